// The document of GET /runs/{id}/clusters: the critical contacts and their clusters of every
// snapshot of a run against theta, the power law of the susceptibility and the precursor
// bursts (analysis/clusters.hpp). Conventions of texture_json.hpp: undefined values and
// non-finite numbers are null, angles in degrees.
#pragma once

#include <nlohmann/json.hpp>
#include <span>

#include "nscd/analysis/clusters.hpp"

namespace nscd::api {

/// {theta_c, xi, threshold_tolerance, includes_base_contacts, shuffles, window [lo, hi],
///  snapshots {theta, step, in_window, contacts, critical, critical_fraction, clusters,
///             largest_contacts, largest_grains, largest_extent_x, largest_extent_y,
///             susceptibility, random_susceptibility, correlation_length} (arrays indexed
///             alike, increasing theta),
///  distributions [{theta, step, edges, count, density}],
///  fit {exponent, exponent_error, prefactor, low, high, points} | null, fit_range [lo, hi],
///  susceptibility_peak, susceptibility_peak_theta,
///  precursors [{theta_start, theta_peak, theta_end, baseline, peak_energy, energy_released,
///               grains_moved, snapshot_before, snapshot_after}],
///  precursor_settings {baseline_window, factor, floor_energy, moved_distance}}.
/// A snapshot is in the window when its slope is in [window_low, window_high] (within 1e-9).
nlohmann::json clusters_to_json(const ClusterReport& report, double window_low, double window_high);

/// The precursor bursts as the document lists them, for the run's result too.
nlohmann::json precursor_bursts_to_json(std::span<const PrecursorBurst> bursts);

/// Keeps, of a clusters document's distributions, only those of the snapshots nearest the
/// given slopes (each once, in increasing theta); no slope keeps them all.
void keep_nearest_distributions(nlohmann::json& document, std::span<const double> thetas);

}  // namespace nscd::api
