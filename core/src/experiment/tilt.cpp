#include "nscd/experiment/tilt.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>

#include "nscd/world.hpp"
#include "range_check.hpp"

namespace nscd {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

Vec2 tilted_gravity(double theta_degrees) {
  const double theta = theta_degrees * kPi / 180.0;
  return {std::sin(theta), -std::cos(theta)};
}

// The settings of the world that runs the experiment: the bed's width, gravity at theta.
WorldSettings experiment_world(const TiltSettings& settings, double friction, double theta) {
  WorldSettings world = settings.world;
  world.periodic_width = settings.bed.width;
  world.friction = friction;
  world.gravity = tilted_gravity(theta);
  return world;
}

std::string unsettled_message(double final_energy, const BedSettings& bed, const char* what) {
  char text[200];
  std::snprintf(text, sizeof text,
                "%s did not come to rest within %g sqrt(D/g): the mean kinetic energy per grain "
                "was still %.3g m g D, above settle_energy %.3g",
                what, bed.max_settle_time, final_energy, bed.settle_energy);
  return text;
}

// The largest overlap an imported bed may have: a solver at rest leaves far less, and more is
// a mistake in the file (diameters given as radii, another unit of length).
constexpr double kAcceptedOverlap = 0.01;

struct Overlap {
  int a = 0;
  int b = 0;
  double depth = 0.0;
};

// The deepest overlap of two disks (minimum image in x), through a sparse grid of cells one
// largest diameter wide, each disk compared with the disks of its own and the neighbouring
// cells. Positions and radii are within the bounds import_bed checks first.
std::optional<Overlap> deepest_overlap(const std::vector<DiskDef>& disks, double width) {
  double largest = 0.0;
  for (const DiskDef& d : disks) largest = std::max(largest, d.radius);
  const double cell = 2.0 * largest;
  const std::int64_t columns = std::max<std::int64_t>(1, static_cast<std::int64_t>(width / cell));
  const auto wrap = [&](std::int64_t column) { return (column % columns + columns) % columns; };
  const auto key = [&](std::int64_t row, std::int64_t column) { return row * columns + column; };
  const auto row_of = [&](const DiskDef& d) {
    return static_cast<std::int64_t>(std::floor(d.position.y() / cell));
  };
  const auto column_of = [&](const DiskDef& d) {
    return std::min(columns - 1, static_cast<std::int64_t>(d.position.x() / width *
                                                           static_cast<double>(columns)));
  };
  std::unordered_map<std::int64_t, std::vector<int>> cells;
  for (int i = 0; i < static_cast<int>(disks.size()); ++i) {
    cells[key(row_of(disks[i]), column_of(disks[i]))].push_back(i);
  }
  std::optional<Overlap> deepest;
  for (int i = 0; i < static_cast<int>(disks.size()); ++i) {
    const std::int64_t row = row_of(disks[i]);
    const std::int64_t column = column_of(disks[i]);
    // The neighbouring columns, each once (with fewer than three columns they coincide).
    std::vector<std::int64_t> neighbours;
    for (std::int64_t dc = -1; dc <= 1; ++dc) {
      const std::int64_t c = wrap(column + dc);
      if (std::find(neighbours.begin(), neighbours.end(), c) == neighbours.end()) {
        neighbours.push_back(c);
      }
    }
    for (std::int64_t dr = -1; dr <= 1; ++dr) {
      for (const std::int64_t c : neighbours) {
        const auto found = cells.find(key(row + dr, c));
        if (found == cells.end()) continue;
        for (const int j : found->second) {
          if (j <= i) continue;
          double dx = disks[j].position.x() - disks[i].position.x();
          dx -= width * std::round(dx / width);
          const double dy = disks[j].position.y() - disks[i].position.y();
          const double depth = disks[i].radius + disks[j].radius - std::hypot(dx, dy);
          if (depth > kAcceptedOverlap && (!deepest || depth > deepest->depth)) {
            deepest = Overlap{i, j, depth};
          }
        }
      }
    }
  }
  return deepest;
}

// The observer's view of a settling (the rain or the relaxation): `progress` updated from
// each reported step, its fraction of the whole run given by `fraction`.
SettleProgress settle_progress(const TiltObserver& observer, TiltProgress& progress,
                               std::function<double(const StepReport&)> fraction) {
  SettleProgress settle;
  settle.every = observer.progress_every;
  settle.should_stop = observer.should_stop;
  if (observer.on_progress) {
    settle.callback = [&observer, &progress, fraction = std::move(fraction)](const StepReport& step,
                                                                             double energy) {
      progress.step = step.step;
      progress.sweeps = step.sweeps;
      progress.mean_energy = energy;
      progress.fraction = fraction(step);
      observer.on_progress(progress);
    };
  }
  return settle;
}

// The free grains of `world` as the avalanche's track reads them, in body order.
void sample_grains(const World& world, std::vector<GrainSample>& grains) {
  grains.clear();
  for (int i = 0; i < world.body_count(); ++i) {
    const BodyId id{i};
    if (world.is_fixed(id)) continue;
    grains.push_back({world.position(id), world.velocity(id), disk_mass(world.radius(id))});
  }
}

int count_free(const std::vector<DiskDef>& disks) {
  return static_cast<int>(
      std::count_if(disks.begin(), disks.end(), [](const DiskDef& d) { return !d.fixed; }));
}

}  // namespace

