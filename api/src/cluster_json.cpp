#include "nscd/api/cluster_json.hpp"

#include <cmath>
#include <cstddef>
#include <optional>
#include <set>

#include "json_number.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

using detail::number;

json fit_json(const std::optional<PowerLawFit>& fit) {
  if (!fit) return nullptr;
  return {{"exponent", number(fit->exponent)},   {"exponent_error", number(fit->exponent_error)},
          {"prefactor", number(fit->prefactor)}, {"low", number(fit->low)},
          {"high", number(fit->high)},           {"points", fit->points}};
}

json precursor_json(const PrecursorBurst& burst) {
  return {{"theta_start", number(burst.theta_start)},
          {"theta_peak", number(burst.theta_peak)},
          {"theta_end", number(burst.theta_end)},
          {"baseline", number(burst.baseline)},
          {"peak_energy", number(burst.peak_energy)},
          {"energy_released", number(burst.energy_released)},
          {"grains_moved", burst.grains_moved ? json(*burst.grains_moved) : json(nullptr)},
          {"snapshot_before", number(burst.snapshot_before)},
          {"snapshot_after", number(burst.snapshot_after)}};
}

}  // namespace

json clusters_to_json(const ClusterReport& report, double window_low, double window_high) {
  json theta = json::array(), step = json::array(), in_window = json::array(),
       contacts = json::array(), critical = json::array(), fraction = json::array(),
       clusters = json::array(), largest_contacts = json::array(), largest_grains = json::array(),
       extent_x = json::array(), extent_y = json::array(), susceptibility = json::array(),
       random_susceptibility = json::array(), correlation = json::array();
  for (const ClusterSnapshot& s : report.snapshots) {
    theta.push_back(number(s.theta_degrees));
    step.push_back(s.step);
    in_window.push_back(s.theta_degrees >= window_low - 1e-9 &&
                        s.theta_degrees <= window_high + 1e-9);
    contacts.push_back(s.contacts);
    critical.push_back(s.critical);
    fraction.push_back(number(s.critical_fraction));
    clusters.push_back(s.clusters);
    largest_contacts.push_back(s.largest_contacts);
    largest_grains.push_back(s.largest_grains);
    extent_x.push_back(number(s.largest_extent_x));
    extent_y.push_back(number(s.largest_extent_y));
    susceptibility.push_back(number(s.susceptibility));
    random_susceptibility.push_back(number(s.random_susceptibility));
    correlation.push_back(number(s.correlation_length));
  }

  json distributions = json::array();
  for (std::size_t i = 0; i < report.snapshots.size(); ++i) {
    const ClusterSnapshot& s = report.snapshots[i];
    json density = json::array();
    for (const double value : s.distribution.density) density.push_back(number(value));
    distributions.push_back({{"theta", number(s.theta_degrees)},
                             {"step", s.step},
                             {"edges", s.distribution.edges},
                             {"count", s.distribution.count},
                             {"density", std::move(density)}});
  }

  const PrecursorSettings& p = report.precursor_settings;
  return {{"theta_c", number(report.theta_c)},
          {"xi", number(report.settings.xi)},
          {"threshold_tolerance", number(report.settings.threshold_tolerance)},
          {"includes_base_contacts", report.settings.include_base_contacts},
          {"shuffles", report.settings.shuffles},
          {"window", {number(window_low), number(window_high)}},
          {"snapshots",
           {{"theta", std::move(theta)},
            {"step", std::move(step)},
            {"in_window", std::move(in_window)},
            {"contacts", std::move(contacts)},
            {"critical", std::move(critical)},
            {"critical_fraction", std::move(fraction)},
            {"clusters", std::move(clusters)},
            {"largest_contacts", std::move(largest_contacts)},
            {"largest_grains", std::move(largest_grains)},
            {"largest_extent_x", std::move(extent_x)},
            {"largest_extent_y", std::move(extent_y)},
            {"susceptibility", std::move(susceptibility)},
            {"random_susceptibility", std::move(random_susceptibility)},
            {"correlation_length", std::move(correlation)}}},
          {"distributions", std::move(distributions)},
          {"fit", fit_json(report.fit)},
          {"fit_range", {number(report.settings.fit_low), number(report.settings.fit_high)}},
          {"susceptibility_peak", number(report.susceptibility_peak)},
          {"susceptibility_peak_theta", number(report.susceptibility_peak_theta)},
          {"precursors", precursor_bursts_to_json(report.precursors)},
          {"precursor_settings",
           {{"baseline_window", number(p.baseline_window)},
            {"factor", number(p.factor)},
            {"floor_energy", number(p.floor_energy)},
            {"moved_distance", number(p.moved_distance)}}}};
}

json precursor_bursts_to_json(std::span<const PrecursorBurst> bursts) {
  json list = json::array();
  for (const PrecursorBurst& burst : bursts) list.push_back(precursor_json(burst));
  return list;
}

void keep_nearest_distributions(json& document, std::span<const double> thetas) {
  if (thetas.empty() || !document.is_object() || !document.contains("distributions") ||
      !document["distributions"].is_array()) {
    return;
  }
  const json& all = document["distributions"];
  std::set<std::size_t> chosen;
  for (const double wanted : thetas) {
    std::optional<std::size_t> nearest;
    double nearest_distance = 0.0;
    for (std::size_t i = 0; i < all.size(); ++i) {
      const json theta = all[i].is_object() ? all[i].value("theta", json()) : json();
      if (!theta.is_number()) continue;
      const double distance = std::abs(theta.get<double>() - wanted);
      if (!nearest || distance < nearest_distance) {
        nearest = i;
        nearest_distance = distance;
      }
    }
    if (nearest) chosen.insert(*nearest);
  }
  json kept = json::array();
  for (const std::size_t i : chosen) kept.push_back(all[i]);
  document["distributions"] = std::move(kept);
}

}  // namespace nscd::api
