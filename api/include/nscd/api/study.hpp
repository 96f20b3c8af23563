// A study: one base parameter set and the axes along which its runs vary (`POST /studies`,
// SPEC section 4), and the aggregates of its runs' texture documents
// (`GET /studies/{id}/summary`).
//
// Wire contract of the body:
//   {"name": "mu sweep",
//    "base": {run parameters, as POST /runs takes them, without "name"},
//    "vary": {"friction": [0.2, 0.3, 0.5, 0.8], "seed": [1, 2, 3]},
//    "points": [{"grains": 2000}, {"grains": 4000, "width": 100}]}
// - `vary` is a product of axes; `points` a list of explicit overrides, each combined with
//   every combination of `vary`. At least one of the two; a field is either an axis or in the
//   points, not both; "name" is neither.
// - The runs are expanded points first, then the axes in name order with "seed" last, so the
//   seeds of one point are consecutive.
// - Every run is validated like a POST /runs body; an error names where the value came from:
//   "base.grains", "vary.friction[2]", "points[1].seed", or "vary"/"points" for the study as a
//   whole (the cap on its runs). All errors are collected.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "nscd/api/run_params.hpp"
#include "nscd/status.hpp"

namespace nscd::api {

/// Most runs one study may have.
inline constexpr std::size_t kMaxStudyRuns = 200;

struct StudySpec {
  std::string name;
  nlohmann::json base = nlohmann::json::object();   ///< as given (run fields)
  nlohmann::json vary = nlohmann::json::object();   ///< field -> array of values
  nlohmann::json points = nlohmann::json::array();  ///< array of objects of run fields
  /// The varied fields in expansion order: the points' fields, then the axes of vary, each
  /// set in name order, "seed" last.
  std::vector<std::string> axes;
};

/// One run of a study.
struct StudyRun {
  RunParams params;
  /// The varied fields' values of this run (every field of `axes`, "seed" included when
  /// varied), as the run's parameters hold them.
  nlohmann::json point = nlohmann::json::object();
};

/// Reads and checks a body; never throws.
Result<StudySpec> parse_study_spec(const nlohmann::json& body);

/// Every run of a valid spec, in expansion order, each named "<study name> <field>=<value>...".
/// Fails, with fields named as above, when a run is out of range or there are too many.
Result<std::vector<StudyRun>> expand_study(const StudySpec& spec);

/// The spec as the study resource shows it: {name, base, vary, points}.
nlohmann::json to_json(const StudySpec& spec);

/// The quantities a summary aggregates, by name, in order: theta_c, p_xi_0, p_xi_005, a_0,
/// a_all, fabric_direction, stress_direction, weak_fraction_c005, low_mobilisation (from the
/// texture documents), cluster_exponent, susceptibility_peak, theta_stop and hysteresis (of the
/// first avalanche to its arrest of a run with cycles; from the runs' results).
const std::vector<std::string>& summary_quantities();

/// One run as the summary sees it.
struct StudyRunResult {
  std::string id;
  std::string status;  ///< the run's status
  nlohmann::json point = nlohmann::json::object();
  /// The run's texture document (SPEC section 3) when it succeeded; null otherwise.
  nlohmann::json texture = nullptr;
  /// The `result` of its run resource (the clusters' exponent and susceptibility peak);
  /// null when it has none.
  nlohmann::json result = nullptr;
};

/// A sample's mean, standard deviation (n - 1 in the denominator) and the 95 % interval of the
/// mean (Student's t with n - 1 degrees of freedom); sd and interval are null below 2 values,
/// everything but n below 1.
nlohmann::json sample_statistics(const std::vector<double>& values);

/// The two-sided 95 % quantile of Student's t with `degrees` (>= 1) degrees of freedom.
double student_t_975(int degrees);

/// The summary of a study's runs: one entry per point of the varied fields other than the
/// seed (over its succeeded runs), and one row per run.
///   {"axes": [...], "xi": [101], "quantities": [...],
///    "points": [{"point", "runs", "succeeded", "run_ids",
///                "stats": {quantity: sample_statistics}, "p_xi_mean": [101],
///                "a_xi_mean": [101]}],
///    "runs": [{"id", "status", "point", quantity: value | null, ...}]}
/// Directions (in (-90, 90], axial) are averaged after bringing each within 90 degrees of the
/// sample's first, then wrapped back. A study that varies `height` also has
///   "depth_law": {"stop": fit | null, "start": fit | null}
/// the depth law h(theta) = A (tan theta_2 - tan theta) / (tan theta - tan theta_1) fitted to
/// the points' mean theta_stop (h_stop) and mean theta_c (h_start) against their height, fit =
/// {theta_1, theta_1_error, theta_2, theta_2_error, a, a_error, rms, points}.
nlohmann::json summarise_study(const std::vector<std::string>& axes,
                               const std::vector<StudyRunResult>& runs);

/// The per-run table of a summary as CSV (RFC 4180): id, status, the varied fields, then the
/// quantities; an unknown value is an empty cell.
std::string study_table_csv(const nlohmann::json& summary, const std::vector<std::string>& axes);

}  // namespace nscd::api
