#include "nscd/api/run_params.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <type_traits>
#include <variant>

#include "nscd/api/hash.hpp"
#include "number_text.hpp"

namespace nscd::api {
namespace {

using detail::format_number;

using nlohmann::json;

using Member =
    std::variant<std::string RunParams::*, std::uint64_t RunParams::*, int RunParams::*,
                 double RunParams::*, SweepOrder RunParams::*, ConvergenceNorm RunParams::*,
                 Preparation RunParams::*, SolverMethod RunParams::*>;

/// The JSON names of an enumerated field's values.
template <class E>
struct EnumNames;
template <>
struct EnumNames<SweepOrder> {
  static constexpr std::array<std::pair<const char*, SweepOrder>, 2> kValues{
      {{"ordered", SweepOrder::ordered}, {"shuffled", SweepOrder::shuffled}}};
};
template <>
struct EnumNames<ConvergenceNorm> {
  static constexpr std::array<std::pair<const char*, ConvergenceNorm>, 2> kValues{
      {{"quad", ConvergenceNorm::quad}, {"qm16", ConvergenceNorm::quad_and_maximum}}};
};

template <>
struct EnumNames<SolverMethod> {
  static constexpr std::array<std::pair<const char*, SolverMethod>, 2> kValues{
      {{"nlgs", SolverMethod::gauss_seidel}, {"nncg", SolverMethod::nonsmooth_cg}}};
};

template <>
struct EnumNames<Preparation> {
  static constexpr std::array<std::pair<const char*, Preparation>, 3> kValues{
      {{"lattice_drop", Preparation::lattice_drop},
       {"rain", Preparation::rain},
       {"deposit", Preparation::deposit}}};
};

template <class E>
const char* enum_name(E value) {
  for (const auto& [name, candidate] : EnumNames<E>::kValues) {
    if (candidate == value) return name;
  }
  return nullptr;
}

/// "must be \"a\" or \"b\"", "must be \"a\", \"b\" or \"c\"".
template <class E>
std::string enum_message() {
  std::string message = "must be ";
  const auto& values = EnumNames<E>::kValues;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0) message += i + 1 == values.size() ? " or " : ", ";
    message += std::string("\"") + values[i].first + "\"";
  }
  return message;
}

template <class T>
constexpr bool kIsEnum = std::is_enum_v<T>;

/// One field of the body: its JSON name, where it lives, its static range (cross-field bounds
/// are checked apart), its unit and a sentence for the docs.
struct Field {
  const char* name;
  Member member;
  double low;
  double high;
  bool low_open;
  bool high_open;
  const char* unit;
  const char* description;
};

constexpr double kMaxSeedAsDouble = 9007199254740992.0;  // 2^53

constexpr const char* kNotRain = "applies only to preparation \"rain\"";

bool is_rain_field(std::string_view name) {
  return std::find(kRainFields.begin(), kRainFields.end(), name) != kRainFields.end();
}

