// The protocols that bring the free grains of a bed onto its base (experiment/bed.hpp), each
// in its own file; bed.cpp chooses one and settles what it built.
#pragma once

#include <cstdint>

#include "nscd/experiment/bed.hpp"
#include "nscd/random.hpp"
#include "nscd/status.hpp"
#include "nscd/world.hpp"

namespace nscd::detail {

/// A diameter uniform in [d_min, size_ratio d_min] with mean 1.
double draw_diameter(Random& random, double size_ratio);

/// The largest diameter of the distribution, size_ratio d_min.
double largest_diameter(double size_ratio);

/// lattice_drop: the free grains on a loose lattice of sites a little wider than the largest
/// grain, starting just above the base, filled in a random order and jittered so that no two
/// grains touch, with small random velocities. No step is taken.
Status add_lattice_drop(World& world, const BedSettings& settings, Random& random);

/// deposit: each grain in turn at its lowest stable place on the surface of the grains
/// already placed (the base first), at rest. No step is taken.
Status add_deposit(World& world, const BedSettings& settings, Random& random);

/// How the rain's steps ended.
struct RainOutcome {
  std::int64_t steps = 0;
  bool stopped = false;  ///< progress.should_stop asked for it
  Status status;         ///< a grain the world refused
};

/// rain: steps the world while the grains enter, until the last one has; settling the rest is
/// the caller's.
RainOutcome rain_grains(World& world, const BedSettings& settings, Random& random,
                        const SettleProgress& progress);

}  // namespace nscd::detail
