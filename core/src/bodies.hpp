// Body storage split by how hot the data is (Box2D v3's b2BodyState): the Gauss–Seidel loop
// touches only BodyState; positions and mass properties are read once per step.
#pragma once

#include <cstdint>
#include <vector>

#include "nscd/types.hpp"

namespace nscd::detail {

/// The state every contact update reads and writes: linear and angular velocity.
struct BodyState {
  double vx;
  double vy;
  double w;
  double padding;  // keeps one state per half cache line
};
static_assert(sizeof(BodyState) == 32, "BodyState is the solver's hot data: keep it 32 bytes");

/// Structure of arrays over the disks. `states` has one more entry than there are bodies: the
/// identity state (zero velocity, never changed) that wall contacts use as their second body,
/// so the contact loop has no branch for walls (Box2D's b2_identityBodyState).
struct BodySet {
  std::vector<BodyState> states{BodyState{0.0, 0.0, 0.0, 0.0}};
  std::vector<Vec2> position;   // X_k, x wrapped into [0, W) when periodic
  std::vector<Vec2> predicted;  // X_k + (1 - theta) h V_k, where contacts are detected
  std::vector<double> angle;
  std::vector<double> radius;
  std::vector<double> inv_mass;     // 0 for fixed bodies
  std::vector<double> inv_inertia;  // 0 for fixed bodies
  std::vector<std::uint8_t> fixed;

  int count() const { return static_cast<int>(position.size()); }
  std::int32_t identity_index() const { return static_cast<std::int32_t>(position.size()); }

  void add(const Vec2& at, double disk_radius, const Vec2& velocity, double angular_velocity,
           bool is_fixed) {
    const double mass = disk_mass(disk_radius);
    states.back() = is_fixed ? BodyState{0.0, 0.0, 0.0, 0.0}
                             : BodyState{velocity.x(), velocity.y(), angular_velocity, 0.0};
    states.push_back(BodyState{0.0, 0.0, 0.0, 0.0});
    position.push_back(at);
    predicted.push_back(at);
    angle.push_back(0.0);
    radius.push_back(disk_radius);
    inv_mass.push_back(is_fixed ? 0.0 : 1.0 / mass);
    inv_inertia.push_back(is_fixed ? 0.0 : 1.0 / disk_inertia(disk_radius));
    fixed.push_back(is_fixed ? 1 : 0);
  }
};

}  // namespace nscd::detail