Result<World> world_from_bed(const WorldSettings& world_settings, const BedState& bed) {
  Result<World> created = World::create(world_settings);
  if (!created.ok()) return created.status();
  World& world = created.value();
  for (const DiskDef& disk : bed.disks) {
    Result<BodyId> added = world.add_disk(disk);
    if (!added.ok()) return added.status();
  }
  return created;
}

std::string_view to_string(TiltEnd end) {
  switch (end) {
    case TiltEnd::theta_max:
      return "theta_max";
    case TiltEnd::onset:
      return "onset";
    case TiltEnd::cycles:
      return "cycles";
    case TiltEnd::arrest_time_max:
      return "arrest_time_max";
  }
  return "unknown";
}

std::string_view to_string(TiltPhase phase) {
  switch (phase) {
    case TiltPhase::bed:
      return "bed";
    case TiltPhase::relax:
      return "relax";
    case TiltPhase::tilt:
      return "tilt";
    case TiltPhase::done:
      return "done";
  }
  return "unknown";
}

Status validate(const TiltSettings& settings) {
  using detail::check_range;
  Status status;
  detail::merge_under(status, "bed", validate(settings.bed));
  WorldSettings world = settings.world;
  world.periodic_width = settings.bed.width;
  detail::merge_under(status, "world", validate(world));
  check_range(status, "preparation_friction", settings.preparation_friction,
              {.low = 0.0, .high = 10.0});
  check_range(status, "preparation_tolerance", settings.preparation_tolerance,
              {.low = 0.0, .high = 0.1, .low_open = true});
  check_range(status, "tilt_rate", settings.tilt_rate,
              {.low = 0.0, .high = 0.1, .low_open = true, .unit = "degrees per step"});
  check_range(status, "theta_start", settings.theta_start,
              {.low = 0.0, .high = 80.0, .high_open = true, .unit = "degrees"});
  check_range(status, "theta_max", settings.theta_max,
              {.low = {"theta_start", settings.theta_start},
               .high = 80.0,
               .low_open = true,
               .unit = "degrees"});
  check_range(status, "window", settings.window,
              {.low = 0.0, .high = 20.0, .low_open = true, .unit = "degrees"});
  check_range(status, "snapshot_every", settings.snapshot_every,
              {.low = {"tilt_rate", settings.tilt_rate},
               .high = {"window", settings.window},
               .unit = "degrees"});
  check_range(status, "survey_every", settings.survey_every,
              {.low = 0.0, .high = 80.0, .unit = "degrees"});
  check_range(status, "series_every", settings.series_every, 1, 10000);
  const OnsetSettings& onset = settings.onset;
  check_range(status, "onset.energy", onset.energy,
              {.low = 0.0, .high = 1.0, .low_open = true, .unit = "m g D"});
  check_range(
      status, "onset.flow_energy", onset.flow_energy,
      {.low = {"onset.energy", onset.energy}, .high = 10.0, .low_open = true, .unit = "m g D"});
  check_range(status, "onset.persistence_time", onset.persistence_time,
              {.low = 0.0, .high = 100.0, .unit = "sqrt(D/g)"});
  check_range(status, "onset.run_past_time", onset.run_past_time,
              {.low = 0.0, .high = 100.0, .unit = "sqrt(D/g)"});
  check_range(status, "episode_tolerance", settings.episode_tolerance,
              {.low = 0.0, .high = 0.1, .low_open = true});
  check_range(status, "snapshot_tolerance", settings.snapshot_tolerance,
              {.low = 0.0, .high = 0.1, .low_open = true});
  check_range(status, "cycles", settings.cycles, 0, 20);
  check_range(status, "hold_time", settings.hold_time,
              {.low = 0.0, .high = 1e4, .unit = "sqrt(D/g)"});
  check_range(status, "tilt_back_rate", settings.tilt_back_rate,
              {.low = 0.0, .high = 0.1, .unit = "degrees per step"});
  check_range(status, "arrest_time_max", settings.arrest_time_max,
              {.low = 0.0, .high = 1e5, .low_open = true, .unit = "sqrt(D/g)"});
  return status;
}

