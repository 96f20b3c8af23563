// The parameters of one run, as `POST /runs` and `granular run params.json` take them (SPEC
// section 4), and their mapping to the core's TiltSettings.
//
// Wire contract:
// - The body is a JSON object; every field is optional and takes the paper's value when missing
//   (or when it is `null`, so a form may send empty inputs as null).
// - Every unknown field is an error naming it ("unknown field"); a value of the wrong JSON type
//   is an error naming its field ("must be an integer", "must be a number", "must be a string").
//   Integer fields accept a JSON number with an integral value (8000 or 8000.0, not 8000.5).
// - Out-of-range values are errors naming the field; the API's ranges are stricter than the
//   core's (one run must fit a 2-core machine). All errors are collected, not only the first.
// - Field names in errors are exactly the JSON names below. A body that is not an object is
//   reported with the empty field name "" (the whole document).
//
// Units (SPEC section 1): lengths in D, time in sqrt(D/g), energies in m g D, angles in degrees.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "nscd/analysis/clusters.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/settings.hpp"
#include "nscd/status.hpp"

namespace nscd::api {

struct RunParams {
  /// Free label, at most 200 characters (Unicode code points), no control characters.
  std::string name;
  /// Seed of the bed (diameters, lattice, jitter) and of the shuffled sweep order.
  /// Range [0, 2^53] (exact in a JavaScript number). Default 1.
  std::uint64_t seed = 1;
  /// Free grains. Range [10, 20000]. Paper: 8000. With `height` it is the count that height
  /// gives (grains_for_height), and the body may not give it.
  int grains = 8000;
  /// The bed's depth in D, an alternative to `grains` at the given width: grains_for_height
  /// grains (the bed's measured height is in the result's bed). 0: `grains` sets the bed.
  /// Range 0 or [2, 200], the grains it gives within [10, 20000]; refused with `grains` in the
  /// same body, and with an uploaded `bed`. In the run's parameters (to_json) with `height`,
  /// `grains` is left out.
  double height = 0.0;
  /// d_max / d_min. Range [1, 3]. Paper: 1.5.
  double size_ratio = 1.5;
  /// Periodic width of the bed, in D. Range [4, 400]. Paper: 200.
  double width = 200.0;
  /// Coulomb friction mu during the tilt. Range [0, 2]. Paper: 0.5.
  double friction = 0.5;
  /// How the bed is prepared: JSON "deposit" (default: each grain at its lowest stable place on
  /// the surface, then settled at preparation_friction), "lattice_drop" (the grains dropped at
  /// once from a loose lattice, the default before docs/preparation.md) or "rain" (grains
  /// entering one by one at a set flux); BedSettings::preparation. The deposit gives the
  /// paper's fabric at paper size (docs/preparation.md): a_0 0.76 against the lattice drop's
  /// 0.61, the direction of C_0 +37 against +32, theta_c 20.7 against 19.2.
  Preparation preparation = Preparation::deposit;
  /// rain only: grains per D of width per sqrt(D/g). Range [0.01, 100], and the rain,
  /// grains / (rain_intensity width), at most 5000 sqrt(D/g). Default 1.
  double rain_intensity = 1.0;
  /// rain only: height above the growing surface at which a grain enters, at rest, in D.
  /// Range [1, 100]. Default 10.
  double rain_height = 10.0;
  /// Friction of the rain that prepares the bed. Range [0, 2]. Default 0.1 (gives the
  /// paper's solid fraction 0.82; see TiltSettings::preparation_friction).
  double preparation_friction = 0.1;
  /// Gauss–Seidel tolerance of the rain. Range [1e-8, 1e-1]. Default 1e-3 (the packing of
  /// 1e-4 at a fifth of the cost; see TiltSettings::preparation_tolerance).
  double preparation_tolerance = 1e-3;
  /// Degrees of tilt per step. Range (0, 0.05]; also (theta_max - theta_start) / tilt_rate
  /// must not exceed 2e6 steps. Paper: 1e-3.
  double tilt_rate = 1e-3;
  /// Time step h, in sqrt(D/g). Range (0, 0.1]. Default 0.0031: with the paper's 1e-3 degree
  /// per step it fixes the tilt rate in physical time (0.32 degree per sqrt(D/g)), and with it
  /// the share of contacts at the Coulomb threshold (docs/solver-sensitivity.md).
  double time_step = 0.0031;
  /// Relative tolerance of the Gauss–Seidel solver in the relaxation and the tilt. Range
  /// [1e-8, 1e-1]. Default 3e-4: the steps between two snapshots carry the bed's motion, and
  /// the snapshots' own steps are solved at snapshot_tolerance (docs/performance.md).
  double tolerance = 3e-4;
  /// Gauss–Seidel tolerance of the steps whose contacts are kept (a snapshot every
  /// snapshot_every degrees), on which the texture is measured
  /// (TiltSettings::snapshot_tolerance). Not below `tolerance`: off. Range [1e-8, 1e-1].
  /// Default 1e-4.
  double snapshot_tolerance = 1e-4;
  /// Gauss–Seidel tolerance of an episode of motion, where the energy is above onset_energy;
  /// an episode that dies is run again at `tolerance`, so that only the avalanche after
  /// theta_c is solved at this one (TiltSettings::episode_tolerance). Not above `tolerance`:
  /// off. Range [1e-8, 1e-1]. Default 1e-3.
  double episode_tolerance = 1e-3;
  /// Cap on Gauss–Seidel sweeps per step (solver.max_sweeps). Range [1, 100000]. Default 2000.
  int max_iterations = 2000;
  /// Sweeps between two convergence checks. Range [1, max_iterations]. Default 5.
  int check_every = 5;
  /// Slope at the start of the tilt, degrees. Range [0, 60). Default 0.
  double theta_start = 0.0;
  /// Slope at which the run stops without an avalanche, degrees. Range (theta_start, 80].
  /// Default 40.
  double theta_max = 40.0;
  /// Width of the averaging window [theta_c - window, theta_c], degrees. Range (0, 20].
  /// Paper: 3.
  double window = 3.0;
  /// Degrees between two contact snapshots. Range [tilt_rate, window]. Default 0.1.
  double snapshot_every = 0.1;
  /// Degrees between two snapshots of the survey, kept over the whole tilt for the critical
  /// contacts' clusters (GET /runs/{id}/clusters); rounded to a multiple of snapshot_every
  /// (at least one). Range [0, 80]; 0 keeps none. Default 0.5.
  double survey_every = 0.5;
  /// Critical contacts: eta >= 1 - critical_xi (within 1e-9). Range [0, 1]. Default 0 (the
  /// friction fully mobilised).
  double critical_xi = 0.0;
  /// Steps between two recorded points of the series. Range [1, 10000]. Default 1.
  int series_every = 1;
  /// Rest: mean kinetic energy per free grain below which the bed is at rest, in m g D.
  /// Range (0, 1e-3]. Default 1e-7 (a converged solve leaves 1e-10 to 1e-9).
  double settle_energy = 1e-7;
  /// Rest: how long the energy must stay below settle_energy, in sqrt(D/g), for the rain and
  /// for the relaxation before the tilt. Range (0, 100]. Default 1.
  double settle_time = 1.0;
  /// Onset: mean kinetic energy per free grain whose crossings start and end an episode of
  /// motion, in m g D. Range (0, 1]. Default 1e-3.
  double onset_energy = 1e-3;
  /// Onset: the episode is the avalanche once the energy has stayed above this level for
  /// onset_persistence_time, in m g D. Range (onset_energy, 10]. Default 1e-2.
  double onset_flow_energy = 1e-2;
  /// Onset: how long the energy must stay above onset_flow_energy, in sqrt(D/g). Range
  /// [0, 100]. Default 1.
  double onset_persistence_time = 1.0;
  /// Time recorded past the confirmed onset, in sqrt(D/g). Range [0, 100]. Default 0.5.
  double onset_run_past_time = 0.5;
  /// Avalanches followed to their arrest (TiltSettings::cycles): after each onset the slope is
  /// held for hold_time, tilted back at tilt_rate until the bed is at rest (theta_stop), then
  /// tilted up again, for `cycles` avalanches in all (GET /runs/{id}/avalanches). Range
  /// [0, 20]. Default 0: the run ends onset_run_past_time after the onset.
  int cycles = 0;
  /// Time the slope is held after each onset before tilting back, in sqrt(D/g). Range
  /// [0, 1000]. Default 0.
  double hold_time = 0.0;
  /// Degrees per step of the tilt back after each onset; 0: tilt_rate
  /// (TiltSettings::tilt_back_rate). Range [0, 0.05]. Default 0.
  double tilt_back_rate = 0.0;
  /// An avalanche not at rest this long after its start ends the run (its result's `end` is
  /// "arrest_time_max"), in sqrt(D/g). Range (0, 3000]. Default 300.
  double arrest_time_max = 300.0;
  /// Gauss–Seidel visiting order: JSON "ordered" (default) or "shuffled".
  SweepOrder sweep_order = SweepOrder::ordered;
  /// Gauss–Seidel stopping test: JSON "quad" (LMGC90's Quad) or "qm16" (default, QM/16).
  ConvergenceNorm convergence_norm = ConvergenceNorm::quad_and_maximum;
  /// The tilt's solver: JSON "nlgs" (default, nonlinear Gauss–Seidel) or "nncg" (the same
  /// sweeps with a nonsmooth nonlinear conjugate gradient step after each; ordered sweeps
  /// only). The bed is prepared by "nlgs" either way.
  SolverMethod solver = SolverMethod::gauss_seidel;
  /// Id of an uploaded bed to tilt instead of a rain (16 lower-case hex digits, the hash of
  /// the bed's content); empty: the rain of seed, grains, size_ratio and width.
  std::string bed;

