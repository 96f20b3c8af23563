// Critical contacts, their clusters and the precursor bursts (see clusters.hpp).
//
// Choices where the issue and the 2002 letter are silent (also in docs/clusters.md):
// - Two critical contacts are connected when they share a grain, fixed base grains included:
//   a cluster is a connected component of the graph whose edges are the critical contacts,
//   found by a union-find over the grains.
// - Geometry across the periodic seam: a cluster's grains are unwrapped along its own
//   contacts (each neighbour at the minimum image of its branch), so a cluster that crosses
//   x = 0 or x = W is measured in one piece; its contact points follow their first grain.
// - The susceptibility is sum s^2 / sum s and the correlation length sum s R_g / sum s, s the
//   contacts of a cluster and R_g the radius of gyration of its contact points (0 for one
//   contact).
// - A burst's threshold is max(factor x baseline, floor_energy), the baseline frozen at its
//   start; a burst still above it at the end of the series is not a precursor.
#include "nscd/analysis/clusters.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <deque>
#include <numeric>
#include <utility>

#include "nscd/analysis/texture.hpp"
#include "nscd/random.hpp"
#include "range_check.hpp"

namespace nscd {
namespace {

using detail::check_range;

class DisjointSets {
 public:
  explicit DisjointSets(std::size_t count) : parent_(count) {
    std::iota(parent_.begin(), parent_.end(), std::size_t{0});
  }
  std::size_t find(std::size_t item) {
    while (parent_[item] != item) {
      parent_[item] = parent_[parent_[item]];  // path halving
      item = parent_[item];
    }
    return item;
  }
  void join(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);  // the lower index is the root
  }

 private:
  std::vector<std::size_t> parent_;
};

bool valid_grain(const Snapshot& snapshot, std::int32_t index) {
  return index >= 0 && static_cast<std::size_t>(index) < snapshot.grains.size();
}

bool counted(const Snapshot& snapshot, const ContactRecord& contact,
             const ClusterSettings& settings) {
  if (!valid_grain(snapshot, contact.a) || !valid_grain(snapshot, contact.b)) return false;
  if (settings.include_base_contacts) return true;
  return !snapshot.grains[static_cast<std::size_t>(contact.a)].fixed &&
         !snapshot.grains[static_cast<std::size_t>(contact.b)].fixed;
}

bool critical(const Snapshot& snapshot, const ContactRecord& contact,
              const ClusterSettings& settings) {
  return mobilisation(contact, snapshot.friction) >=
         1.0 - settings.xi - settings.threshold_tolerance;
}

/// The minimum image of a separation along x.
double minimum_image(double dx, double width) {
  if (!(width > 0.0)) return dx;
  return dx - width * std::round(dx / width);
}

struct Labelling {
  std::vector<std::int32_t> label;          ///< per contact, -1 for none
  std::vector<std::int64_t> cluster_size;   ///< contacts per cluster, decreasing
  std::vector<std::int32_t> cluster_grain;  ///< a grain of each cluster, to start its walk
  std::int64_t considered = 0;
  std::int64_t critical = 0;
};

// Per contact: -1 not considered (a base contact left out, or bad indices), 0 not critical,
// 1 critical.
std::vector<std::int8_t> critical_flags(const Snapshot& snapshot, const ClusterSettings& settings) {
  std::vector<std::int8_t> flags(snapshot.contacts.size(), -1);
  for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
    const ContactRecord& contact = snapshot.contacts[c];
    if (counted(snapshot, contact, settings)) flags[c] = critical(snapshot, contact, settings);
  }
  return flags;
}

