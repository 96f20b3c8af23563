// Nonlinear Gauss–Seidel over exact local 2D Signorini–Coulomb solves (Jean 1999; Moreau 1994;
// LMGC90 mod_nlgs.f90; Siconos fc2d_nsgs.c).
//
// For a contact alpha between bodies a and b with normal n (a towards b) and t = e_z x n, the
// local relative velocity at the contact point is
//   u_n = (v_b - v_a) . n,       u_t = (v_b - v_a) . t - (R_a w_a + R_b w_b),
// and an impulse r = r_n n + r_t t on b (minus on a) changes it by W r with the diagonal
//   W_nn = 1/m_a + 1/m_b,        W_tt = W_nn + R_a^2/I_a + R_b^2/I_b,     W_nt = 0
// (the normal impulse has no torque about either centre). Given the velocity q that the
// contact sees without its own impulse (q = u - W r), the exact local solution is:
//   q_n + bias >= 0                 -> r = 0                      (the contact opens)
//   else r_n = -(q_n + bias) / W_nn, r_t = -q_t / W_tt            (stick trial)
//   and if |r_t| > mu r_n           -> r_t = -mu r_n sign(q_t)    (slip; r_n is unchanged)
// where bias = max(0, g)/h lets an open gap g close within the step (inelastic shock law,
// LMGC90's IQS_CLB). Body velocities are kept current: after each local solve the change of
// impulse is applied to the two bodies at once.
//
// Convergence (LMGC90's "Quad" norm): over the contacts carrying an impulse,
//   sqrt(mean |W dr|^2) / sqrt(mean |W r|^2) < tolerance,
// where W dr is the change of the contact's local velocity that its update makes in the
// checked sweep; with "QM/16" also max |W dr| / sqrt(mean |W r|^2) < maximum_factor *
// tolerance, so that one new contact cannot stay under-resolved inside a good mean.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "bodies.hpp"
#include "nscd/random.hpp"
#include "nscd/settings.hpp"

namespace nscd::detail {

/// One contact as the solver sees it: indices of its two states and everything its local
/// solve needs, precomputed once per step at the predicted configuration.
struct ContactConstraint {
  std::int32_t a;                 // state index of the first body
  std::int32_t b;                 // state index of the second body (the identity state for walls)
  double nx, ny;                  // unit normal, a towards b
  double lever_a, lever_b;        // distances from the centres to the contact point
  double inv_mass_a, inv_mass_b;  // 0 for fixed bodies
  double spin_a, spin_b;          // lever / inertia: angular velocity per unit r_t
  double normal_mass;             // 1 / W_nn
  double tangent_mass;            // 1 / W_tt
  double bias;                    // max(0, gap) / h
  double rn, rt;                  // accumulated impulses, warm-started across steps
};
static_assert(sizeof(ContactConstraint) == 112, "the solver streams these: keep them compact");

struct SolveReport {
  int sweeps = 0;
  double residual = 0.0;
  bool converged = false;
};

class GaussSeidelSolver {
 public:
  explicit GaussSeidelSolver(const SolverSettings& settings)
      : settings_(settings), random_(settings.order_seed) {}

  /// Applies the contacts' current impulses (warm start) to the states.
  static void apply_impulses(std::span<const ContactConstraint> contacts,
                             std::span<BodyState> states);

  /// Sweeps until converged or max_sweeps; states must already include the warm start.
  SolveReport solve(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                    double friction);

  /// One plain sweep in list order: exposed for the benchmark of the per-contact cost.
  static void sweep_once(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                         double friction);

 private:
  SolverSettings settings_;
  Random random_;
  std::vector<std::int32_t> order_;
};

}  // namespace nscd::detail
