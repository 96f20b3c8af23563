// The stage driver: one function per stage of the Moreau–Jean step, called in order by step().
#include "nscd/world.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "bodies.hpp"
#include "collision/cell_list.hpp"
#include "collision/narrow.hpp"
#include "contact/contact_set.hpp"
#include "nscd/fnv1a.hpp"
#include "solver/gauss_seidel.hpp"

namespace nscd {

using detail::BodySet;
using detail::BodyState;
using detail::ContactSet;
using detail::PairKey;
using detail::WallGeometry;

struct World::Impl {
  explicit Impl(const WorldSettings& world_settings)
      : settings(world_settings), solver(world_settings.solver, world_settings.threads) {}

  WorldSettings settings;
  BodySet bodies;
  std::vector<WallGeometry> walls;
  ContactSet contacts;
  detail::CellList cell_list;
  detail::GaussSeidelSolver solver;
  std::vector<detail::DiskPair> pair_scratch;
  std::vector<std::int32_t> strip_of_body;
  int strip_count = 1;
  // With threads, the solver sweeps a copy of the states laid out strip by strip, so that two
  // threads never write the same cache line (bodies are numbered in rain order, which mixes
  // the strips; measured on the 2000-grain bed, two threads were slower than one without
  // this). Empty on one thread: the solver works on bodies.states directly, with the same bits.
  std::vector<std::int32_t> state_slot;  // body (and identity) -> index in solver_states
  std::vector<BodyState> solver_states;
  // The start of an nncg solve, to solve the step again by Gauss–Seidel if nncg fails.
  std::vector<BodyState> fallback_states;
  std::vector<double> fallback_impulses;
  std::vector<Vec2> positions_at_rebuild;
  int steps_since_rebuild = 0;
  bool candidates_stale = true;
  std::int64_t step_count = 0;
  double max_radius = 0.0;

  double wrap_x(double x) const {
    const double width = settings.periodic_width;
    if (width <= 0.0) return x;
    x -= width * std::floor(x / width);
    return x < width ? x : 0.0;  // x just below 0 can round up to exactly W
  }

  // Stage 1: the configuration at which contacts are detected, X_k + (1 - theta) h V_k.
  void predict_positions() {
    const double lead = (1.0 - settings.theta) * settings.time_step;
    for (int i = 0; i < bodies.count(); ++i) {
      const BodyState& s = bodies.states[i];
      bodies.predicted[i] = bodies.position[i] + lead * Vec2(s.vx, s.vy);
      bodies.angle[i] += lead * s.w;
    }
  }

  // A pair that was not a candidate at the last rebuild was farther than r_a + r_b + alert;
  // while no body has moved alert/2 (counting the step ahead), it cannot be touching.
  bool candidates_expired() const {
    if (candidates_stale || steps_since_rebuild >= settings.rebuild_every) return true;
    const double half_alert = 0.5 * settings.alert_distance;
    for (int i = 0; i < bodies.count(); ++i) {
      if (bodies.fixed[i] != 0) continue;
      const Vec2 moved = bodies.predicted[i] - positions_at_rebuild[i];
      const double dx = detail::minimum_image(moved.x(), settings.periodic_width);
      const BodyState& s = bodies.states[i];
      const double ahead = settings.time_step * std::sqrt(s.vx * s.vx + s.vy * s.vy);
      if (std::sqrt(dx * dx + moved.y() * moved.y()) + ahead > half_alert) return true;
    }
    return false;
  }

  // The vertical strips of the parallel sweep (solver/gauss_seidel.hpp), by the predicted x:
  // the period when x is periodic, the bodies' extent otherwise: strip_count, strip_of_body
  // and the solver's layout of the states.
  void assign_strips() {
    constexpr int kMaxStrips = 64;
    const int count = bodies.count();
    strip_of_body.assign(static_cast<std::size_t>(count), 0);
    strip_count = 1;
    state_slot.clear();
    if (count == 0) return;
    double low = 0.0;
    double extent = settings.periodic_width;
    if (extent <= 0.0) {
      const auto [lowest, highest] = std::minmax_element(
          bodies.predicted.begin(), bodies.predicted.end(),
          [](const Vec2& left, const Vec2& right) { return left.x() < right.x(); });
      low = lowest->x();
      extent = highest->x() - low;
    }
    const double strips = std::floor(extent / settings.solver.strip_width);
    strip_count = static_cast<int>(std::clamp(strips, 1.0, double{kMaxStrips}));
    if (strip_count == 1) return;
    const double per_length = strip_count / extent;
    for (int i = 0; i < count; ++i) {
      const double x = settings.periodic_width > 0.0 ? wrap_x(bodies.predicted[i].x())
                                                     : bodies.predicted[i].x() - low;
      strip_of_body[i] = std::clamp(static_cast<int>(x * per_length), 0, strip_count - 1);
    }
    lay_out_states();
  }

