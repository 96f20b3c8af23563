// The accelerated solver (SolverMethod::nonsmooth_cg) solves the same contact problem as
// Gauss–Seidel: from one state of a tilted deposit, both solved to 1e-9 give the same
// velocities, and each answer's natural residual is below the tolerance's order.
#include <gtest/gtest.h>

#include <cmath>

#include "nscd/world.hpp"
#include "support/small_beds.hpp"

namespace nscd {
namespace {

// A 300-grain deposit 15 D wide, tilted at once to 15 degrees and stepped for 200 steps at
// the run's time step: a creeping bed with sliding contacts.
World creeping_bed() {
  WorldSettings settings;
  settings.time_step = 0.0031;
  settings.solver.max_sweeps = 200000;
  World world = test_support::deposit(settings, 300, 15.0);
  const double theta = 15.0 * std::acos(-1.0) / 180.0;
  world.set_gravity({std::sin(theta), -std::cos(theta)});
  for (int step = 0; step < 200; ++step) world.step();
  return world;
}

World solved_by(const World& state, SolverMethod method) {
  WorldSettings settings = state.settings();
  settings.solver.method = method;
  World world = World::restore(settings, state.save_state()).value();
  EXPECT_TRUE(world.set_solver_tolerance(1e-9).ok());
  const StepReport report = world.step();
  EXPECT_TRUE(report.converged);
  return world;
}

TEST(AcceleratedSolver, GivesGaussSeidelsVelocities) {
  const World state = creeping_bed();
  const World reference = solved_by(state, SolverMethod::gauss_seidel);
  const World accelerated = solved_by(state, SolverMethod::nonsmooth_cg);
  double largest = 0.0;
  for (int i = 0; i < state.body_count(); ++i) {
    const BodyId id{i};
    largest = std::max(largest, (accelerated.velocity(id) - reference.velocity(id)).norm());
  }
  EXPECT_LT(largest, 1e-6);  // D / sqrt(D/g)
  EXPECT_LT(reference.contact_residual().quad, 1e-8);
  EXPECT_LT(accelerated.contact_residual().quad, 1e-8);
  EXPECT_GT(accelerated.active_contacts().size(), 300u);
}

// A step on which nncg fails (here: a cap of 40 sweeps, far short of 1e-9) is Gauss–Seidel's,
// solved again from the same warm start: the same bits as Gauss–Seidel alone, the fall back
// reported and the sweeps of both solves counted.
TEST(AcceleratedSolver, AFailedStepFallsBackToGaussSeidel) {
  const World state = creeping_bed();
  const auto capped = [&](SolverMethod method, StepReport& report) {
    WorldSettings settings = state.settings();
    settings.solver.method = method;
    settings.solver.max_sweeps = 40;
    World world = World::restore(settings, state.save_state()).value();
    EXPECT_TRUE(world.set_solver_tolerance(1e-9).ok());
    report = world.step();
    return world.state_hash();
  };
  StepReport plain, accelerated;
  const std::uint64_t reference = capped(SolverMethod::gauss_seidel, plain);
  const std::uint64_t fallen_back = capped(SolverMethod::nonsmooth_cg, accelerated);
  EXPECT_FALSE(plain.converged);
  EXPECT_FALSE(plain.fell_back);
  EXPECT_TRUE(accelerated.fell_back);
  EXPECT_FALSE(accelerated.converged);
  EXPECT_EQ(accelerated.sweeps, 80);
  EXPECT_EQ(fallen_back, reference);
  EXPECT_EQ(accelerated.residual, plain.residual);
}

}  // namespace
}  // namespace nscd