Result<BedState> prepare_tilt_bed(const TiltSettings& settings, const TiltObserver& observer) {
  Status status = validate(settings);
  if (!status.ok()) return status;
  WorldSettings rain_world = experiment_world(settings, settings.preparation_friction, 0.0);
  rain_world.solver.tolerance = settings.preparation_tolerance;
  // One bed whatever solver tilts it: the bed's id holds no solver.
  rain_world.solver.method = SolverMethod::gauss_seidel;
  Result<World> created = World::create(rain_world);
  if (!created.ok()) return created.status();
  World& world = created.value();

  TiltProgress progress;
  progress.phase = TiltPhase::bed;
  // Settling takes a few fall times; the cap is far longer. A rain lasts as long as its
  // grains take to enter. Call the bed a tenth of the run.
  double expected_time = 0.05 * settings.bed.max_settle_time;
  if (settings.bed.preparation == Preparation::rain) {
    expected_time += settings.bed.grains / (settings.bed.rain_intensity * settings.bed.width);
  }
  const SettleProgress settle = settle_progress(observer, progress, [&](const StepReport& step) {
    const double elapsed = static_cast<double>(step.step) * settings.world.time_step;
    return 0.1 * std::min(1.0, elapsed / expected_time);
  });
  Result<BedReport> report = prepare_bed(world, settings.bed, settle);
  if (!report.ok()) return report.status();
  if (!report.value().settled) {
    return Status::failure("bed.max_settle_time",
                           unsettled_message(report.value().final_energy, settings.bed, "the bed"));
  }

  BedState bed;
  bed.report = report.value();
  bed.disks.reserve(world.body_count());
  for (int i = 0; i < world.body_count(); ++i) {
    const BodyId id{i};
    DiskDef disk;
    disk.position = world.position(id);
    disk.radius = world.radius(id);
    disk.velocity = world.velocity(id);
    disk.angular_velocity = world.angular_velocity(id);
    disk.fixed = world.is_fixed(id);
    bed.disks.push_back(disk);
  }
  return bed;
}

double physical_tilt_rate(const TiltSettings& settings) {
  return settings.tilt_rate / settings.world.time_step;
}

Result<BedState> import_bed(std::vector<DiskDef> disks, double width) {
  Status status;
  // The range of BedSettings::width.
  detail::check_range(status, "width", width, {.low = 4.0, .high = 10000.0, .unit = "D"});
  if (disks.empty()) status.add("grains", "the bed has no grain");
  if (!status.ok()) return status;
  if (count_free(disks) == 0) return Status::failure("grains", "the bed has no free grain");

  WorldSettings world_settings;
  world_settings.periodic_width = width;
  Result<World> created = World::create(world_settings);
  if (!created.ok()) return created.status();
  World& world = created.value();
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const DiskDef& disk = disks[i];
    const std::string grain = "grain " + std::to_string(i);
    if (!(disk.position.x() >= 0.0 && disk.position.x() < width)) {
      return Status::failure("grains", grain + " has x = " + std::to_string(disk.position.x()) +
                                           ", outside the period [0, width)");
    }
    // Bounds that also keep the overlap search's grid of cells small.
    if (!(std::abs(disk.position.y()) <= 1e6)) {
      return Status::failure("grains", grain + " has y outside [-1e6, 1e6] D");
    }
    if (!(disk.radius >= 0.01 && disk.radius <= 100.0)) {
      return Status::failure("grains", grain + " has a radius outside [0.01, 100] D");
    }
    Result<BodyId> added = world.add_disk(disk);
    if (!added.ok()) {
      const FieldError& error = added.status().errors().front();
      return Status::failure("grains", grain + ": " + error.field + " " + error.message);
    }
  }
  if (const std::optional<Overlap> overlap = deepest_overlap(disks, width); overlap) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "grains %d and %d overlap by %.3g D (at most %g D is accepted)", overlap->a,
                  overlap->b, overlap->depth, kAcceptedOverlap);
    return Status::failure("grains", text);
  }

  BedState bed;
  bed.report.base_grains = static_cast<int>(disks.size()) - count_free(disks);
  bed.report.free_grains = count_free(disks);
  bed.report.height = surface_height(world);
  bed.report.solid_fraction = solid_fraction(world, 2.0, bed.report.height - 2.0);
  bed.report.settled = true;
  bed.disks = std::move(disks);
  return bed;
}