Labelling label(const Snapshot& snapshot, const std::vector<std::int8_t>& flags) {
  Labelling result;
  result.label.assign(snapshot.contacts.size(), -1);
  DisjointSets grains(snapshot.grains.size());
  std::vector<std::size_t> critical_contacts;
  for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
    if (flags[c] < 0) continue;
    ++result.considered;
    if (flags[c] == 0) continue;
    const ContactRecord& contact = snapshot.contacts[c];
    critical_contacts.push_back(c);
    grains.join(static_cast<std::size_t>(contact.a), static_cast<std::size_t>(contact.b));
  }
  result.critical = static_cast<std::int64_t>(critical_contacts.size());

  // One cluster per root, in order of its first contact; then renumbered by decreasing size.
  std::vector<std::int32_t> cluster_of_root(snapshot.grains.size(), -1);
  std::vector<std::int64_t> size;
  std::vector<std::int32_t> first_grain;
  for (const std::size_t c : critical_contacts) {
    const ContactRecord& contact = snapshot.contacts[c];
    const std::size_t root = grains.find(static_cast<std::size_t>(contact.a));
    if (cluster_of_root[root] < 0) {
      cluster_of_root[root] = static_cast<std::int32_t>(size.size());
      size.push_back(0);
      first_grain.push_back(contact.a);
    }
    ++size[static_cast<std::size_t>(cluster_of_root[root])];
    result.label[c] = cluster_of_root[root];
  }
  std::vector<std::int32_t> order(size.size());
  std::iota(order.begin(), order.end(), 0);
  // Stable: equal sizes keep the order of their first contact.
  std::stable_sort(order.begin(), order.end(), [&size](std::int32_t x, std::int32_t y) {
    return size[static_cast<std::size_t>(x)] > size[static_cast<std::size_t>(y)];
  });
  std::vector<std::int32_t> rank(size.size());
  for (std::size_t r = 0; r < order.size(); ++r) {
    rank[static_cast<std::size_t>(order[r])] = static_cast<std::int32_t>(r);
    result.cluster_size.push_back(size[static_cast<std::size_t>(order[r])]);
    result.cluster_grain.push_back(first_grain[static_cast<std::size_t>(order[r])]);
  }
  for (std::int32_t& value : result.label) {
    if (value >= 0) value = rank[static_cast<std::size_t>(value)];
  }
  return result;
}

struct ClusterGeometry {
  std::int64_t grains = 0;
  double extent_x = 0.0;
  double extent_y = 0.0;
  double radius_of_gyration = 0.0;
};

/// Every cluster's grains and contact points, unwrapped by a walk along its contacts.
std::vector<ClusterGeometry> measure(const Snapshot& snapshot, const Labelling& labelling) {
  const std::size_t clusters = labelling.cluster_size.size();
  std::vector<ClusterGeometry> geometry(clusters);
  if (clusters == 0) return geometry;
  // The critical contacts of each grain, for the walk.
  std::vector<std::vector<std::size_t>> touching(snapshot.grains.size());
  for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
    if (labelling.label[c] < 0) continue;
    touching[static_cast<std::size_t>(snapshot.contacts[c].a)].push_back(c);
    touching[static_cast<std::size_t>(snapshot.contacts[c].b)].push_back(c);
  }
  const double width = snapshot.width;
  std::vector<Vec2> unwrapped(snapshot.grains.size());
  std::vector<char> reached(snapshot.grains.size(), 0);
  std::vector<char> point_taken(snapshot.contacts.size(), 0);
  std::deque<std::int32_t> queue;
  for (std::size_t k = 0; k < clusters; ++k) {
    ClusterGeometry& cluster = geometry[k];
    const std::int32_t start = labelling.cluster_grain[k];
    unwrapped[static_cast<std::size_t>(start)] =
        snapshot.grains[static_cast<std::size_t>(start)].position;
    reached[static_cast<std::size_t>(start)] = 1;
    queue.push_back(start);
    Vec2 low = unwrapped[static_cast<std::size_t>(start)];
    Vec2 high = low;
    Vec2 point_sum = Vec2::Zero();
    double point_square_sum = 0.0;
    std::int64_t points = 0;
    while (!queue.empty()) {
      const auto grain = static_cast<std::size_t>(queue.front());
      queue.pop_front();
      ++cluster.grains;
      low = low.cwiseMin(unwrapped[grain]);
      high = high.cwiseMax(unwrapped[grain]);
      for (const std::size_t c : touching[grain]) {
        const ContactRecord& contact = snapshot.contacts[c];
        const auto other = static_cast<std::size_t>(
            static_cast<std::size_t>(contact.a) == grain ? contact.b : contact.a);
        if (!point_taken[c]) {
          point_taken[c] = 1;
          Vec2 offset = contact.point - snapshot.grains[grain].position;
          offset.x() = minimum_image(offset.x(), width);
          const Vec2 point = unwrapped[grain] + offset;
          point_sum += point;
          point_square_sum += point.squaredNorm();
          ++points;
        }
        if (reached[other]) continue;
        Vec2 branch = snapshot.grains[other].position - snapshot.grains[grain].position;
        branch.x() = minimum_image(branch.x(), width);
        unwrapped[other] = unwrapped[grain] + branch;
        reached[other] = 1;
        queue.push_back(static_cast<std::int32_t>(other));
      }
    }
    cluster.extent_x = high.x() - low.x();
    cluster.extent_y = high.y() - low.y();
    const Vec2 mean = point_sum / static_cast<double>(points);
    cluster.radius_of_gyration = std::sqrt(
        std::max(0.0, point_square_sum / static_cast<double>(points) - mean.squaredNorm()));
  }
  return geometry;
}

