// The texture analysis of SPEC section 3 over contact snapshots (see texture.hpp).
//
// Choices where the SPEC is silent (also in the header):
// - Local free surface: per snapshot, x is cut into max(1, floor(W / surface_column_width))
//   equal columns; a column's surface is the highest y + r of the free grains whose centre is
//   in it; an empty column takes the mean of the others. Without free grains the fixed ones
//   are used; without grains the surface is y = 0. A snapshot that is not periodic (W = 0)
//   uses the grains' x extent [min(x - r), max(x + r)] instead of [0, W).
// - Depth of a contact = surface of the column of its point - its y, clamped at 0; its layer
//   is floor(depth / layer_thickness); F_h is the mean f_N of the kept contacts of the same
//   snapshot and layer (a dropped base contact alone in its layer uses all of the layer's).
// - Stress: sigma = sum f l^T / A with A = (width) x (mean surface height), pooled as the sum
//   over the snapshots' contacts divided by the sum of their areas. Only its direction and
//   the ratio of its principal values are meaningful. A non-positive total area falls back to
//   one unit area per snapshot.
// - Mobilisation groups: eta >= 0.9, 0.3 <= eta < 0.9, eta < 0.3, each threshold lowered by
//   threshold_tolerance like C_xi, so the three shares sum to 1.
// - An isotropic tensor (lambda1 - lambda2 <= 1e-12 of its scale) has direction 0.
#include "nscd/analysis/texture.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <string>
#include <utility>

#include "range_check.hpp"

namespace nscd {
namespace {

constexpr double kDegrees = 180.0 / kPi;
/// Bound on the number of bins of the force PDF (values beyond fall in the last one).
constexpr std::int64_t kMaxPdfBins = 1000000;

using detail::check_range;

/// The settings with every invalid field replaced by its default, for the functions that
/// return no Status (depth_normalised_forces, network_view): they never divide by zero.
TextureSettings sanitised(const TextureSettings& settings) {
  const TextureSettings defaults;
  TextureSettings safe = settings;
  const auto positive = [](double value) { return std::isfinite(value) && value > 0.0; };
  if (!positive(safe.layer_thickness)) safe.layer_thickness = defaults.layer_thickness;
  if (!positive(safe.surface_column_width)) {
    safe.surface_column_width = defaults.surface_column_width;
  }
  if (!(safe.threshold_tolerance >= 0.0 && safe.threshold_tolerance <= 1e-3)) {
    safe.threshold_tolerance = defaults.threshold_tolerance;
  }
  return safe;
}

bool periodic(const Snapshot& snapshot) {
  return std::isfinite(snapshot.width) && snapshot.width > 0.0;
}

bool grain_fixed(const Snapshot& snapshot, std::int32_t index) {
  return index >= 0 && static_cast<std::size_t>(index) < snapshot.grains.size() &&
         snapshot.grains[static_cast<std::size_t>(index)].fixed;
}

/// Whether a contact takes part in the statistics: base contacts only when included.
bool kept(const Snapshot& snapshot, const ContactRecord& contact, const TextureSettings& settings) {
  return settings.include_base_contacts ||
         !(grain_fixed(snapshot, contact.a) || grain_fixed(snapshot, contact.b));
}

/// The local free surface of one snapshot: equal columns over [x0, x0 + span).
struct Surface {
  double x0 = 0.0;
  double span = 0.0;
  bool wraps = false;
  std::vector<double> height;  ///< per column

  std::size_t column(double x) const {
    const std::size_t columns = height.size();
    if (columns <= 1 || !(span > 0.0)) return 0;
    double u = x - x0;
    if (wraps) u -= span * std::floor(u / span);
    const double index = std::floor(u / span * static_cast<double>(columns));
    if (!(index >= 0.0)) return 0;  // also NaN
    return std::min(columns - 1, static_cast<std::size_t>(index));
  }

  double at(double x) const { return height[column(x)]; }

