#include "contact/contact_set.hpp"

#include <algorithm>
#include <array>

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

// Appends one group's contacts (`members`, key indices in key order) to `order` as batches of
// kBatchLanes contacts that share no body, then the rest in key order; returns how many are in
// batches. The batches are picked greedily from the front, so each stays among neighbours.
int lay_out_in_batches(std::span<const PairKey> keys, std::span<const std::int32_t> members,
                       std::vector<std::int32_t>& order) {
  const std::size_t count = members.size();
  std::vector<std::uint8_t> placed(count, 0);
  std::size_t first_open = 0;  // every member before it is placed
  std::size_t placed_count = 0;
  while (count - placed_count >= kBatchLanes) {
    std::array<std::size_t, kBatchLanes> lanes{};
    std::array<std::int32_t, std::size_t{2} * kBatchLanes> bodies{};
    int filled = 0;
    int body_count = 0;
    for (std::size_t i = first_open; i < count && filled < kBatchLanes; ++i) {
      if (placed[i] != 0) continue;
      const PairKey& key = keys[members[i]];
      const auto taken = bodies.begin() + body_count;
      // A wall's second body is the identity state, which no contact changes.
      if (std::find(bodies.begin(), taken, key.a) != taken) continue;
      if (!key.wall && std::find(bodies.begin(), taken, key.other) != taken) continue;
      lanes[filled++] = i;
      bodies[body_count++] = key.a;
      if (!key.wall) bodies[body_count++] = key.other;
    }
    if (filled < kBatchLanes) break;
    for (const std::size_t i : lanes) {
      placed[i] = 1;
      order.push_back(members[i]);
    }
    placed_count += kBatchLanes;
    while (first_open < count && placed[first_open] != 0) ++first_open;
  }
  for (std::size_t i = first_open; i < count; ++i) {
    if (placed[i] == 0) order.push_back(members[i]);
  }
  return static_cast<int>(placed_count);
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
    // The keys of each group in key order, then each group laid out in batches.
    std::vector<std::int32_t> fill(group_start_.begin(), group_start_.end() - 1);
    std::vector<std::int32_t> keys_by_group(keys.size());
    for (std::size_t k = 0; k < keys.size(); ++k)
      keys_by_group[fill[slot_of_key[k]]++] = static_cast<std::int32_t>(k);
    batched_end_.resize(static_cast<std::size_t>(group_count));
    std::vector<std::int32_t> solve_order;
    solve_order.reserve(keys.size());
    for (int g = 0; g < group_count; ++g) {
      const std::span<const std::int32_t> members(keys_by_group.data() + group_start_[g],
                                                  group_start_[g + 1] - group_start_[g]);
      batched_end_[g] = group_start_[g] + lay_out_in_batches(keys, members, solve_order);
    }
    for (std::size_t slot = 0; slot < solve_order.size(); ++slot) {
      slot_of_key[solve_order[slot]] = static_cast<std::int32_t>(slot);
    }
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
    ContactGeometry geometry;
    ContactInertia inertia_b;  // a wall's: the identity state, which no impulse moves
    if (key.wall) {
      geometry = disk_wall_geometry(bodies.predicted[a], bodies.radius[a], walls[key.other]);
      c.b = slot(bodies.identity_index());
    } else {
      const int b = key.other;
      geometry = disk_disk_geometry(bodies.predicted[a], bodies.radius[a], bodies.predicted[b],
                                    bodies.radius[b], periodic_width);
      inertia_b = disk_inertia(bodies.inv_mass[b], bodies.inv_inertia[b], geometry.lever_b);
      c.b = slot(b);
    }
    c.a = slot(a);
    const ContactInertia inertia_a =
        disk_inertia(bodies.inv_mass[a], bodies.inv_inertia[a], geometry.lever_a);
    set_local_problem(c, geometry, inertia_a, inertia_b, inv_h);
    gaps_[k] = geometry.gap;
  }
}

}  // namespace nscd::detail