ClusterSizeDistribution size_distribution(const std::vector<std::int64_t>& sizes) {
  ClusterSizeDistribution distribution;
  if (sizes.empty()) return distribution;
  const std::int64_t largest = sizes.front();
  std::int64_t edge = 1;
  distribution.edges.push_back(edge);
  while (edge <= largest) {
    edge *= 2;
    distribution.edges.push_back(edge);
  }
  distribution.count.assign(distribution.edges.size() - 1, 0);
  for (const std::int64_t size : sizes) {
    std::size_t bin = 0;
    while (distribution.edges[bin + 1] <= size) ++bin;
    ++distribution.count[bin];
  }
  const auto clusters = static_cast<double>(sizes.size());
  for (std::size_t bin = 0; bin < distribution.count.size(); ++bin) {
    const auto bin_width =
        static_cast<double>(distribution.edges[bin + 1] - distribution.edges[bin]);
    distribution.density.push_back(static_cast<double>(distribution.count[bin]) /
                                   (clusters * bin_width));
  }
  return distribution;
}

double median(std::vector<double> values) {
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  if (values.size() % 2 == 1) return *middle;
  return 0.5 * (*middle + *std::max_element(values.begin(), middle));
}

std::optional<std::int64_t> grains_moved(const Snapshot& before, const Snapshot& after,
                                         double distance) {
  if (before.grains.size() != after.grains.size()) return std::nullopt;
  std::int64_t moved = 0;
  for (std::size_t g = 0; g < before.grains.size(); ++g) {
    if (before.grains[g].fixed) continue;
    Vec2 displacement = after.grains[g].position - before.grains[g].position;
    displacement.x() = minimum_image(displacement.x(), before.width);
    if (displacement.norm() > distance) ++moved;
  }
  return moved;
}

}  // namespace

Status validate(const ClusterSettings& settings) {
  Status status;
  check_range(status, "xi", settings.xi, 0.0, 1.0, false);
  check_range(status, "threshold_tolerance", settings.threshold_tolerance, 0.0, 1e-3, false);
  check_range(status, "shuffles", settings.shuffles, 0, 1000);
  check_range(status, "fit_low", settings.fit_low, 0.0, 90.0, true);
  check_range(status, "fit_high", settings.fit_high, 0.0, 90.0, true);
  if (std::isfinite(settings.fit_low) && std::isfinite(settings.fit_high) &&
      !(settings.fit_low < settings.fit_high)) {
    status.add("fit_high", "must be above fit_low");
  }
  return status;
}

Status validate(const PrecursorSettings& settings) {
  Status status;
  check_range(status, "baseline_window", settings.baseline_window, 0.0, 20.0, true);
  check_range(status, "factor", settings.factor, 1.0, 1e6, true);
  check_range(status, "floor_energy", settings.floor_energy, 0.0, 1.0, false);
  check_range(status, "moved_distance", settings.moved_distance, 0.0, 100.0, true);
  return status;
}

std::vector<std::int32_t> label_clusters(const Snapshot& snapshot,
                                         const ClusterSettings& settings) {
  return label(snapshot, critical_flags(snapshot, settings)).label;
}

