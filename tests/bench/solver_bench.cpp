// Cost of the engine on dense deposits of polydisperse disks, printed in one run so that the
// ratios are measured on the same machine state:
//   BM_SweepKeyOrder      one scalar sweep in key order on one thread (the solver of issue 10)
//   BM_SweepStrips/T/V    the solver's sweep in strips and batches on T threads, scalar (V = 0)
//                         or vector (V = 1), 50 sweeps per solve
//   BM_PackBatches        the vector update's set-up: batches packed and unpacked, once
//   BM_Detection          one rebuild of the candidate list by the cell list, 8000 disks
//   BM_Step/T             one full step of the settled 8000-grain bed on T threads
//   BM_StepScale/N/T      one step of beds of N grains, the same depth, wider, on T threads
//   BM_CheckpointCapture  the tilt's wait for the copy of its state at a checkpoint, 8000 grains
// ns per contact update and per grain are printed as inverted rates ("9.3n" = 9.3 ns), over
// wall time (the threads' work is not the main thread's CPU time).
// The 8000-grain deposit (W = 200 D) and a 2000-grain one (W = 50 D) are rained once per
// process (a minute or two); 32k and 128k grains are the 8000-grain bed repeated in x.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>

#include "bodies.hpp"
#include "collision/cell_list.hpp"
#include "contact/contact_set.hpp"
#include "nscd/experiment/bed.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/world.hpp"
#include "solver/batch_sweep.hpp"
#include "solver/gauss_seidel.hpp"

