#include "analysis/texture_statistics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include "analysis/depth_normalisation.hpp"

namespace nscd::detail {
namespace {

/// Bound on the number of bins of the force PDF (values beyond fall in the last one).
constexpr std::int64_t kMaxPdfBins = 1000000;

/// Running sums of a subset: count, fabric and F / F_h.
struct SubsetSum {
  std::int64_t count = 0;
  double nxx = 0.0;
  double nxy = 0.0;
  double nyy = 0.0;
  double force = 0.0;

  void add(const Sample& sample) {
    ++count;
    nxx += sample.normal.x() * sample.normal.x();
    nxy += sample.normal.x() * sample.normal.y();
    nyy += sample.normal.y() * sample.normal.y();
    force += sample.normalised;
  }

  std::optional<PrincipalValues> fabric() const {
    if (count == 0) return std::nullopt;
    Mat2 tensor;
    tensor << nxx, nxy, nxy, nyy;
    return principal_values(tensor / static_cast<double>(count));
  }
};

std::optional<double> share(std::int64_t part, std::int64_t whole) {
  if (whole == 0) return std::nullopt;
  return static_cast<double>(part) / static_cast<double>(whole);
}

ForcePdf force_pdf(const std::vector<double>& values, const TextureSettings& settings) {
  ForcePdf pdf;
  pdf.xi = settings.pdf_xi;
  const double width = settings.pdf_bin_width;
  double top = 3.0;
  for (const double value : values) top = std::max(top, value);
  // Round the top up to a whole bin; the small allowance keeps 3 / 0.05 at 60 bins.
  const double ratio = std::ceil(top / width - 1e-9);
  const std::int64_t bins =
      std::clamp(static_cast<std::int64_t>(std::min(ratio, 1e9)), std::int64_t{1}, kMaxPdfBins);
  pdf.edges.resize(static_cast<std::size_t>(bins) + 1);
  for (std::size_t i = 0; i < pdf.edges.size(); ++i) {
    pdf.edges[i] = static_cast<double>(i) * width;
  }
  pdf.density.assign(static_cast<std::size_t>(bins), 0.0);
  if (values.empty()) return pdf;
  // Bins are [lo, hi), the last one closed.
  for (const double value : values) {
    const double index = std::floor(value / width);
    const std::int64_t bin =
        index >= 0.0 ? std::min(static_cast<std::int64_t>(std::min(index, 1e18)), bins - 1) : 0;
    pdf.density[static_cast<std::size_t>(bin)] += 1.0;
  }
  const double norm = static_cast<double>(values.size()) * width;
  for (double& density : pdf.density) density /= norm;
  return pdf;
}

}  // namespace

PooledContacts pool_contacts(std::span<const Snapshot> snapshots, const TextureSettings& settings) {
  const double friction = snapshots.front().friction;
  PooledContacts pooled;
  for (const Snapshot& snapshot : snapshots) {
    const SnapshotSurface surface = snapshot_surface(snapshot, settings);
    const std::vector<double> normalised = normalised_forces(snapshot, surface, settings);
    pooled.area += surface.columns.span * surface.mean_height();
    for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
      const ContactRecord& contact = snapshot.contacts[c];
      if (!kept(snapshot, contact, settings)) continue;
      const Vec2 n = contact.normal.normalized();
      pooled.samples.push_back(
          {mobilisation(contact, friction), axial_direction_degrees(n), n, normalised[c]});
      // Force on b from a, and the branch vector a -> b with the minimum image in x.
      const Vec2 t(-n.y(), n.x());
      const Vec2 force = contact.normal_force * n + contact.tangential_force * t;
      Vec2 branch = snapshot.grains[static_cast<std::size_t>(contact.b)].position -
                    snapshot.grains[static_cast<std::size_t>(contact.a)].position;
      if (periodic(snapshot)) {
        branch.x() -= snapshot.width * std::round(branch.x() / snapshot.width);
      }
      pooled.stress_sum += force * branch.transpose();
    }
  }
  if (!(pooled.area > 0.0) || !std::isfinite(pooled.area)) {
    pooled.area = static_cast<double>(snapshots.size());
  }
  return pooled;
}