  double mean_height() const {
    return std::accumulate(height.begin(), height.end(), 0.0) / static_cast<double>(height.size());
  }
};

Surface free_surface(const Snapshot& snapshot, const TextureSettings& settings) {
  Surface surface;
  if (periodic(snapshot)) {
    surface.x0 = 0.0;
    surface.span = snapshot.width;
    surface.wraps = true;
  } else if (!snapshot.grains.empty()) {
    double low = std::numeric_limits<double>::infinity();
    double high = -low;
    for (const GrainRecord& grain : snapshot.grains) {
      low = std::min(low, grain.position.x() - grain.radius);
      high = std::max(high, grain.position.x() + grain.radius);
    }
    surface.x0 = low;
    surface.span = std::isfinite(high - low) ? std::max(0.0, high - low) : 0.0;
  }
  const double ratio = surface.span / settings.surface_column_width;
  const std::size_t columns =
      ratio >= 1.0 ? static_cast<std::size_t>(std::min(std::floor(ratio), 1e6)) : 1;
  surface.height.assign(columns, -std::numeric_limits<double>::infinity());

  // The highest top of the free grains in each column (the fixed ones if there are none).
  const bool any_free = std::any_of(snapshot.grains.begin(), snapshot.grains.end(),
                                    [](const GrainRecord& grain) { return !grain.fixed; });
  for (const GrainRecord& grain : snapshot.grains) {
    if (grain.fixed && any_free) continue;
    double& top = surface.height[surface.column(grain.position.x())];
    top = std::max(top, grain.position.y() + grain.radius);
  }
  // An empty column takes the mean of the others; without any grain the surface is y = 0.
  double sum = 0.0;
  std::size_t filled = 0;
  for (const double top : surface.height) {
    if (std::isfinite(top)) {
      sum += top;
      ++filled;
    }
  }
  const double fill = filled > 0 ? sum / static_cast<double>(filled) : 0.0;
  for (double& top : surface.height) {
    if (!std::isfinite(top)) top = fill;
  }
  return surface;
}

/// F / F_h of every contact of a snapshot, given its surface (settings already sanitised).
std::vector<double> normalised_forces(const Snapshot& snapshot, const Surface& surface,
                                      const TextureSettings& settings) {
  const std::size_t count = snapshot.contacts.size();
  std::vector<std::int64_t> layer(count);
  // Sums of F and counts per layer, over the kept contacts and over all of them.
  struct LayerSum {
    double kept_force = 0.0;
    std::int64_t kept_count = 0;
    double all_force = 0.0;
    std::int64_t all_count = 0;
  };
  std::vector<LayerSum> sums;
  for (std::size_t c = 0; c < count; ++c) {
    const ContactRecord& contact = snapshot.contacts[c];
    const double depth = std::max(0.0, surface.at(contact.point.x()) - contact.point.y());
    const double index = std::floor(depth / settings.layer_thickness);
    // Depths are bounded by the bed; the cap only guards against absurd input.
    layer[c] = std::isfinite(index) ? static_cast<std::int64_t>(std::min(index, 1e7)) : 0;
    const auto slot = static_cast<std::size_t>(layer[c]);
    if (slot >= sums.size()) sums.resize(slot + 1);
    sums[slot].all_force += contact.normal_force;
    ++sums[slot].all_count;
    if (kept(snapshot, contact, settings)) {
      sums[slot].kept_force += contact.normal_force;
      ++sums[slot].kept_count;
    }
  }
  std::vector<double> normalised(count, 0.0);
  for (std::size_t c = 0; c < count; ++c) {
    const LayerSum& sum = sums[static_cast<std::size_t>(layer[c])];
    const double mean = sum.kept_count > 0 ? sum.kept_force / static_cast<double>(sum.kept_count)
                                           : sum.all_force / static_cast<double>(sum.all_count);
    normalised[c] = mean > 0.0 ? snapshot.contacts[c].normal_force / mean : 0.0;
  }
  return normalised;
}

/// The input checks of analyse_texture: one error per snapshot at most, the field named.
Status validate_snapshots(std::span<const Snapshot> snapshots) {
  Status status;
  if (snapshots.empty()) {
    status.add("snapshots", "at least one snapshot is needed");
    return status;
  }
  const double friction = snapshots.front().friction;
  if (!std::isfinite(friction) || !(friction > 0.0)) {
    status.add("friction", "the snapshots' friction must be a finite number > 0");
  }
  for (std::size_t s = 0; s < snapshots.size(); ++s) {
    const Snapshot& snapshot = snapshots[s];
    const std::string name = "snapshots[" + std::to_string(s) + "]";
    if (snapshot.friction != friction) {
      status.add("friction", name + " has friction " + std::to_string(snapshot.friction) +
                                 ", the first one " + std::to_string(friction) +
                                 ": pooled snapshots must share one friction");
    }
    if (!std::isfinite(snapshot.width) || snapshot.width < 0.0) {
      status.add(name + ".width", "must be 0 (not periodic) or a finite width > 0");
    }
    for (std::size_t g = 0; g < snapshot.grains.size(); ++g) {
      const GrainRecord& grain = snapshot.grains[g];
      if (!grain.position.allFinite() || !std::isfinite(grain.radius) || grain.radius < 0.0) {
        status.add(name + ".grains[" + std::to_string(g) + "]",
                   "must have a finite position and a finite radius >= 0");
        break;
      }
    }
    const auto in_range = [&](std::int32_t index) {
      return index >= 0 && static_cast<std::size_t>(index) < snapshot.grains.size();
    };
    for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
      const ContactRecord& contact = snapshot.contacts[c];
      const std::string field = name + ".contacts[" + std::to_string(c) + "]";
      if (!in_range(contact.a) || !in_range(contact.b)) {
        status.add(field, "grain index out of range");
        break;
      }
      if (!contact.point.allFinite() || !contact.normal.allFinite() ||
          !(contact.normal.norm() > 0.0)) {
        status.add(field, "must have a finite point and a finite, non-zero normal");
        break;
      }
      if (!std::isfinite(contact.normal_force) || contact.normal_force < 0.0 ||
          !std::isfinite(contact.tangential_force)) {
        status.add(field, "must have finite forces with f_N >= 0");
        break;
      }
    }
  }
  return status;
}

/// One kept contact, reduced to what the statistics need.
struct Sample {
  double eta;
  double phi;         ///< axial direction of the normal, degrees
  Vec2 normal;        ///< unit
  double normalised;  ///< F / F_h
};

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

PolarMap polar_map(const std::vector<Sample>& samples, double sector_degrees) {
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

std::optional<double> share(std::int64_t part, std::int64_t whole) {
  if (whole == 0) return std::nullopt;
  return static_cast<double>(part) / static_cast<double>(whole);
}

}  // namespace

Status validate(const TextureSettings& settings) {
  Status status;
  check_range(status, "threshold_tolerance", settings.threshold_tolerance, 0.0, 1e-3, false);
  if (settings.xi_count < 2 || settings.xi_count > 10001) {
    status.add("xi_count", "must be an integer in [2, 10001]");
  }
  const double sector = settings.sector_degrees;
  if (!std::isfinite(sector) || !(sector >= 0.01) || !(sector <= 180.0) ||
      std::abs(static_cast<double>(std::llround(180.0 / sector)) * sector - 180.0) > 1e-9) {
    status.add("sector_degrees", "must be in [0.01, 180] degrees and divide 180");
  }
  check_range(status, "layer_thickness", settings.layer_thickness, 0.0, 1e6, true);
  check_range(status, "surface_column_width", settings.surface_column_width, 0.0, 1e6, true);
  check_range(status, "pdf_xi", settings.pdf_xi, 0.0, 1.0, false);
  check_range(status, "pdf_bin_width", settings.pdf_bin_width, 1e-4, 10.0, false);
  return status;
}

double mobilisation(const ContactRecord& contact, double friction) {
  const double bound = friction * contact.normal_force;
  const double tangential = std::abs(contact.tangential_force);
  // A contact that can carry no friction is fully mobilised by any tangential force.
  if (!(bound > 0.0)) return tangential > 0.0 ? 1.0 : 0.0;
  return std::clamp(tangential / bound, 0.0, 1.0);
}

double axial_direction_degrees(const Vec2& direction) {
  double phi = std::atan2(direction.y(), direction.x()) * kDegrees;  // [-180, 180]
  // n and -n are one direction: fold into (-90, 90].
  if (phi > 90.0) phi -= 180.0;
  if (phi <= -90.0) phi += 180.0;
  return phi;
}

PrincipalValues principal_values(const Mat2& tensor) {
  const double a = tensor(0, 0);
  const double d = tensor(1, 1);
  const double b = 0.5 * (tensor(0, 1) + tensor(1, 0));
  const double mean = 0.5 * (a + d);
  const double radius = std::hypot(0.5 * (a - d), b);
  PrincipalValues values;
  values.lambda1 = mean + radius;
  values.lambda2 = mean - radius;
  // SPEC section 3: a = 2 (lambda1 - lambda2) for a fabric tensor (trace 1), the a of an
  // orientation density (1/pi)(1 + a cos 2(phi - theta_Phi)); the paper's 0.75 comes out in
  // this normalisation. Divided by the trace, the same formula makes the stress's a deviatoric
  // ratio, 2 (sigma1 - sigma2) / (sigma1 + sigma2).
  const double trace = values.lambda1 + values.lambda2;
  values.anisotropy = 2.0 * (values.lambda1 - values.lambda2) / (trace > 0.0 ? trace : 1.0);
  const double scale = std::max({std::abs(a), std::abs(d), std::abs(b)});
  if (radius <= 1e-12 * scale) {
    values.direction_degrees = 0.0;  // isotropic: every direction is principal
    return values;
  }
  // The major axis makes the angle atan2(2 b, a - d) / 2 with +x.
  double direction = 0.5 * std::atan2(2.0 * b, a - d) * kDegrees;
  if (direction <= -90.0) direction += 180.0;
  values.direction_degrees = direction;
  return values;
}

std::vector<double> depth_normalised_forces(const Snapshot& snapshot,
                                            const TextureSettings& settings) {
  const TextureSettings safe = sanitised(settings);
  return normalised_forces(snapshot, free_surface(snapshot, safe), safe);
}

Result<TextureReport> analyse_texture(std::span<const Snapshot> snapshots,
                                      std::optional<double> theta_c, double window_low,
                                      double window_high, const TextureSettings& settings) {
  Status status = validate(settings);
  status.merge(validate_snapshots(snapshots));
  if (!std::isfinite(window_low) || !std::isfinite(window_high) || window_low > window_high) {
    status.add("window", "must be two finite angles with low <= high");
  }
  if (theta_c.has_value() && !std::isfinite(*theta_c)) {
    status.add("theta_c", "must be finite when given");
  }
  if (!status.ok()) return status;

  const double friction = snapshots.front().friction;
  const double tolerance = settings.threshold_tolerance;

  // Reduce the kept contacts of every snapshot; pool the stress on the way.
  std::vector<Sample> samples;
  Mat2 stress_sum = Mat2::Zero();
  double area = 0.0;
  for (const Snapshot& snapshot : snapshots) {
    const Surface surface = free_surface(snapshot, settings);
    const std::vector<double> normalised = normalised_forces(snapshot, surface, settings);
    area += surface.span * surface.mean_height();
    for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
      const ContactRecord& contact = snapshot.contacts[c];
      if (!kept(snapshot, contact, settings)) continue;
      const Vec2 n = contact.normal.normalized();
      samples.push_back(
          {mobilisation(contact, friction), axial_direction_degrees(n), n, normalised[c]});
      // Force on b from a, and the branch vector a -> b with the minimum image in x.
      const Vec2 t(-n.y(), n.x());
      const Vec2 force = contact.normal_force * n + contact.tangential_force * t;
      Vec2 branch = snapshot.grains[static_cast<std::size_t>(contact.b)].position -
                    snapshot.grains[static_cast<std::size_t>(contact.a)].position;
      if (periodic(snapshot)) {
        branch.x() -= snapshot.width * std::round(branch.x() / snapshot.width);
      }
      stress_sum += force * branch.transpose();
    }
  }
  if (!(area > 0.0) || !std::isfinite(area)) area = static_cast<double>(snapshots.size());