namespace {

// The episodes of motion at the episode tolerance (TiltSettings::episode_tolerance): the run at
// an episode's start, to go back to if the episode dies.
struct EpisodeStart {
  World world;
  OnsetDetector onset;
  std::int64_t step;
  std::size_t series_size;
  std::size_t snapshot_count;
  std::int64_t unconverged_steps;
  double max_penetration;
  std::int64_t fallback_steps;
};

double theta_at(const TiltSettings& settings, std::int64_t step) {
  return std::min(settings.theta_max,
                  settings.theta_start + static_cast<double>(step) * settings.tilt_rate);
}

// The slope of a step in the cycles: each phase turns at its own rate from where it began, so
// that its slopes do not carry the rounding of the phases before.
double cycle_theta(const TiltSettings& settings, const CycleState& cycle, std::int64_t step) {
  const auto steps = static_cast<double>(step - cycle.phase_step);
  switch (cycle.phase) {
    case CyclePhase::first_rise:
      return theta_at(settings, step);
    case CyclePhase::hold:
      return cycle.phase_theta;
    case CyclePhase::back: {
      const double rate =
          settings.tilt_back_rate > 0.0 ? settings.tilt_back_rate : settings.tilt_rate;
      return std::max(0.0, cycle.phase_theta - steps * rate);
    }
    case CyclePhase::rise:
      return std::min(settings.theta_max, cycle.phase_theta + steps * settings.tilt_rate);
  }
  return cycle.phase_theta;
}

void begin_phase(CycleState& cycle, CyclePhase phase, std::int64_t step, double theta) {
  cycle.phase = phase;
  cycle.phase_step = step;
  cycle.phase_theta = theta;
}

// The tilt from `start` (its first step, or a checkpoint) to the end, in `world`.
Result<TiltResult> tilt(const TiltSettings& settings, World world, int free_grains,
                        TiltCheckpoint start, std::optional<EpisodeStart> episode_start,
                        const TiltObserver& observer) {
  TiltResult result;
  result.bed = start.bed;
  result.series = std::move(start.series);
  result.relax_steps = start.relax_steps;
  result.relax_seconds = start.relax_seconds;
  result.tilt_steps = start.step;
  result.unconverged_steps = start.unconverged_steps;
  result.fallback_steps = start.fallback_steps;
  result.episodes_rerun = start.episodes_rerun;
  result.max_penetration = start.max_penetration;
  TiltProgress progress;
  progress.phase = TiltPhase::tilt;

  const auto tilt_start = Clock::now();
  OnsetDetector onset(settings.onset, settings.world.time_step, std::move(start.onset));
  // Snapshots older than the window below any theta_c still possible are dropped as we go.
  // Shared with the checkpoints taken meanwhile, which then copy pointers, not contacts.
  std::deque<std::shared_ptr<const Snapshot>> recent(start.snapshots.begin(),
                                                     start.snapshots.end());
  const auto total_steps = static_cast<std::int64_t>(
      std::ceil((settings.theta_max - settings.theta_start) / settings.tilt_rate - 1e-9));
  const auto snapshot_interval =
      std::max<std::int64_t>(1, std::llround(settings.snapshot_every / settings.tilt_rate));
  // Survey snapshots are window snapshots too (a multiple of their interval), told apart by
  // their step, which their slope gives back exactly.
  const std::int64_t survey_interval =
      settings.survey_every > 0.0
          ? snapshot_interval * std::max<std::int64_t>(1, std::llround(settings.survey_every /
                                                                       settings.snapshot_every))
          : 0;
  const auto in_survey = [&](const Snapshot& snapshot) {
    if (survey_interval == 0) return false;
    const std::int64_t step =
        std::llround((snapshot.theta_degrees - settings.theta_start) / settings.tilt_rate);
    return step % survey_interval == 0;
  };
  const bool loosen_episodes = settings.episode_tolerance > settings.world.solver.tolerance;
  const bool tighten_snapshots = settings.snapshot_tolerance < settings.world.solver.tolerance;
  bool rerunning = start.rerunning;  // the episode after a return runs at the tolerance
  bool was_in_episode = start.was_in_episode;
  // The cycles (TiltSettings::cycles): absent in a run without them.
  std::optional<CycleState> cycle = std::move(start.cycle);
  if (settings.cycles > 0 && !cycle) cycle.emplace();
  std::optional<OnsetDetector> rise;
  if (cycle && cycle->phase == CyclePhase::rise) {
    rise.emplace(settings.onset, settings.world.time_step, cycle->rise_onset);
  }
  std::vector<GrainSample> grains;
  const double h = settings.world.time_step;
  const auto avalanche_step = [&](std::int64_t step, double theta, double energy) {
    return AvalancheStep{step,
                         theta,
                         energy,
                         tilted_gravity(theta),
                         h,
                         settings.bed.width,
                         settings.onset.energy,
                         settings.onset.persistence_time,
                         settings.bed.settle_energy};
  };
  const auto start_track = [&](std::int64_t step, double theta) {
    sample_grains(world, grains);
    cycle->track = begin_avalanche(step, theta, grains, surface_height(world));
  };
  const auto end_track = [&](std::int64_t step, double theta, double energy, bool arrested) {
    cycle->avalanches.push_back(finish_avalanche(*cycle->track, avalanche_step(step, theta, energy),
                                                 surface_height(world), arrested));
    cycle->track.reset();
  };

  // What resume_tilt needs to go on after `step`.
  const auto checkpoint = [&](std::int64_t step) {
    TiltCheckpoint saved;
    saved.step = step;
    saved.bed = result.bed;
    saved.world = world.save_state();
    saved.onset = onset.state();
    saved.series = result.series;
    saved.snapshots.assign(recent.begin(), recent.end());
    saved.relax_steps = result.relax_steps;
    saved.unconverged_steps = result.unconverged_steps;
    saved.fallback_steps = result.fallback_steps;
    saved.episodes_rerun = result.episodes_rerun;
    saved.max_penetration = result.max_penetration;
    saved.was_in_episode = was_in_episode;
    saved.rerunning = rerunning;
    saved.relax_seconds = result.relax_seconds;
    saved.tilt_seconds = start.tilt_seconds + seconds_since(tilt_start);
    if (cycle) {
      saved.cycle = cycle;
      if (rise) saved.cycle->rise_onset = rise->state();
    }
    if (episode_start) {
      saved.episode_start =
          TiltCheckpoint::EpisodeStart{episode_start->world.save_state(),
                                       episode_start->onset.state(),
                                       episode_start->step,
                                       static_cast<std::int64_t>(episode_start->series_size),
                                       static_cast<std::int64_t>(episode_start->snapshot_count),
                                       episode_start->unconverged_steps,
                                       episode_start->max_penetration,
                                       episode_start->fallback_steps};
    }
    return saved;
  };

  double theta = cycle ? cycle_theta(settings, *cycle, start.step) : theta_at(settings, start.step);
  // The mean kinetic energy per free grain after the last step (the world's, on a resume).
  double energy = world.kinetic_energy() / free_grains;
  bool stopped = false;
  TiltEnd end = TiltEnd::theta_max;
  auto episode_clock = Clock::now();
  for (std::int64_t step = start.step + 1;; ++step) {
    const CyclePhase phase = cycle ? cycle->phase : CyclePhase::first_rise;
    if (phase == CyclePhase::first_rise && step > total_steps) break;
    if (phase == CyclePhase::first_rise) {
      theta = theta_at(settings, step);
    } else {
      theta = cycle_theta(settings, *cycle, step);
      // After an onset the flow is solved at the episode tolerance while it moves (as the
      // avalanche of a run without cycles), the rest and the rise at the tolerance.
      const bool moving = energy > settings.onset.energy;
      const bool loose = loosen_episodes && phase != CyclePhase::rise && moving;
      (void)world.set_solver_tolerance(loose ? settings.episode_tolerance
                                             : settings.world.solver.tolerance);
    }
    world.set_gravity(tilted_gravity(theta));
    const bool snapshot_step = phase == CyclePhase::first_rise && step % snapshot_interval == 0;
    // In range: validate() bounds both tolerances as the world bounds its own.
    const bool tighten = tighten_snapshots && snapshot_step && !episode_start;
    if (tighten) (void)world.set_solver_tolerance(settings.snapshot_tolerance);
    const StepReport report = world.step();
    if (tighten) (void)world.set_solver_tolerance(settings.world.solver.tolerance);
    energy = world.kinetic_energy() / free_grains;
    if (phase == CyclePhase::first_rise) {
      onset.observe(theta, step, energy);
      if (onset.in_episode() && !was_in_episode) episode_clock = Clock::now();
      was_in_episode = onset.in_episode();
    } else if (phase == CyclePhase::rise) {
      rise->observe(theta, step, energy);
    }
    if (episode_start && !onset.confirmed() && (!onset.in_episode() || step == total_steps)) {
      // A precursor that died, or an episode still unresolved at theta_max (its steps are then
      // in the window): its steps are part of the bed's history before theta_c, so they are
      // run again at the tolerance. Nothing of this step was recorded yet.
      world = std::move(episode_start->world);
      onset = episode_start->onset;
      step = episode_start->step;
      result.series.resize(episode_start->series_size);
      recent.resize(episode_start->snapshot_count);
      result.unconverged_steps = episode_start->unconverged_steps;
      result.max_penetration = episode_start->max_penetration;
      result.fallback_steps = episode_start->fallback_steps;
      result.tilt_steps = step;
      episode_start.reset();
      was_in_episode = true;  // the episode goes on, from its start again
      rerunning = true;
      ++result.episodes_rerun;
      energy = world.kinetic_energy() / free_grains;
      if (cycle) start_track(step, theta_at(settings, step));
      continue;
    }
    if (!report.converged) ++result.unconverged_steps;
    if (report.fell_back) ++result.fallback_steps;
    result.max_penetration = std::max(result.max_penetration, report.max_penetration);

    if (step % settings.series_every == 0 || step == total_steps) {
      const ContactSummary contacts = world.summarise_contacts();
      result.series.push_back({step, theta, contacts.mean_mobilisation, energy, contacts.active,
                               report.sweeps, report.residual, report.converged,
                               report.max_penetration});
    }
    if (snapshot_step) {
      recent.push_back(std::make_shared<const Snapshot>(world.snapshot(theta)));
    }
    const double oldest = onset.earliest_theta_c(theta) - settings.window - 1e-9;
    std::erase_if(recent, [&](const std::shared_ptr<const Snapshot>& snapshot) {
      return snapshot->theta_degrees < oldest && !in_survey(*snapshot);
    });
    if (observer.on_progress && step % observer.progress_every == 0) {
      progress.step = step;
      progress.theta = theta;
      progress.sweeps = report.sweeps;
      progress.mean_energy = energy;
      const double risen = static_cast<double>(step) / static_cast<double>(total_steps);
      if (cycle) {
        // Each avalanche an equal share: half to its onset, half to its arrest.
        const double within = phase == CyclePhase::first_rise ? 0.5 * risen : 0.5;
        progress.fraction =
            0.1 + 0.9 * std::min(1.0, (static_cast<double>(cycle->avalanches.size()) + within) /
                                          settings.cycles);
      } else {
        progress.fraction = 0.1 + 0.9 * risen;
      }
      observer.on_progress(progress);
    }
    result.tilt_steps = step;
    if (!cycle && onset.finished(step)) {
      end = TiltEnd::onset;
      break;
    }
    if (cycle) {
      if (phase == CyclePhase::first_rise || phase == CyclePhase::rise) {
        const OnsetDetector& detector = phase == CyclePhase::first_rise ? onset : *rise;
        // Every episode of motion is followed from its start; one that dies was a precursor.
        if (!detector.in_episode() && !detector.confirmed()) {
          cycle->track.reset();
        } else if (!cycle->track) {
          start_track(step, theta);
        } else {
          sample_grains(world, grains);
          observe(*cycle->track, avalanche_step(step, theta, energy), grains);
        }
        if (detector.confirmed()) {
          begin_phase(*cycle, CyclePhase::hold, step, theta);
          rise.reset();
          episode_start.reset();  // the first rise's episodes are settled
        } else if (phase == CyclePhase::rise && theta >= settings.theta_max) {
          break;  // TiltEnd::theta_max
        }
      } else {
        sample_grains(world, grains);
        observe(*cycle->track, avalanche_step(step, theta, energy), grains);
        const double calm_time = static_cast<double>(cycle->track->calm_steps) * h;
        const double age = static_cast<double>(step - cycle->track->start_step) * h;
        if (calm_time >= settings.bed.settle_time - 1e-9 * h) {
          end_track(step, theta, energy, true);
          if (static_cast<int>(cycle->avalanches.size()) == settings.cycles) {
            end = TiltEnd::cycles;
            break;
          }
          begin_phase(*cycle, CyclePhase::rise, step, theta);
          rise.emplace(settings.onset, h);
        } else if (age >= settings.arrest_time_max - 1e-9 * h) {
          end_track(step, theta, energy, false);
          end = TiltEnd::arrest_time_max;
          break;
        } else if (phase == CyclePhase::hold && static_cast<double>(step - cycle->phase_step) * h >=
                                                    settings.hold_time - 1e-9 * h) {
          begin_phase(*cycle, CyclePhase::back, step, theta);
        }
      }
    }

    if (loosen_episodes && (!cycle || cycle->phase == CyclePhase::first_rise)) {
      if (rerunning) {
        rerunning = onset.in_episode();
      } else if (!episode_start && onset.in_episode()) {
        // While the episode lasts no snapshot is dropped (the oldest kept is set by its start),
        // so going back truncates the snapshots, like the series.
        episode_start.emplace(EpisodeStart{world.clone(), onset, step, result.series.size(),
                                           recent.size(), result.unconverged_steps,
                                           result.max_penetration, result.fallback_steps});
        // In range: validate() bounds episode_tolerance as the world bounds its tolerance.
        (void)world.set_solver_tolerance(settings.episode_tolerance);
      }
    }
    if (observer.checkpoint_due && observer.on_checkpoint && observer.checkpoint_due()) {
      observer.on_checkpoint(checkpoint(step));
    }
    if (observer.should_stop && observer.should_stop()) {
      stopped = true;
      break;
    }
  }
  result.tilt_seconds = start.tilt_seconds + seconds_since(tilt_start);
  if (onset.confirmed()) result.avalanche_seconds = seconds_since(episode_clock);
  if (stopped) return Status::failure("run", "cancelled");
  result.end = end;
  if (cycle) result.avalanches = std::move(cycle->avalanches);

  result.avalanched = onset.confirmed();
  result.precursors = onset.precursors();
  if (result.avalanched) {
    result.theta_c = onset.theta_c();
    result.onset_step = onset.onset_step();
    result.window_high = onset.theta_c();
  } else {
    result.window_high = theta;
  }
  result.window_low = result.window_high - settings.window;
  // Each snapshot is released as soon as it is copied (the run's last reference, unless a
  // checkpoint still holds it), so that the kept snapshots are not held twice at the end.
  while (!recent.empty()) {
    const std::shared_ptr<const Snapshot> snapshot = std::move(recent.front());
    recent.pop_front();
    if (snapshot->theta_degrees >= result.window_low - 1e-9 &&
        snapshot->theta_degrees <= result.window_high + 1e-9) {
      result.snapshots.push_back(*snapshot);
    } else if (in_survey(*snapshot)) {
      result.survey.push_back(*snapshot);
    }
  }
  if (observer.on_progress) {
    progress.phase = TiltPhase::done;
    progress.fraction = 1.0;
    progress.theta = theta;
    observer.on_progress(progress);
  }
  return result;
}

}  // namespace

