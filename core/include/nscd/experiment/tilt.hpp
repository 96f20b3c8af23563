// The tilt experiment of the paper: a bed prepared by random rain (or given by the user) is
// tilted by rotating gravity in the bed frame, g(theta) = (sin theta, -cos theta), by
// `tilt_rate` degrees per step until a surface avalanche starts (theta_c) or theta_max is
// reached. It records the series of Fig. 1 and the solver's diagnostics, and keeps the contact
// snapshots of the averaging window [theta_c - window, theta_c].
//
// The onset of the avalanche is detected by experiment/onset.hpp. With `cycles` the run goes on
// past the onset: it holds the slope, tilts back until the bed is at rest again (theta_stop),
// and tilts up again for the next avalanche (experiment/avalanche.hpp).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "nscd/experiment/avalanche.hpp"
#include "nscd/experiment/bed.hpp"
#include "nscd/experiment/onset.hpp"
#include "nscd/settings.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"
#include "nscd/types.hpp"
#include "nscd/world.hpp"

namespace nscd {

struct TiltSettings {
  /// The rain; its rest criterion (settle_energy, settle_time, max_settle_time) is also that
  /// of the relaxation before the tilt. A bed that does not come to rest fails the run under
  /// "bed.max_settle_time".
  BedSettings bed;
  /// Engine settings; world.friction is the tilt's mu, world.gravity and periodic_width are
  /// set by the experiment.
  WorldSettings world;
  /// Friction of the rain: the bed is prepared with it and then relaxed with world.friction,
  /// so runs that differ only in mu start from the same packing (and share a cached bed).
  /// The paper does not say how its rain was made; 0.1 gives its solid fraction, 0.82 (a rain
  /// at mu = 0.5 settles at 0.80 and fails far below the paper's 20 degrees: docs/reproduction.md).
  /// Range [0, 10]. Default 0.1.
  double preparation_friction = 0.1;
  /// Gauss–Seidel tolerance of the rain. Its cost is in the impacts of the falling grains on
  /// the growing pile; 1e-3 there gives the packing of 1e-4 (solid fraction and theta_c,
  /// docs/performance.md) in a fifth of the time. The relaxation and the tilt use
  /// world.solver.tolerance. Range (0, 0.1]. Default 1e-3.
  double preparation_tolerance = 1e-3;
  /// Degrees per step. Range (0, 0.1]. Paper: 1e-3.
  double tilt_rate = 1e-3;
  /// Slope at the start, degrees. Range [0, 80).
  double theta_start = 0.0;
  /// The run stops here if no avalanche has started, degrees. Range (theta_start, 80].
  double theta_max = 40.0;
  /// Width of the averaging window below theta_c, degrees. Range (0, 20]. Paper: 3.
  double window = 3.0;
  /// Degrees between two contact snapshots. Range [tilt_rate, window].
  double snapshot_every = 0.1;
  /// Gauss–Seidel tolerance of the snapshots' steps (one every snapshot_every, the window's
  /// and the survey's). The texture is measured on those steps' forces, and the share of
  /// contacts at the Coulomb threshold depends on how far their solve went; the steps between
  /// only carry the bed's motion to the next snapshot, at world.solver.tolerance. A value not
  /// below world.solver.tolerance turns this off. The steps of a loose episode
  /// (episode_tolerance) keep that one. Range (0, 0.1]. Default 1e-4.
  double snapshot_tolerance = 1e-4;
  /// Degrees between two snapshots of the survey: the snapshots kept over the whole tilt,
  /// outside the window too, for the critical contacts' clusters against theta
  /// (analysis/clusters.hpp). Rounded to a multiple of snapshot_every (at least one), so that
  /// the survey's snapshots are snapshots of the window where they fall in it; 0 keeps none.
  /// Range [0, 80]. Default 0.5.
  double survey_every = 0.5;
  /// Steps between two points of the series. Range [1, 10000].
  int series_every = 1;
  OnsetSettings onset;
  /// Gauss–Seidel tolerance of the steps of an episode of motion (the energy above
  /// onset.energy). The run keeps a copy of the world at each episode's start; an episode that
  /// dies is rerun from there at world.solver.tolerance, so every step up to theta_c, the
  /// window's snapshots and the precursors are those of a run at that tolerance throughout,
  /// and only the avalanche after theta_c is solved loosely. A value not above the tolerance
  /// turns this off. Range (0, 0.1]. Default 1e-3.
  double episode_tolerance = 1e-3;
  /// Avalanches followed to their arrest. 0: the run ends run_past_time after the onset. n: after
  /// each onset the slope is held for hold_time, then tilted back at tilt_rate (down to 0 at
  /// most) until the bed is at rest by the bed's settle criterion (settle_energy for
  /// settle_time); the slope where that rest began is the avalanche's theta_stop. The bed is
  /// then tilted up again at tilt_rate, for n avalanches in all. Range [0, 20]. Default 0.
  int cycles = 0;
  /// Time the slope is held after an onset before tilting back, in sqrt(D/g). Range [0, 1e4].
  /// Default 0.
  double hold_time = 0.0;
  /// Degrees per step of the tilt back after an onset; 0: tilt_rate. theta_stop lags the flow's
  /// arrest by how far the slope turns while the flow decays, so a slower tilt back measures it
  /// closer to a quasi-static one (docs/avalanches.md). Range [0, 0.1]. Default 0.
  double tilt_back_rate = 0.0;
  /// An avalanche not at rest this long after its start ends the run (TiltEnd::arrest_time_max),
  /// in sqrt(D/g). Range (0, 1e5]. Default 300.
  double arrest_time_max = 300.0;
};

/// Every out-of-range field, named by its dotted path in TiltSettings: "bed.grains",
/// "world.solver.tolerance", "onset.energy", "tilt_rate". world.periodic_width is checked as
/// bed.width, which the experiment gives the world.
Status validate(const TiltSettings& settings);

/// One point of the series of Fig. 1 (and of the solver's diagnostics).
struct SeriesPoint {
  std::int64_t step;      ///< steps since the tilt started
  double theta;           ///< degrees
  double mean_eta;        ///< over active contacts (0 when there are none)
  double kinetic_energy;  ///< mean per free grain, translational + rotational, in m g D
  std::int32_t contacts;  ///< active contacts
  std::int32_t sweeps;    ///< Gauss–Seidel sweeps of the step
  double residual;        ///< final relative residual of the step (the solver's norm)
  bool converged;         ///< the convergence test passed before the sweep cap
  double penetration;     ///< deepest overlap of two grains at the step's detection, in D
};

/// A prepared bed: enough to restart the tilt without the rain.
struct BedState {
  BedReport report;
  std::vector<DiskDef> disks;  ///< base grains (fixed) first, then the free grains
};

/// A world of `world_settings` holding the bed's disks, in their order.
Result<World> world_from_bed(const WorldSettings& world_settings, const BedState& bed);

enum class TiltPhase : std::uint8_t { bed, relax, tilt, done };
std::string_view to_string(TiltPhase phase);

struct TiltProgress {
  TiltPhase phase = TiltPhase::bed;
  double fraction = 0.0;  ///< of the whole run, a best estimate in [0, 1]
  std::int64_t step = 0;  ///< steps of the current phase
  double theta = 0.0;
  int sweeps = 0;
  double mean_energy = 0.0;
};

/// Where a run with cycles is: the first rise (the tilt of a run without cycles), the hold and
/// the tilt back after an onset, or a later rise.
enum class CyclePhase : std::uint8_t { first_rise, hold, back, rise };

/// The cycles' state between two steps (TiltSettings::cycles > 0).
struct CycleState {
  CyclePhase phase = CyclePhase::first_rise;
  std::int64_t phase_step = 0;  ///< the step the phase began after
  double phase_theta = 0.0;     ///< and the slope there
  /// The detector of a later rise (the first rise's is TiltCheckpoint::onset).
  OnsetState rise_onset;
  /// The avalanche under way, from the start of its episode of motion.
  std::optional<AvalancheTrack> track;
  std::vector<Avalanche> avalanches;  ///< those that ended
};

/// The whole state of a tilt between two of its steps: resume_tilt goes on from it with the
/// bits of the run that was not interrupted (series, snapshots, texture).
struct TiltCheckpoint {
  std::int64_t step = 0;  ///< tilt steps completed
  BedReport bed;
  WorldState world;
  OnsetState onset;
  std::vector<SeriesPoint> series;
  /// The snapshots kept so far: those that may still fall in the window below theta_c, and
  /// the survey's. Shared with the run, which never changes one: taking a checkpoint copies no
  /// contact.
  std::vector<std::shared_ptr<const Snapshot>> snapshots;
  std::int64_t relax_steps = 0;
  std::int64_t unconverged_steps = 0;
  std::int64_t fallback_steps = 0;
  int episodes_rerun = 0;
  double max_penetration = 0.0;
  bool was_in_episode = false;
  /// The episode under way runs at the tolerance (it is the rerun of one that died).
  bool rerunning = false;
  /// Wall time spent so far, carried into the result's timings.
  double relax_seconds = 0.0;
  double tilt_seconds = 0.0;
  /// While an episode runs at the episode tolerance: the run as it was at the episode's start,
  /// to go back to if the episode dies (TiltSettings::episode_tolerance).
  struct EpisodeStart {
    WorldState world;
    OnsetState onset;
    std::int64_t step = 0;
    std::int64_t series_size = 0;
    std::int64_t snapshot_count = 0;
    std::int64_t unconverged_steps = 0;
    double max_penetration = 0.0;
    std::int64_t fallback_steps = 0;
  };
  std::optional<EpisodeStart> episode_start;
  /// Present when the run has cycles.
  std::optional<CycleState> cycle;
};

struct TiltObserver {
  int progress_every = 200;  ///< steps between two progress calls
  std::function<void(const TiltProgress&)> on_progress;
  /// Polled every step; returning true stops the run, which then reports a failure.
  std::function<bool()> should_stop;
  /// Polled after every tilt step, before should_stop; when it returns true, on_checkpoint
  /// receives the state the run could resume from (resume_tilt). Both unset: no checkpoints.
  std::function<bool()> checkpoint_due;
  std::function<void(TiltCheckpoint&&)> on_checkpoint;
};

/// Why the tilt ended.
enum class TiltEnd : std::uint8_t {
  theta_max,        ///< the slope reached theta_max without an avalanche
  onset,            ///< run_past_time after the onset (no cycles)
  cycles,           ///< the last of the cycles' avalanches came to rest
  arrest_time_max,  ///< an avalanche did not come to rest within arrest_time_max
};
std::string_view to_string(TiltEnd end);

struct TiltResult {
  BedReport bed;
  bool avalanched = false;
  std::optional<double> theta_c;
  std::int64_t onset_step = -1;  ///< tilt step at theta_c
  double window_low = 0.0;       ///< the averaging window actually used
  double window_high = 0.0;
  std::vector<SeriesPoint> series;
  std::vector<Snapshot> snapshots;  ///< those inside the window, in increasing theta
  /// The survey's snapshots outside the window (TiltSettings::survey_every), increasing theta.
  std::vector<Snapshot> survey;
  std::vector<Precursor> precursors;  ///< in increasing theta
  std::int64_t relax_steps = 0;
  std::int64_t tilt_steps = 0;
  std::int64_t unconverged_steps = 0;  ///< tilt steps that reached the sweep cap
  /// Tilt steps on which the accelerated solver failed and Gauss–Seidel solved the step again
  /// (StepReport::fell_back); 0 with nlgs.
  std::int64_t fallback_steps = 0;
  int episodes_rerun = 0;  ///< episodes that died at episode_tolerance, rerun at the tolerance
  double max_penetration = 0.0;  ///< deepest overlap over the tilt, in D
  double bed_seconds = 0.0;      ///< 0 when the bed came from a cache
  double relax_seconds = 0.0;
  double tilt_seconds = 0.0;
  /// The part of tilt_seconds from theta_c on (the avalanche's episode); 0 without avalanche.
  double avalanche_seconds = 0.0;
  TiltEnd end = TiltEnd::theta_max;
  /// With cycles: each avalanche to its arrest (the last one unarrested at arrest_time_max).
  std::vector<Avalanche> avalanches;
};

/// Tilt per unit of physical time, degrees per sqrt(D/g): tilt_rate / h.
double physical_tilt_rate(const TiltSettings& settings);

/// Rains and settles the bed of `settings` with the preparation friction.
Result<BedState> prepare_tilt_bed(const TiltSettings& settings, const TiltObserver& observer = {});

/// A bed given by the user (another code's packing, or one exported from here): checks that
/// it fits the periodic width and does not overlap, and measures its height and solid
/// fraction. Velocities are kept; the relaxation before the tilt settles it anyway.
Result<BedState> import_bed(std::vector<DiskDef> disks, double width);

/// Runs the experiment from a prepared bed (from prepare_tilt_bed, import_bed or a cache).
Result<TiltResult> run_tilt(const TiltSettings& settings, const BedState& bed,
                            const TiltObserver& observer = {});

/// Goes on with the experiment from a checkpoint that run_tilt (or resume_tilt) gave with the
/// same settings: the result has the bits of the run that was not interrupted, only the
/// timings differ. Any number of threads. A checkpoint that does not fit the settings or does
/// not hold together fails under the field "checkpoint" before any step.
Result<TiltResult> resume_tilt(const TiltSettings& settings, TiltCheckpoint checkpoint,
                               const TiltObserver& observer = {});

}  // namespace nscd
