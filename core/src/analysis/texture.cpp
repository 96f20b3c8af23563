// The texture analysis of SPEC section 3 over contact snapshots (see texture.hpp), in stages:
// - the input checks (analysis/texture_validation.hpp);
// - the local free surface and the forces normalised by depth
//   (analysis/depth_normalisation.hpp);
// - the statistics over the pooled contacts: packing, subsets C_xi, polar map, force PDF
//   (analysis/texture_statistics.hpp).
// Each of those files says the choices it makes where the SPEC is silent.
#include "nscd/analysis/texture.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "analysis/depth_normalisation.hpp"
#include "analysis/texture_statistics.hpp"
#include "analysis/texture_validation.hpp"

namespace nscd {
namespace {

constexpr double kDegrees = 180.0 / kPi;

}  // namespace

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

Result<TextureReport> analyse_texture(std::span<const Snapshot> snapshots,
                                      std::optional<double> theta_c, double window_low,
                                      double window_high, const TextureSettings& settings) {
  Status status =
      detail::validate_texture_input(snapshots, theta_c, window_low, window_high, settings);
  if (!status.ok()) return status;

  const detail::PooledContacts pooled = detail::pool_contacts(snapshots, settings);
  TextureReport report;
  report.theta_c = theta_c;
  report.window_low = window_low;
  report.window_high = window_high;
  report.snapshots = static_cast<int>(snapshots.size());
  report.contacts = static_cast<std::int64_t>(pooled.samples.size());
  report.includes_base_contacts = settings.include_base_contacts;
  const double theta = window_high / kDegrees;
  report.gravity_direction_degrees =
      axial_direction_degrees(Vec2(std::sin(theta), -std::cos(theta)));

  detail::add_packing_statistics(report, pooled, settings.threshold_tolerance);
  detail::add_subset_statistics(report, pooled.samples, settings);
  report.eta_polar = detail::polar_map(pooled.samples, settings.sector_degrees);
  detail::add_force_distribution(report, pooled.samples, settings);
  return report;
}

NetworkView network_view(const Snapshot& snapshot, const TextureSettings& settings) {
  const TextureSettings safe = detail::sanitised(settings);
  NetworkView view;
  view.theta_degrees = snapshot.theta_degrees;
  view.width = snapshot.width;
  view.grains = snapshot.grains;
  const std::vector<double> normalised = depth_normalised_forces(snapshot, safe);
  view.contacts.reserve(snapshot.contacts.size());
  for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
    const ContactRecord& contact = snapshot.contacts[c];
    if (!detail::kept(snapshot, contact, safe)) continue;
    view.contacts.push_back(
        {contact.a, contact.b, normalised[c], mobilisation(contact, snapshot.friction)});
  }
  return view;
}

}  // namespace nscd