  // With threads, the solver's copy of the states strip by strip (state_slot); none otherwise.
  void lay_out_states() {
    state_slot.clear();
    if (settings.threads <= 1 || strip_count <= 1) return;
    // A stable counting sort of the bodies by strip; the identity state goes last.
    const int count = bodies.count();
    std::vector<std::int32_t> next(static_cast<std::size_t>(strip_count) + 1, 0);
    for (int i = 0; i < count; ++i) ++next[strip_of_body[i] + 1];
    for (int s = 0; s < strip_count; ++s) next[s + 1] += next[s];
    state_slot.resize(static_cast<std::size_t>(count) + 1);
    for (int i = 0; i < count; ++i) state_slot[i] = next[strip_of_body[i]]++;
    state_slot[count] = count;
  }

  void rebuild_candidates() {
    detail::PairQuery query;
    query.positions = bodies.predicted;
    query.radii = bodies.radius;
    query.fixed = bodies.fixed;
    query.periodic_width = settings.periodic_width;
    query.alert_distance = settings.alert_distance;
    cell_list.find_pairs(query, pair_scratch);

    std::vector<PairKey> keys;
    keys.reserve(pair_scratch.size() + 16);
    for (const detail::DiskPair& pair : pair_scratch) keys.push_back({pair.a, pair.b, false});
    for (int w = 0; w < static_cast<int>(walls.size()); ++w) {
      for (int i = 0; i < bodies.count(); ++i) {
        if (bodies.fixed[i] != 0) continue;
        const double gap = detail::disk_wall_gap(bodies.predicted[i], bodies.radius[i], walls[w]);
        if (gap < settings.alert_distance) keys.push_back({i, w, true});
      }
    }
    assign_strips();
    contacts.rebuild(std::move(keys), strip_of_body, strip_count);
    positions_at_rebuild = bodies.predicted;
    steps_since_rebuild = 0;
    candidates_stale = false;
  }

  // Stage 2: candidates (rebuilt when expired) and their geometry at the predicted positions.
  bool detect_contacts() {
    const bool rebuild = candidates_expired();
    if (rebuild) rebuild_candidates();
    ++steps_since_rebuild;
    contacts.update_geometry(bodies, walls, settings.periodic_width, settings.time_step,
                             state_slot);
    return rebuild;
  }

  // Stage 3: V_free = V_k + h g for the free bodies.
  void integrate_free_velocities() {
    const double dvx = settings.time_step * settings.gravity.x();
    const double dvy = settings.time_step * settings.gravity.y();
    for (int i = 0; i < bodies.count(); ++i) {
      if (bodies.fixed[i] != 0) continue;
      bodies.states[i].vx += dvx;
      bodies.states[i].vy += dvy;
    }
  }

