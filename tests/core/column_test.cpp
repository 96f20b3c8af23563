// A column of k equal disks dropped onto a wall from small gaps: the inelastic shocks leave it at
// rest, the contact below disk i carrying the weight of the k - i disks from i up, and the
// column does not sink into itself.
#include <gtest/gtest.h>

#include <algorithm>

#include "nscd/world.hpp"

namespace nscd {
namespace {

constexpr int kDisks = 10;

// Disk i starts `gap` above disk i - 1 (the lowest `gap` above the wall).
World make_column(double gap, SolverMethod method = SolverMethod::gauss_seidel) {
  WorldSettings settings;
  settings.solver.method = method;
  World world = World::create(settings).value();
  EXPECT_TRUE(world.add_wall(WallDef{Vec2(0.0, 0.0), Vec2(0.0, 1.0)}).ok());
  for (int i = 0; i < kDisks; ++i) {
    DiskDef def;
    def.position = Vec2(0.0, 0.5 + i * (1.0 + gap) + gap);
    EXPECT_TRUE(world.add_disk(def).ok());
  }
  return world;
}

// Dropped from gaps of 0.05 D: the disks fall together until the lowest meets the wall, then
// stop one on the other with no rebound (zero restitution), and rest.
void expect_rest_under_the_weight_above(World& world) {
  double fastest = 0.0;  // the column's kinetic energy, in m g D (a disk's mass is 1)
  for (int k = 0; k < 300; ++k) {
    world.step();
    fastest = std::max(fastest, world.kinetic_energy());
  }
  ASSERT_GT(fastest, 0.1);  // a fall of 0.05 D: v^2 / 2 = 0.05 per disk before the first shock
  EXPECT_LT(world.kinetic_energy(), 1e-10);
  EXPECT_NEAR(world.position(BodyId{kDisks - 1}).y(), kDisks - 0.5, 1e-3);
  const auto contacts = world.active_contacts();
  ASSERT_EQ(contacts.size(), static_cast<std::size_t>(kDisks));
  for (const ContactView& contact : contacts) {
    // The upper body of the contact is b for disk pairs and a for the wall contact.
    const int upper =
        contact.wall.valid() ? contact.a.index : std::max(contact.a.index, contact.b.index);
    const double weight_above = kDisks - upper;  // each disk has m = 1 in these units
    EXPECT_NEAR(contact.normal_force, weight_above, 2e-3 * weight_above)
        << "contact under disk " << upper;
  }
}

TEST(RestingColumn, NormalForcesEqualWeightAbove) {
  World world = make_column(0.05);
  expect_rest_under_the_weight_above(world);
}

// The column's load crosses ten contacts: the accelerated solver's steps along its directions
// must end on the same static solution.
TEST(RestingColumn, TheAcceleratedSolverFindsTheSameForces) {
  World world = make_column(0.05, SolverMethod::nonsmooth_cg);
  expect_rest_under_the_weight_above(world);
}

TEST(RestingColumn, PenetrationStaysBelowAThousandthOverTenThousandSteps) {
  World world = make_column(0.0);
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