ClusterSnapshot analyse_clusters(const Snapshot& snapshot, const ClusterSettings& settings) {
  std::vector<std::int8_t> flags = critical_flags(snapshot, settings);
  const Labelling labelling = label(snapshot, flags);
  const std::vector<ClusterGeometry> geometry = measure(snapshot, labelling);
  ClusterSnapshot result;
  result.step = snapshot.step;
  result.theta_degrees = snapshot.theta_degrees;
  result.contacts = labelling.considered;
  result.critical = labelling.critical;
  if (labelling.considered > 0) {
    result.critical_fraction =
        static_cast<double>(labelling.critical) / static_cast<double>(labelling.considered);
  }
  result.clusters = static_cast<std::int64_t>(labelling.cluster_size.size());
  if (!geometry.empty()) {
    result.largest_contacts = labelling.cluster_size.front();
    result.largest_grains = geometry.front().grains;
    result.largest_extent_x = geometry.front().extent_x;
    result.largest_extent_y = geometry.front().extent_y;
    double size_sum = 0.0;
    double square_sum = 0.0;
    double gyration_sum = 0.0;
    for (std::size_t k = 0; k < geometry.size(); ++k) {
      const auto size = static_cast<double>(labelling.cluster_size[k]);
      size_sum += size;
      square_sum += size * size;
      gyration_sum += size * geometry[k].radius_of_gyration;
    }
    result.susceptibility = square_sum / size_sum;
    result.correlation_length = gyration_sum / size_sum;
  }
  result.distribution = size_distribution(labelling.cluster_size);

  // The same number of critical contacts placed at random among the considered ones: what the
  // susceptibility is without any correlation between critical contacts. Seeded by the
  // snapshot's step, so that a snapshot's value is the same in every analysis.
  std::vector<std::size_t> considered;
  for (std::size_t c = 0; c < flags.size(); ++c) {
    if (flags[c] >= 0) considered.push_back(c);
  }
  if (settings.shuffles > 0 && labelling.critical > 0) {
    Random random(0x636c757374657273ull ^ static_cast<std::uint64_t>(snapshot.step));
    double sum = 0.0;
    for (int shuffle = 0; shuffle < settings.shuffles; ++shuffle) {
      // Fisher-Yates over the considered contacts' flags.
      for (std::size_t k = considered.size(); k > 1; --k) {
        const std::size_t j = random.below(static_cast<std::uint32_t>(k));
        std::swap(flags[considered[k - 1]], flags[considered[j]]);
      }
      const Labelling shuffled = label(snapshot, flags);
      double size_sum = 0.0;
      double square_sum = 0.0;
      for (const std::int64_t size : shuffled.cluster_size) {
        size_sum += static_cast<double>(size);
        square_sum += static_cast<double>(size) * static_cast<double>(size);
      }
      sum += square_sum / size_sum;
    }
    result.random_susceptibility = sum / settings.shuffles;
  }
  return result;
}

std::optional<PowerLawFit> fit_susceptibility(std::span<const ClusterSnapshot> snapshots,
                                              double theta_c, const ClusterSettings& settings) {
  std::vector<double> xs;
  std::vector<double> ys;
  PowerLawFit fit;
  fit.low = settings.fit_high;
  fit.high = settings.fit_low;
  for (const ClusterSnapshot& snapshot : snapshots) {
    const double distance = theta_c - snapshot.theta_degrees;
    if (!(distance >= settings.fit_low && distance <= settings.fit_high)) continue;
    if (!(snapshot.susceptibility > 0.0)) continue;
    xs.push_back(std::log(distance));
    ys.push_back(std::log(snapshot.susceptibility));
    fit.low = std::min(fit.low, distance);
    fit.high = std::max(fit.high, distance);
  }
  const auto n = static_cast<double>(xs.size());
  if (xs.size() < 3) return std::nullopt;
  const double mean_x = std::accumulate(xs.begin(), xs.end(), 0.0) / n;
  const double mean_y = std::accumulate(ys.begin(), ys.end(), 0.0) / n;
  double sxx = 0.0;
  double sxy = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    sxx += (xs[i] - mean_x) * (xs[i] - mean_x);
    sxy += (xs[i] - mean_x) * (ys[i] - mean_y);
  }
  if (!(sxx > 0.0)) return std::nullopt;
  const double slope = sxy / sxx;
  const double intercept = mean_y - slope * mean_x;
  double residual_sum = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const double residual = ys[i] - (intercept + slope * xs[i]);
    residual_sum += residual * residual;
  }
  fit.exponent = -slope;
  fit.exponent_error = std::sqrt(residual_sum / (n - 2.0) / sxx);
  fit.prefactor = std::exp(intercept);
  fit.points = static_cast<int>(xs.size());
  return fit;
}