// clang-format off
const std::array<Field, 40> kFields{{
  {"name", &RunParams::name, 0, 0, false, false, "",
   "Free label, at most 200 characters, no control characters."},
  {"seed", &RunParams::seed, 0, kMaxSeedAsDouble, false, false, "",
   "Seed of the bed (diameters, lattice, jitter) and of the shuffled sweep order."},
  {"grains", &RunParams::grains, 10, 20000, false, false, "",
   "Free grains of the bed. Paper: 8000. Not with height."},
  {"height", &RunParams::height, 0, 200, false, false, "D",
   "The bed's depth, an alternative to grains at the given width: 0.818 height width / "
   "(pi <d^2> / 4) grains (the bed's measured height is in the result). 0: grains sets the "
   "bed. 0 or in [2, 200]; not with grains."},
  {"size_ratio", &RunParams::size_ratio, 1, 3, false, false, "",
   "d_max / d_min of the uniform diameter distribution (mean diameter D). Paper: 1.5."},
  {"width", &RunParams::width, 4, 400, false, false, "D",
   "Periodic width of the bed. Paper: 200 D."},
  {"friction", &RunParams::friction, 0, 2, false, false, "",
   "Coulomb friction coefficient mu during the tilt. Paper: 0.5."},
  {"preparation", &RunParams::preparation, 0, 0, false, false, "",
   "How the bed is prepared: \"lattice_drop\" (the grains dropped at once from a loose lattice "
   "just above the base), \"rain\" (grains entering one by one at random x, rain_height above "
   "the growing surface, at the flux rain_intensity) or \"deposit\" (each grain at its lowest "
   "stable place on the surface, then settled)."},
  {"rain_intensity", &RunParams::rain_intensity, 0.01, 100, false, false,
   "grains per D per sqrt(D/g)",
   "rain only: the flux of entering grains per D of width; the rain, grains / (rain_intensity "
   "width), lasts at most 5000 sqrt(D/g)."},
  {"rain_height", &RunParams::rain_height, 1, 100, false, false, "D",
   "rain only: height above the growing surface at which a grain enters, at rest."},
  {"preparation_friction", &RunParams::preparation_friction, 0, 2, false, false, "",
   "Friction of the preparation (the fall and the settling of every protocol; runs differing "
   "only in mu share a bed)."},
  {"preparation_tolerance", &RunParams::preparation_tolerance, 1e-8, 1e-1, false, false, "",
   "Relative tolerance of the Gauss-Seidel solver during the preparation (the relaxation and the "
   "tilt use tolerance)."},
  {"tilt_rate", &RunParams::tilt_rate, 0, 0.05, true, false, "degrees per step",
   "Tilt per step. (theta_max - theta_start) / tilt_rate must not exceed 2e6 steps. "
   "Paper: 1e-3."},
  {"time_step", &RunParams::time_step, 0, 0.1, true, false, "sqrt(D/g)",
   "Time step h of the Moreau-Jean scheme."},
  {"tolerance", &RunParams::tolerance, 1e-8, 1e-1, false, false, "",
   "Relative tolerance of the Gauss-Seidel solver in the relaxation and the tilt."},
  {"snapshot_tolerance", &RunParams::snapshot_tolerance, 1e-8, 1e-1, false, false, "",
   "Relative tolerance of the steps whose contacts are kept (the snapshots the texture is "
   "measured on). Not below tolerance: off."},
  {"episode_tolerance", &RunParams::episode_tolerance, 1e-8, 1e-1, false, false, "",
   "Relative tolerance during an episode of motion (energy above onset_energy); an episode "
   "that dies is rerun at tolerance, so only the avalanche past theta_c uses it. Not above "
   "tolerance: off."},
  {"max_iterations", &RunParams::max_iterations, 1, 100000, false, false, "sweeps",
   "Cap on Gauss-Seidel sweeps per step."},
  {"check_every", &RunParams::check_every, 1, 100000, false, false, "sweeps",
   "Sweeps between two convergence checks; at most max_iterations."},
  {"theta_start", &RunParams::theta_start, 0, 60, false, true, "degrees",
   "Slope at the start of the tilt."},
  {"theta_max", &RunParams::theta_max, 0, 80, true, false, "degrees",
   "Slope at which the run stops if no avalanche started; greater than theta_start."},
  {"window", &RunParams::window, 0, 20, true, false, "degrees",
   "Width of the averaging window [theta_c - window, theta_c]. Paper: 3."},
  {"snapshot_every", &RunParams::snapshot_every, 0, 20, true, false, "degrees",
   "Tilt between two contact snapshots; in [tilt_rate, window]."},
  {"survey_every", &RunParams::survey_every, 0, 80, false, false, "degrees",
   "Tilt between two snapshots of the survey, kept over the whole tilt for the critical "
   "contacts' clusters; rounded to a multiple of snapshot_every (at least one); 0: none."},
  {"critical_xi", &RunParams::critical_xi, 0, 1, false, false, "",
   "Critical contacts of the cluster analysis: friction mobilisation eta >= 1 - critical_xi."},
  {"series_every", &RunParams::series_every, 1, 10000, false, false, "steps",
   "Steps between two recorded points of the series."},
  {"settle_energy", &RunParams::settle_energy, 0, 1e-3, true, false, "m g D",
   "Rest: the bed is at rest when the mean kinetic energy per free grain stays below this."},
  {"settle_time", &RunParams::settle_time, 0, 100, true, false, "sqrt(D/g)",
   "Rest: how long the energy must stay below settle_energy (preparation and relaxation)."},
  {"onset_energy", &RunParams::onset_energy, 0, 1, true, false, "m g D",
   "Onset: mean kinetic energy per free grain whose crossings start and end an episode of "
   "motion; theta_c is where the avalanche's episode began."},
  {"onset_flow_energy", &RunParams::onset_flow_energy, 0, 10, true, false, "m g D",
   "Onset: the episode is the avalanche once the energy has stayed above this for "
   "onset_persistence_time; greater than onset_energy."},
  {"onset_persistence_time", &RunParams::onset_persistence_time, 0, 100, false, false,
   "sqrt(D/g)", "Onset: how long the energy must stay above onset_flow_energy."},
  {"onset_run_past_time", &RunParams::onset_run_past_time, 0, 100, false, false, "sqrt(D/g)",
   "Time recorded after the onset is confirmed."},
  {"cycles", &RunParams::cycles, 0, 20, false, false, "",
   "Avalanches followed to their arrest: after each onset the slope is held for hold_time, "
   "tilted back at tilt_rate until the bed is at rest (theta_stop), then tilted up again, for "
   "this many avalanches in all. 0: the run ends onset_run_past_time after the onset."},
  {"hold_time", &RunParams::hold_time, 0, 1000, false, false, "sqrt(D/g)",
   "cycles: time the slope is held after each onset before tilting back."},
  {"tilt_back_rate", &RunParams::tilt_back_rate, 0, 0.05, false, false, "degrees per step",
   "cycles: tilt per step of the tilt back after each onset; 0: tilt_rate. theta_stop lags "
   "the flow's arrest by the turn made while the flow decays."},
  {"arrest_time_max", &RunParams::arrest_time_max, 0, 3000, true, false, "sqrt(D/g)",
   "cycles: an avalanche not at rest this long after its start ends the run (end "
   "\"arrest_time_max\")."},
  {"sweep_order", &RunParams::sweep_order, 0, 0, false, false, "",
   "Order in which the Gauss-Seidel loop visits the contacts: \"ordered\" or \"shuffled\"."},
  {"convergence_norm", &RunParams::convergence_norm, 0, 0, false, false, "",
   "Stopping test of the Gauss-Seidel loop: \"quad\" (LMGC90's Quad) or \"qm16\" (QM/16: Quad "
   "and a bound of 16.666 tolerances on the largest change)."},
  {"solver", &RunParams::solver, 0, 0, false, false, "",
   "The tilt's solver: \"nlgs\" (nonlinear Gauss-Seidel) or \"nncg\" (the same sweeps, each "
   "followed by a nonsmooth nonlinear conjugate gradient step; with sweep_order \"ordered\" "
   "only). The bed is prepared by nlgs either way."},
  {"bed", &RunParams::bed, 0, 0, false, false, "",
   "Id of an uploaded bed (POST /beds) to tilt instead of a prepared one; empty: the bed that "
   "the preparation of seed, grains, size_ratio and width makes."},
}};
// clang-format on

