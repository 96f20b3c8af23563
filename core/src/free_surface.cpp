#include "free_surface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nscd::detail {

std::size_t SurfaceColumns::of(double x) const {
  if (count <= 1 || !(span > 0.0)) return 0;
  double u = x - x0;
  if (wraps) u -= span * std::floor(u / span);
  const double index = std::floor(u / span * static_cast<double>(count));
  if (!(index >= 0.0)) return 0;  // also NaN
  return std::min(count - 1, static_cast<std::size_t>(index));
}

SurfaceColumns surface_columns(double x0, double span, bool wraps, double column_width) {
  SurfaceColumns columns;
  columns.x0 = x0;
  columns.span = span;
  columns.wraps = wraps;
  const double ratio = span / column_width;
  columns.count = ratio >= 1.0 ? static_cast<std::size_t>(std::min(std::floor(ratio), 1e6)) : 1;
  return columns;
}

std::vector<double> highest_tops(std::span<const GrainRecord> grains, const SurfaceColumns& columns,
                                 SurfaceGrains which) {
  std::vector<double> tops(columns.count, -std::numeric_limits<double>::infinity());
  const bool fixed_count =
      which == SurfaceGrains::free_or_else_fixed &&
      std::none_of(grains.begin(), grains.end(), [](const GrainRecord& g) { return !g.fixed; });
  for (const GrainRecord& grain : grains) {
    if (grain.fixed && !fixed_count) continue;
    double& top = tops[columns.of(grain.position.x())];
    top = std::max(top, grain.position.y() + grain.radius);
  }
  return tops;
}

}  // namespace nscd::detail
