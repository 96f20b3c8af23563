// The persistent set of contact candidates: the pairs the broad phase found at the last
// rebuild, each with its solver constraint. Impulses live in the constraints and survive from
// step to step, and across rebuilds for the pairs that persist (matched by pair): that warm
// start is what makes a quasi-static step cost one or two sweeps.
//
// The keys stay sorted by pair (the order of the merge and of every output); the constraints
// are stored in solve order: grouped by the strip of the bed their two bodies lie in, the
// contacts of bodies in two strips last (solver/gauss_seidel.hpp); each group in batches of
// four contacts that share no body, picked greedily in key order, then the few left over.
// Consecutive contacts on different bodies let the processor overlap their updates, and the
// vector update solves a batch at once (solver/batch_sweep.hpp).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "bodies.hpp"
#include "collision/narrow.hpp"
#include "solver/gauss_seidel.hpp"

namespace nscd::detail {

/// A candidate pair: disk `a` with disk `other`, or with wall `other` when `wall` is set.
struct PairKey {
  std::int32_t a;
  std::int32_t other;
  bool wall;
  friend bool operator==(const PairKey&, const PairKey&) = default;
};

class ContactSet {
 public:
  /// Replaces the candidates by `keys` (sorted disk pairs first, then wall pairs by wall and
  /// disk), carrying the impulses of every pair already present. `strip_of_body` gives each
  /// body's strip in [0, strip_count); a wall contact belongs to its disk's strip.
  void rebuild(std::vector<PairKey> keys, std::span<const std::int32_t> strip_of_body,
               int strip_count);

  /// Sets the impulses of the candidates, in key order (a restored checkpoint's warm start).
  void set_impulse(std::size_t key, double rn, double rt) {
    ContactConstraint& c = constraints_[slot_of_key_[key]];
    c.rn = rn;
    c.rt = rt;
  }

  /// Recomputes every candidate's normal, gap, lever arms and masses at the predicted
  /// configuration (collision/narrow.hpp); the impulses are kept. The constraints name their
  /// bodies' states by
  /// `state_slot[body]` (the identity state by state_slot[count]), or by the body's index
  /// when state_slot is empty.
  void update_geometry(const BodySet& bodies, std::span<const WallGeometry> walls,
                       double periodic_width, double time_step,
                       std::span<const std::int32_t> state_slot = {});

  /// In solve order.
  std::span<ContactConstraint> constraints() { return constraints_; }
  std::span<const ContactConstraint> constraints() const { return constraints_; }
  /// Offsets into constraints(): group g is [group_start[g], group_start[g + 1]); the groups
  /// are the strips, then the contacts between strips.
  std::span<const std::int32_t> group_start() const { return group_start_; }
  /// Group g's contacts in [group_start[g], batched_end[g]) come in batches of kBatchLanes
  /// that share no moving body, the rest after them (solver/gauss_seidel.hpp).
  std::span<const std::int32_t> batched_end() const { return batched_end_; }
  /// In key order, with the constraint and the gap of key k at constraint_of(k) and gaps()[k].
  std::span<const PairKey> keys() const { return keys_; }
  const ContactConstraint& constraint_of(std::size_t key) const {
    return constraints_[slot_of_key_[key]];
  }
  std::span<const double> gaps() const { return gaps_; }
  int size() const { return static_cast<int>(keys_.size()); }

 private:
  std::vector<PairKey> keys_;
  std::vector<std::int32_t> slot_of_key_;
  std::vector<ContactConstraint> constraints_;
  std::vector<std::int32_t> group_start_{0, 0};
  std::vector<std::int32_t> batched_end_{0};
  std::vector<double> gaps_;
};

}  // namespace nscd::detail