std::string format_integer(double value) {
  return std::to_string(static_cast<std::int64_t>(value));
}

bool is_integer_field(const Field& field) {
  return std::holds_alternative<int RunParams::*>(field.member) ||
         std::holds_alternative<std::uint64_t RunParams::*>(field.member);
}

std::string range_message(const Field& field) {
  if (is_integer_field(field)) {
    return "must be an integer in [" + format_integer(field.low) + ", " +
           format_integer(field.high) + "]" + (field.unit[0] ? std::string(" ") + field.unit : "");
  }
  return std::string("must be a number in ") + (field.low_open ? "(" : "[") +
         format_number(field.low) + ", " + format_number(field.high) +
         (field.high_open ? ")" : "]") + (field.unit[0] ? std::string(" ") + field.unit : "");
}

bool in_range(const Field& field, double value) {
  const bool above_low = field.low_open ? value > field.low : value >= field.low;
  const bool below_high = field.high_open ? value < field.high : value <= field.high;
  return above_low && below_high;  // false for NaN
}

// --- name: UTF-8, length in code points, no control characters -------------------------------

/// Checks the name; returns an empty string when it is acceptable, else the message.
std::string name_problem(const std::string& name) {
  std::size_t code_points = 0;
  bool control = false;
  const auto* bytes = reinterpret_cast<const unsigned char*>(name.data());
  const std::size_t size = name.size();
  for (std::size_t i = 0; i < size;) {
    const unsigned char lead = bytes[i];
    std::uint32_t code = 0;
    std::size_t length = 0;
    if (lead < 0x80) {
      code = lead;
      length = 1;
    } else if (lead >= 0xC2 && lead <= 0xDF) {
      code = lead & 0x1Fu;
      length = 2;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      code = lead & 0x0Fu;
      length = 3;
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      code = lead & 0x07u;
      length = 4;
    } else {
      return "must be valid UTF-8";
    }
    if (i + length > size) return "must be valid UTF-8";
    for (std::size_t k = 1; k < length; ++k) {
      const unsigned char next = bytes[i + k];
      if ((next & 0xC0u) != 0x80u) return "must be valid UTF-8";
      code = (code << 6) | (next & 0x3Fu);
    }
    // Reject overlong forms, surrogates and code points past U+10FFFF.
    if ((length == 3 && code < 0x800) || (length == 4 && code < 0x10000) || code > 0x10FFFF ||
        (code >= 0xD800 && code <= 0xDFFF)) {
      return "must be valid UTF-8";
    }
    if (code < 0x20 || code == 0x7F || (code >= 0x80 && code <= 0x9F)) control = true;
    ++code_points;
    i += length;
  }
  if (control) return "must not contain control characters";
  if (code_points > kMaxNameLength) {
    return "must be at most " + std::to_string(kMaxNameLength) + " characters";
  }
  return {};
}