Result<TiltResult> run_tilt(const TiltSettings& settings, const BedState& bed,
                            const TiltObserver& observer) {
  Status status = validate(settings);
  if (bed.disks.empty()) status.add("bed", "is empty");
  if (!status.ok()) return status;
  Result<World> created = world_from_bed(
      experiment_world(settings, settings.world.friction, settings.theta_start), bed);
  if (!created.ok()) return created.status();
  World& world = created.value();
  const int free_grains = count_free(bed.disks);
  if (free_grains == 0) return Status::failure("bed", "has no free grain");

  // The bed was rained with the preparation friction (and no tilt), or comes from elsewhere:
  // let it find its rest under the run's friction and initial slope first, by the rain's
  // own rest criterion.
  const auto relax_start = Clock::now();
  TiltProgress progress;
  progress.phase = TiltPhase::relax;
  progress.theta = settings.theta_start;
  progress.fraction = 0.1;
  const SettleProgress relax_progress =
      settle_progress(observer, progress, [](const StepReport&) { return 0.1; });
  const SettleOutcome relaxed = settle(world, free_grains, settings.bed, relax_progress);
  if (relaxed.stopped) return Status::failure("run", "cancelled");
  if (!relaxed.settled) {
    return Status::failure("bed.max_settle_time",
                           unsettled_message(relaxed.final_energy, settings.bed,
                                             "the bed, relaxed under the run's friction,"));
  }
  TiltCheckpoint start;
  start.bed = bed.report;
  start.relax_steps = relaxed.steps;
  start.relax_seconds = seconds_since(relax_start);
  return tilt(settings, std::move(world), free_grains, std::move(start), std::nullopt, observer);
}

