#include "contact/contact_set.hpp"

#include <cmath>

#include "collision/cell_list.hpp"

namespace nscd::detail {
namespace {

// The order of PairKey used by rebuild's merge: disk pairs before wall pairs, then by index.
bool precedes(const PairKey& left, const PairKey& right) {
  if (left.wall != right.wall) return !left.wall;
  if (left.wall) {
    if (left.other != right.other) return left.other < right.other;
    return left.a < right.a;
  }
  if (left.a != right.a) return left.a < right.a;
  return left.other < right.other;
}

}  // namespace

void ContactSet::rebuild(std::vector<PairKey> keys, std::span<const std::int32_t> strip_of_body,
                         int strip_count) {
  // Each key's group, then a stable counting sort of the keys into their slots.
  const int group_count = strip_count + 1;
  std::vector<std::int32_t> slot_of_key(keys.size());
  group_start_.assign(static_cast<std::size_t>(group_count) + 1, 0);
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const std::int32_t strip_a = strip_of_body[keys[k].a];
    const bool inside = keys[k].wall || strip_of_body[keys[k].other] == strip_a;
    slot_of_key[k] = inside ? strip_a : strip_count;
    ++group_start_[slot_of_key[k] + 1];
  }
  for (int g = 0; g < group_count; ++g) group_start_[g + 1] += group_start_[g];
  {
    std::vector<std::int32_t> fill(group_start_.begin(), group_start_.end() - 1);
    for (std::int32_t& slot : slot_of_key) slot = fill[slot]++;
  }

  std::vector<ContactConstraint> constraints(keys.size(), ContactConstraint{});
  // Both key lists are sorted the same way: one linear merge carries the impulses over.
  std::size_t old_index = 0;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    while (old_index < keys_.size() && precedes(keys_[old_index], keys[k])) ++old_index;
    if (old_index < keys_.size() && keys_[old_index] == keys[k]) {
      const ContactConstraint& old = constraints_[slot_of_key_[old_index]];
      constraints[slot_of_key[k]].rn = old.rn;
      constraints[slot_of_key[k]].rt = old.rt;
    }
  }
  keys_ = std::move(keys);
  slot_of_key_ = std::move(slot_of_key);
  constraints_ = std::move(constraints);
  gaps_.assign(keys_.size(), 0.0);
}

void ContactSet::update_geometry(const BodySet& bodies, std::span<const WallGeometry> walls,
                                 double periodic_width, double time_step,
                                 std::span<const std::int32_t> state_slot) {
  const double inv_h = 1.0 / time_step;
  auto slot = [&](std::int32_t body) { return state_slot.empty() ? body : state_slot[body]; };
  for (std::size_t k = 0; k < keys_.size(); ++k) {
    const PairKey& key = keys_[k];
    ContactConstraint& c = constraints_[slot_of_key_[k]];
    const int a = key.a;
    const Vec2& xa = bodies.predicted[a];
    double gap = 0.0;
    c.a = slot(a);
    c.lever_a = bodies.radius[a];
    c.inv_mass_a = bodies.inv_mass[a];
    c.spin_a = bodies.inv_inertia[a] * bodies.radius[a];
    if (key.wall) {
      const WallGeometry& wall = walls[key.other];
      gap = (xa - wall.point).dot(wall.normal) - bodies.radius[a];
      c.nx = -wall.normal.x();
      c.ny = -wall.normal.y();
      c.b = slot(bodies.identity_index());
      c.lever_b = 0.0;
      c.inv_mass_b = 0.0;
      c.spin_b = 0.0;
    } else {
      const int b = key.other;
      const Vec2& xb = bodies.predicted[b];
      const double dx = minimum_image(xb.x() - xa.x(), periodic_width);
      const double dy = xb.y() - xa.y();
      const double distance = std::sqrt(dx * dx + dy * dy);
      // Coincident centres have no normal; any unit vector keeps the solve well defined.
      c.nx = distance > 0.0 ? dx / distance : 0.0;
      c.ny = distance > 0.0 ? dy / distance : 1.0;
      gap = distance - bodies.radius[a] - bodies.radius[b];
      c.b = slot(b);
      c.lever_b = bodies.radius[b];
      c.inv_mass_b = bodies.inv_mass[b];
      c.spin_b = bodies.inv_inertia[b] * bodies.radius[b];
    }
    const double w_nn = c.inv_mass_a + c.inv_mass_b;
    const double w_tt = w_nn + c.spin_a * c.lever_a + c.spin_b * c.lever_b;
    c.normal_mass = 1.0 / w_nn;
    c.tangent_mass = 1.0 / w_tt;
    c.bias = std::max(0.0, gap) * inv_h;
    gaps_[k] = gap;
  }
}

}  // namespace nscd::detail