// --- reading one JSON value ---------------------------------------------------------------------

/// An integral JSON number inside the field's static range, or the message that rejects it.
/// Every integer bound is at most 2^53, so the value fits an int64 exactly.
std::variant<std::int64_t, std::string> read_integer(const Field& field, const json& value) {
  if (value.is_number_unsigned()) {
    const auto number = value.get<std::uint64_t>();
    if (number < static_cast<std::uint64_t>(field.low) ||
        number > static_cast<std::uint64_t>(field.high)) {
      return range_message(field);
    }
    return static_cast<std::int64_t>(number);
  }
  if (value.is_number_integer()) {
    const auto number = value.get<std::int64_t>();
    if (number < static_cast<std::int64_t>(field.low) ||
        number > static_cast<std::int64_t>(field.high)) {
      return range_message(field);
    }
    return number;
  }
  if (value.is_number_float()) {
    const auto number = value.get<double>();
    if (!std::isfinite(number) || std::floor(number) != number) return "must be an integer";
    if (!(number >= field.low && number <= field.high)) return range_message(field);
    return static_cast<std::int64_t>(number);
  }
  return "must be an integer";
}

/// Reads `value` into the field of `params`; returns an empty string or the message.
std::string read_field(const Field& field, const json& value, RunParams& params) {
  return std::visit(
      [&](auto member) -> std::string {
        using T = std::remove_cvref_t<decltype(params.*member)>;
        if constexpr (std::is_same_v<T, std::string>) {
          if (!value.is_string()) return "must be a string";
          params.*member = value.get<std::string>();
          return {};
        } else if constexpr (std::is_same_v<T, double>) {
          if (!value.is_number()) return "must be a number";
          params.*member = value.get<double>();
          return {};
        } else if constexpr (kIsEnum<T>) {
          if (!value.is_string()) return enum_message<T>();
          const auto& text = value.get_ref<const std::string&>();
          for (const auto& [name, candidate] : EnumNames<T>::kValues) {
            if (text == name) {
              params.*member = candidate;
              return {};
            }
          }
          return enum_message<T>();
        } else {
          auto number = read_integer(field, value);
          if (auto* message = std::get_if<std::string>(&number)) return *message;
          params.*member = static_cast<T>(std::get<std::int64_t>(number));
          return {};
        }
      },
      field.member);
}

