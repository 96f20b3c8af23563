// rain (experiment/preparation.hpp): grains enter at rest, at random x, rain_height above the
// surface of the grains that have landed, at a mean flux of rain_intensity grains per D of
// width per sqrt(D/g), while the world steps. They enter in batches, one every kBatchTime of
// physical time (the expected count of the batch carried over from one to the next), so that
// the candidates of the contact detection are not rebuilt at every step for one grain.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "collision/cell_list.hpp"
#include "experiment/preparation.hpp"
#include "free_surface.hpp"

namespace nscd::detail {
namespace {

// Physical time between two batches of entering grains, sqrt(D/g): a grain falls less than
// 0.05 D in it from rest, so a batch is a layer of grains at one height.
constexpr double kBatchTime = 0.1;
// Positions tried for a grain before it waits for the next batch (its place is taken).
constexpr int kTriesPerGrain = 20;
// A grain has landed once it has been in the world for its fall from rain_height and this
// much longer, or has slowed below kLandedSpeed.
constexpr double kLandingAllowance = 1.0;
constexpr double kLandedSpeed = 0.1;

// Mean height of the surface of the grains that have landed (and of the base): the highest
// top per column about 2 D wide, averaged over the columns.
double landed_surface(const World& world, const std::vector<double>& entered_at, double now,
                      double fall_time) {
  const double width = world.settings().periodic_width;
  const SurfaceColumns columns = surface_columns(0.0, width, false, 2.0);
  std::vector<double> top(columns.count, -std::numeric_limits<double>::infinity());
  for (int i = 0; i < world.body_count(); ++i) {
    const BodyId id{i};
    if (!world.is_fixed(id)) {
      const bool long_in = now - entered_at[i] > fall_time + kLandingAllowance;
      const bool slow =
          now - entered_at[i] > 0.5 * fall_time && world.velocity(id).norm() < kLandedSpeed;
      if (!long_in && !slow) continue;
    }
    const Vec2 p = world.position(id);
    double& column = top[columns.of(p.x())];
    column = std::max(column, p.y() + world.radius(id));
  }
  double sum = 0.0;
  int count = 0;
  for (const double t : top) {
    if (t == -std::numeric_limits<double>::infinity()) continue;
    sum += t;
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

}  // namespace

RainOutcome rain_grains(World& world, const BedSettings& settings, Random& random,
                        const SettleProgress& progress) {
  RainOutcome outcome;
  const double h = world.settings().time_step;
  const auto batch_steps = std::max<std::int64_t>(1, std::llround(kBatchTime / h));
  const double per_batch =
      settings.rain_intensity * settings.width * static_cast<double>(batch_steps) * h;
  const double fall_time = std::sqrt(2.0 * settings.rain_height);
  const double largest = largest_diameter(settings.size_ratio);

  // Entry time of every body (the base's unused), in the world's time.
  std::vector<double> entered_at(static_cast<std::size_t>(world.body_count()), 0.0);
  double due = 0.0;
  int entered = 0;
  std::optional<double> waiting_diameter;  // drawn, found no place yet
  while (entered < settings.grains) {
    due += per_batch;
    const double now = world.time();
    const double entry = landed_surface(world, entered_at, now, fall_time) + settings.rain_height;
    // The grains already near the entry height, which a new one must not overlap.
    std::vector<int> nearby;
    for (int i = 0; i < world.body_count(); ++i) {
      if (std::abs(world.position(BodyId{i}).y() - entry - 0.5 * largest) < 2.0 * largest) {
        nearby.push_back(i);
      }
    }
    while (due >= 1.0 && entered < settings.grains) {
      const double d =
          waiting_diameter ? *waiting_diameter : draw_diameter(random, settings.size_ratio);
      waiting_diameter.reset();
      std::optional<Vec2> place;
      for (int attempt = 0; attempt < kTriesPerGrain && !place; ++attempt) {
        const Vec2 p(random.uniform(0.0, settings.width), entry + 0.5 * d);
        const bool free = std::none_of(nearby.begin(), nearby.end(), [&](int j) {
          const Vec2 pj = world.position(BodyId{j});
          const double dx = minimum_image(pj.x() - p.x(), settings.width);
          const double reach = 0.5 * d + world.radius(BodyId{j});
          return dx * dx + (pj.y() - p.y()) * (pj.y() - p.y()) < reach * reach;
        });
        if (free) place = p;
      }
      if (!place) {
        waiting_diameter = d;  // the layer is full: the grain waits for the next batch
        break;
      }
      DiskDef def;
      def.radius = 0.5 * d;
      def.position = *place;
      Result<BodyId> added = world.add_disk(def);
      if (!added.ok()) {
        outcome.status = added.status();
        return outcome;
      }
      nearby.push_back(added.value().index);
      entered_at.push_back(now);
      ++entered;
      due -= 1.0;
    }
    for (std::int64_t k = 0; k < batch_steps; ++k) {
      const StepReport step = world.step();
      ++outcome.steps;
      if (progress.should_stop && progress.should_stop()) {
        outcome.stopped = true;
        return outcome;
      }
      if (progress.callback && outcome.steps % progress.every == 0) {
        progress.callback(step, world.kinetic_energy() / std::max(1, entered));
      }
    }
  }
  return outcome;
}

}  // namespace nscd::detail
