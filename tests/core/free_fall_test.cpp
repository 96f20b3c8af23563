// A free disk falls as x(t) = x0 + v0 t + g t^2 / 2 at the step points: the theta = 1/2 scheme
// integrates a constant acceleration exactly.
#include <gtest/gtest.h>

#include "nscd/world.hpp"

namespace nscd {
namespace {

TEST(FreeFall, MatchesParabolaAtStepPoints) {
  WorldSettings settings;
  settings.time_step = 0.01;
  settings.gravity = Vec2(0.0, -1.0);
  World world = World::create(settings).value();
  DiskDef disk;
  disk.position = Vec2(1.0, 100.0);
  disk.velocity = Vec2(0.3, 2.0);
  disk.radius = 0.4;
  const BodyId id = world.add_disk(disk).value();

  for (int k = 1; k <= 1000; ++k) {
    world.step();
    const double t = k * settings.time_step;
    ASSERT_NEAR(world.position(id).x(), 1.0 + 0.3 * t, 1e-10) << "step " << k;
    ASSERT_NEAR(world.position(id).y(), 100.0 + 2.0 * t - 0.5 * t * t, 1e-10) << "step " << k;
    ASSERT_NEAR(world.velocity(id).y(), 2.0 - t, 1e-10) << "step " << k;
  }
  EXPECT_NEAR(world.time(), 10.0, 1e-12);
}

TEST(FreeFall, TiltedGravityAcceleratesAlongIt) {
  WorldSettings settings;
  const double theta = 0.3;
  settings.gravity = Vec2(std::sin(theta), -std::cos(theta));
  World world = World::create(settings).value();
  const BodyId id = world.add_disk(DiskDef{}).value();
  for (int k = 0; k < 500; ++k) world.step();
  const double t = world.time();
  EXPECT_NEAR(world.position(id).x(), 0.5 * std::sin(theta) * t * t, 1e-10);
  EXPECT_NEAR(world.position(id).y(), -0.5 * std::cos(theta) * t * t, 1e-10);
}

}  // namespace
}  // namespace nscd