/// The field's value as a double (for the range checks), NaN for a non-numeric field.
double numeric_value(const Field& field, const RunParams& params) {
  return std::visit(
      [&](auto member) -> double {
        using T = std::remove_cvref_t<decltype(params.*member)>;
        if constexpr (std::is_same_v<T, double>) {
          return params.*member;
        } else if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::uint64_t>) {
          return static_cast<double>(params.*member);
        } else {
          return std::nan("");
        }
      },
      field.member);
}

json field_json(const Field& field, const RunParams& params) {
  return std::visit(
      [&](auto member) -> json {
        using T = std::remove_cvref_t<decltype(params.*member)>;
        if constexpr (kIsEnum<T>) {
          const char* name = enum_name(params.*member);
          return name != nullptr ? json(name) : json(nullptr);
        } else {
          return params.*member;
        }
      },
      field.member);
}

/// Every range error of `params`, except for the fields in `skip` (already rejected while
/// parsing); cross-field bounds are checked only when both ends are themselves valid.
Status validate_except(const RunParams& params, const std::set<std::string>& skip) {
  Status status;
  std::set<std::string> bad = skip;
  for (const Field& field : kFields) {
    if (skip.count(field.name) != 0) continue;
    const std::string_view name = field.name;
    if (name == "name") {
      if (std::string message = name_problem(params.name); !message.empty()) {
        status.add(field.name, std::move(message));
        bad.insert(field.name);
      }
      continue;
    }
    // An enumerated field: nullopt for the others, an empty message when its value is named.
    const std::optional<std::string> enum_problem = std::visit(
        [&](auto member) -> std::optional<std::string> {
          using T = std::remove_cvref_t<decltype(params.*member)>;
          if constexpr (kIsEnum<T>) {
            return enum_name(params.*member) == nullptr ? enum_message<T>() : std::string();
          } else {
            return std::nullopt;
          }
        },
        field.member);
    if (enum_problem) {
      if (!enum_problem->empty()) {
        status.add(field.name, *enum_problem);
        bad.insert(field.name);
      }
      continue;
    }
    if (name == "bed") {
      if (!bed_id_is_valid(params.bed)) {
        status.add(field.name, "must be empty or the id of an uploaded bed (16 hex digits)");
        bad.insert(field.name);
      }
      continue;
    }
    if (!in_range(field, numeric_value(field, params))) {
      status.add(field.name, range_message(field));
      bad.insert(field.name);
    }
  }

  const auto good = [&](const char* name) { return bad.count(name) == 0; };
  if (good("check_every") && good("max_iterations") && params.check_every > params.max_iterations) {
    status.add("check_every", "must be an integer in [1, max_iterations] = [1, " +
                                  std::to_string(params.max_iterations) + "] sweeps");
    bad.insert("check_every");
  }
  if (good("theta_max") && good("theta_start") && !(params.theta_max > params.theta_start)) {
    status.add("theta_max", "must be a number in (theta_start, 80] = (" +
                                format_number(params.theta_start) + ", 80] degrees");
    bad.insert("theta_max");
  }
  if (good("snapshot_every") && good("tilt_rate") && good("window") &&
      !(params.snapshot_every >= params.tilt_rate && params.snapshot_every <= params.window)) {
    status.add("snapshot_every", "must be a number in [tilt_rate, window] = [" +
                                     format_number(params.tilt_rate) + ", " +
                                     format_number(params.window) + "] degrees");
  }
  if (good("onset_flow_energy") && good("onset_energy") &&
      !(params.onset_flow_energy > params.onset_energy)) {
    status.add("onset_flow_energy", "must be a number in (onset_energy, 10] = (" +
                                        format_number(params.onset_energy) + ", 10] m g D");
  }
  if (good("height") && params.height > 0.0) {
    if (!params.bed.empty()) {
      status.add("height", "must be 0 with an uploaded bed, whose grains are its own");
    } else if (params.height < 2.0) {
      status.add("height", "must be 0 (grains sets the bed) or a number in [2, 200] D");
    } else if (good("width") && good("size_ratio")) {
      const int grains = grains_for_height(params.height, params.width, params.size_ratio);
      if (grains < 10 || grains > 20000) {
        status.add("height",
                   "must give grains in [10, 20000] at this width, not " + std::to_string(grains));
      } else if (params.grains != grains) {
        status.add("height", "gives " + std::to_string(grains) +
                                 " grains, not grains = " + std::to_string(params.grains));
      }
    }
  }
  if (good("solver") && good("sweep_order") && params.solver == SolverMethod::nonsmooth_cg &&
      params.sweep_order == SweepOrder::shuffled) {
    status.add("solver", "\"nncg\" accelerates the ordered sweep only (sweep_order \"ordered\")");
  }
  const RunParams defaults;
  if (good("preparation") && params.preparation != Preparation::rain) {
    if (good("rain_intensity") && params.rain_intensity != defaults.rain_intensity) {
      status.add("rain_intensity", kNotRain);
    }
    if (good("rain_height") && params.rain_height != defaults.rain_height) {
      status.add("rain_height", kNotRain);
    }
  }
  if (good("preparation") && good("rain_intensity") && good("grains") && good("width") &&
      params.preparation == Preparation::rain) {
    const double rain_time = params.grains / (params.rain_intensity * params.width);
    if (rain_time > kMaxRainTime) {
      status.add("rain_intensity", "gives a rain of grains / (rain_intensity width) = " +
                                       format_number(std::ceil(rain_time)) +
                                       " sqrt(D/g), longer than the " +
                                       format_number(kMaxRainTime) + " allowed");
    }
  }
  if (good("tilt_rate") && good("theta_start") && good("theta_max")) {
    const double steps = (params.theta_max - params.theta_start) / params.tilt_rate;
    if (steps > kMaxTiltSteps) {
      status.add("tilt_rate", "gives (theta_max - theta_start) / tilt_rate = " +
                                  format_number(std::ceil(steps)) +
                                  " tilt steps, more than the 2000000 allowed");
    }
  }
  return status;
}

