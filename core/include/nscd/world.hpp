// A 2D world of rigid disks (free or fixed) and walls, advanced by Non-Smooth Contact Dynamics.
//
// The problem solved each step (Moreau–Jean theta-scheme; Jean 1999, Moreau 1994):
//   M (V_{k+1} - V_k) = h F_ext + H r,     u = H^T V_{k+1}  (local relative velocities)
//   for every contact alpha, with u_n shifted by max(0, g)/h (g the gap at the predicted
//   configuration X_k + (1 - theta) h V_k: inelastic shocks, no restitution):
//     Signorini:  0 <= r_n  _|_  u_n + max(0, g)/h >= 0
//     Coulomb:    |r_t| <= mu r_n, and r_t = -mu r_n sign(u_t) when u_t != 0.
// The unknowns are the impulses r = (r_n, r_t) (mean force times h); they are found by the
// nonlinear Gauss–Seidel loop of solver/gauss_seidel.hpp.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "nscd/settings.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"
#include "nscd/types.hpp"

namespace nscd {

struct DiskDef {
  Vec2 position{0.0, 0.0};
  double radius = 0.5;  ///< in D; > 0
  Vec2 velocity{0.0, 0.0};
  double angular_velocity = 0.0;  ///< anticlockwise, rad per sqrt(D/g)
  bool fixed = false;             ///< fixed bodies never move (the rough base)
};

/// A half-plane: the points x with (x - point) . normal < 0 are solid; normal points out of it.
struct WallDef {
  Vec2 point{0.0, 0.0};
  Vec2 normal{0.0, 1.0};  ///< normalised by add_wall
};

/// Everything a world holds between two steps, as plain arrays: restored into a world of the
/// same settings (World::restore), it steps on with exactly the bits the saved world would
/// have had (a run's checkpoint). Body arrays are by body index.
struct WorldState {
  std::int64_t step_count = 0;
  /// The loading and tolerance of the next step (the experiment changes them as it goes).
  Vec2 gravity{0.0, -1.0};
  double friction = 0.0;
  double solver_tolerance = 0.0;
  /// Position X_k (x wrapped), radius, velocity V_k, fixed; in the order they were added.
  std::vector<DiskDef> disks;
  std::vector<Vec2> predicted;  ///< the last step's detection configuration
  std::vector<double> angle;
  std::vector<WallDef> walls;
  /// The candidate list's bookkeeping: where the bodies were at its last rebuild and how the
  /// bed was cut into strips there (the solve order derives from it).
  std::vector<Vec2> positions_at_rebuild;
  std::int32_t steps_since_rebuild = 0;
  bool candidates_stale = true;
  std::vector<std::int32_t> strip_of_body;
  std::int32_t strip_count = 1;
  /// Candidate pairs in the contact set's key order, with their impulses (the warm start).
  struct Candidate {
    std::int32_t a = 0;
    std::int32_t other = 0;  ///< a disk, or a wall when `wall`
    bool wall = false;
    double rn = 0.0;
    double rt = 0.0;
  };
  std::vector<Candidate> candidates;
  std::uint64_t solver_random_state = 0;  ///< the generator of the shuffled sweep order
};

/// One contact as the rest of the program sees it, in the frame of SPEC section 2.
struct ContactView {
  BodyId a;
  BodyId b;                 ///< invalid when the contact is with a wall
  WallId wall;              ///< valid only for a disk-wall contact
  Vec2 point;               ///< middle of the gap on the line of centres
  Vec2 normal;              ///< unit, from the centre of a towards b (minimum image in x)
  double gap;               ///< at the predicted configuration of the step, in D
  double normal_force;      ///< r_n / h, >= 0, in units of m g
  double tangential_force;  ///< r_t / h, signed along t = e_z x n
};

/// What one step did.
struct StepReport {
  std::int64_t step = 0;   ///< index of the step just completed (1 for the first)
  int sweeps = 0;          ///< Gauss–Seidel sweeps performed
  double residual = 0.0;   ///< last relative quadratic-mean change of local velocities
  bool converged = false;  ///< the convergence test passed before max_sweeps
  /// The accelerated solver (SolverMethod::nonsmooth_cg) reached max_sweeps and the step was
  /// solved again by Gauss–Seidel from the same start; `sweeps` counts both solves.
  bool fell_back = false;
  int candidates = 0;       ///< pairs in the solver
  int active_contacts = 0;  ///< pairs with r_n > 0 at the end of the step
  bool rebuilt = false;     ///< the candidate list was rebuilt this step
  /// Deepest overlap of a candidate pair at the predicted configuration, in D (0: none).
  double max_penetration = 0.0;
  std::chrono::nanoseconds detection_time{0};
  std::chrono::nanoseconds solve_time{0};
};

/// Counts over the contacts of the last step that carry a normal force.
struct ContactSummary {
  int active = 0;
  double mean_mobilisation = 0.0;  ///< mean |f_T| / (mu f_N); 0 when none or mu = 0
};

class World {
 public:
  static Result<World> create(const WorldSettings& settings);
  /// A world of `settings` (those the saved world was created with; gravity, friction and
  /// tolerance come from the state) in the state `state`. Fails on a state that does not hold
  /// together (arrays of different lengths, indices out of range), as a damaged file would.
  static Result<World> restore(const WorldSettings& settings, const WorldState& state);

