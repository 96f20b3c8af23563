// The same parameters and seed give bit-identical states; another seed gives another state.
#include <gtest/gtest.h>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"

namespace nscd {
namespace {

std::uint64_t rain_hash(std::uint64_t seed, SweepOrder order) {
  WorldSettings settings;
  settings.periodic_width = 10.0;
  settings.solver.order = order;
  settings.solver.order_seed = seed;
  World world = World::create(settings).value();
  BedSettings bed;
  bed.grains = 120;
  bed.width = 10.0;
  bed.seed = seed;
  bed.max_settle_time = 30.0;
  EXPECT_TRUE(prepare_bed(world, bed).ok());
  return world.state_hash();
}

TEST(Determinism, SameSeedGivesIdenticalStates) {
  EXPECT_EQ(rain_hash(5, SweepOrder::ordered), rain_hash(5, SweepOrder::ordered));
  EXPECT_EQ(rain_hash(5, SweepOrder::shuffled), rain_hash(5, SweepOrder::shuffled));
}

TEST(Determinism, OtherSeedOrOrderGivesOtherStates) {
  EXPECT_NE(rain_hash(5, SweepOrder::ordered), rain_hash(6, SweepOrder::ordered));
  EXPECT_NE(rain_hash(5, SweepOrder::ordered), rain_hash(5, SweepOrder::shuffled));
}

}  // namespace
}  // namespace nscd
