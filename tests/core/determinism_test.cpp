// The same parameters and seed give bit-identical states; another seed gives another state;
// the number of threads sweeping the strips changes nothing.
#include <gtest/gtest.h>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"
#include "solver/batch_sweep.hpp"
#include "support/small_beds.hpp"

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

using test_support::dropping_pile;

// The pile after 150 steps, while grains still move.
std::uint64_t drop_hash(int threads, double strip_width, bool symmetric, bool vector = true,
                        SolverMethod method = SolverMethod::gauss_seidel) {
  WorldSettings settings;
  settings.solver.method = method;
  settings.solver.strip_width = strip_width;
  settings.solver.symmetric = symmetric;
  settings.solver.min_contacts_per_thread = 0;  // so small a bed is shared all the same
  settings.solver.vector_sweep = vector;
  settings.threads = threads;
  World world = dropping_pile(settings);
  int long_solves = 0;
  for (int step = 0; step < 150; ++step) long_solves += world.step().sweeps > 16 ? 1 : 0;
  // The vector update starts after 5 scalar sweeps, the team after 16: the pile needs more.
  EXPECT_GT(long_solves, 20);
  EXPECT_GT(world.kinetic_energy(), 0.0);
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

// Solved in 5 strips of 4 D, which really change the sweep order (another hash than one
// strip); one, two or three threads give the same bits, forward and with backward sweeps.
TEST(Determinism, ThreadCountDoesNotChangeTheBits) {
  const std::uint64_t one_thread = drop_hash(1, 4.0, false);
  EXPECT_NE(drop_hash(1, 1e6, false), one_thread);
  EXPECT_EQ(drop_hash(2, 4.0, false), one_thread);
  EXPECT_EQ(drop_hash(3, 4.0, false), one_thread);
  const std::uint64_t symmetric = drop_hash(1, 4.0, true);
  EXPECT_NE(symmetric, one_thread);
  EXPECT_EQ(drop_hash(2, 4.0, true), symmetric);
}

// The AVX2 update of four contacts at once and the scalar one, one after the other, give the
// same bits, on one and two threads, forward and symmetric.
TEST(Determinism, VectorAndScalarUpdatesGiveTheSameBits) {
  if (!detail::vector_sweep_available()) GTEST_SKIP() << "this processor has no AVX2";
  for (const bool symmetric : {false, true}) {
    const std::uint64_t scalar = drop_hash(1, 4.0, symmetric, false);
    EXPECT_EQ(drop_hash(1, 4.0, symmetric, true), scalar) << "symmetric " << symmetric;
    EXPECT_EQ(drop_hash(2, 4.0, symmetric, true), scalar) << "symmetric " << symmetric;
  }
}

// The accelerated solver's step after each sweep is shared among the team by groups and by
// slices of the states, its beta added in group order: two threads and the scalar update give
// the bits of one thread and the vector update, and not those of Gauss–Seidel alone.
TEST(Determinism, TheAcceleratedSolverKeepsTheBitsOnAnyThreadCount) {
  const SolverMethod accelerated = SolverMethod::nonsmooth_cg;
  const std::uint64_t one_thread = drop_hash(1, 4.0, false, true, accelerated);
  EXPECT_NE(one_thread, drop_hash(1, 4.0, false));
  EXPECT_EQ(drop_hash(2, 4.0, false, true, accelerated), one_thread);
  if (detail::vector_sweep_available()) {
    EXPECT_EQ(drop_hash(1, 4.0, false, false, accelerated), one_thread);
  }
}

// The other tests compare two runs of one build. These hashes were those of this engine (bed
// protocol 5) when they were pinned, in the release and the sanitizer builds alike, on the
// scalar and the AVX2 update: a change of the engine's results, or of the compiler's or the
// maths library's arithmetic, shows here. Pin them again only for a change of the results
// made on purpose, and say so in its commit.
TEST(Determinism, PinnedStateHashesOfAPileAndARain) {
  EXPECT_EQ(drop_hash(1, 4.0, false), 0x2c272e5723b57a61ull)
      << std::hex << drop_hash(1, 4.0, false);
  EXPECT_EQ(rain_hash(5, SweepOrder::ordered), 0x0a4b769cbf905c83ull)
      << std::hex << rain_hash(5, SweepOrder::ordered);
}

// A clone taken mid-pile steps on with the bits of the original, shuffled order (the clone
// carries the order's generator) and two threads (it brings a team of its own) included.
TEST(Determinism, ACloneStepsOnWithTheSameBits) {
  for (const int threads : {1, 2}) {
    WorldSettings settings;
    settings.solver.order = SweepOrder::shuffled;
    settings.threads = threads;
    World world = dropping_pile(settings);
    for (int step = 0; step < 60; ++step) world.step();
    World copy = world.clone();
    EXPECT_EQ(copy.state_hash(), world.state_hash());
    EXPECT_EQ(copy.step_count(), world.step_count());
    for (int step = 0; step < 90; ++step) {
      world.step();
      copy.step();
    }
    EXPECT_EQ(copy.state_hash(), world.state_hash()) << threads << " threads";
    EXPECT_GT(world.kinetic_energy(), 0.0);
  }
}

}  // namespace
}  // namespace nscd
