// How close a step solved at a given tolerance comes to the converged step, on saved states of
// a tilted bed, printed for beds of any depth: the measure of whether the convergence test's
// accuracy depends on the bed's size (issue 30).
//
//   solver_states GRAINS WIDTH ANGLE STATES TEST...
//
// (SOLVER_STATES_THREADS=N in the environment: the tilted world's thread count, 1 by default.)
//
// A deposit of GRAINS grains (the run default) in a period of WIDTH D is tilted at once to
// ANGLE degrees and stepped for 400 steps at the run's defaults (h = 0.0031, tolerance 3e-4,
// QM/16), then STATES states are kept, 50 steps apart. From each, one step is solved to the
// converged floor (tolerance 1e-9, at most 200,000 sweeps: the reference) and
// one at each TEST: a tolerance for Gauss–Seidel ("1e-4") or for nonsmooth_cg ("n1e-4"). For each
// it prints the sweeps, the natural residual of the answer (World::contact_residual), the step's
// solve time, and the velocity error against the reference: the RMS over the grains within 5 D of
// the surface and over the whole bed, both over the RMS velocity of those grains in the reference,
// and the RMS over the whole bed in units of g h, the velocity gravity gives in one step.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"

namespace {

constexpr double kTimeStep = 0.0031;
constexpr double kSurfaceLayer = 5.0;  // D

nscd::Vec2 gravity_at(double degrees) {
  const double theta = degrees * M_PI / 180.0;
  return {std::sin(theta), -std::cos(theta)};
}

struct Answer {
  nscd::StepReport report;
  nscd::World::ContactResidual residual;
  std::vector<nscd::Vec2> velocities;
};

// One step from `state` at `tolerance` by `method`: the world is restored from the state with
// that method, as a resumed run would be.
Answer solve_once(const nscd::World& state, double tolerance, nscd::SolverMethod method) {
  nscd::WorldSettings settings = state.settings();
  settings.solver.method = method;
  nscd::World world = nscd::World::restore(settings, state.save_state()).value();
  (void)world.set_solver_tolerance(tolerance);
  Answer answer;
  answer.report = world.step();
  answer.residual = world.contact_residual();
  for (int i = 0; i < world.body_count(); ++i) {
    answer.velocities.push_back(world.velocity(nscd::BodyId{i}));
  }
  return answer;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 6) {
    std::fprintf(stderr, "usage: solver_states GRAINS WIDTH ANGLE STATES TEST...\n");
    return 2;
  }
  const int grains = std::atoi(argv[1]);
  const double width = std::atof(argv[2]);
  const double angle = std::atof(argv[3]);
  const int states = std::atoi(argv[4]);

  nscd::WorldSettings settings;
  settings.periodic_width = width;
  nscd::World made = nscd::World::create(settings).value();
  nscd::BedSettings bed;
  bed.grains = grains;
  bed.width = width;
  bed.preparation = nscd::Preparation::deposit;
  const nscd::BedReport report = nscd::prepare_bed(made, bed).value();
  std::printf("bed: %d grains, W %.0f, height %.1f D, tilted to %.1f degrees\n", report.free_grains,
              width, report.height, angle);

  settings.time_step = kTimeStep;
  if (const char* threads = std::getenv("SOLVER_STATES_THREADS")) {
    settings.threads = std::atoi(threads);
  }
  settings.solver.tolerance = 3e-4;
  settings.solver.max_sweeps = 200000;
  nscd::World world = nscd::World::create(settings).value();
  for (int i = 0; i < made.body_count(); ++i) {
    const nscd::BodyId id{i};
    (void)world
        .add_disk({made.position(id), made.radius(id), made.velocity(id), made.angular_velocity(id),
                   made.is_fixed(id)})
        .value();
  }
  world.set_gravity(gravity_at(angle));
  for (int step = 0; step < 400; ++step) world.step();

  std::printf("%5s %9s | %8s %9s %9s %9s | %10s %10s %10s\n", "state", "test", "sweeps", "solve_ms",
              "residual", "res_max", "top_error", "bed_error", "bed_gh");
  for (int kept = 0; kept < states; ++kept) {
    for (int step = 0; step < 50; ++step) world.step();
    const Answer reference = solve_once(world, 1e-9, nscd::SolverMethod::gauss_seidel);
    double surface = 0.0;
    for (int i = 0; i < world.body_count(); ++i) {
      surface = std::max(surface, world.position(nscd::BodyId{i}).y());
    }
    auto print = [&](const Answer& answer, const char* test) {
      double top_error = 0.0, top_speed = 0.0, bed_error = 0.0, bed_speed = 0.0;
      int top = 0, moving = 0;
      for (int i = 0; i < world.body_count(); ++i) {
        const nscd::BodyId id{i};
        if (world.is_fixed(id)) continue;
        const double error = (answer.velocities[i] - reference.velocities[i]).squaredNorm();
        const double speed = reference.velocities[i].squaredNorm();
        bed_error += error;
        bed_speed += speed;
        ++moving;
        if (world.position(id).y() > surface - kSurfaceLayer) {
          top_error += error;
          top_speed += speed;
          ++top;
        }
      }
      std::printf("%5d %9s | %8d %9.2f %9.2e %9.2e | %10.3e %10.3e %10.3e\n", kept, test,
                  answer.report.sweeps,
                  std::chrono::duration<double, std::milli>(answer.report.solve_time).count(),
                  answer.residual.quad, answer.residual.maximum, std::sqrt(top_error / top_speed),
                  std::sqrt(bed_error / bed_speed), std::sqrt(bed_error / moving) / kTimeStep);
    };
    print(reference, "1e-9");
    for (int t = 5; t < argc; ++t) {
      // "n1e-4": nonsmooth_cg at 1e-4; "1e-4": Gauss–Seidel at 1e-4.
      const bool accelerated = argv[t][0] == 'n';
      const double tolerance = std::atof(argv[t] + (accelerated ? 1 : 0));
      print(solve_once(
                world, tolerance,
                accelerated ? nscd::SolverMethod::nonsmooth_cg : nscd::SolverMethod::gauss_seidel),
            argv[t]);
    }
    std::fflush(stdout);
  }
  return 0;
}
