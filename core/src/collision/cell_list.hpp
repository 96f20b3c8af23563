// Broad phase: every pair of disks whose centres are closer than r_a + r_b + alert, found with
// a uniform grid of cells at least 2 r_max + alert wide (LMGC90 uses 1.01 times that), its
// columns wrapped when x is periodic. Pairs of two fixed disks are skipped: they never interact.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "nscd/types.hpp"

namespace nscd::detail {

struct DiskPair {
  std::int32_t a;  // a < b
  std::int32_t b;
  friend bool operator==(DiskPair, DiskPair) = default;
  // NOLINTNEXTLINE(modernize-use-nullptr): clang-tidy 14 flags the defaulted comparison's 0.
  friend auto operator<=>(DiskPair, DiskPair) = default;
};

struct PairQuery {
  std::span<const Vec2> positions;
  std::span<const double> radii;
  std::span<const std::uint8_t> fixed;
  double periodic_width = 0.0;  // 0: not periodic
  double alert_distance = 0.0;
};

/// Periodic x difference folded to the minimum image (no-op when width is 0).
inline double minimum_image(double dx, double width) {
  if (width <= 0.0 || (dx <= 0.5 * width && dx >= -0.5 * width)) return dx;
  return dx - width * std::round(dx / width);
}

class CellList {
 public:
  /// Fills `pairs` with every candidate pair, sorted, each once.
  void find_pairs(const PairQuery& query, std::vector<DiskPair>& pairs);

 private:
  struct SortedDisk {
    double x, y, radius;
    bool fixed;
  };
  std::vector<std::int32_t> cell_of_;
  std::vector<std::int32_t> cell_start_;
  std::vector<std::int32_t> sorted_bodies_;  // body at each sorted slot
  std::vector<SortedDisk> sorted_;           // the bodies' data, by slot
  std::vector<DiskPair> unsorted_;
  std::vector<std::int32_t> first_start_;
};

}  // namespace nscd::detail