  // Stage 4: the contact problem, warm-started from the previous impulses.
  detail::SolveReport solve_contacts() {
    std::span<BodyState> states = bodies.states;
    if (!state_slot.empty()) {
      solver_states.resize(bodies.states.size());
      for (std::size_t i = 0; i < bodies.states.size(); ++i) {
        solver_states[state_slot[i]] = bodies.states[i];
      }
      states = solver_states;
    }
    const std::span<detail::ContactConstraint> constraints = contacts.constraints();
    const detail::ContactLayout layout{contacts.group_start(), contacts.batched_end()};
    const bool accelerated = solver.method() == SolverMethod::nonsmooth_cg;
    if (accelerated) {
      fallback_states.assign(states.begin(), states.end());
      fallback_impulses.resize(2 * constraints.size());
      for (std::size_t k = 0; k < constraints.size(); ++k) {
        fallback_impulses[2 * k] = constraints[k].rn;
        fallback_impulses[2 * k + 1] = constraints[k].rt;
      }
    }
    detail::GaussSeidelSolver::apply_impulses(constraints, states);
    detail::SolveReport report = solver.solve(constraints, layout, states, settings.friction);
    if (accelerated && !report.converged) {
      // nncg failed (it reached its cap, diverging or not): the step is Gauss–Seidel's, from the
      // same warm start, and the step's sweeps count both solves.
      std::copy(fallback_states.begin(), fallback_states.end(), states.begin());
      for (std::size_t k = 0; k < constraints.size(); ++k) {
        constraints[k].rn = fallback_impulses[2 * k];
        constraints[k].rt = fallback_impulses[2 * k + 1];
      }
      detail::GaussSeidelSolver::apply_impulses(constraints, states);
      solver.set_method(SolverMethod::gauss_seidel);
      detail::SolveReport again = solver.solve(constraints, layout, states, settings.friction);
      solver.set_method(SolverMethod::nonsmooth_cg);
      again.sweeps += report.sweeps;
      again.fell_back = true;
      report = again;
    }
    if (!state_slot.empty()) {
      for (std::size_t i = 0; i < bodies.states.size(); ++i) {
        bodies.states[i] = solver_states[state_slot[i]];
      }
    }
    return report;
  }

  // Stage 5: X_{k+1} = X_mid + theta h V_{k+1}, x wrapped into the period.
  void integrate_positions() {
    const double lag = settings.theta * settings.time_step;
    for (int i = 0; i < bodies.count(); ++i) {
      const BodyState& s = bodies.states[i];
      const Vec2 next = bodies.predicted[i] + lag * Vec2(s.vx, s.vy);
      bodies.position[i] = Vec2(wrap_x(next.x()), next.y());
      bodies.angle[i] += lag * s.w;
    }
  }