  TextureReport report;
  report.theta_c = theta_c;
  report.window_low = window_low;
  report.window_high = window_high;
  report.snapshots = static_cast<int>(snapshots.size());
  report.contacts = static_cast<std::int64_t>(samples.size());
  report.includes_base_contacts = settings.include_base_contacts;
  const double theta = window_high / kDegrees;
  report.gravity_direction_degrees =
      axial_direction_degrees(Vec2(std::sin(theta), -std::cos(theta)));

  // Whole-packing quantities.
  SubsetSum all;
  double eta_sum = 0.0;
  std::int64_t strong = 0;
  std::array<std::int64_t, 3> groups{};  // high, intermediate, low mobilisation
  for (const Sample& sample : samples) {
    all.add(sample);
    eta_sum += sample.eta;
    if (sample.normalised > 1.0) ++strong;
    if (sample.eta >= 0.9 - tolerance) {
      ++groups[0];
    } else if (sample.eta >= 0.3 - tolerance) {
      ++groups[1];
    } else {
      ++groups[2];
    }
  }
  if (all.count > 0) {
    report.mean_eta = eta_sum / static_cast<double>(all.count);
    report.stress = principal_values(stress_sum / area);
  }
  report.fabric_all = all.fabric();
  report.strong_fraction = share(strong, all.count);
  report.high_mobilisation_fraction = share(groups[0], all.count);
  report.intermediate_fraction = share(groups[1], all.count);
  report.low_mobilisation_fraction = share(groups[2], all.count);

