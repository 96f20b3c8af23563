#include "collision/cell_list.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <utility>

namespace nscd::detail {
namespace {

// A grain flung far from the bed must not blow the grid up: beyond this many cells the last
// row (or column) absorbs everything past it, which stays correct (a clamped cell only holds
// bodies farther than one cell from the rows below it) and merely costs more distance tests.
constexpr std::int64_t kCellsPerBody = 4;
constexpr std::int64_t kMinimumCells = 64;

struct Axis {
  double origin = 0.0;
  double cell = 1.0;
  int count = 1;
  bool periodic = false;

  int index(double coordinate) const {
    const double offset = coordinate - origin;
    const int raw = static_cast<int>(std::floor(offset / cell));
    if (periodic) return ((raw % count) + count) % count;
    return std::clamp(raw, 0, count - 1);
  }
};

}  // namespace

void CellList::find_pairs(const PairQuery& query, std::vector<DiskPair>& pairs) {
  pairs.clear();
  const int body_count = static_cast<int>(query.positions.size());
  if (body_count < 2) return;

  double max_radius = 0.0;
  Vec2 low = query.positions[0];
  Vec2 high = query.positions[0];
  for (int i = 0; i < body_count; ++i) {
    max_radius = std::max(max_radius, query.radii[i]);
    low = low.cwiseMin(query.positions[i]);
    high = high.cwiseMax(query.positions[i]);
  }
  const double cell = 2.0 * max_radius + query.alert_distance;
  const std::int64_t max_cells = kMinimumCells + kCellsPerBody * body_count;

  Axis x_axis;
  if (query.periodic_width > 0.0) {
    x_axis.periodic = true;
    x_axis.origin = 0.0;
    x_axis.count = std::max(1, static_cast<int>(query.periodic_width / cell));
    x_axis.cell = query.periodic_width / x_axis.count;
  } else {
    x_axis.origin = low.x();
    x_axis.cell = cell;
    const auto wanted = static_cast<std::int64_t>((high.x() - low.x()) / cell) + 1;
    x_axis.count = static_cast<int>(std::clamp<std::int64_t>(wanted, 1, max_cells));
  }
  Axis y_axis;
  y_axis.origin = low.y();
  y_axis.cell = cell;
  const auto wanted_rows = static_cast<std::int64_t>((high.y() - low.y()) / cell) + 1;
  y_axis.count = static_cast<int>(std::clamp<std::int64_t>(
      wanted_rows, 1, std::max<std::int64_t>(1, max_cells / x_axis.count)));

  // Counting sort of the bodies by cell, and their data in that order: the pair tests below
  // then read neighbouring cells as contiguous runs.
  const int cell_count = x_axis.count * y_axis.count;
  cell_of_.resize(body_count);
  cell_start_.assign(cell_count + 1, 0);
  for (int i = 0; i < body_count; ++i) {
    const Vec2& p = query.positions[i];
    cell_of_[i] = y_axis.index(p.y()) * x_axis.count + x_axis.index(p.x());
    ++cell_start_[cell_of_[i] + 1];
  }
  for (int c = 0; c < cell_count; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_bodies_.resize(body_count);
  {
    std::vector<std::int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (int i = 0; i < body_count; ++i) sorted_bodies_[fill[cell_of_[i]]++] = i;
  }
  sorted_.resize(body_count);
  for (int s = 0; s < body_count; ++s) {
    const int i = sorted_bodies_[s];
    sorted_[s] = {query.positions[i].x(), query.positions[i].y(), query.radii[i],
                  query.fixed[i] != 0};
  }

  // Neighbour columns of a column, each once even when there are fewer than three columns.
  auto neighbour_columns = [&](int column, int(&out)[3]) {
    int n = 0;
    for (int d = -1; d <= 1; ++d) {
      int c = column + d;
      if (x_axis.periodic) {
        c = (c + x_axis.count) % x_axis.count;
      } else if (c < 0 || c >= x_axis.count) {
        continue;
      }
      if (std::find(out, out + n, c) == out + n) out[n++] = c;
    }
    return n;
  };

  // Each pair is found from both of its bodies' cells and kept from the one whose sorted slot
  // comes first.
  const double width = query.periodic_width;
  const double alert = query.alert_distance;
  unsorted_.clear();
  for (int row = 0; row < y_axis.count; ++row) {
    for (int column = 0; column < x_axis.count; ++column) {
      const int home = row * x_axis.count + column;
      if (cell_start_[home] == cell_start_[home + 1]) continue;
      int columns[3];
      const int column_count = neighbour_columns(column, columns);
      int range_count = 0;
      std::array<std::pair<int, int>, 9> ranges;
      for (int r = std::max(0, row - 1); r <= std::min(y_axis.count - 1, row + 1); ++r) {
        for (int k = 0; k < column_count; ++k) {
          const int c = r * x_axis.count + columns[k];
          // Neighbouring columns of a row are neighbouring runs of slots: one range.
          if (range_count > 0 && ranges[range_count - 1].second == cell_start_[c]) {
            ranges[range_count - 1].second = cell_start_[c + 1];
          } else {
            ranges[range_count++] = {cell_start_[c], cell_start_[c + 1]};
          }
        }
      }
      for (int s = cell_start_[home]; s < cell_start_[home + 1]; ++s) {
        const SortedDisk& disk = sorted_[s];
        for (int k = 0; k < range_count; ++k) {
          for (int t = std::max(ranges[k].first, s + 1); t < ranges[k].second; ++t) {
            const SortedDisk& other = sorted_[t];
            if (disk.fixed && other.fixed) continue;
            const double dx = minimum_image(other.x - disk.x, width);
            const double dy = other.y - disk.y;
            const double reach = disk.radius + other.radius + alert;
            if (dx * dx + dy * dy < reach * reach) {
              const std::int32_t i = sorted_bodies_[s];
              const std::int32_t j = sorted_bodies_[t];
              unsorted_.push_back(i < j ? DiskPair{i, j} : DiskPair{j, i});
            }
          }
        }
      }
    }
  }

  // Sorted by first body (a counting sort), then each first body's few partners.
  first_start_.assign(static_cast<std::size_t>(body_count) + 1, 0);
  for (const DiskPair& pair : unsorted_) ++first_start_[pair.a + 1];
  for (int i = 0; i < body_count; ++i) first_start_[i + 1] += first_start_[i];
  pairs.resize(unsorted_.size());
  {
    std::vector<std::int32_t> fill(first_start_.begin(), first_start_.end() - 1);
    for (const DiskPair& pair : unsorted_) pairs[fill[pair.a]++] = pair;
  }
  for (int i = 0; i < body_count; ++i) {
    if (first_start_[i + 1] - first_start_[i] > 1) {
      std::sort(pairs.begin() + first_start_[i], pairs.begin() + first_start_[i + 1]);
    }
  }
}

}  // namespace nscd::detail
