// Invalid settings are rejected with the field named, never a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"
#include "support/field_errors.hpp"

namespace nscd {
namespace {

using test_support::names_field;

TEST(Settings, DefaultsAreValid) {
  EXPECT_TRUE(validate(WorldSettings{}).ok());
  EXPECT_TRUE(validate(BedSettings{}).ok());
}

TEST(Settings, EveryBadFieldIsNamed) {
  WorldSettings settings;
  settings.time_step = -1.0;
  settings.theta = 0.2;
  settings.friction = std::numeric_limits<double>::quiet_NaN();
  settings.solver.tolerance = 0.0;
  settings.solver.max_sweeps = 0;
  settings.solver.strip_width = 0.5;
  settings.solver.min_contacts_per_thread = -1;
  settings.threads = 0;
  const Status status = validate(settings);
  EXPECT_TRUE(names_field(status, "time_step"));
  EXPECT_TRUE(names_field(status, "theta"));
  EXPECT_TRUE(names_field(status, "friction"));
  EXPECT_TRUE(names_field(status, "solver.tolerance"));
  EXPECT_TRUE(names_field(status, "solver.max_sweeps"));
  EXPECT_TRUE(names_field(status, "solver.strip_width"));
  EXPECT_TRUE(names_field(status, "solver.min_contacts_per_thread"));
  EXPECT_TRUE(names_field(status, "threads"));
  const Result<World> world = World::create(settings);
  ASSERT_FALSE(world.ok());
  EXPECT_EQ(world.status().errors().size(), status.errors().size());
}

TEST(Settings, BadBodiesAreRefused) {
  WorldSettings settings;
  settings.periodic_width = 3.0;
  World world = World::create(settings).value();
  DiskDef nan_radius;
  nan_radius.radius = std::nan("");
  EXPECT_TRUE(names_field(world.add_disk(nan_radius).status(), "radius"));
  DiskDef too_wide;
  too_wide.radius = 1.0;  // 2 (2 r + alert) = 4.1 > 3
  EXPECT_TRUE(names_field(world.add_disk(too_wide).status(), "radius"));
  DiskDef far;
  far.position = Vec2(std::numeric_limits<double>::infinity(), 0.0);
  EXPECT_TRUE(
      names_field(far.position.allFinite() ? Status{} : world.add_disk(far).status(), "position"));
  EXPECT_FALSE(world.add_wall(WallDef{Vec2(0, 0), Vec2(0, 0)}).ok());
  EXPECT_EQ(world.body_count(), 0);
  EXPECT_FALSE(world.set_friction(-0.1).ok());
  EXPECT_EQ(world.settings().friction, 0.5);
}

TEST(Settings, BedMessagesGiveTheRangeAndTheUnit) {
  BedSettings bed;
  bed.size_ratio = 0.5;
  bed.max_settle_time = std::numeric_limits<double>::quiet_NaN();
  const Status status = validate(bed);
  ASSERT_EQ(status.errors().size(), 2u);
  EXPECT_EQ(status.errors()[0].message, "must be a number in [1, 3]");
  EXPECT_EQ(status.errors()[1].message, "must be a number in (0, 1e5] sqrt(D/g)");
}

TEST(Settings, BedRejectsAMismatchedWorld) {
  WorldSettings settings;
  settings.periodic_width = 10.0;
  World world = World::create(settings).value();
  BedSettings bed;
  bed.width = 12.0;
  bed.grains = 0;
  const Result<BedReport> report = prepare_bed(world, bed);
  ASSERT_FALSE(report.ok());
  EXPECT_TRUE(names_field(report.status(), "width"));
  EXPECT_TRUE(names_field(report.status(), "grains"));
}

}  // namespace
}  // namespace nscd
