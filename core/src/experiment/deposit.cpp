// deposit (experiment/preparation.hpp): sequential geometric deposition, LMGC90's
// depositInBox2D on a rough periodic base. Each grain is placed in turn, at rest, at the lowest
// place where it
// - touches two grains already placed (the base included) without overlapping any,
// - is stable under vertical gravity: its centre lies strictly between the two supports' x,
// - is on the surface: a drop from above reaches it, no grain's centre above it lies within
//   r + r_m of its vertical.
// Only the grains near the surface can hold it: the candidates are the pairs whose first
// grain's top is at most two largest diameters below the lowest column top. A place deeper
// than that lies two diameters under the top of its own column, in a cavity that a drop from
// above would reach only through a gap wider than a grain: a bound of the search, assumed,
// not proved (the small beds' tests check the deposit's contacts and overlaps).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <optional>
#include <vector>

#include "collision/cell_list.hpp"
#include "experiment/preparation.hpp"

namespace nscd::detail {
namespace {

// The placed grains, found by a grid of square cells one largest diameter wide, periodic in x.
class DepositGrid {
 public:
  DepositGrid(double width, double cell)
      : width_(width),
        columns_(std::max(1, static_cast<int>(width / cell))),
        cell_x_(width / columns_),
        cell_y_(cell) {}

  void add(Vec2 position, double radius) {
    const int index = static_cast<int>(position_.size());
    position_.push_back(position);
    radius_.push_back(radius);
    const int row = row_of(position.y());
    if (row >= rows_) {
      rows_ = row + 1;
      cells_.resize(cell_index(rows_, 0));
    }
    cells_[cell_index(row, column_of(position.x()))].push_back(index);
  }

  int count() const { return static_cast<int>(position_.size()); }
  Vec2 position(int i) const { return position_[i]; }
  double radius(int i) const { return radius_[i]; }
  double width() const { return width_; }
  int columns() const { return columns_; }
  int column_of(double x) const {
    return std::clamp(static_cast<int>(x / cell_x_), 0, columns_ - 1);
  }
  int row_of(double y) const {
    // Rows start one cell below y = 0, where the base's lowest points are.
    return std::max(0, static_cast<int>(std::floor(y / cell_y_)) + 1);
  }
  int rows() const { return rows_; }

  /// Calls visit(j) for every grain of the cells within `reach` columns and rows [low, high].
  template <class Visit>
  void for_each(double x, int reach, int low_row, int high_row, Visit&& visit) const {
    const int column = column_of(x);
    const int span = std::min(2 * reach + 1, columns_);
    low_row = std::max(low_row, 0);
    high_row = std::min(high_row, rows_ - 1);
    for (int k = 0; k < span; ++k) {
      const int c = ((column - reach + k) % columns_ + columns_) % columns_;
      for (int row = low_row; row <= high_row; ++row) {
        for (const int j : cells_[cell_index(row, c)]) visit(j);
      }
    }
  }

 private:
  std::size_t cell_index(int row, int column) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(columns_) +
           static_cast<std::size_t>(column);
  }

