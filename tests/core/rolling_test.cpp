// A disk on a flat wall under gravity rotated by theta (the bed frame of the tilt experiment).
// With W_tt = 3 W_nn for a uniform disk, it rolls without slip with acceleration (2/3) g
// sin(theta) while tan(theta) < 3 mu, and otherwise slides with g (sin(theta) - mu cos(theta))
// while friction spins it up at 2 mu g cos(theta) / R.
#include <gtest/gtest.h>

#include <cmath>

#include "nscd/world.hpp"

namespace nscd {
namespace {

struct Incline {
  World world;
  BodyId disk;
};

Incline make_incline(double theta, double friction, double radius) {
  WorldSettings settings;
  settings.friction = friction;
  settings.gravity = Vec2(std::sin(theta), -std::cos(theta));
  World world = World::create(settings).value();
  EXPECT_TRUE(world.add_wall(WallDef{Vec2(0.0, 0.0), Vec2(0.0, 1.0)}).ok());
  DiskDef def;
  def.radius = radius;
  def.position = Vec2(0.0, radius);
  const BodyId disk = world.add_disk(def).value();
  return {std::move(world), disk};
}

double degrees(double value) {
  return value * kPi / 180.0;
}

TEST(Rolling, RollsWithoutSlipBelowThreshold) {
  const double theta = degrees(20.0);
  const double radius = 0.45;
  Incline incline = make_incline(theta, 0.5, radius);
  for (int k = 0; k < 500; ++k) incline.world.step();
  const double t = incline.world.time();
  const double expected_speed = 2.0 / 3.0 * std::sin(theta) * t;
  EXPECT_NEAR(incline.world.velocity(incline.disk).x(), expected_speed, 1e-9);
  EXPECT_NEAR(incline.world.velocity(incline.disk).y(), 0.0, 1e-9);
  // Rolling to +x is a clockwise spin: w R = -v.
  EXPECT_NEAR(incline.world.angular_velocity(incline.disk) * radius, -expected_speed, 1e-9);
  EXPECT_NEAR(incline.world.position(incline.disk).x(), 1.0 / 3.0 * std::sin(theta) * t * t, 1e-8);
  // The contact carries the weight's normal part and the friction that rolling needs.
  const auto contacts = incline.world.active_contacts();
  ASSERT_EQ(contacts.size(), 1u);
  const double mass = disk_mass(radius);
  EXPECT_NEAR(contacts[0].normal_force, mass * std::cos(theta), 1e-9);
  EXPECT_NEAR(std::abs(contacts[0].tangential_force), mass * std::sin(theta) / 3.0, 1e-9);
  EXPECT_LT(std::abs(contacts[0].tangential_force), 0.5 * contacts[0].normal_force);
}

TEST(Rolling, SlidesAboveThresholdWithFrictionSpinUp) {
  const double theta = degrees(60.0);
  const double mu = 0.5;
  const double radius = 0.5;
  Incline incline = make_incline(theta, mu, radius);
  for (int k = 0; k < 500; ++k) incline.world.step();
  const double t = incline.world.time();
  EXPECT_NEAR(incline.world.velocity(incline.disk).x(),
              (std::sin(theta) - mu * std::cos(theta)) * t, 1e-9);
  EXPECT_NEAR(incline.world.angular_velocity(incline.disk),
              -2.0 * mu * std::cos(theta) / radius * t, 1e-9);
  const auto contacts = incline.world.active_contacts();
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NEAR(std::abs(contacts[0].tangential_force), mu * contacts[0].normal_force, 1e-12);
}

// Slip speed at the contact point, v + w R, after a while on the incline.
double slip_speed(double tan_theta, double mu) {
  Incline incline = make_incline(std::atan(tan_theta), mu, 0.5);
  for (int k = 0; k < 200; ++k) incline.world.step();
  return incline.world.velocity(incline.disk).x() +
         incline.world.angular_velocity(incline.disk) * 0.5;
}

class RollSlideThreshold : public ::testing::TestWithParam<double> {};

TEST_P(RollSlideThreshold, SwitchesAtTanThetaEqualsThreeMu) {
  const double mu = GetParam();
  EXPECT_NEAR(slip_speed(3.0 * mu * 0.98, mu), 0.0, 1e-9);
  // Above the threshold the slip grows as g (sin - 3 mu cos) t.
  const double theta = std::atan(3.0 * mu * 1.02);
  const double expected = (std::sin(theta) - 3.0 * mu * std::cos(theta)) * 200 * 0.02;
  EXPECT_GT(expected, 1e-4);
  EXPECT_NEAR(slip_speed(3.0 * mu * 1.02, mu), expected, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Frictions, RollSlideThreshold, ::testing::Values(0.1, 0.3, 0.5));

}  // namespace
}  // namespace nscd
