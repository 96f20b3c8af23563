// Vocabulary types shared by the engine, the experiment and the analysis.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace nscd {

using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

/// Opaque handle of a body (disk) in a World; it crosses module boundaries instead of pointers.
struct BodyId {
  std::int32_t index = -1;
  bool valid() const { return index >= 0; }
  friend bool operator==(BodyId, BodyId) = default;
};

/// Opaque handle of a wall (half-plane) in a World.
struct WallId {
  std::int32_t index = -1;
  bool valid() const { return index >= 0; }
  friend bool operator==(WallId, WallId) = default;
};

/// Units of the whole project (SPEC section 1): length = mean grain diameter D, acceleration =
/// g, mass = mass of a disk of diameter D. The 2D density is 4/pi so that m(D = 1) = 1.
inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDiskDensity = 4.0 / kPi;

inline double disk_mass(double radius) {
  return kDiskDensity * kPi * radius * radius;
}
/// Moment of inertia of a uniform disk about its centre: m r^2 / 2.
inline double disk_inertia(double radius) {
  return 0.5 * disk_mass(radius) * radius * radius;
}

}  // namespace nscd
