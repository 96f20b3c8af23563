// Cost of the engine on a dense deposit of about 8000 polydisperse disks (the paper's bed):
//   BM_GaussSeidelSweep  one plain sweep over the deposit's contacts; ns per contact update
//   BM_Step              one full step of the settled bed, split into detection and solve
//   BM_Detection         one rebuild of the candidate list by the cell list
// The deposit is rained and settled once per process (a minute or so), then shared.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>

#include "bodies.hpp"
#include "collision/cell_list.hpp"
#include "contact/contact_set.hpp"
#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"
#include "solver/gauss_seidel.hpp"

namespace {

constexpr int kGrains = 8000;
constexpr double kWidth = 200.0;

nscd::World& deposit() {
  static std::unique_ptr<nscd::World> world = [] {
    nscd::WorldSettings settings;
    settings.periodic_width = kWidth;
    auto created = std::make_unique<nscd::World>(nscd::World::create(settings).value());
    nscd::BedSettings bed;
    bed.grains = kGrains;
    bed.width = kWidth;
    const nscd::BedReport report = nscd::prepare_bed(*created, bed).value();
    std::fprintf(stderr,
                 "deposit: %d grains, %d base, height %.1f, solid fraction %.3f, %lld "
                 "settling steps\n",
                 report.free_grains, report.base_grains, report.height, report.solid_fraction,
                 static_cast<long long>(report.settle_steps));
    return created;
  }();
  return *world;
}

// The deposit's bodies in the engine's own storage, to drive its stages one by one.
nscd::detail::BodySet body_set(const nscd::World& world) {
  nscd::detail::BodySet bodies;
  for (int i = 0; i < world.body_count(); ++i) {
    const nscd::BodyId id{i};
    bodies.add(world.position(id), world.radius(id), world.velocity(id), world.angular_velocity(id),
               world.is_fixed(id));
  }
  return bodies;
}

std::vector<nscd::detail::DiskPair> candidate_pairs(const nscd::detail::BodySet& bodies,
                                                    nscd::detail::CellList& cells) {
  nscd::detail::PairQuery query{bodies.predicted, bodies.radius, bodies.fixed, kWidth, 0.05};
  std::vector<nscd::detail::DiskPair> pairs;
  cells.find_pairs(query, pairs);
  return pairs;
}

void BM_GaussSeidelSweep(benchmark::State& state) {
  nscd::detail::BodySet bodies = body_set(deposit());
  nscd::detail::CellList cells;
  std::vector<nscd::detail::PairKey> keys;
  for (const auto& pair : candidate_pairs(bodies, cells)) keys.push_back({pair.a, pair.b, false});
  nscd::detail::ContactSet contacts;
  contacts.rebuild(std::move(keys));
  contacts.update_geometry(bodies, {}, kWidth, 0.02);
  for (int i = 0; i < bodies.count(); ++i) {
    if (bodies.fixed[i] == 0) bodies.states[i].vy -= 0.02;  // gravity's free velocity
  }
  // Converge first so the timed sweeps see the network of a loaded bed.
  for (int k = 0; k < 200; ++k) {
    nscd::detail::GaussSeidelSolver::sweep_once(contacts.constraints(), bodies.states, 0.5);
  }
  for (auto _ : state) {
    nscd::detail::GaussSeidelSolver::sweep_once(contacts.constraints(), bodies.states, 0.5);
    benchmark::ClobberMemory();
  }
  const double updates = static_cast<double>(contacts.size());
  state.counters["contacts"] = updates;
  // Inverted rate: seconds per contact update, printed with an SI prefix ("9.3n" = 9.3 ns).
  state.counters["per_contact"] =
      benchmark::Counter(updates * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_GaussSeidelSweep)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

void BM_Detection(benchmark::State& state) {
  const nscd::detail::BodySet bodies = body_set(deposit());
  nscd::detail::CellList cells;
  std::size_t pairs = 0;
  for (auto _ : state) {
    pairs = candidate_pairs(bodies, cells).size();
    benchmark::DoNotOptimize(pairs);
  }
  state.counters["pairs"] = static_cast<double>(pairs);
}
BENCHMARK(BM_Detection)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_Step(benchmark::State& state) {
  nscd::World& world = deposit();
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
BENCHMARK(BM_Step)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(200)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
