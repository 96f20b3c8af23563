// JSON documents of a run's results (SPEC section 4): the texture of section 3 (the document
// `GET /runs/{id}/texture` serves and `granular run --texture` writes), the per-step series and
// a network snapshot for Fig. 6.
//
// Conventions shared by the three documents:
// - A value that is undefined (std::nullopt, an empty subset) is `null`; so is any NaN or
//   infinity, so the output is always valid JSON.
// - Angles and directions are in degrees; directions are axial, in (-90, 90].
// - Every per-xi array has exactly the length of "xi": a shorter input array is padded with
//   null, a longer one cut.
// - An absent principal-value set (fabric_all, stress, fabric[i]) keeps its keys, each null,
//   so a client can always read texture.fabric_all.lambda1.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <span>

#include "nscd/analysis/texture.hpp"
#include "nscd/experiment/tilt.hpp"

namespace nscd::api {

/// The texture document. The SPEC keys:
///   theta_c, window [lo, hi], snapshots, contacts, mean_eta, xi, p_xi, mean_force,
///   fabric {lambda1, lambda2, anisotropy, direction} (arrays like xi),
///   fabric_all {lambda1, lambda2, anisotropy, direction}, stress_direction,
///   gravity_direction, eta_polar {phi, eta, count}, force_pdf {xi, edges, density},
///   weak_fraction_c005, very_weak_fraction_c005, strong_fraction;
/// and the extra keys:
///   includes_base_contacts, stress {lambda1, lambda2, anisotropy, direction},
///   groups {high_mobilisation, intermediate, low_mobilisation}, anisotropy_min {xi, value}.
nlohmann::json texture_to_json(const TextureReport& report);

/// Principal values as {lambda1, lambda2, anisotropy, direction}, each null when absent.
nlohmann::json principal_to_json(const std::optional<PrincipalValues>& values);

/// The series as column arrays: {every, step, theta, mean_eta, kinetic_energy, contacts,
/// iterations, residual, converged, penetration}, keeping the points 0, every, 2 every, ... and
/// always the last one. `every` below 1 counts as 1; the document reports the value used.
nlohmann::json series_to_json(std::span<const SeriesPoint> series, int every = 1);

/// A network snapshot: {theta, width, grains {x, y, r, fixed}, contacts {a, b, force, eta}},
/// with force = F / F_h and fixed a boolean.
nlohmann::json network_to_json(const NetworkView& view);

}  // namespace nscd::api