  double width_;
  int columns_;
  double cell_x_;
  double cell_y_;
  int rows_ = 0;
  std::vector<Vec2> position_;
  std::vector<double> radius_;
  std::vector<std::vector<int>> cells_;
};

// The position touching grains i and j, above them, for a grain of radius r; none when the
// two are too far apart or the grain would not sit between them.
std::optional<Vec2> cradle(const DepositGrid& grid, int i, int j, double r) {
  const Vec2 pi = grid.position(i);
  const Vec2 pj = grid.position(j);
  const Vec2 d(minimum_image(pj.x() - pi.x(), grid.width()), pj.y() - pi.y());
  const double distance = d.norm();
  const double a = grid.radius(i) + r;
  const double b = grid.radius(j) + r;
  if (distance < 1e-12 || distance >= a + b) return std::nullopt;
  const double along = (a * a - b * b + distance * distance) / (2.0 * distance);
  const double across2 = a * a - along * along;
  if (across2 <= 0.0) return std::nullopt;
  const Vec2 u = d / distance;
  const Vec2 normal(-u.y(), u.x());
  const Vec2 foot = pi + along * u;
  const double across = std::sqrt(across2);
  Vec2 p = foot + across * normal;
  const Vec2 q = foot - across * normal;
  if (q.y() > p.y()) p = q;
  // Stable: the centre strictly between the supports' x (in the frame of i).
  const double left = std::min(0.0, d.x());
  const double right = std::max(0.0, d.x());
  const double x = p.x() - pi.x();
  if (!(x > left && x < right)) return std::nullopt;
  return p;
}

// Whether a grain of radius r at p overlaps none of the grid's grains (but its supports, which
// it touches within rounding) and no grain's centre above it lies within r + r_m of its
// vertical.
bool free_place(const DepositGrid& grid, Vec2 p, double r, double largest) {
  constexpr double kContactAllowance = 1e-9;
  const int reach = static_cast<int>(std::ceil((r + 0.5 * largest) / largest)) + 1;
  bool free = true;
  grid.for_each(p.x(), reach, grid.row_of(p.y() - r - 0.5 * largest), grid.rows() - 1, [&](int m) {
    if (!free) return;
    const Vec2 pm = grid.position(m);
    const double dx = minimum_image(pm.x() - p.x(), grid.width());
    const double dy = pm.y() - p.y();
    const double reach_m = r + grid.radius(m);
    const double allowed = reach_m - kContactAllowance;
    const bool overlaps = dx * dx + dy * dy < allowed * allowed;
    const bool lies_over = dy > 0.0 && std::abs(dx) < allowed;  // a drop would not reach p
    if (overlaps || lies_over) free = false;
  });
  return free;
}

}  // namespace

Status add_deposit(World& world, const BedSettings& settings, Random& random) {
  const double largest = largest_diameter(settings.size_ratio);
  DepositGrid grid(settings.width, largest);
  for (int i = 0; i < world.body_count(); ++i) {
    grid.add(world.position(BodyId{i}), world.radius(BodyId{i}));
  }
  // The highest top over each grid column, every grain counted in the columns its width
  // covers: the lowest of them bounds from above where the next grain can settle.
  std::vector<double> column_top(static_cast<std::size_t>(grid.columns()),
                                 -std::numeric_limits<double>::infinity());
  const auto raise_tops = [&](Vec2 p, double r) {
    const int first = static_cast<int>(std::floor((p.x() - r) / settings.width * grid.columns()));
    const int last = static_cast<int>(std::floor((p.x() + r) / settings.width * grid.columns()));
    for (int c = first; c <= last; ++c) {
      const int wrapped = (c % grid.columns() + grid.columns()) % grid.columns();
      column_top[wrapped] = std::max(column_top[wrapped], p.y() + r);
    }
  };
  for (int i = 0; i < grid.count(); ++i) raise_tops(grid.position(i), grid.radius(i));
  // The grains whose top is within the band, in placing order: the base first.
  std::vector<int> near_surface(static_cast<std::size_t>(grid.count()));
  std::iota(near_surface.begin(), near_surface.end(), 0);

  for (int k = 0; k < settings.grains; ++k) {
    const double r = 0.5 * draw_diameter(random, settings.size_ratio);
    const double lowest_top = *std::min_element(column_top.begin(), column_top.end());
    const double band = lowest_top - 2.0 * largest;
    std::erase_if(near_surface,
                  [&](int i) { return grid.position(i).y() + grid.radius(i) < band; });

    std::optional<Vec2> best;
    for (const int i : near_surface) {
      const Vec2 pi = grid.position(i);
      // Supports of one grain are within r_i + r_j + 2 r <= 2 largest of each other.
      grid.for_each(pi.x(), 2, grid.row_of(pi.y() - 2.0 * largest),
                    grid.row_of(pi.y() + 2.0 * largest), [&](int j) {
                      if (j == i) return;
                      const std::optional<Vec2> p = cradle(grid, i, j, r);
                      if (!p || (best && p->y() >= best->y())) return;
                      if (free_place(grid, *p, r, largest)) best = p;
                    });
    }
    if (!best) return Status::failure("preparation", "the deposit found no place for a grain");
    const Vec2 place(best->x() - settings.width * std::floor(best->x() / settings.width),
                     best->y());
    grid.add(place, r);
    raise_tops(place, r);
    near_surface.push_back(grid.count() - 1);

    DiskDef def;
    def.radius = r;
    def.position = place;
    Result<BodyId> added = world.add_disk(def);
    if (!added.ok()) return added.status();
  }
  return {};
}

}  // namespace nscd::detail
