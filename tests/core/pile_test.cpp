// A pile of a few hundred disks at rest on the rough base: the base carries the whole weight.
#include <gtest/gtest.h>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"

namespace nscd {
namespace {

TEST(RestingPile, BaseCarriesTheTotalWeight) {
  WorldSettings settings;
  settings.periodic_width = 20.0;
  World world = World::create(settings).value();
  BedSettings bed;
  bed.grains = 300;
  bed.width = 20.0;
  bed.seed = 3;
  const BedReport report = prepare_bed(world, bed).value();
  ASSERT_TRUE(report.settled);
  // Let the last creep die out, then read one step's forces.
  for (int k = 0; k < 200; ++k) world.step();

  double weight = 0.0;
  for (int i = 0; i < world.body_count(); ++i) {
    if (!world.is_fixed(BodyId{i})) weight += disk_mass(world.radius(BodyId{i}));
  }
  double carried = 0.0;  // upward force of the base on the pile
  for (const ContactView& c : world.active_contacts()) {
    const bool a_fixed = world.is_fixed(c.a);
    const bool b_fixed = world.is_fixed(c.b);
    if (a_fixed == b_fixed) continue;
    // Force on b from a is f_N n + f_T t, t = (-n_y, n_x).
    const double force_on_b_y = c.normal_force * c.normal.y() + c.tangential_force * c.normal.x();
    carried += a_fixed ? force_on_b_y : -force_on_b_y;
  }
  EXPECT_NEAR(carried / weight, 1.0, 1e-3) << "weight " << weight << ", carried " << carried;
  EXPECT_GT(report.height, 10.0);
  EXPECT_GT(report.solid_fraction, 0.75);
  EXPECT_LT(report.solid_fraction, 0.92);
}

}  // namespace
}  // namespace nscd
