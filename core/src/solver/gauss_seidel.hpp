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
//
// Two threads on one solve, with the same bits as one (Gauss–Seidel in a fixed order): the bed
// is cut into vertical strips at each rebuild, a fixed number of them set by the bed's width
// (SolverSettings::strip_width), never by the thread count. A strip's contacts touch only its
// own bodies, so the strips are independent and may be swept at once; the few contacts
// between strips follow, on one thread. The order of a sweep, the sums of its convergence
// check (per group, added in group order) and so every bit of the result are those of the
// same sweep on one thread.
//
// With SolverMethod::nonsmooth_cg, each check that does not stop the solve is followed by a
// nonsmooth nonlinear conjugate gradient step (Silcowitz, Niebe & Erleben 2010) on the change of
// the last check_every sweeps: the impulses move by beta p, p becomes beta p + s (s the change,
// beta = |W s|^2 / |W s_previous|^2, a beta above 1 restarts p), and the velocities, linear in
// the impulses, follow. The step is shared among the team by groups and by slices of the
// states, and beta is summed in group order: the same bits on any thread count.
//
// Within a group the contacts come in batches of four that share no body (ContactSet), so
// that the four local solves of a batch may run at once: the AVX2 update does so
// (solver/batch_sweep.hpp), with the bits of the scalar one, which is the portable path.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "bodies.hpp"
#include "nscd/random.hpp"
#include "nscd/settings.hpp"
#include "solver/worker_team.hpp"

namespace nscd::detail {

/// Contacts per batch of the solve order: four that share no body are solved at once.
inline constexpr int kBatchLanes = 4;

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

/// kBatchLanes consecutive contacts of the solve order that share no moving body, field by
/// field, for the vector update (solver/batch_sweep.hpp). Solving its lanes at once gives the
/// bits of solving them one after the other: no lane reads what another writes.
struct alignas(32) ConstraintBatch {
  double nx[kBatchLanes], ny[kBatchLanes];
  double lever_a[kBatchLanes], lever_b[kBatchLanes];
  double inv_mass_a[kBatchLanes], inv_mass_b[kBatchLanes];
  double spin_a[kBatchLanes], spin_b[kBatchLanes];
  double normal_mass[kBatchLanes], tangent_mass[kBatchLanes];
  double bias[kBatchLanes];
  double rn[kBatchLanes], rt[kBatchLanes];
  std::int32_t a[kBatchLanes], b[kBatchLanes];
};

/// Where the solve order's groups and batches are (ContactSet::group_start, batched_end).
struct ContactLayout {
  std::span<const std::int32_t> group_start;
  std::span<const std::int32_t> batched_end;
};

struct SolveReport {
  int sweeps = 0;
  double residual = 0.0;
  bool converged = false;
  /// nncg reached its cap and the step was solved again by Gauss–Seidel from the same start.
  bool fell_back = false;
};

/// The sums of one convergence check over a group of contacts.
struct CheckSums {
  double change_squared = 0.0;  // sum |W dr|^2
  double max_change_squared = 0.0;
  double impulse_squared = 0.0;  // sum |W r|^2
  int loaded = 0;                // contacts with r != 0

  /// The change relative to the quadratic mean of W r: its quadratic mean (`quad`) and its
  /// largest (`maximum`); both 0 when nothing carries load.
  struct Relative {
    double quad = 0.0;
    double maximum = 0.0;
  };
  Relative relative() const;
};

class GaussSeidelSolver {
 public:
  /// `threads` members sweep the strips of a solve together (1: the calling thread alone).
  GaussSeidelSolver(const SolverSettings& settings, int threads);
  ~GaussSeidelSolver();
  /// A copy continues with the same bits (settings, the generator of the shuffled order) on a
  /// team of its own of the same size.
  GaussSeidelSolver(const GaussSeidelSolver& other);
  GaussSeidelSolver& operator=(const GaussSeidelSolver&) = delete;

  void set_tolerance(double tolerance) { settings_.tolerance = tolerance; }
  void set_method(SolverMethod method) { settings_.method = method; }
  SolverMethod method() const { return settings_.method; }
  /// The generator of the shuffled order, saved and restored with a checkpoint.
  std::uint64_t random_state() const { return random_.state(); }
  void set_random_state(std::uint64_t state) { random_ = Random(state); }

  /// Applies the contacts' current impulses (warm start) to the states.
  static void apply_impulses(std::span<const ContactConstraint> contacts,
                             std::span<BodyState> states);

  /// Sweeps until converged or max_sweeps; states must already include the warm start.
  /// `group_start` splits the contacts into groups (ContactSet::group_start): the strips, whose
  /// contacts share no moving body with another strip's, then the contacts between strips.
  /// Each sweep solves the strips side by side, then the last group; the result is the same
  /// whatever the number of threads.
  SolveReport solve(std::span<ContactConstraint> contacts, ContactLayout layout,
                    std::span<BodyState> states, double friction);

  /// The sums of a convergence check of every contact's exact local solve at the current
  /// impulses and states, all at once and changing nothing: the natural residual of the
  /// contact problem (World::contact_residual).
  static CheckSums natural_residual(std::span<const ContactConstraint> contacts,
                                    std::span<const BodyState> states, double friction);

  /// One plain sweep in list order on the calling thread: the benchmark's scalar reference.
  static void sweep_once(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                         double friction);

 private:
  SolveReport solve_shuffled(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                             double friction);
  SolveReport solve_in_groups(std::span<ContactConstraint> contacts, ContactLayout layout,
                              std::span<BodyState> states, double friction);
  // Nonsmooth nonlinear conjugate gradients (SolverMethod::nonsmooth_cg): the state of the
  // acceleration when it starts (on one member), and its step after a sweep, run by every
  // member of the team on its groups and its share of the states (the caller meets the team
  // after it).
  void start_acceleration(std::span<ContactConstraint> contacts, ContactLayout layout,
                          std::span<const BodyState> states, bool vector);
  template <typename Sync>
  void accelerate(std::span<ContactConstraint> contacts, ContactLayout layout,
                  std::span<BodyState> states, bool vector, int member, int members,
                  double& previous_step, Sync sync);
  // visit(rn, rt, normal_mass, tangent_mass, k) on every contact k of `group`, wherever its
  // impulses are during the solve (in batches_ while the vector update runs).
  template <typename Visit>
  void visit_impulses(std::span<ContactConstraint> contacts, ContactLayout layout, int group,
                      bool vector, Visit visit);
  // The batched contacts into batches_ for the vector update, and their impulses back.
  void pack_groups(std::span<const ContactConstraint> contacts, ContactLayout layout);
  void unpack_groups(std::span<ContactConstraint> contacts, ContactLayout layout) const;

  SolverSettings settings_;
  Random random_;
  std::vector<std::int32_t> order_;
  std::unique_ptr<WorkerTeam> team_;      // null with one thread
  std::vector<CheckSums> group_sums_[2];  // per group, double-buffered by sweep parity
  std::vector<ConstraintBatch> batches_;  // the batched contacts while the vector update runs
  std::vector<std::size_t> batch_start_;  // group g's first batch
  // The acceleration's memory within a solve: impulses (2 per contact, in solve order) and
  // states after the last step, and the directions of both.
  std::vector<double> previous_impulses_, direction_impulses_;
  std::vector<BodyState> previous_states_, direction_states_;
  std::vector<double> group_step_squared_;
};

}  // namespace nscd::detail
