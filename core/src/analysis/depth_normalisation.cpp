#include "analysis/depth_normalisation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "analysis/texture_validation.hpp"

namespace nscd {
namespace detail {
namespace {

bool grain_fixed(const Snapshot& snapshot, std::int32_t index) {
  return index >= 0 && static_cast<std::size_t>(index) < snapshot.grains.size() &&
         snapshot.grains[static_cast<std::size_t>(index)].fixed;
}

// The columns of a snapshot: the period when it has one, else the grains' x extent.
SurfaceColumns snapshot_columns(const Snapshot& snapshot, double column_width) {
  double x0 = 0.0;
  double span = 0.0;
  if (periodic(snapshot)) {
    span = snapshot.width;
  } else if (!snapshot.grains.empty()) {
    double low = std::numeric_limits<double>::infinity();
    double high = -low;
    for (const GrainRecord& grain : snapshot.grains) {
      low = std::min(low, grain.position.x() - grain.radius);
      high = std::max(high, grain.position.x() + grain.radius);
    }
    x0 = low;
    span = std::isfinite(high - low) ? std::max(0.0, high - low) : 0.0;
  }
  return surface_columns(x0, span, periodic(snapshot), column_width);
}

}  // namespace

bool periodic(const Snapshot& snapshot) {
  return std::isfinite(snapshot.width) && snapshot.width > 0.0;
}

bool kept(const Snapshot& snapshot, const ContactRecord& contact, const TextureSettings& settings) {
  return settings.include_base_contacts ||
         !(grain_fixed(snapshot, contact.a) || grain_fixed(snapshot, contact.b));
}

double SnapshotSurface::mean_height() const {
  return std::accumulate(height.begin(), height.end(), 0.0) / static_cast<double>(height.size());
}

SnapshotSurface snapshot_surface(const Snapshot& snapshot, const TextureSettings& settings) {
  SnapshotSurface surface;
  surface.columns = snapshot_columns(snapshot, settings.surface_column_width);
  // A snapshot of a bare base still has depths: its fixed grains make the surface then.
  surface.height =
      highest_tops(snapshot.grains, surface.columns, SurfaceGrains::free_or_else_fixed);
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

std::vector<double> normalised_forces(const Snapshot& snapshot, const SnapshotSurface& surface,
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

}  // namespace detail

std::vector<double> depth_normalised_forces(const Snapshot& snapshot,
                                            const TextureSettings& settings) {
  const TextureSettings safe = detail::sanitised(settings);
  return detail::normalised_forces(snapshot, detail::snapshot_surface(snapshot, safe), safe);
}

}  // namespace nscd
