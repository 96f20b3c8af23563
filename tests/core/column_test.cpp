// A column of k equal disks resting on a wall: the contact below disk i carries the weight of
// the k - i disks from i up, and the column does not sink into itself.
#include <gtest/gtest.h>

#include <algorithm>

#include "nscd/world.hpp"

namespace nscd {
namespace {

constexpr int kDisks = 10;

World make_column() {
  WorldSettings settings;
  World world = World::create(settings).value();
  EXPECT_TRUE(world.add_wall(WallDef{Vec2(0.0, 0.0), Vec2(0.0, 1.0)}).ok());
  for (int i = 0; i < kDisks; ++i) {
    DiskDef def;
    def.position = Vec2(0.0, 0.5 + i);
    EXPECT_TRUE(world.add_disk(def).ok());
  }
  return world;
}

TEST(RestingColumn, NormalForcesEqualWeightAbove) {
  World world = make_column();
  for (int k = 0; k < 200; ++k) world.step();
  const auto contacts = world.active_contacts();
  ASSERT_EQ(contacts.size(), static_cast<std::size_t>(kDisks));
  for (const ContactView& contact : contacts) {
    // The upper body of the contact is b for disk pairs and a for the wall contact.
    const int upper =
        contact.wall.valid() ? contact.a.index : std::max(contact.a.index, contact.b.index);
    const double weight_above = kDisks - upper;  // each disk has m = 1 in these units
    EXPECT_NEAR(contact.normal_force, weight_above, 2e-3 * weight_above)
        << "contact under disk " << upper;
    EXPECT_NEAR(contact.tangential_force, 0.0, 1e-9);
  }
}

TEST(RestingColumn, PenetrationStaysBelowAThousandthOverTenThousandSteps) {
  World world = make_column();
  double deepest = 0.0;
  for (int k = 0; k < 10000; ++k) {
    world.step();
    for (const ContactView& contact : world.active_contacts()) {
      deepest = std::min(deepest, contact.gap);
    }
  }
  EXPECT_GT(deepest, -1e-3);
  EXPECT_NEAR(world.position(BodyId{kDisks - 1}).y(), kDisks - 0.5, 1e-3);
  EXPECT_LT(world.kinetic_energy(), 1e-10);
}

}  // namespace
}  // namespace nscd