  // The subsets C_xi are nested: walk the contacts by decreasing eta and accumulate.
  std::vector<Sample> by_eta = samples;
  std::stable_sort(by_eta.begin(), by_eta.end(),
                   [](const Sample& x, const Sample& y) { return x.eta > y.eta; });
  const auto xi_count = static_cast<std::size_t>(settings.xi_count);
  report.xi.resize(xi_count);
  report.p_xi.resize(xi_count);
  report.mean_force.resize(xi_count);
  report.fabric.resize(xi_count);
  SubsetSum subset;
  std::size_t next = 0;
  for (std::size_t k = 0; k < xi_count; ++k) {
    const double xi = static_cast<double>(k) / static_cast<double>(xi_count - 1);
    const double threshold = 1.0 - xi - tolerance;
    while (next < by_eta.size() && by_eta[next].eta >= threshold) subset.add(by_eta[next++]);
    report.xi[k] = xi;
    report.p_xi[k] =
        all.count > 0 ? static_cast<double>(subset.count) / static_cast<double>(all.count) : 0.0;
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

  report.eta_polar = polar_map(samples, settings.sector_degrees);

  // F / F_h within C_pdf_xi: its PDF and its weak shares.
  std::vector<double> pdf_values;
  std::int64_t weak = 0;
  std::int64_t very_weak = 0;
  const double pdf_threshold = 1.0 - settings.pdf_xi - tolerance;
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
  return report;
}

NetworkView network_view(const Snapshot& snapshot, const TextureSettings& settings) {
  const TextureSettings safe = sanitised(settings);
  NetworkView view;
  view.theta_degrees = snapshot.theta_degrees;
  view.width = snapshot.width;
  view.grains = snapshot.grains;
  const std::vector<double> normalised = depth_normalised_forces(snapshot, safe);
  view.contacts.reserve(snapshot.contacts.size());
  for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
    const ContactRecord& contact = snapshot.contacts[c];
    if (!kept(snapshot, contact, safe)) continue;
    view.contacts.push_back(
        {contact.a, contact.b, normalised[c], mobilisation(contact, snapshot.friction)});
  }
  return view;
}

}  // namespace nscd
