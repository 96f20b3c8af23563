// The persistent set of contact candidates: the pairs the broad phase found at the last
// rebuild, each with its solver constraint. Impulses live in the constraints and survive from
// step to step, and across rebuilds for the pairs that persist (matched by pair): that warm
// start is what makes a quasi-static step cost one or two sweeps.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "bodies.hpp"
#include "solver/gauss_seidel.hpp"

namespace nscd::detail {

/// A candidate pair: disk `a` with disk `other`, or with wall `other` when `wall` is set.
struct PairKey {
  std::int32_t a;
  std::int32_t other;
  bool wall;
  friend bool operator==(const PairKey&, const PairKey&) = default;
};

/// Wall k as a half-plane; solid where (x - point) . normal < 0.
struct WallGeometry {
  Vec2 point;
  Vec2 normal;
};

class ContactSet {
 public:
  /// Replaces the candidates by `keys` (sorted disk pairs first, then wall pairs by wall and
  /// disk), carrying the impulses of every pair already present.
  void rebuild(std::vector<PairKey> keys);

  /// Recomputes every candidate's normal, gap, lever arms and masses at the predicted
  /// configuration; the impulses are kept.
  void update_geometry(const BodySet& bodies, std::span<const WallGeometry> walls,
                       double periodic_width, double time_step);

  std::span<ContactConstraint> constraints() { return constraints_; }
  std::span<const ContactConstraint> constraints() const { return constraints_; }
  std::span<const PairKey> keys() const { return keys_; }
  std::span<const double> gaps() const { return gaps_; }
  int size() const { return static_cast<int>(keys_.size()); }

 private:
  std::vector<PairKey> keys_;
  std::vector<ContactConstraint> constraints_;
  std::vector<double> gaps_;
};

}  // namespace nscd::detail
