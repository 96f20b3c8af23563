// Two disks meeting head-on with zero restitution: the shock leaves no normal relative
// velocity, and momentum is conserved.
#include <gtest/gtest.h>

#include "nscd/world.hpp"

namespace nscd {
namespace {

struct Pair {
  World world;
  BodyId left;
  BodyId right;
};

// Disks of radii 0.5 and 0.4 approaching at 1.5 D per time unit; `gap` is their initial gap.
Pair make_pair(double gap, double friction = 0.5) {
  WorldSettings settings;
  settings.gravity = Vec2(0.0, 0.0);
  settings.friction = friction;
  World world = World::create(settings).value();
  DiskDef left;
  left.radius = 0.5;
  left.velocity = Vec2(1.0, 0.0);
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

TEST(HeadOnCollision, FrictionlessPairHasNoTangentialImpulse) {
  Pair pair = make_pair(0.5 * 0.02 * 1.5, 0.0);
  pair.world.step();
  for (const ContactView& contact : pair.world.active_contacts()) {
    EXPECT_EQ(contact.tangential_force, 0.0);
  }
}

}  // namespace
}  // namespace nscd
