// The avalanche from its start to its arrest (TiltSettings::cycles): what the field measures of
// a tilted bed after the onset (Daerr & Douady, Nature 399, 241, 1999; Pouliquen, Phys. Fluids
// 11, 542, 1999). The tilt feeds an AvalancheTrack every step from the start of the episode of
// motion that becomes the avalanche until the bed is at rest again by the bed's settle
// criterion, and turns it into an Avalanche. The track is plain data, fed by plain samples, so
// that it goes into a checkpoint and can be fed a synthetic motion in a test.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "nscd/types.hpp"

namespace nscd {

/// A free grain at the end of a step, as the track reads it.
struct GrainSample {
  Vec2 position{0.0, 0.0};  ///< x wrapped into the period
  Vec2 velocity{0.0, 0.0};
  double mass = 1.0;  ///< in m, the mass of a disk of diameter D
};

/// Mean v_x of the free grains in slabs of 1 D: slab k holds the grains whose centre lies in
/// [k, k + 1) D above the base's line y = 0. Slabs without a grain give 0.
struct VelocityProfile {
  double time = 0.0;  ///< since the avalanche's start, in sqrt(D/g)
  double theta = 0.0;
  double energy = 0.0;  ///< mean kinetic energy per free grain, in m g D
  std::vector<double> vx;
};

/// The profile of `grains` (grains below y = 0 go to slab 0).
std::vector<double> velocity_profile(std::span<const GrainSample> grains);

/// The depth of the flowing layer, in D: from the surface at `surface_height` down to the bottom
/// of the lowest slab moving at least `fraction` of the fastest slab's |v_x| (0 without motion).
double flowing_depth(std::span<const double> vx, double surface_height, double fraction = 0.1);

/// One avalanche, from the start of its episode of motion (the energy rising above
/// OnsetSettings::energy) to its stop: the first fall of the energy below that level after
/// which it stays below for OnsetSettings::persistence_time, the mirror of the onset's
/// persistence. Bursts above the level after the stop and before the bed's rest (by the settle
/// criterion) was proven are its aftershocks.
struct Avalanche {
  double theta_start = 0.0;  ///< where the episode began: theta_c for the first avalanche
  double theta_stop = 0.0;   ///< where it stopped
  std::int64_t start_step = 0;
  std::int64_t stop_step = 0;
  double duration = 0.0;  ///< (stop_step - start_step) h, in sqrt(D/g)
  double peak_energy = 0.0;
  double theta_peak = 0.0;
  double peak_time = 0.0;  ///< since the start, in sqrt(D/g)
  /// Work of gravity on the free grains from the start to the rest, per free grain, in m g D:
  /// the potential energy the flow released (and dissipated, since it ends at rest).
  double energy_released = 0.0;
  /// Free grains displaced by more than 1 D from the start to the rest (unwrapped in x).
  int mobilised = 0;
  /// flowing_depth of the profile at the peak, below the surface at the start.
  double flowing_depth = 0.0;
  double height_before = 0.0;  ///< surface_height at the start, in D
  double height_after = 0.0;   ///< and at rest
  /// The slope where the rest was proven (the tilt back goes on until then): the slope the next
  /// rise starts from.
  double rest_theta = 0.0;
  /// False when the run ended at arrest_time_max with the bed still moving; stop_step and
  /// theta_stop are then the last step's.
  bool arrested = false;
  int aftershocks = 0;
  VelocityProfile peak_profile;
  /// At 1, 2, 4, 8 ... sqrt(D/g) after the start, until it stops.
  std::vector<VelocityProfile> profiles;
};

/// What the tilt knows of the avalanche under way: with the samples, all it needs to go on.
struct AvalancheTrack {
  std::int64_t start_step = 0;
  double theta_start = 0.0;
  double height_before = 0.0;
  std::vector<Vec2> displacement;   ///< per free grain since the start, unwrapped
  std::vector<Vec2> last_position;  ///< per free grain at the last step, wrapped
  double work = 0.0;                ///< of gravity since the start, per free grain
  double peak_energy = 0.0;
  double theta_peak = 0.0;
  std::int64_t peak_step = 0;
  VelocityProfile peak_profile;
  std::vector<VelocityProfile> profiles;
  /// The last step whose energy fell to the episode level from above, and its slope.
  std::int64_t end_step = 0;
  double end_theta = 0.0;
  bool moving = true;    ///< the last step's energy was above the episode level
  bool stopped = false;  ///< below it for the persistence time since end_step
  int aftershocks = 0;
  /// Consecutive steps, up to the last, below the settle energy.
  std::int64_t calm_steps = 0;
};

/// A track that starts at the end of step `step` at slope `theta`, with the grains then.
AvalancheTrack begin_avalanche(std::int64_t step, double theta, std::span<const GrainSample> grains,
                               double surface_height);

/// One step of the avalanche under way.
struct AvalancheStep {
  std::int64_t step = 0;  ///< consecutive after the track's start_step
  double theta = 0.0;
  double energy = 0.0;          ///< mean kinetic energy per free grain, in m g D
  Vec2 gravity{0.0, -1.0};      ///< of the step, in g
  double time_step = 0.0;       ///< h, in sqrt(D/g)
  double width = 0.0;           ///< the period in x, for the displacement's minimum image
  double episode_energy = 0;    ///< OnsetSettings::energy: the level that starts and stops it
  double persistence_time = 0;  ///< OnsetSettings::persistence_time, in sqrt(D/g)
  double settle_energy = 0;     ///< BedSettings::settle_energy
};

/// Feeds the step; `grains` in the order of begin_avalanche.
void observe(AvalancheTrack& track, const AvalancheStep& step, std::span<const GrainSample> grains);

/// The avalanche of `track` once it has ended (the rest proven, `arrested`, or the run's limit).
Avalanche finish_avalanche(const AvalancheTrack& track, const AvalancheStep& last,
                           double surface_height, bool arrested);

}  // namespace nscd
