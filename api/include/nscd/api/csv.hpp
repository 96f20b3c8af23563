// CSV downloads of a run's documents (GET /runs/{id}/series, /texture and /avalanches with
// ?format=csv), for spreadsheets and pandas.read_csv: RFC 4180 text, a header row of column names,
// then one row per point; an undefined value (JSON null) is an empty field, a number is printed as
// the JSON document prints it (the shortest text that reads back to the same double).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace nscd::api {

/// The series document of series_to_json as CSV: step, theta, mean_eta, kinetic_energy,
/// contacts, iterations, residual, converged (1 or 0), penetration.
std::string series_to_csv(const nlohmann::json& series);

/// The per-xi arrays of the texture document of texture_to_json as CSV: xi, p_xi, mean_force,
/// fabric_lambda1, fabric_lambda2, fabric_anisotropy, fabric_direction (101 rows). The
/// document's single numbers (theta_c, the window, the polar map ...) stay in its JSON.
std::string texture_to_csv(const nlohmann::json& texture);

/// The avalanches document of avalanches_to_json as CSV, one row per avalanche of its single
/// numbers (the velocity profiles stay in its JSON): index, theta_start, theta_stop,
/// hysteresis, start_step, stop_step, duration, peak_energy, theta_peak, peak_time,
/// energy_released, mobilised, flowing_depth, height_before, height_after, rest_theta,
/// arrested (1 or 0), aftershocks.
std::string avalanches_to_csv(const nlohmann::json& avalanches);

}  // namespace nscd::api