void add_packing_statistics(TextureReport& report, const PooledContacts& pooled,
                            double threshold_tolerance) {
  SubsetSum all;
  double eta_sum = 0.0;
  std::int64_t strong = 0;
  std::array<std::int64_t, 3> groups{};  // high, intermediate, low mobilisation
  for (const Sample& sample : pooled.samples) {
    all.add(sample);
    eta_sum += sample.eta;
    if (sample.normalised > 1.0) ++strong;
    if (sample.eta >= 0.9 - threshold_tolerance) {
      ++groups[0];
    } else if (sample.eta >= 0.3 - threshold_tolerance) {
      ++groups[1];
    } else {
      ++groups[2];
    }
  }
  if (all.count > 0) {
    report.mean_eta = eta_sum / static_cast<double>(all.count);
    report.stress = principal_values(pooled.stress_sum / pooled.area);
  }
  report.fabric_all = all.fabric();
  report.strong_fraction = share(strong, all.count);
  report.high_mobilisation_fraction = share(groups[0], all.count);
  report.intermediate_fraction = share(groups[1], all.count);
  report.low_mobilisation_fraction = share(groups[2], all.count);
}

void add_subset_statistics(TextureReport& report, std::span<const Sample> samples,
                           const TextureSettings& settings) {
  // The subsets C_xi are nested: walk the contacts by decreasing eta and accumulate.
  std::vector<Sample> by_eta(samples.begin(), samples.end());
  std::stable_sort(by_eta.begin(), by_eta.end(),
                   [](const Sample& x, const Sample& y) { return x.eta > y.eta; });
  const auto total = static_cast<std::int64_t>(samples.size());
  const auto xi_count = static_cast<std::size_t>(settings.xi_count);
  report.xi.resize(xi_count);
  report.p_xi.resize(xi_count);
  report.mean_force.resize(xi_count);
  report.fabric.resize(xi_count);
  SubsetSum subset;
  std::size_t next = 0;
  for (std::size_t k = 0; k < xi_count; ++k) {
    const double xi = static_cast<double>(k) / static_cast<double>(xi_count - 1);
    const double threshold = 1.0 - xi - settings.threshold_tolerance;
    while (next < by_eta.size() && by_eta[next].eta >= threshold) subset.add(by_eta[next++]);
    report.xi[k] = xi;
    report.p_xi[k] =
        total > 0 ? static_cast<double>(subset.count) / static_cast<double>(total) : 0.0;
    if (subset.count > 0) {
      report.mean_force[k] = subset.force / static_cast<double>(subset.count);
    }
    report.fabric[k] = subset.fabric();
    if (report.fabric[k].has_value() && (!report.anisotropy_min.has_value() ||
                                         report.fabric[k]->anisotropy < *report.anisotropy_min)) {
      report.anisotropy_min = report.fabric[k]->anisotropy;
      report.anisotropy_min_xi = xi;
    }
  }
}

PolarMap polar_map(std::span<const Sample> samples, double sector_degrees) {
  PolarMap map;
  const auto sectors = static_cast<std::size_t>(std::llround(180.0 / sector_degrees));
  std::vector<double> sums(sectors, 0.0);
  map.count.assign(sectors, 0);
  map.phi_degrees.resize(sectors);
  for (std::size_t s = 0; s < sectors; ++s) {
    map.phi_degrees[s] = -90.0 + (static_cast<double>(s) + 0.5) * sector_degrees;
  }
  for (const Sample& sample : samples) {
    // Sector s covers (-90 + s w, -90 + (s + 1) w].
    const double index = std::ceil((sample.phi + 90.0) / sector_degrees) - 1.0;
    const auto s =
        static_cast<std::size_t>(std::clamp(index, 0.0, static_cast<double>(sectors - 1)));
    sums[s] += sample.eta;
    ++map.count[s];
  }
  map.eta.resize(sectors);
  for (std::size_t s = 0; s < sectors; ++s) {
    if (map.count[s] > 0) map.eta[s] = sums[s] / static_cast<double>(map.count[s]);
  }
  return map;
}

void add_force_distribution(TextureReport& report, std::span<const Sample> samples,
                            const TextureSettings& settings) {
  std::vector<double> pdf_values;
  std::int64_t weak = 0;
  std::int64_t very_weak = 0;
  const double pdf_threshold = 1.0 - settings.pdf_xi - settings.threshold_tolerance;
  for (const Sample& sample : samples) {
    if (sample.eta < pdf_threshold) continue;
    pdf_values.push_back(sample.normalised);
    if (sample.normalised < 1.0) ++weak;
    if (sample.normalised <= 0.25) ++very_weak;
  }
  const auto pdf_count = static_cast<std::int64_t>(pdf_values.size());
  report.weak_fraction_c005 = share(weak, pdf_count);
  report.very_weak_fraction_c005 = share(very_weak, pdf_count);
  report.force_pdf = force_pdf(pdf_values, settings);
}

}  // namespace nscd::detail
