#include "nscd/experiment/bed.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "experiment/preparation.hpp"
#include "free_surface.hpp"
#include "nscd/random.hpp"
#include "range_check.hpp"

namespace nscd {
namespace {

// Area of the part of a disk (centre height y, radius r) between two horizontal lines.
double disk_area_below(double y, double r, double line) {
  const double d = std::clamp(line - y, -r, r);  // signed distance of the line above the centre
  // Area of the disk below height y + d: a circular segment.
  return r * r * std::acos(-d / r) + d * std::sqrt(r * r - d * d);
}

// Fixed grains of the same size distribution glued along y = 0, spread evenly over the period:
// gaps between them stay far below the smallest grain, so nothing falls through.
Status add_rough_base(World& world, const BedSettings& settings, Random& random) {
  std::vector<double> diameters;
  double length = 0.0;
  while (true) {
    const double d = detail::draw_diameter(random, settings.size_ratio);
    if (length + d > settings.width) break;
    diameters.push_back(d);
    length += d;
  }
  const double gap = (settings.width - length) / static_cast<double>(diameters.size());
  double x = 0.0;
  for (const double d : diameters) {
    DiskDef def;
    def.position = Vec2(x + 0.5 * d, 0.0);
    def.radius = 0.5 * d;
    def.fixed = true;
    Result<BodyId> added = world.add_disk(def);
    if (!added.ok()) return added.status();
    x += d + gap;
  }
  return {};
}

}  // namespace

std::string_view to_string(Preparation preparation) {
  switch (preparation) {
    case Preparation::lattice_drop:
      return "lattice_drop";
    case Preparation::rain:
      return "rain";
    case Preparation::deposit:
      return "deposit";
  }
  return "unknown";
}

Status validate(const BedSettings& settings) {
  using detail::check_range;
  Status status;
  if (to_string(settings.preparation) == "unknown") {
    status.add("preparation", "must be lattice_drop, rain or deposit");
  }
  check_range(status, "grains", settings.grains, 1, 100000);
  check_range(status, "size_ratio", settings.size_ratio, {.low = 1.0, .high = 3.0});
  check_range(status, "width", settings.width, {.low = 4.0, .high = 10000.0, .unit = "D"});
  check_range(status, "settle_energy", settings.settle_energy,
              {.low = 0.0, .high = 1.0, .low_open = true, .unit = "m g D"});
  check_range(status, "settle_time", settings.settle_time,
              {.low = 0.0, .high = 1000.0, .low_open = true, .unit = "sqrt(D/g)"});
  check_range(status, "max_settle_time", settings.max_settle_time,
              {.low = 0.0, .high = 1e5, .low_open = true, .unit = "sqrt(D/g)"});
  check_range(status, "rain_intensity", settings.rain_intensity,
              {.low = 0.01, .high = 100.0, .unit = "grains per D per sqrt(D/g)"});
  check_range(status, "rain_height", settings.rain_height,
              {.low = 1.0, .high = 100.0, .unit = "D"});
  const double rain_time = settings.grains / (settings.rain_intensity * settings.width);
  if (status.ok() && settings.preparation == Preparation::rain && rain_time > kMaxRainTime) {
    status.add("rain_intensity", "gives a rain of " + detail::bound_text(std::ceil(rain_time)) +
                                     " sqrt(D/g), longer than the " +
                                     detail::bound_text(kMaxRainTime) + " allowed");
  }
  return status;
}

Result<BedReport> prepare_bed(World& world, const BedSettings& settings,
                              const SettleProgress& progress) {
  Status status = validate(settings);
  if (world.body_count() != 0) status.add("world", "must be empty");
  if (std::abs(world.settings().periodic_width - settings.width) > 1e-12) {
    status.add("width", "must equal the world's periodic width");
  }
  if (!status.ok()) return status;

  Random random(settings.seed);
  status.merge(add_rough_base(world, settings, random));
  if (!status.ok()) return status;
  BedReport report;
  report.base_grains = world.body_count();
  std::int64_t rain_steps = 0;
  switch (settings.preparation) {
    case Preparation::lattice_drop:
      status.merge(detail::add_lattice_drop(world, settings, random));
      break;
    case Preparation::deposit:
      status.merge(detail::add_deposit(world, settings, random));
      break;
    case Preparation::rain: {
      const detail::RainOutcome rain = detail::rain_grains(world, settings, random, progress);
      if (rain.stopped) return Status::failure("run", "cancelled");
      status.merge(rain.status);
      rain_steps = rain.steps;
      break;
    }
  }
  if (!status.ok()) return status;
  report.free_grains = world.body_count() - report.base_grains;

  const SettleOutcome settled = settle(world, report.free_grains, settings, progress);
  if (settled.stopped) return Status::failure("run", "cancelled");
  report.settle_steps = rain_steps + settled.steps;
  report.settled = settled.settled;
  report.final_energy = settled.final_energy;
  report.height = surface_height(world);
  report.solid_fraction = solid_fraction(world, 2.0, report.height - 2.0);
  return report;
}

SettleOutcome settle(World& world, int free_grains, const BedSettings& settings,
                     const SettleProgress& progress) {
  const double h = world.settings().time_step;
  const auto calm_needed = static_cast<std::int64_t>(std::ceil(settings.settle_time / h - 1e-9));
  const auto max_steps = static_cast<std::int64_t>(std::ceil(settings.max_settle_time / h - 1e-9));
  SettleOutcome outcome;
  std::int64_t calm_steps = 0;
  while (outcome.steps < max_steps) {
    const StepReport step = world.step();
    ++outcome.steps;
    outcome.final_energy = world.kinetic_energy() / std::max(1, free_grains);
    if (progress.should_stop && progress.should_stop()) {
      outcome.stopped = true;
      break;
    }
    if (progress.callback && outcome.steps % progress.every == 0) {
      progress.callback(step, outcome.final_energy);
    }
    calm_steps = outcome.final_energy < settings.settle_energy ? calm_steps + 1 : 0;
    if (calm_steps >= calm_needed) {
      outcome.settled = true;
      break;
    }
  }
  return outcome;
}

double surface_height(const World& world) {
  std::vector<GrainRecord> grains;
  grains.reserve(static_cast<std::size_t>(world.body_count()));
  for (int i = 0; i < world.body_count(); ++i) {
    const BodyId id{i};
    grains.push_back({world.position(id), world.radius(id), world.is_fixed(id)});
  }
  // Columns about 2 D wide over the period. x is not folded: the world keeps it in [0, W)
  // already, where folding changes nothing (and an x outside has always fallen in an end column).
  const detail::SurfaceColumns columns =
      detail::surface_columns(0.0, world.settings().periodic_width, false, 2.0);
  // Heights above the base at y = 0, averaged over the columns a free grain reached; without
  // free grains the bed has no surface: 0.
  double sum = 0.0;
  int count = 0;
  for (const double top : detail::highest_tops(grains, columns, detail::SurfaceGrains::free)) {
    if (top == -std::numeric_limits<double>::infinity()) continue;  // no grain in the column
    sum += std::max(0.0, top);
    ++count;
  }
  return count > 0 ? sum / count : 0.0;
}

double solid_fraction(const World& world, double low, double high) {
  const double width = world.settings().periodic_width;
  if (!(high > low) || !(width > 0.0)) return 0.0;
  double covered = 0.0;
  for (int i = 0; i < world.body_count(); ++i) {
    const BodyId id{i};
    const double y = world.position(id).y();
    const double r = world.radius(id);
    covered += disk_area_below(y, r, high) - disk_area_below(y, r, low);
  }
  return covered / (width * (high - low));
}

}  // namespace nscd