  World(World&&) noexcept;
  /// An independent copy that steps on with exactly the bits this world would have (the
  /// tilt's checkpoint at the start of an episode of motion); with threads, it has its own.
  World clone() const;
  World& operator=(World&&) noexcept;
  ~World();

  /// Fails when the radius is not positive or finite, the position not finite, or the disk too
  /// large for the periodic width.
  Result<BodyId> add_disk(const DiskDef& def);
  Result<WallId> add_wall(const WallDef& def);

  /// Advances the world by one time step through the stages of world.cpp.
  StepReport step();

  // Changing the loading between steps (tilting rotates gravity).
  void set_gravity(const Vec2& gravity);
  /// Fails for a value out of the range of WorldSettings::friction.
  Status set_friction(double friction);
  /// The Gauss–Seidel tolerance of the next steps; fails out of the range of
  /// SolverSettings::tolerance.
  Status set_solver_tolerance(double tolerance);

  const WorldSettings& settings() const;
  int body_count() const;
  std::int64_t step_count() const;
  double time() const;

  Vec2 position(BodyId body) const;  ///< x wrapped into [0, W) when periodic
  Vec2 velocity(BodyId body) const;
  double angle(BodyId body) const;  ///< anticlockwise rotation since creation, rad
  double angular_velocity(BodyId body) const;
  double radius(BodyId body) const;
  bool is_fixed(BodyId body) const;

  /// The contacts of the last step with a positive normal force.
  std::vector<ContactView> active_contacts() const;
  ContactSummary summarise_contacts() const;
  /// The last step's contact problem at its answer: the change of local velocity that each
  /// contact's exact local solve would still make, all at once, in the Quad norm (`quad`) and
  /// the largest contact's (`maximum`), relative to the quadratic mean of W r. A residual, not
  /// the change of one sweep: it does not shrink because a sweep moved little.
  struct ContactResidual {
    double quad = 0.0;
    double maximum = 0.0;
  };
  ContactResidual contact_residual() const;
  /// Translational plus rotational kinetic energy of the free bodies, in m g D.
  double kinetic_energy() const;
  /// Grains and active contacts in the SPEC's frame, for the analysis (no walls in it).
  Snapshot snapshot(double theta_degrees) const;
  /// The state to restore() from.
  WorldState save_state() const;
  /// A hash of every body's position and velocity bits: equal hashes, identical states.
  std::uint64_t state_hash() const;

 private:
  struct Impl;
  explicit World(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace nscd