  friend bool operator==(const RunParams&, const RunParams&) = default;
};

/// Largest accepted seed: 2^53, the largest integer every JSON reader holds exactly.
inline constexpr std::uint64_t kMaxSeed = std::uint64_t{1} << 53;
/// Largest number of tilt steps, (theta_max - theta_start) / tilt_rate.
inline constexpr double kMaxTiltSteps = 2e6;
/// Longest name, in Unicode code points.
inline constexpr std::size_t kMaxNameLength = 200;

/// Reads the text of a request body or of a parameter file as one JSON value; blank text is
/// the empty object (every default). Fails under the field "body" on a syntax error, a number
/// beyond a double (1e999) or a NUL byte anywhere. Never throws.
Result<nlohmann::json> parse_json_text(std::string_view text);

/// Reads a request body. Missing (or null) fields take their defaults; every unknown field,
/// wrong type and out-of-range value is reported, each under its JSON name. Never throws.
Result<RunParams> parse_run_params(const nlohmann::json& body);

/// Every out-of-range field of `params`, named by its JSON name.
Status validate(const RunParams& params);

/// Every field, under its JSON name: parse_run_params(to_json(p)) == p for valid p.
nlohmann::json to_json(const RunParams& params);

/// to_json(RunParams{}): the paper's parameters, for the web form and the docs.
nlohmann::json default_params_json();

/// A JSON Schema (draft 2020-12) of the request body: per field its type, default, bounds,
/// unit and description. Cross-field bounds (check_every <= max_iterations, theta_max >
/// theta_start, snapshot_every in [tilt_rate, window], the tilt-step cap) are in descriptions.
nlohmann::json params_schema_json();

/// "ordered" / "shuffled".
std::string_view to_string(SweepOrder order);

/// The grains' area per unit of the bed's cross-section, from the base's line y = 0 to the
/// free surface of surface_height: the deposit's, measured at paper size (8000 grains in
/// 200 D x 38.9 D).
inline constexpr double kBedFill = 0.818;

/// The free grains of a bed `height` D deep and `width` D wide, of diameters uniform in
/// [d_min, size_ratio d_min] with mean 1: kBedFill height width / (pi <d^2> / 4), rounded.
int grains_for_height(double height, double width, double size_ratio);

/// The fields that only the protocol `rain` takes; another protocol refuses them.
inline constexpr std::array<const char*, 2> kRainFields{"rain_intensity", "rain_height"};

/// An empty id or 16 lower-case hex digits.
bool bed_id_is_valid(std::string_view id);

/// The core's settings of the run. bed.seed and world.solver.order_seed are both `seed`;
/// world.periodic_width is `width`; the rest of the core's settings keep their defaults.
TiltSettings to_tilt_settings(const RunParams& params);

/// The settings of the run's cluster analysis: xi is critical_xi, the rest the core's defaults.
ClusterSettings to_cluster_settings(const RunParams& params);

/// Key of the prepared bed: 16 lower-case hex digits of the 64-bit FNV-1a of the canonical
/// JSON (sorted keys, shortest round-trip numbers) of exactly the fields that determine it:
/// grains, size_ratio, width, seed, preparation_friction, preparation_tolerance, time_step,
/// max_iterations, check_every, sweep_order, plus a protocol version, and for a protocol other
/// than lattice_drop (whose keys are those of the beds cached before there were protocols)
/// the preparation and its own parameters. Runs that differ only
/// in friction, the tilt, the window, the onset or the name share it. Stable across runs and
/// platforms.
std::string bed_cache_key(const RunParams& params);

}  // namespace nscd::api