/// Bumped whenever the preparation protocol changes, so that old cached beds are not reused
/// (3: the sweep visits the bed's strips in turn, solver/gauss_seidel.hpp; 4: the rain at
/// preparation_tolerance; 5: each strip's contacts in batches of four, contact/contact_set.cpp).
constexpr int kBedProtocolVersion = 5;

}  // namespace

std::string_view to_string(SweepOrder order) {
  const char* name = enum_name(order);
  return name != nullptr ? name : "ordered";
}

bool bed_id_is_valid(std::string_view id) {
  return id.empty() || (id.size() == 16 && std::all_of(id.begin(), id.end(), [](char c) {
                          return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
                        }));
}

Result<json> parse_json_text(std::string_view text) {
  if (std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isspace(c) != 0; })) {
    return json::object();
  }
  // nlohmann reads a NUL byte as the end of its input: {"grains": 150}<NUL>garbage passed.
  // No JSON text holds one (control characters in strings are escaped).
  if (text.find('\0') != std::string_view::npos) {
    return Status::failure("body", "is not valid JSON: it contains a NUL byte");
  }
  try {
    return json::parse(text);
  } catch (const json::exception& error) {
    // Not only parse_error: a number beyond a double (1e999) is out_of_range.406.
    return Status::failure("body", std::string("is not valid JSON: ") + error.what());
  }
}

