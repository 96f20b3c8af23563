// Two disks meeting head-on with zero restitution: the shock leaves no normal relative
// velocity, and momentum is conserved; a spinning one slides on the other with Coulomb's
// friction, and keeps its spin without friction.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nscd/world.hpp"

namespace nscd {
namespace {

struct Pair {
  World world;
  BodyId left;
  BodyId right;
};

// Disks of radii 0.5 and 0.4 approaching at 1.5 D per time unit; `gap` is their initial gap,
// `spin` the left one's angular velocity.
Pair make_pair(double gap, double friction = 0.5, double spin = 0.0) {
  WorldSettings settings;
  settings.gravity = Vec2(0.0, 0.0);
  settings.friction = friction;
  World world = World::create(settings).value();
  DiskDef left;
  left.radius = 0.5;
  left.velocity = Vec2(1.0, 0.0);
  left.angular_velocity = spin;
  DiskDef right;
  right.radius = 0.4;
  right.position = Vec2(0.9 + gap, 0.0);
  right.velocity = Vec2(-0.5, 0.0);
  const BodyId l = world.add_disk(left).value();
  const BodyId r = world.add_disk(right).value();
  return {std::move(world), l, r};
}

double momentum(const Pair& pair) {
  return disk_mass(0.5) * pair.world.velocity(pair.left).x() +
         disk_mass(0.4) * pair.world.velocity(pair.right).x();
}

TEST(HeadOnCollision, TouchingAtPredictionLeavesNoRelativeVelocity) {
  // Gap chosen so the disks touch exactly at the predicted configuration X + h/2 V.
  Pair pair = make_pair(0.5 * 0.02 * 1.5);
  const double before = momentum(pair);
  pair.world.step();
  const double relative = pair.world.velocity(pair.right).x() - pair.world.velocity(pair.left).x();
  EXPECT_NEAR(relative, 0.0, 1e-12);
  EXPECT_NEAR(momentum(pair), before, 1e-12);
  const double common = before / (disk_mass(0.5) + disk_mass(0.4));
  EXPECT_NEAR(pair.world.velocity(pair.left).x(), common, 1e-12);
  EXPECT_NEAR(pair.world.angular_velocity(pair.left), 0.0, 1e-15);
}

TEST(HeadOnCollision, OpenGapClosesWithinTheStepThenStops) {
  // Predicted gap 0.01: the shock lets the gap close at exactly g / h, and the next step stops
  // the approach with no rebound.
  Pair pair = make_pair(0.01 + 0.5 * 0.02 * 1.5);
  const double before = momentum(pair);
  pair.world.step();
  double relative = pair.world.velocity(pair.right).x() - pair.world.velocity(pair.left).x();
  EXPECT_NEAR(relative, -0.01 / 0.02, 1e-12);
  pair.world.step();
  relative = pair.world.velocity(pair.right).x() - pair.world.velocity(pair.left).x();
  EXPECT_NEAR(relative, 0.0, 1e-12);
  EXPECT_NEAR(momentum(pair), before, 1e-12);
  const double gap = pair.world.position(pair.right).x() - pair.world.position(pair.left).x() - 0.9;
  EXPECT_GT(gap, -1e-12);
  for (int k = 0; k < 10; ++k) pair.world.step();
  relative = pair.world.velocity(pair.right).x() - pair.world.velocity(pair.left).x();
  EXPECT_NEAR(relative, 0.0, 1e-12);
}

// The left disk spins at 20 rad per time unit: its contact point slides upward on the right
// disk at 0.5 * 20 = 10 D per time unit. The normal impulse is that of the plain shock, P_N =
// m_red * 1.5 (for disks the tangential impulse does not load the normal direction). Sticking
// would need the tangential impulse 10 / W_tt, W_tt = 1/m1 + 1/m2 + r1^2/I1 + r2^2/I2 =
// 3 / m_red, that is m_red * 10 / 3, above mu P_N = 0.75 m_red: the disks slide, and P_T =
// mu P_N, downward on the left disk.
constexpr double kSpin = 20.0;

TEST(HeadOnCollision, FrictionlessPairLeavesTheSpinAlone) {
  Pair pair = make_pair(0.5 * 0.02 * 1.5, 0.0, kSpin);
  pair.world.step();
  const std::vector<ContactView> contacts = pair.world.active_contacts();
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_GT(contacts[0].normal_force, 0.0);
  EXPECT_EQ(contacts[0].tangential_force, 0.0);
  EXPECT_EQ(pair.world.angular_velocity(pair.left), kSpin);
  EXPECT_EQ(pair.world.angular_velocity(pair.right), 0.0);
  EXPECT_EQ(pair.world.velocity(pair.left).y(), 0.0);
}

TEST(HeadOnCollision, SpinningDiskSlidesWithCoulombFriction) {
  const double mu = 0.5;
  Pair pair = make_pair(0.5 * 0.02 * 1.5, mu, kSpin);
  pair.world.step();
  const std::vector<ContactView> contacts = pair.world.active_contacts();
  ASSERT_EQ(contacts.size(), 1u);
  const double m1 = disk_mass(0.5);
  const double m2 = disk_mass(0.4);
  const double normal_impulse = m1 * m2 / (m1 + m2) * 1.5;
  const double friction_impulse = mu * normal_impulse;
  // On the Coulomb cone's edge, opposing the slip.
  EXPECT_NEAR(std::abs(contacts[0].tangential_force), mu * contacts[0].normal_force, 1e-12);
  EXPECT_NEAR(contacts[0].normal_force * 0.02, normal_impulse, 1e-12);
  EXPECT_NEAR(pair.world.angular_velocity(pair.left),
              kSpin - 0.5 * friction_impulse / disk_inertia(0.5), 1e-9);
  EXPECT_NEAR(pair.world.angular_velocity(pair.right), -0.4 * friction_impulse / disk_inertia(0.4),
              1e-9);
  EXPECT_NEAR(pair.world.velocity(pair.left).y(), -friction_impulse / m1, 1e-12);
  EXPECT_NEAR(pair.world.velocity(pair.right).y(), friction_impulse / m2, 1e-12);
}

}  // namespace
}  // namespace nscd