  StepReport step() {
    using Clock = std::chrono::steady_clock;
    StepReport report;
    const auto start = Clock::now();
    predict_positions();
    report.rebuilt = detect_contacts();
    const auto detected = Clock::now();
    integrate_free_velocities();
    const detail::SolveReport solve = solve_contacts();
    integrate_positions();
    const auto solved = Clock::now();

    report.step = ++step_count;
    report.sweeps = solve.sweeps;
    report.residual = solve.residual;
    report.converged = solve.converged;
    report.fell_back = solve.fell_back;
    report.candidates = contacts.size();
    report.active_contacts = static_cast<int>(
        std::count_if(contacts.constraints().begin(), contacts.constraints().end(),
                      [](const detail::ContactConstraint& c) { return c.rn > 0.0; }));
    for (const double gap : contacts.gaps()) {
      report.max_penetration = std::max(report.max_penetration, -gap);
    }
    report.detection_time = detected - start;
    report.solve_time = solved - detected;
    return report;
  }
};

World::World(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
World::World(World&&) noexcept = default;
World World::clone() const {
  return World(std::make_unique<Impl>(*impl_));
}
World& World::operator=(World&&) noexcept = default;
World::~World() = default;

Result<World> World::create(const WorldSettings& settings) {
  Status status = validate(settings);
  if (!status.ok()) return status;
  return World(std::make_unique<Impl>(settings));
}

WorldState World::save_state() const {
  const Impl& impl = *impl_;
  const BodySet& bodies = impl.bodies;
  WorldState state;
  state.step_count = impl.step_count;
  state.gravity = impl.settings.gravity;
  state.friction = impl.settings.friction;
  state.solver_tolerance = impl.settings.solver.tolerance;
  state.disks.reserve(bodies.count());
  for (int i = 0; i < bodies.count(); ++i) {
    const BodyState& s = bodies.states[i];
    state.disks.push_back(
        {bodies.position[i], bodies.radius[i], Vec2(s.vx, s.vy), s.w, bodies.fixed[i] != 0});
  }
  state.predicted = bodies.predicted;
  state.angle = bodies.angle;
  for (const WallGeometry& wall : impl.walls) state.walls.push_back({wall.point, wall.normal});
  state.positions_at_rebuild = impl.positions_at_rebuild;
  state.steps_since_rebuild = impl.steps_since_rebuild;
  state.candidates_stale = impl.candidates_stale;
  state.strip_of_body = impl.strip_of_body;
  state.strip_count = impl.strip_count;
  const auto keys = impl.contacts.keys();
  state.candidates.reserve(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const detail::ContactConstraint& c = impl.contacts.constraint_of(k);
    state.candidates.push_back({keys[k].a, keys[k].other, keys[k].wall, c.rn, c.rt});
  }
  state.solver_random_state = impl.solver.random_state();
  return state;
}

namespace {

// The state's arrays agree with one another and every index is in range: what restore() needs
// to rebuild a world that cannot read out of bounds, whatever file the state came from.
Status check_state(const WorldState& state) {
  const std::size_t count = state.disks.size();
  const auto body_in_range = [&](std::int32_t i) { return i >= 0 && std::size_t(i) < count; };
  if (state.predicted.size() != count || state.angle.size() != count ||
      state.positions_at_rebuild.size() != count) {
    return Status::failure("checkpoint", "its body arrays have different lengths");
  }
  if (!state.strip_of_body.empty() && state.strip_of_body.size() != count) {
    return Status::failure("checkpoint", "its strips do not cover its bodies");
  }
  if (state.strip_count < 1 || state.strip_count > 64) {
    return Status::failure("checkpoint", "its strip count is out of range");
  }
  for (const std::int32_t strip : state.strip_of_body) {
    if (strip < 0 || strip >= state.strip_count) {
      return Status::failure("checkpoint", "a body is in a strip out of range");
    }
  }
  // The key order of ContactSet: disk pairs by (a, other), then wall pairs by (wall, a).
  const auto rank = [](const WorldState::Candidate& c) {
    return c.wall ? std::tuple(1, c.other, c.a) : std::tuple(0, c.a, c.other);
  };
  for (std::size_t k = 0; k < state.candidates.size(); ++k) {
    const WorldState::Candidate& c = state.candidates[k];
    const bool other_ok = c.wall ? c.other >= 0 && std::size_t(c.other) < state.walls.size()
                                 : body_in_range(c.other) && c.other > c.a;
    if (!body_in_range(c.a) || !other_ok || !std::isfinite(c.rn) || !std::isfinite(c.rt)) {
      return Status::failure("checkpoint", "a contact names a body out of range");
    }
    if (k > 0 && !(rank(state.candidates[k - 1]) < rank(c))) {
      return Status::failure("checkpoint", "its contacts are not in key order");
    }
  }
  return {};
}

}  // namespace

Result<World> World::restore(const WorldSettings& settings, const WorldState& state) {
  Status status = check_state(state);
  if (!status.ok()) return status;
  WorldSettings restored_settings = settings;
  restored_settings.gravity = state.gravity;
  restored_settings.friction = state.friction;
  restored_settings.solver.tolerance = state.solver_tolerance;
  Result<World> created = World::create(restored_settings);
  if (!created.ok()) return created.status();
  World& world = created.value();
  for (const DiskDef& disk : state.disks) {
    Result<BodyId> added = world.add_disk(disk);
    if (!added.ok()) return added.status();
  }
  Impl& impl = *world.impl_;
  // add_disk wrapped x and derived the masses as it did for the saved world; the rest is
  // copied bit for bit.
  impl.bodies.predicted = state.predicted;
  impl.bodies.angle = state.angle;
  for (const WallDef& wall : state.walls) impl.walls.push_back({wall.point, wall.normal});
  impl.positions_at_rebuild = state.positions_at_rebuild;
  impl.steps_since_rebuild = state.steps_since_rebuild;
  impl.candidates_stale = state.candidates_stale;
  impl.step_count = state.step_count;
  impl.strip_count = state.strip_count;
  impl.strip_of_body = state.strip_of_body;
  impl.strip_of_body.resize(state.disks.size(), 0);
  impl.lay_out_states();
  std::vector<PairKey> keys;
  keys.reserve(state.candidates.size());
  for (const WorldState::Candidate& c : state.candidates) keys.push_back({c.a, c.other, c.wall});
  impl.contacts.rebuild(std::move(keys), impl.strip_of_body, impl.strip_count);
  for (std::size_t k = 0; k < state.candidates.size(); ++k) {
    impl.contacts.set_impulse(k, state.candidates[k].rn, state.candidates[k].rt);
  }
  // The geometry of the last step, so that the contacts read before the next step are those the
  // saved world would have shown.
  impl.contacts.update_geometry(impl.bodies, impl.walls, impl.settings.periodic_width,
                                impl.settings.time_step, impl.state_slot);
  impl.solver.set_random_state(state.solver_random_state);
  return created;
}

Result<BodyId> World::add_disk(const DiskDef& def) {
  Status status;
  if (!std::isfinite(def.radius) || def.radius <= 0.0 || def.radius > 1e3) {
    status.add("radius", "must be a finite number in (0, 1000] D");
  }
  if (!def.position.allFinite()) status.add("position", "must be finite");
  if (!def.velocity.allFinite() || !std::isfinite(def.angular_velocity)) {
    status.add("velocity", "must be finite");
  }
  const double width = impl_->settings.periodic_width;
  const double largest = std::max(impl_->max_radius, def.radius);
  if (status.ok() && width > 0.0 &&
      width < 2.0 * (2.0 * largest + impl_->settings.alert_distance)) {
    status.add("radius",
               "too large for the periodic width: the width must be at least twice "
               "the contact range 2 r_max + alert_distance");
  }
  if (!status.ok()) return status;

  impl_->max_radius = largest;
  impl_->bodies.add(Vec2(impl_->wrap_x(def.position.x()), def.position.y()), def.radius,
                    def.velocity, def.angular_velocity, def.fixed);
  impl_->positions_at_rebuild.push_back(impl_->bodies.position.back());
  impl_->candidates_stale = true;
  return BodyId{impl_->bodies.count() - 1};
}

Result<WallId> World::add_wall(const WallDef& def) {
  if (!def.point.allFinite() || !def.normal.allFinite() || def.normal.norm() < 1e-12) {
    return Status::failure("wall", "needs a finite point and a finite, non-zero normal");
  }
  impl_->walls.push_back({def.point, def.normal.normalized()});
  impl_->candidates_stale = true;
  return WallId{static_cast<std::int32_t>(impl_->walls.size()) - 1};
}

StepReport World::step() {
  return impl_->step();
}

void World::set_gravity(const Vec2& gravity) {
  impl_->settings.gravity = gravity;
}

Status World::set_friction(double friction) {
  WorldSettings changed = impl_->settings;
  changed.friction = friction;
  Status status = validate(changed);
  if (status.ok()) impl_->settings.friction = friction;
  return status;
}

World::ContactResidual World::contact_residual() const {
  std::span<const BodyState> states = impl_->bodies.states;
  std::vector<BodyState> laid_out;
  if (!impl_->state_slot.empty()) {
    laid_out.resize(states.size());
    for (std::size_t i = 0; i < states.size(); ++i) laid_out[impl_->state_slot[i]] = states[i];
    states = laid_out;
  }
  const detail::CheckSums::Relative residual =
      detail::GaussSeidelSolver::natural_residual(impl_->contacts.constraints(), states,
                                                  impl_->settings.friction)
          .relative();
  return {residual.quad, residual.maximum};
}

Status World::set_solver_tolerance(double tolerance) {
  WorldSettings changed = impl_->settings;
  changed.solver.tolerance = tolerance;
  Status status = validate(changed);
  if (status.ok()) {
    impl_->settings.solver.tolerance = tolerance;
    impl_->solver.set_tolerance(tolerance);
  }
  return status;
}

const WorldSettings& World::settings() const {
  return impl_->settings;
}
int World::body_count() const {
  return impl_->bodies.count();
}
std::int64_t World::step_count() const {
  return impl_->step_count;
}
double World::time() const {
  return static_cast<double>(impl_->step_count) * impl_->settings.time_step;
}

Vec2 World::position(BodyId body) const {
  return impl_->bodies.position[body.index];
}
Vec2 World::velocity(BodyId body) const {
  const BodyState& s = impl_->bodies.states[body.index];
  return {s.vx, s.vy};
}
double World::angle(BodyId body) const {
  return impl_->bodies.angle[body.index];
}
double World::angular_velocity(BodyId body) const {
  return impl_->bodies.states[body.index].w;
}
double World::radius(BodyId body) const {
  return impl_->bodies.radius[body.index];
}
bool World::is_fixed(BodyId body) const {
  return impl_->bodies.fixed[body.index] != 0;
}

std::vector<ContactView> World::active_contacts() const {
  const BodySet& bodies = impl_->bodies;
  const double inv_h = 1.0 / impl_->settings.time_step;
  std::vector<ContactView> views;
  const auto keys = impl_->contacts.keys();
  const auto gaps = impl_->contacts.gaps();
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const detail::ContactConstraint& c = impl_->contacts.constraint_of(k);
    if (!(c.rn > 0.0)) continue;
    ContactView view;
    view.a = BodyId{keys[k].a};
    view.b = keys[k].wall ? BodyId{} : BodyId{keys[k].other};
    view.wall = keys[k].wall ? WallId{keys[k].other} : WallId{};
    view.normal = Vec2(c.nx, c.ny);
    view.gap = gaps[k];
    const Vec2 point =
        detail::contact_point(bodies.predicted[keys[k].a], c.lever_a, gaps[k], view.normal);
    view.point = Vec2(impl_->wrap_x(point.x()), point.y());
    view.normal_force = c.rn * inv_h;
    view.tangential_force = c.rt * inv_h;
    views.push_back(view);
  }
  return views;
}

ContactSummary World::summarise_contacts() const {
  ContactSummary summary;
  const double friction = impl_->settings.friction;
  double sum = 0.0;
  for (const detail::ContactConstraint& c : impl_->contacts.constraints()) {
    if (!(c.rn > 0.0)) continue;
    ++summary.active;
    if (friction > 0.0) sum += std::min(1.0, std::abs(c.rt) / (friction * c.rn));
  }
  if (summary.active > 0) summary.mean_mobilisation = sum / summary.active;
  return summary;
}

double World::kinetic_energy() const {
  const BodySet& bodies = impl_->bodies;
  double energy = 0.0;
  for (int i = 0; i < bodies.count(); ++i) {
    if (bodies.fixed[i] != 0) continue;
    const BodyState& s = bodies.states[i];
    energy += 0.5 * (s.vx * s.vx + s.vy * s.vy) / bodies.inv_mass[i] +
              0.5 * s.w * s.w / bodies.inv_inertia[i];
  }
  return energy;
}

Snapshot World::snapshot(double theta_degrees) const {
  const BodySet& bodies = impl_->bodies;
  Snapshot snapshot;
  snapshot.step = impl_->step_count;
  snapshot.theta_degrees = theta_degrees;
  snapshot.width = impl_->settings.periodic_width;
  snapshot.friction = impl_->settings.friction;
  snapshot.grains.reserve(bodies.count());
  for (int i = 0; i < bodies.count(); ++i) {
    const BodyState& state = bodies.states[i];
    snapshot.grains.push_back({bodies.position[i], bodies.radius[i], bodies.fixed[i] != 0,
                               Vec2(state.vx, state.vy), state.w});
  }
  for (const ContactView& view : active_contacts()) {
    if (!view.b.valid()) continue;  // walls are not grains: the analysis sees grains only
    snapshot.contacts.push_back({view.a.index, view.b.index, view.point, view.normal,
                                 view.normal_force, view.tangential_force});
  }
  return snapshot;
}

std::uint64_t World::state_hash() const {
  // Over the exact bits of every position, angle and velocity.
  Fnv1a hash;
  const BodySet& bodies = impl_->bodies;
  for (int i = 0; i < bodies.count(); ++i) {
    hash.add(bodies.position[i].x());
    hash.add(bodies.position[i].y());
    hash.add(bodies.angle[i]);
    hash.add(bodies.states[i].vx);
    hash.add(bodies.states[i].vy);
    hash.add(bodies.states[i].w);
  }
  return hash.value();
}

}  // namespace nscd