Result<RunParams> parse_run_params(const json& body) {
  if (!body.is_object()) return Status::failure("", "the request body must be a JSON object");
  RunParams params;
  Status status;
  std::set<std::string> rejected;
  for (const auto& [key, value] : body.items()) {
    const Field* field = nullptr;
    for (const Field& candidate : kFields) {
      if (key == candidate.name) field = &candidate;
    }
    if (field == nullptr) {
      status.add(key, "unknown field");
      continue;
    }
    if (value.is_null()) continue;  // null means the default
    if (std::string message = read_field(*field, value, params); !message.empty()) {
      status.add(key, std::move(message));
      rejected.insert(key);
    }
  }
  if (rejected.count("preparation") == 0 && params.preparation != Preparation::rain) {
    for (const char* name : kRainFields) {
      const auto found = body.find(name);
      if (found != body.end() && !found->is_null() && rejected.count(name) == 0) {
        status.add(name, kNotRain);
        rejected.insert(name);
      }
    }
  }
  // A height out of its range, or one that gives too many grains, is named by validate_except
  // below; only one in range sets grains.
  if (params.height >= 2.0 && params.height <= 200.0 && rejected.count("height") == 0) {
    const auto grains = body.find("grains");
    if (grains != body.end() && !grains->is_null()) {
      status.add("height", "must not be given with grains: it sets the bed's grains");
      rejected.insert("height");
    } else if (const int derived =
                   grains_for_height(params.height, params.width, params.size_ratio);
               derived >= 10 && derived <= 20000) {
      params.grains = derived;
    }
  }
  status.merge(validate_except(params, rejected));
  if (!status.ok()) return status;
  return params;
}

int grains_for_height(double height, double width, double size_ratio) {
  const double smallest = 2.0 / (1.0 + size_ratio);  // the mean diameter is 1
  const double spread = (size_ratio - 1.0) * smallest;
  const double mean_area = kPi / 4.0 * (1.0 + spread * spread / 12.0);
  return static_cast<int>(std::lround(kBedFill * height * width / mean_area));
}

Status validate(const RunParams& params) {
  return validate_except(params, {});
}

json to_json(const RunParams& params) {
  json out = json::object();
  for (const Field& field : kFields) {
    // Another protocol refuses the rain's parameters: they are not part of its runs.
    if (params.preparation != Preparation::rain && is_rain_field(field.name)) continue;
    // A bed set by its height has the grains it gives, which a body may not give beside it.
    if (params.height > 0.0 && std::string_view(field.name) == "grains") continue;
    out[field.name] = field_json(field, params);
  }
  return out;
}

json default_params_json() {
  return to_json(RunParams{});
}

json params_schema_json() {
  const RunParams defaults;
  json properties = json::object();
  for (const Field& field : kFields) {
    json property = {{"description", field.description}, {"default", field_json(field, defaults)}};
    const std::string_view name = field.name;
    if (name == "name") {
      property["type"] = "string";
      property["maxLength"] = kMaxNameLength;
    } else if (name == "bed") {
      property["type"] = "string";
      property["pattern"] = "^([0-9a-f]{16})?$";
    } else if (std::visit(
                   [&](auto member) {
                     using T = std::remove_cvref_t<decltype(defaults.*member)>;
                     if constexpr (kIsEnum<T>) {
                       property["type"] = "string";
                       json names = json::array();
                       for (const auto& entry : EnumNames<T>::kValues) names.push_back(entry.first);
                       property["enum"] = std::move(names);
                       return true;
                     } else {
                       return false;
                     }
                   },
                   field.member)) {
    } else {
      const bool integer = is_integer_field(field);
      property["type"] = integer ? "integer" : "number";
      const auto bound = [&](double value) -> json {
        if (integer) return static_cast<std::int64_t>(value);
        return value;
      };
      property[field.low_open ? "exclusiveMinimum" : "minimum"] = bound(field.low);
      property[field.high_open ? "exclusiveMaximum" : "maximum"] = bound(field.high);
      if (field.unit[0] != '\0') property["x-unit"] = field.unit;
    }
    properties[field.name] = std::move(property);
  }
  return {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
          {"title", "Run parameters"},
          {"type", "object"},
          {"additionalProperties", false},
          {"properties", std::move(properties)}};
}