std::vector<PrecursorBurst> detect_precursors(std::span<const SeriesPoint> series,
                                              std::optional<double> theta_c,
                                              std::span<const Snapshot* const> snapshots,
                                              const PrecursorSettings& settings) {
  std::vector<PrecursorBurst> bursts;
  std::deque<std::size_t> window;  // the points of the baseline's window
  std::optional<PrecursorBurst> burst;
  double threshold = 0.0;
  for (std::size_t i = 0; i < series.size(); ++i) {
    const double energy = series[i].kinetic_energy;
    if (burst) {
      if (energy > threshold) {
        burst->theta_end = series[i].theta;
        burst->energy_released += std::max(0.0, energy - series[i - 1].kinetic_energy);
        if (energy > burst->peak_energy) {
          burst->peak_energy = energy;
          burst->theta_peak = series[i].theta;
        }
        continue;
      }
      bursts.push_back(*burst);
      burst.reset();
      window.clear();  // the baseline after a burst is that of the quiet bed again
    }
    while (!window.empty() &&
           series[window.front()].theta < series[i].theta - settings.baseline_window) {
      window.pop_front();
    }
    if (!window.empty()) {
      std::vector<double> energies;
      energies.reserve(window.size());
      for (const std::size_t w : window) energies.push_back(series[w].kinetic_energy);
      const double baseline = median(std::move(energies));
      threshold = std::max(settings.factor * baseline, settings.floor_energy);
      if (energy > threshold) {
        burst = PrecursorBurst{};
        burst->theta_start = burst->theta_peak = burst->theta_end = series[i].theta;
        burst->baseline = baseline;
        burst->peak_energy = energy;
        burst->energy_released = std::max(0.0, energy - series[i - 1].kinetic_energy);
        continue;
      }
    }
    window.push_back(i);
  }
  if (theta_c) {
    std::erase_if(bursts, [&](const PrecursorBurst& b) { return !(b.theta_end < *theta_c); });
  }
  for (PrecursorBurst& b : bursts) {
    const Snapshot* before = nullptr;
    const Snapshot* after = nullptr;
    for (const Snapshot* snapshot : snapshots) {
      if (snapshot->theta_degrees <= b.theta_start) before = snapshot;
      if (!after && snapshot->theta_degrees >= b.theta_end) after = snapshot;
    }
    if (!before || !after) continue;
    b.snapshot_before = before->theta_degrees;
    b.snapshot_after = after->theta_degrees;
    b.grains_moved = grains_moved(*before, *after, settings.moved_distance);
  }
  return bursts;
}

Result<ClusterReport> analyse_run_clusters(std::span<const Snapshot* const> snapshots,
                                           std::span<const SeriesPoint> series,
                                           std::optional<double> theta_c,
                                           const ClusterSettings& settings,
                                           const PrecursorSettings& precursor_settings) {
  Status status = validate(settings);
  status.merge(validate(precursor_settings));
  if (!status.ok()) return status;
  std::vector<const Snapshot*> ordered(snapshots.begin(), snapshots.end());
  std::stable_sort(ordered.begin(), ordered.end(), [](const Snapshot* a, const Snapshot* b) {
    return a->theta_degrees < b->theta_degrees;
  });
  ClusterReport report;
  report.theta_c = theta_c;
  report.settings = settings;
  report.precursor_settings = precursor_settings;
  for (const Snapshot* snapshot : ordered) {
    report.snapshots.push_back(analyse_clusters(*snapshot, settings));
    const ClusterSnapshot& last = report.snapshots.back();
    if (!report.susceptibility_peak || last.susceptibility > *report.susceptibility_peak) {
      report.susceptibility_peak = last.susceptibility;
      report.susceptibility_peak_theta = last.theta_degrees;
    }
  }
  if (theta_c) report.fit = fit_susceptibility(report.snapshots, *theta_c, settings);
  report.precursors = detect_precursors(series, theta_c, ordered, precursor_settings);
  return report;
}

}  // namespace nscd
