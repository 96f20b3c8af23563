// Every tunable of the engine, with its default, unit and range. validate() rejects a value
// out of range with the field named; World::create refuses settings that do not validate.
#pragma once

#include <cstdint>

#include "nscd/status.hpp"
#include "nscd/types.hpp"

namespace nscd {

/// Order in which the Gauss–Seidel loop visits the contacts.
enum class SweepOrder : std::uint8_t {
  ordered,   ///< the contact list's order (sorted by body pair): fastest, deterministic
  shuffled,  ///< a fresh permutation every step, drawn from `order_seed`: deterministic too
};

/// Which convergence test stops the Gauss–Seidel loop (LMGC90's check types).
enum class ConvergenceNorm : std::uint8_t {
  quad,             ///< quadratic mean of the local velocity change only ("Quad")
  quad_and_maximum  ///< "QM/16": also bounds the largest change by `maximum_factor` * tolerance
};

/// How a step's contact problem is solved.
enum class SolverMethod : std::uint8_t {
  gauss_seidel,  ///< nonlinear Gauss–Seidel, one contact at a time: the reference
  /// the same sweeps, each followed by a nonlinear conjugate gradient step on the impulses and
  /// the velocities (Silcowitz, Niebe & Erleben 2010), which carries a whole-bed correction
  /// from sweep to sweep; ordered sweeps only
  nonsmooth_cg
};

struct SolverSettings {
  SolverMethod method = SolverMethod::gauss_seidel;
  /// Relative tolerance on the quadratic mean of the change of local velocities W dr over the
  /// quadratic mean of W r (LMGC90's "Quad" norm). Range (0, 0.1]. Default 1e-4.
  double tolerance = 1e-4;
  /// With quad_and_maximum, the largest local change may be this many tolerances. Range
  /// [1, 1e3]. Default 16.666 (LMGC90's QM/16).
  double maximum_factor = 16.666;
  ConvergenceNorm norm = ConvergenceNorm::quad_and_maximum;
  /// Cap on sweeps per step; a step that reaches it is reported unconverged. Range [1, 1e6].
  /// It must exceed the number of grain layers for forces to cross the bed (Unger et al. 2002).
  int max_sweeps = 2000;
  /// Sweeps between two convergence checks. Range [1, max_sweeps]. Default 5.
  int check_every = 5;
  SweepOrder order = SweepOrder::ordered;
  /// Alternate forward and backward sweeps (symmetric Gauss–Seidel). A one-way sweep carries
  /// a load across the whole packing in the sweep's direction but only one contact per sweep
  /// against it, and list order follows the bodies' creation order (bottom-up after a rain).
  bool symmetric = false;
  /// Seed of the permutations when order is shuffled.
  std::uint64_t order_seed = 1;
  /// Width of the vertical strips the bed is cut into for the parallel sweep, in D: the strip
  /// count is the bed's width over this (at least 1, at most 64), whatever the thread count, so
  /// it is part of the sweep order and of the result. Contacts between strips (about 4 % at
  /// 25 D in a 40 D deep bed) are solved on one thread. Range [1, 1e6]. Default 25.
  double strip_width = 25.0;
  /// Below this many contacts per thread a solve runs on one thread: a sweep of a small bed is
  /// shorter than the two meetings of the threads it needs. Speed only. Range [0, 1e9].
  int min_contacts_per_thread = 2000;
  /// Solve batches of four contacts at once with AVX2 where the processor has it. Speed only:
  /// the vector and the scalar update give the same bits. Default true.
  bool vector_sweep = true;
};

struct WorldSettings {
  /// Time step h, in sqrt(D/g). Range (0, 1]. Default 0.02, a generic engine default; the tilt
  /// experiment takes its h from its run parameters, where h also sets the physical tilt rate
  /// (SPEC section 1; docs/solver-sensitivity.md).
  double time_step = 0.02;
  /// Moreau–Jean theta: X_{k+1} = X_k + h ((1 - theta) V_k + theta V_{k+1}); contacts are
  /// detected at X_k + (1 - theta) h V_k. 0.5 is the midpoint rule, 1 the implicit Euler one,
  /// which damps more. Range [0.5, 1]. Default 0.5.
  double theta = 0.5;
  /// Acceleration of gravity in the bed frame, in g. Tilting rotates it (SPEC section 1).
  Vec2 gravity{0.0, -1.0};
  /// Period W of the domain in x, in D; 0 means no periodicity. A periodic width must be at
  /// least twice the contact range (2 r_max + alert_distance) for minimum images to be unique;
  /// World::add_disk enforces it.
  double periodic_width = 0.0;
  /// Pairs closer than r_a + r_b + alert_distance (at the last rebuild) are contact candidates.
  /// In D. Range (0, 1]. Default 0.05.
  double alert_distance = 0.05;
  /// The candidate list is rebuilt every this many steps, or earlier when a body has moved
  /// more than alert_distance / 2 since the last rebuild. Range [1, 10000]. Default 10.
  int rebuild_every = 10;
  /// Coulomb friction coefficient mu, the same for every contact. Range [0, 10].
  double friction = 0.5;
  SolverSettings solver;
  /// Threads that sweep one world's contacts together. It changes the speed, never the result
  /// (solver/gauss_seidel.hpp). Range [1, 64]. Default 1.
  int threads = 1;
};

/// Every out-of-range field, named by its dotted path ("solver.tolerance"); a struct that holds
/// WorldSettings names them under its member ("world.solver.tolerance" in TiltSettings).
Status validate(const WorldSettings& settings);

}  // namespace nscd
