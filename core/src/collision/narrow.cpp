#include "collision/narrow.hpp"

namespace nscd::detail {

ContactGeometry disk_wall_geometry(const Vec2& centre, double radius, const WallGeometry& wall) {
  ContactGeometry geometry;
  geometry.nx = -wall.normal.x();
  geometry.ny = -wall.normal.y();
  geometry.gap = disk_wall_gap(centre, radius, wall);
  geometry.lever_a = radius;
  geometry.lever_b = 0.0;
  return geometry;
}

double disk_wall_gap(const Vec2& centre, double radius, const WallGeometry& wall) {
  return (centre - wall.point).dot(wall.normal) - radius;
}

Vec2 contact_point(const Vec2& centre_a, double lever_a, double gap, const Vec2& normal) {
  return centre_a + (lever_a + 0.5 * gap) * normal;
}

}  // namespace nscd::detail
