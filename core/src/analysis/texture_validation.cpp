#include "analysis/texture_validation.hpp"

#include <cmath>
#include <string>

#include "range_check.hpp"

namespace nscd {

Status validate(const TextureSettings& settings) {
  using detail::check_range;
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

namespace detail {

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

Status validate_texture_input(std::span<const Snapshot> snapshots, std::optional<double> theta_c,
                              double window_low, double window_high,
                              const TextureSettings& settings) {
  Status status = validate(settings);
  status.merge(validate_snapshots(snapshots));
  if (!std::isfinite(window_low) || !std::isfinite(window_high) || window_low > window_high) {
    status.add("window", "must be two finite angles with low <= high");
  }
  if (theta_c.has_value() && !std::isfinite(*theta_c)) {
    status.add("theta_c", "must be finite when given");
  }
  return status;
}

}  // namespace detail
}  // namespace nscd
