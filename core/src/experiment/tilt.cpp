#include "nscd/experiment/tilt.hpp"

#include <chrono>
#include <cmath>
#include <deque>

#include "nscd/world.hpp"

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

void check(Status& status, bool ok, const char* field, const char* message) {
  if (!ok) status.add(field, message);
}

// The settings of the world that runs the experiment: the bed's width, gravity at theta.
WorldSettings experiment_world(const TiltSettings& settings, double friction, double theta) {
  WorldSettings world = settings.world;
  world.periodic_width = settings.bed.width;
  world.friction = friction;
  world.gravity = tilted_gravity(theta);
  return world;
}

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

// Steps until the mean kinetic energy per free grain has stayed below the bed's threshold for
// its patience; returns the steps taken.
std::int64_t relax(World& world, const BedSettings& bed, int free_grains,
                   const TiltObserver& observer, TiltProgress& progress, bool& stopped) {
  int calm = 0;
  std::int64_t steps = 0;
  while (steps < bed.max_settle_steps) {
    const StepReport report = world.step();
    ++steps;
    const double energy = world.kinetic_energy() / free_grains;
    calm = energy < bed.settle_energy ? calm + 1 : 0;
    if (observer.should_stop && observer.should_stop()) {
      stopped = true;
      break;
    }
    if (observer.on_progress && steps % observer.progress_every == 0) {
      progress.step = steps;
      progress.sweeps = report.sweeps;
      progress.mean_energy = energy;
      observer.on_progress(progress);
    }
    if (calm >= bed.settle_patience) break;
  }
  return steps;
}

// The onset criterion of tilt.hpp, fed one step at a time.
class OnsetDetector {
 public:
  explicit OnsetDetector(const OnsetSettings& settings) : settings_(settings) {}

  void observe(double theta, std::int64_t step, double energy) {
    if (confirmed_) return;
    if (!(energy > settings_.energy)) {
      in_episode_ = false;  // a precursor burst that died
      return;
    }
    if (!in_episode_) {
      in_episode_ = true;
      episode_theta_ = theta;
      episode_step_ = step;
    }
    if (theta - episode_theta_ >= settings_.persistence - 1e-12) {
      confirmed_ = true;
      confirmed_theta_ = theta;
    }
  }

  bool confirmed() const { return confirmed_; }
  bool finished(double theta) const {
    return confirmed_ && theta >= confirmed_theta_ + settings_.run_past - 1e-12;
  }
  double theta_c() const { return episode_theta_; }
  std::int64_t onset_step() const { return episode_step_; }

 private:
  OnsetSettings settings_;
  bool in_episode_ = false;
  double episode_theta_ = 0.0;
  std::int64_t episode_step_ = -1;
  bool confirmed_ = false;
  double confirmed_theta_ = 0.0;
};

}  // namespace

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
  Status status = validate(settings.bed);
  WorldSettings world = settings.world;
  world.periodic_width = settings.bed.width;
  status.merge(validate(world));
  check(status, settings.preparation_friction >= 0.0 && settings.preparation_friction <= 10.0,
        "preparation_friction", "must be a number in [0, 10]");
  check(status, settings.tilt_rate > 0.0 && settings.tilt_rate <= 0.1, "tilt_rate",
        "must be a number in (0, 0.1] degrees per step");
  check(status, settings.theta_start >= 0.0 && settings.theta_start < 80.0, "theta_start",
        "must be a number in [0, 80) degrees");
  check(status, settings.theta_max > settings.theta_start && settings.theta_max <= 80.0,
        "theta_max", "must be a number in (theta_start, 80] degrees");
  check(status, settings.window > 0.0 && settings.window <= 20.0, "window",
        "must be a number in (0, 20] degrees");
  check(status,
        settings.snapshot_every >= settings.tilt_rate && settings.snapshot_every <= settings.window,
        "snapshot_every", "must be a number in [tilt_rate, window] degrees");
  check(status, settings.series_every >= 1 && settings.series_every <= 10000, "series_every",
        "must be an integer in [1, 10000]");
  check(status, settings.onset.energy > 0.0 && settings.onset.energy <= 1.0, "onset_energy",
        "must be a number in (0, 1] m g D");
  check(status, settings.onset.persistence >= 0.0 && settings.onset.persistence <= 10.0,
        "onset_persistence", "must be a number in [0, 10] degrees");
  check(status, settings.onset.run_past >= 0.0 && settings.onset.run_past <= 10.0, "onset_run_past",
        "must be a number in [0, 10] degrees");
  return status;
}

