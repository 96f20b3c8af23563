// The natural residual of the contact problem (World::contact_residual): the change of local
// velocity each contact's exact local solve would make at the current impulses, all at once,
// checked on a hand-computed contact and against the solve's own stopping test.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "nscd/world.hpp"
#include "solver/gauss_seidel.hpp"
#include "support/small_beds.hpp"

namespace nscd::detail {
namespace {

// A disk of unit mass and radius 0.5 (inverse inertia 8) on a floor: state 0 is the disk,
// state 1 the wall's identity state, the normal from the disk to the floor. W_nn = 1 and
// W_tt = 1 + 0.5^2 * 8 = 3.
ContactConstraint disk_on_floor() {
  ContactConstraint c{};
  c.a = 0;
  c.b = 1;
  c.ny = -1.0;
  c.lever_a = 0.5;
  c.inv_mass_a = 1.0;
  c.spin_a = 4.0;
  c.normal_mass = 1.0;
  c.tangent_mass = 1.0 / 3.0;
  return c;
}

TEST(NaturalResidual, IsTheChangeOfTheExactLocalSolve) {
  // Falling at 1 and sliding at 2 with no impulse yet: the local solve gives r_n = 1 and the
  // stick trial r_t = 2/3, clamped to mu r_n = 0.5, so W dr = (1, 0.5 * 3) and |W r| is the
  // same: the relative residual is 1.
  const std::array<ContactConstraint, 1> contacts{disk_on_floor()};
  const std::array<BodyState, 2> states{BodyState{2.0, -1.0, 0.0, 0.0}, BodyState{}};
  const CheckSums sums = GaussSeidelSolver::natural_residual(contacts, states, 0.5);
  EXPECT_NEAR(sums.change_squared, 1.0 + 1.5 * 1.5, 1e-12);
  EXPECT_NEAR(sums.impulse_squared, 1.0 + 1.5 * 1.5, 1e-12);
  EXPECT_EQ(sums.loaded, 1);
}

TEST(NaturalResidual, VanishesAtTheSlidingSolution) {
  // The impulses (1, 0.5) applied: v = (2 - 0.5, -1 + 1) and w = -4 * 0.5, so u_n = 0 and the
  // tangential trial stays beyond the cone: nothing is left to change.
  std::array<ContactConstraint, 1> contacts{disk_on_floor()};
  contacts[0].rn = 1.0;
  contacts[0].rt = 0.5;
  const std::array<BodyState, 2> states{BodyState{1.5, 0.0, -2.0, 0.0}, BodyState{}};
  const CheckSums sums = GaussSeidelSolver::natural_residual(contacts, states, 0.5);
  EXPECT_NEAR(sums.change_squared, 0.0, 1e-24);
  EXPECT_EQ(sums.loaded, 1);
}

TEST(NaturalResidual, FallsWithTheSolversTolerance) {
  // A small deposit at rest: the residual of a step solved to 1e-8 is far below that of the
  // same step solved to 1e-2.
  WorldSettings settings;
  settings.solver.max_sweeps = 100000;
  World loose = test_support::deposit(settings, 200, 20.0);
  for (int step = 0; step < 20; ++step) loose.step();
  World tight = loose.clone();
  ASSERT_TRUE(loose.set_solver_tolerance(1e-2).ok());
  ASSERT_TRUE(tight.set_solver_tolerance(1e-8).ok());
  loose.step();
  tight.step();
  const World::ContactResidual at_loose = loose.contact_residual();
  const World::ContactResidual at_tight = tight.contact_residual();
  EXPECT_GT(at_loose.quad, 0.0);
  EXPECT_LT(at_tight.quad, 1e-6);
  EXPECT_LT(at_tight.quad, at_loose.quad);
  EXPECT_GE(at_tight.maximum, at_tight.quad);
}

}  // namespace
}  // namespace nscd::detail