TiltSettings to_tilt_settings(const RunParams& params) {
  TiltSettings settings;
  settings.bed.grains = params.grains;
  settings.bed.size_ratio = params.size_ratio;
  settings.bed.width = params.width;
  settings.bed.seed = params.seed;
  settings.bed.preparation = params.preparation;
  settings.bed.rain_intensity = params.rain_intensity;
  settings.bed.rain_height = params.rain_height;

  settings.world.friction = params.friction;
  settings.world.time_step = params.time_step;
  settings.world.periodic_width = params.width;
  settings.world.solver.tolerance = params.tolerance;
  settings.episode_tolerance = params.episode_tolerance;
  settings.snapshot_tolerance = params.snapshot_tolerance;
  settings.world.solver.max_sweeps = params.max_iterations;
  settings.world.solver.check_every = params.check_every;
  settings.world.solver.order = params.sweep_order;
  settings.world.solver.norm = params.convergence_norm;
  settings.world.solver.method = params.solver;
  settings.bed.settle_energy = params.settle_energy;
  settings.bed.settle_time = params.settle_time;
  settings.world.solver.order_seed = params.seed;

  settings.preparation_friction = params.preparation_friction;
  settings.preparation_tolerance = params.preparation_tolerance;
  settings.tilt_rate = params.tilt_rate;
  settings.theta_start = params.theta_start;
  settings.theta_max = params.theta_max;
  settings.window = params.window;
  settings.snapshot_every = params.snapshot_every;
  settings.survey_every = params.survey_every;
  settings.series_every = params.series_every;
  settings.onset.energy = params.onset_energy;
  settings.onset.flow_energy = params.onset_flow_energy;
  settings.onset.persistence_time = params.onset_persistence_time;
  settings.onset.run_past_time = params.onset_run_past_time;
  settings.cycles = params.cycles;
  settings.hold_time = params.hold_time;
  settings.tilt_back_rate = params.tilt_back_rate;
  settings.arrest_time_max = params.arrest_time_max;
  return settings;
}

ClusterSettings to_cluster_settings(const RunParams& params) {
  ClusterSettings settings;
  settings.xi = params.critical_xi;
  return settings;
}

std::string bed_cache_key(const RunParams& params) {
  json canonical = {{"version", kBedProtocolVersion},
                    {"grains", params.grains},
                    {"size_ratio", params.size_ratio},
                    {"width", params.width},
                    {"seed", params.seed},
                    {"preparation_friction", params.preparation_friction},
                    {"preparation_tolerance", params.preparation_tolerance},
                    {"time_step", params.time_step},
                    {"max_iterations", params.max_iterations},
                    {"check_every", params.check_every},
                    {"sweep_order", std::string(to_string(params.sweep_order))},
                    {"convergence_norm", enum_name(params.convergence_norm)},
                    {"settle_energy", params.settle_energy},
                    {"settle_time", params.settle_time}};
  if (params.preparation != Preparation::lattice_drop) {
    canonical["preparation"] = enum_name(params.preparation);
  }
  if (params.preparation == Preparation::rain) {
    canonical["rain_intensity"] = params.rain_intensity;
    canonical["rain_height"] = params.rain_height;
  }
  // nlohmann::json keeps object keys sorted and prints doubles in a fixed shortest form.
  return fnv1a_hex(canonical.dump());
}

}  // namespace nscd::api