Result<TiltResult> resume_tilt(const TiltSettings& settings, TiltCheckpoint checkpoint,
                               const TiltObserver& observer) {
  Status status = validate(settings);
  if (!status.ok()) return status;
  const WorldSettings world_settings =
      experiment_world(settings, settings.world.friction, settings.theta_start);
  const auto total_steps = static_cast<std::int64_t>(
      std::ceil((settings.theta_max - settings.theta_start) / settings.tilt_rate - 1e-9));
  const bool rising_first = !checkpoint.cycle || checkpoint.cycle->phase == CyclePhase::first_rise;
  if (checkpoint.step < 0 || (rising_first && checkpoint.step > total_steps)) {
    return Status::failure("checkpoint", "its step is outside the tilt of these settings");
  }
  if (checkpoint.cycle.has_value() != (settings.cycles > 0)) {
    return Status::failure("checkpoint", "its cycles do not fit these settings");
  }
  const int free_grains = count_free(checkpoint.world.disks);
  if (free_grains == 0) return Status::failure("checkpoint", "its bed has no free grain");
  if (checkpoint.cycle && checkpoint.cycle->track) {
    const AvalancheTrack& track = *checkpoint.cycle->track;
    const auto grains = static_cast<std::size_t>(free_grains);
    if (track.displacement.size() != grains || track.last_position.size() != grains ||
        track.start_step > checkpoint.step) {
      return Status::failure("checkpoint", "its avalanche does not fit its bed");
    }
  }
  // Any failure here is the checkpoint's (a damaged or foreign file): said under its name, so
  // that the caller can tell it from a failure of the run and start from the bed instead.
  const auto refused = [](const Status& why) {
    return Status::failure("checkpoint", "its world cannot be restored: " + why.to_string());
  };
  Result<World> world = World::restore(world_settings, checkpoint.world);
  if (!world.ok()) return refused(world.status());
  std::optional<EpisodeStart> episode_start;
  if (checkpoint.episode_start) {
    const TiltCheckpoint::EpisodeStart& saved = *checkpoint.episode_start;
    if (saved.step < 0 || saved.step > checkpoint.step || saved.series_size < 0 ||
        saved.series_size > static_cast<std::int64_t>(checkpoint.series.size()) ||
        saved.snapshot_count < 0 ||
        saved.snapshot_count > static_cast<std::int64_t>(checkpoint.snapshots.size())) {
      return Status::failure("checkpoint", "its episode does not fit its series");
    }
    Result<World> episode_world = World::restore(world_settings, saved.world);
    if (!episode_world.ok()) return refused(episode_world.status());
    episode_start.emplace(EpisodeStart{
        std::move(episode_world).value(),
        OnsetDetector(settings.onset, settings.world.time_step, saved.onset), saved.step,
        static_cast<std::size_t>(saved.series_size), static_cast<std::size_t>(saved.snapshot_count),
        saved.unconverged_steps, saved.max_penetration, saved.fallback_steps});
  }
  return tilt(settings, std::move(world).value(), free_grains, std::move(checkpoint),
              std::move(episode_start), observer);
}

}  // namespace nscd
