// The small beds that several core suites run: a pile dropped on a floor (the determinism and
// checkpoint tests) and the 300-grain tilt (the tilt and checkpoint tests).
#pragma once

#include "nscd/experiment/bed.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/random.hpp"
#include "nscd/world.hpp"

namespace nscd::test_support {

/// 160 disks (diameters in [0.8, 1.2]) over a floor, 20 D wide, in a loose lattice of rows of
/// 16 with sideways velocities, solved with at most 200 sweeps per step: dropped, they collide
/// for a few hundred steps and form a pile. `settings` gives the rest (threads, strips, ...).
inline World dropping_pile(WorldSettings settings) {
  settings.periodic_width = 20.0;
  settings.solver.max_sweeps = 200;
  World world = World::create(settings).value();
  world.add_wall({}).value();
  Random random(9);
  for (int k = 0; k < 160; ++k) {
    const int row = k / 16, column = k % 16;
    const Vec2 at(1.25 * column + 0.6, 0.6 + 1.25 * row);
    world.add_disk({at, random.uniform(0.4, 0.6), Vec2(random.uniform(-0.5, 0.5), 0.0)}).value();
  }
  return world;
}

/// A deposit (the run default's protocol) of `grains` grains in a period of `width` D, at rest,
/// in a world of `settings` with that period.
inline World deposit(WorldSettings settings, int grains, double width) {
  settings.periodic_width = width;
  World world = World::create(settings).value();
  BedSettings bed;
  bed.grains = grains;
  bed.width = width;
  bed.preparation = Preparation::deposit;
  prepare_bed(world, bed).value();
  return world;
}

/// A 300-grain bed 20 D wide (seed 2) tilted at 0.02 degrees per unit time up to 40 degrees,
/// with a window of 3 degrees and a snapshot every 0.2: an avalanche in seconds.
inline TiltSettings small_tilt() {
  TiltSettings settings;
  settings.bed.grains = 300;
  settings.bed.width = 20.0;
  settings.bed.seed = 2;
  settings.tilt_rate = 0.02;
  settings.theta_max = 40.0;
  settings.window = 3.0;
  settings.snapshot_every = 0.2;
  return settings;
}

}  // namespace nscd::test_support