namespace {

// The tilt's time step and solver settings (the run defaults), for the stepped worlds.
constexpr double kTimeStep = 0.0031;

struct Deposit {
  double width = 0.0;
  std::vector<nscd::DiskDef> disks;
};

Deposit rain(int grains, double width) {
  nscd::WorldSettings settings;
  settings.periodic_width = width;
  nscd::World world = nscd::World::create(settings).value();
  nscd::BedSettings bed;
  bed.grains = grains;
  bed.width = width;
  const nscd::BedReport report = nscd::prepare_bed(world, bed).value();
  std::fprintf(stderr, "deposit: %d grains, %d base, W %.0f, height %.1f, solid fraction %.3f\n",
               report.free_grains, report.base_grains, width, report.height, report.solid_fraction);
  Deposit deposit{width, {}};
  for (int i = 0; i < world.body_count(); ++i) {
    const nscd::BodyId id{i};
    deposit.disks.push_back({world.position(id), world.radius(id), world.velocity(id),
                             world.angular_velocity(id), world.is_fixed(id)});
  }
  return deposit;
}

const Deposit& paper_deposit() {
  static const Deposit deposit = rain(8000, 200.0);
  return deposit;
}

const Deposit& small_deposit() {
  static const Deposit deposit = rain(2000, 50.0);
  return deposit;
}

// A settled bed of about `grains` free grains: the 2000- or the 8000-grain deposit, repeated
// side by side; the copies fit because the deposit is periodic.
Deposit bed_of(int grains) {
  if (grains <= 2000) return small_deposit();
  const Deposit& unit = paper_deposit();
  const int copies = std::max(1, grains / 8000);
  Deposit wide{unit.width * copies, {}};
  for (int copy = 0; copy < copies; ++copy) {
    for (nscd::DiskDef disk : unit.disks) {
      disk.position.x() += copy * unit.width;
      wide.disks.push_back(disk);
    }
  }
  return wide;
}

// A world of the bed at the run defaults, its contact network built by a few steps.
std::unique_ptr<nscd::World> settled_world(const Deposit& deposit, int threads) {
  nscd::WorldSettings settings;
  settings.periodic_width = deposit.width;
  settings.time_step = kTimeStep;
  settings.threads = threads;
  auto world = std::make_unique<nscd::World>(nscd::World::create(settings).value());
  for (const nscd::DiskDef& disk : deposit.disks) world->add_disk(disk).value();
  for (int step = 0; step < 20; ++step) world->step();
  return world;
}

double resident_megabytes() {
  std::ifstream statm("/proc/self/statm");
  double pages_total = 0.0;
  double pages_resident = 0.0;
  statm >> pages_total >> pages_resident;
  return pages_resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

// The deposit's bodies in the engine's own storage, to drive its stages one by one.
nscd::detail::BodySet body_set(const Deposit& deposit) {
  nscd::detail::BodySet bodies;
  for (const nscd::DiskDef& disk : deposit.disks) {
    bodies.add(disk.position, disk.radius, disk.velocity, disk.angular_velocity, disk.fixed);
  }
  return bodies;
}

std::vector<nscd::detail::DiskPair> candidate_pairs(const nscd::detail::BodySet& bodies,
                                                    double width, nscd::detail::CellList& cells) {
  nscd::detail::PairQuery query{bodies.predicted, bodies.radius, bodies.fixed, width, 0.05};
  std::vector<nscd::detail::DiskPair> pairs;
  cells.find_pairs(query, pairs);
  return pairs;
}

// The 8000-grain deposit's contacts, loaded by 200 sweeps, in `strip_count` strips of equal
// width (1: the key order of the solver before strips).
struct LoadedContacts {
  nscd::detail::BodySet bodies;
  nscd::detail::ContactSet contacts;
};

LoadedContacts loaded_contacts(int strip_count) {
  // The bodies strip by strip, as World lays out the solver's states for several threads.
  Deposit deposit = paper_deposit();
  auto strip_of = [&](const nscd::DiskDef& disk) {
    return std::min(strip_count - 1,
                    static_cast<int>(disk.position.x() / deposit.width * strip_count));
  };
  std::stable_sort(deposit.disks.begin(), deposit.disks.end(),
                   [&](const nscd::DiskDef& left, const nscd::DiskDef& right) {
                     return strip_of(left) < strip_of(right);
                   });
  LoadedContacts loaded{body_set(deposit), {}};
  nscd::detail::CellList cells;
  std::vector<nscd::detail::PairKey> keys;
  for (const auto& pair : candidate_pairs(loaded.bodies, deposit.width, cells)) {
    keys.push_back({pair.a, pair.b, false});
  }
  std::vector<std::int32_t> strips(loaded.bodies.count());
  for (int i = 0; i < loaded.bodies.count(); ++i) {
    const double x = loaded.bodies.position[i].x() / deposit.width;
    strips[i] = std::min(strip_count - 1, static_cast<int>(x * strip_count));
  }
  loaded.contacts.rebuild(std::move(keys), strips, strip_count);
  loaded.contacts.update_geometry(loaded.bodies, {}, deposit.width, kTimeStep);
  for (int i = 0; i < loaded.bodies.count(); ++i) {
    if (loaded.bodies.fixed[i] == 0) loaded.bodies.states[i].vy -= kTimeStep;
  }
  for (int k = 0; k < 200; ++k) {
    nscd::detail::GaussSeidelSolver::sweep_once(loaded.contacts.constraints(), loaded.bodies.states,
                                                0.5);
  }
  return loaded;
}

void per_contact_counter(benchmark::State& state, double updates_per_iteration) {
  state.counters["contacts"] = updates_per_iteration;
  state.counters["per_contact"] =
      benchmark::Counter(updates_per_iteration * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_SweepKeyOrder(benchmark::State& state) {
  LoadedContacts loaded = loaded_contacts(1);
  std::vector<nscd::detail::ContactConstraint> in_key_order;
  in_key_order.reserve(static_cast<std::size_t>(loaded.contacts.size()));
  for (int k = 0; k < loaded.contacts.size(); ++k) {
    in_key_order.push_back(loaded.contacts.constraint_of(k));
  }
  for (auto _ : state) {
    nscd::detail::GaussSeidelSolver::sweep_once(in_key_order, loaded.bodies.states, 0.5);
    benchmark::ClobberMemory();
  }
  per_contact_counter(state, loaded.contacts.size());
}
BENCHMARK(BM_SweepKeyOrder)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_SweepStrips(benchmark::State& state) {
  constexpr int kSweeps = 50;
  LoadedContacts loaded = loaded_contacts(8);  // 200 D in strips of the default 25 D
  nscd::SolverSettings settings;
  settings.tolerance = 1e-30;  // never met: exactly kSweeps sweeps and one check
  settings.max_sweeps = kSweeps;
  settings.check_every = kSweeps;
  settings.vector_sweep = state.range(1) != 0;
  nscd::detail::GaussSeidelSolver solver(settings, static_cast<int>(state.range(0)));
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver.solve(
        loaded.contacts.constraints(),
        {loaded.contacts.group_start(), loaded.contacts.batched_end()}, loaded.bodies.states, 0.5));
  }
  per_contact_counter(state, static_cast<double>(loaded.contacts.size()) * kSweeps);
  const auto groups = loaded.contacts.group_start();
  state.counters["between_strips"] =
      static_cast<double>(groups[groups.size() - 1] - groups[groups.size() - 2]) /
      loaded.contacts.size();
  double batched = 0.0;
  for (std::size_t g = 0; g + 1 < groups.size(); ++g) {
    batched += loaded.contacts.batched_end()[g] - groups[g];
  }
  state.counters["in_batches"] = batched / loaded.contacts.size();
}
BENCHMARK(BM_SweepStrips)
    ->ArgNames({"threads", "vector"})
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// What the vector update costs before it starts: the batched contacts copied into batches and
// their impulses copied back, once per solve.
void BM_PackBatches(benchmark::State& state) {
  LoadedContacts loaded = loaded_contacts(8);
  const auto constraints = loaded.contacts.constraints();
  const auto groups = loaded.contacts.group_start();
  std::vector<nscd::detail::ConstraintBatch> batches(constraints.size() /
                                                     nscd::detail::kBatchLanes);
  for (auto _ : state) {
    std::size_t first_batch = 0;
    for (std::size_t g = 0; g + 1 < groups.size(); ++g) {
      const auto batched = constraints.subspan(
          groups[g], static_cast<std::size_t>(loaded.contacts.batched_end()[g] - groups[g]));
      const auto span = std::span(batches).subspan(first_batch);
      nscd::detail::pack_batches(batched, span);
      nscd::detail::unpack_impulses(span, batched);
      first_batch += batched.size() / nscd::detail::kBatchLanes;
    }
    benchmark::ClobberMemory();
  }
  per_contact_counter(state, loaded.contacts.size());
}
BENCHMARK(BM_PackBatches)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_Detection(benchmark::State& state) {
  const nscd::detail::BodySet bodies = body_set(paper_deposit());
  nscd::detail::CellList cells;
  std::size_t pairs = 0;
  for (auto _ : state) {
    pairs = candidate_pairs(bodies, paper_deposit().width, cells).size();
    benchmark::DoNotOptimize(pairs);
  }
  state.counters["pairs"] = static_cast<double>(pairs);
}
BENCHMARK(BM_Detection)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void step_counters(benchmark::State& state, nscd::World& world) {
  double detection = 0.0;
  double solve = 0.0;
  double sweeps = 0.0;
  for (auto _ : state) {
    const nscd::StepReport report = world.step();
    detection += static_cast<double>(report.detection_time.count());
    solve += static_cast<double>(report.solve_time.count());
    sweeps += report.sweeps;
  }
  const double steps = static_cast<double>(state.iterations());
  state.counters["detect_ms"] = detection / steps * 1e-6;
  state.counters["solve_ms"] = solve / steps * 1e-6;
  state.counters["sweeps"] = sweeps / steps;
}

void BM_Step(benchmark::State& state) {
  static std::unique_ptr<nscd::World> worlds[3];
  const int threads = static_cast<int>(state.range(0));
  if (!worlds[threads]) worlds[threads] = settled_world(paper_deposit(), threads);
  step_counters(state, *worlds[threads]);
}
BENCHMARK(BM_Step)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(200)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_StepScale(benchmark::State& state) {
  const int grains = static_cast<int>(state.range(0));
  const Deposit deposit = bed_of(grains);
  const double resident_before = resident_megabytes();
  std::unique_ptr<nscd::World> world = settled_world(deposit, static_cast<int>(state.range(1)));
  state.counters["resident_mb"] = resident_megabytes() - resident_before;
  step_counters(state, *world);
  state.counters["per_grain"] = benchmark::Counter(
      static_cast<double>(world->body_count()) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_StepScale)
    ->ArgsProduct({{2000, 8000, 32000, 128000}, {1, 2}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(50);

// The tilt's wait for a checkpoint (TiltObserver::on_checkpoint, issue 13): the copy of its
// whole state on the paper-size bed, from the poll that found it due to the call that gets it
// (the HDF5 write then runs on another thread). The tilt is resumed from a checkpoint that
// holds what one at the onset does: the settled deposit, 30 snapshots of the window and a
// series of 22,000 steps; it then takes a checkpoint after each of 20 steps.
void BM_CheckpointCapture(benchmark::State& state) {
  nscd::TiltSettings settings;
  settings.bed.width = paper_deposit().width;
  settings.bed.grains = 8000;
  settings.world.time_step = kTimeStep;
  const std::unique_ptr<nscd::World> world = settled_world(paper_deposit(), 1);
  nscd::TiltCheckpoint start;
  start.step = 22000;
  start.world = world->save_state();
  start.series.assign(22000, nscd::SeriesPoint{});
  for (int k = 0; k < 30; ++k) {
    start.snapshots.push_back(std::make_shared<const nscd::Snapshot>(world->snapshot(20.0)));
  }
  settings.theta_max =
      settings.theta_start + static_cast<double>(start.step + 20) * settings.tilt_rate;
  using Clock = std::chrono::steady_clock;
  double longest = 0.0;
  for (auto _ : state) {
    Clock::time_point asked;
    double total = 0.0;
    int captures = 0;
    nscd::TiltObserver observer;
    observer.checkpoint_due = [&] {
      asked = Clock::now();
      return true;
    };
    observer.on_checkpoint = [&](nscd::TiltCheckpoint&&) {
      const double seconds = std::chrono::duration<double>(Clock::now() - asked).count();
      total += seconds;
      longest = std::max(longest, seconds);
      ++captures;
    };
    if (!nscd::resume_tilt(settings, start, observer).ok()) state.SkipWithError("tilt failed");
    state.SetIterationTime(total / std::max(1, captures));
  }
  state.counters["longest_ms"] = longest * 1e3;
  state.counters["contacts"] = static_cast<double>(start.snapshots.front()->contacts.size());
}
BENCHMARK(BM_CheckpointCapture)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
