// Preparation of a granular bed: a rough base of glued grains at y = 0, then N free grains
// brought onto it by one of three protocols, in a box periodic in x, stepped until they rest.
// The paper says only "random rain"; how a bed is made sets its solid fraction and its fabric
// (docs/preparation.md), so the protocol is a parameter:
// - lattice_drop: the grains dropped at once from a loose random lattice close above the base
//   (the first protocol of this project, kept bit for bit);
// - rain: grains entering one by one at random x, a set height above the growing surface, at
//   a set flux; a low flux builds the bed grain by grain, a high one as a dense shower;
// - deposit: sequential geometric deposition, each grain at its lowest stable place on the
//   surface (resting on two grains, its centre between them), then settled: LMGC90's
//   depositInBox2D, the bed L of docs/validation.md.
#pragma once

#include <cstdint>
#include <functional>
#include <string_view>

#include "nscd/settings.hpp"
#include "nscd/status.hpp"
#include "nscd/world.hpp"

namespace nscd {

enum class Preparation : std::uint8_t { lattice_drop, rain, deposit };

struct BedSettings {
  /// How the free grains are brought onto the base. Default lattice_drop.
  Preparation preparation = Preparation::lattice_drop;
  /// rain: the flux of grains, per D of width per sqrt(D/g). Range [0.01, 100]. Default 1.
  double rain_intensity = 1.0;
  /// rain: height above the growing surface at which a grain enters at rest, in D (a grain
  /// lands at sqrt(2 g rain_height)). Range [1, 100]. Default 10.
  double rain_height = 10.0;
  /// Free grains. Range [1, 100000]. Paper: 8000.
  int grains = 8000;
  /// d_max / d_min; diameters are uniform in [d_min, size_ratio d_min] with mean 1 (= D).
  /// Range [1, 3]. Paper: 1.5.
  double size_ratio = 1.5;
  /// Period W in D. Range [4, 10000]. Paper: 200.
  double width = 200.0;
  /// Seed of the diameters and of the protocol's draws (the lattice's jitter, the rain's x).
  std::uint64_t seed = 1;
  /// The bed is at rest when the mean kinetic energy per free grain stays below this, in
  /// m g D, for `settle_time`. It must sit far above the solver's floor (a converged solve
  /// leaves 1e-10 to 1e-9 on a resting bed) and far below the onset's threshold. Range (0, 1].
  double settle_energy = 1e-7;
  /// How long the energy must stay below settle_energy, in sqrt(D/g): a physical time, so that
  /// a bed is as settled at every time step. Range (0, 1000]. Default 1.
  double settle_time = 1.0;
  /// Cap on the settling time, in sqrt(D/g), counted once the last grain has entered; a bed
  /// that does not come to rest by then is reported unsettled and is not tilted. Range
  /// (0, 1e5]. Default 2000.
  double max_settle_time = 2000.0;
};

struct BedReport {
  int free_grains = 0;
  int base_grains = 0;
  double height = 0.0;            ///< mean height of the free surface above y = 0, in D
  double solid_fraction = 0.0;    ///< in the band [2 D, height - 2 D]
  std::int64_t settle_steps = 0;  ///< every step of the preparation, the rain's included
  bool settled = false;
  double final_energy = 0.0;  ///< mean kinetic energy per free grain at the end
};

/// Every out-of-range field, and a rain that would last longer than kMaxRainTime.
Status validate(const BedSettings& settings);

/// Longest rain, grains / (rain_intensity width), in sqrt(D/g): 1.6 M steps at h = 0.0031.
inline constexpr double kMaxRainTime = 5000.0;

/// "lattice_drop", "rain", "deposit".
std::string_view to_string(Preparation preparation);

/// Called every `every` settling steps with the step's report and the mean kinetic energy.
struct SettleProgress {
  int every = 100;
  std::function<void(const StepReport&, double mean_energy)> callback;
  /// Polled every step; returning true stops the settling, which then reports a failure.
  std::function<bool()> should_stop;
};

/// Adds the base and the free grains by the protocol to an empty periodic world (its
/// periodic_width must equal the bed's width) and steps it until it rests.
Result<BedReport> prepare_bed(World& world, const BedSettings& settings,
                              const SettleProgress& progress = {});

/// How a settling ended.
struct SettleOutcome {
  std::int64_t steps = 0;
  bool settled = false;
  bool stopped = false;  ///< progress.should_stop asked for it
  double final_energy = 0.0;
};

/// Steps `world` until the mean kinetic energy per free grain has stayed below
/// settle_energy for settle_time, or max_settle_time has passed. The one rest criterion of
/// the rain and of the relaxation before the tilt.
SettleOutcome settle(World& world, int free_grains, const BedSettings& settings,
                     const SettleProgress& progress = {});

/// Mean height of the free surface: the top of the highest free grain in each column of width
/// about 2 D (at least 0: heights above the base at y = 0), averaged over the columns that hold
/// a free grain; 0 without free grains.
double surface_height(const World& world);

/// Fraction of the band [low, high] covered by free and fixed grains (exact circle–band areas).
double solid_fraction(const World& world, double low, double high);

}  // namespace nscd