Result<BedState> prepare_tilt_bed(const TiltSettings& settings, const TiltObserver& observer) {
  Status status = validate(settings);
  if (!status.ok()) return status;
  Result<World> created =
      World::create(experiment_world(settings, settings.preparation_friction, 0.0));
  if (!created.ok()) return created.status();
  World& world = created.value();

  TiltProgress progress;
  progress.phase = TiltPhase::bed;
  SettleProgress settle;
  settle.every = observer.progress_every;
  settle.should_stop = observer.should_stop;
  if (observer.on_progress) {
    settle.callback = [&](const StepReport& step, double energy) {
      progress.step = step.step;
      progress.sweeps = step.sweeps;
      progress.mean_energy = energy;
      // Settling takes roughly the fall time; call the bed a tenth of the run.
      progress.fraction = 0.1 * std::min(1.0, static_cast<double>(step.step) /
                                                  (0.5 * settings.bed.max_settle_steps));
      observer.on_progress(progress);
    };
  }
  Result<BedReport> report = prepare_bed(world, settings.bed, settle);
  if (!report.ok()) return report.status();
  if (!report.value().settled) {
    return Status::failure("max_settle_steps", "the bed did not come to rest within " +
                                                   std::to_string(settings.bed.max_settle_steps) +
                                                   " steps");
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

Result<TiltResult> run_tilt(const TiltSettings& settings, const BedState& bed,
                            const TiltObserver& observer) {
  Status status = validate(settings);
  if (bed.disks.empty()) status.add("bed", "is empty");
  if (!status.ok()) return status;
  Result<World> created = world_from_bed(
      experiment_world(settings, settings.world.friction, settings.theta_start), bed);
  if (!created.ok()) return created.status();
  World& world = created.value();
  int free_grains = 0;
  for (const DiskDef& disk : bed.disks) free_grains += disk.fixed ? 0 : 1;
  if (free_grains == 0) return Status::failure("bed", "has no free grain");

  TiltResult result;
  result.bed = bed.report;
  TiltProgress progress;
  bool stopped = false;

  // The bed was rained with the preparation friction (and no tilt): let it find its rest
  // under the run's friction and initial slope first.
  const auto relax_start = Clock::now();
  progress.phase = TiltPhase::relax;
  progress.theta = settings.theta_start;
  progress.fraction = 0.1;
  result.relax_steps = relax(world, settings.bed, free_grains, observer, progress, stopped);
  result.relax_seconds = seconds_since(relax_start);
  if (stopped) return Status::failure("run", "cancelled");

  const auto tilt_start = Clock::now();
  progress.phase = TiltPhase::tilt;
  OnsetDetector onset(settings.onset);
  // Snapshots older than the window below any theta_c still possible are dropped as we go.
  const double keep = settings.window + settings.onset.persistence + settings.onset.run_past +
                      settings.snapshot_every;
  std::deque<Snapshot> recent;
  const auto total_steps = static_cast<std::int64_t>(
      std::ceil((settings.theta_max - settings.theta_start) / settings.tilt_rate - 1e-9));
  const auto snapshot_interval =
      std::max<std::int64_t>(1, std::llround(settings.snapshot_every / settings.tilt_rate));

  double theta = settings.theta_start;
  for (std::int64_t step = 1; step <= total_steps; ++step) {
    theta = std::min(settings.theta_max,
                     settings.theta_start + static_cast<double>(step) * settings.tilt_rate);
    world.set_gravity(tilted_gravity(theta));
    const StepReport report = world.step();
    const double energy = world.kinetic_energy() / free_grains;
    onset.observe(theta, step, energy);

    if (step % settings.series_every == 0 || step == total_steps) {
      const ContactSummary contacts = world.summarise_contacts();
      result.series.push_back({step, theta, contacts.mean_mobilisation, energy, contacts.active,
                               report.sweeps, report.residual});
    }
    if (step % snapshot_interval == 0) {
      recent.push_back(world.snapshot(theta));
      while (!recent.empty() && recent.front().theta_degrees < theta - keep) recent.pop_front();
    }
    if (observer.should_stop && observer.should_stop()) {
      stopped = true;
      break;
    }
    if (observer.on_progress && step % observer.progress_every == 0) {
      progress.step = step;
      progress.theta = theta;
      progress.sweeps = report.sweeps;
      progress.mean_energy = energy;
      progress.fraction = 0.1 + 0.9 * static_cast<double>(step) / static_cast<double>(total_steps);
      observer.on_progress(progress);
    }
    result.tilt_steps = step;
    if (onset.finished(theta)) break;
  }
  result.tilt_seconds = seconds_since(tilt_start);
  if (stopped) return Status::failure("run", "cancelled");

  result.avalanched = onset.confirmed();
  if (result.avalanched) {
    result.theta_c = onset.theta_c();
    result.onset_step = onset.onset_step();
    result.window_high = onset.theta_c();
  } else {
    result.window_high = theta;
  }
  result.window_low = result.window_high - settings.window;
  for (Snapshot& snapshot : recent) {
    if (snapshot.theta_degrees >= result.window_low - 1e-9 &&
        snapshot.theta_degrees <= result.window_high + 1e-9) {
      result.snapshots.push_back(std::move(snapshot));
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

}  // namespace nscd
