#include "solver/gauss_seidel.hpp"

#include "solver/batch_sweep.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace nscd::detail {
namespace {

inline void apply(const ContactConstraint& c, BodyState& a, BodyState& b, double dn, double dt) {
  const double px = dn * c.nx - dt * c.ny;  // P = dn n + dt t, with t = (-n_y, n_x)
  const double py = dn * c.ny + dt * c.nx;
  a.vx -= c.inv_mass_a * px;
  a.vy -= c.inv_mass_a * py;
  a.w -= c.spin_a * dt;
  b.vx += c.inv_mass_b * px;
  b.vy += c.inv_mass_b * py;
  b.w -= c.spin_b * dt;
}

// One local Signorini–Coulomb solve; returns the impulse change through dn, dt.
template <bool kCheck>
inline void solve_one(ContactConstraint& c, std::span<BodyState> states, double friction,
                      CheckSums& sums) {
  // Load the two states into locals.
  BodyState a = states[c.a];
  BodyState b = states[c.b];

  // Local relative velocity with every current impulse, the own one included.
  const double dvx = b.vx - a.vx;
  const double dvy = b.vy - a.vy;
  const double un = dvx * c.nx + dvy * c.ny + c.bias;
  const double ut = -dvx * c.ny + dvy * c.nx - (c.lever_a * a.w + c.lever_b * b.w);

  // Stick trial on the accumulated impulse; it opens when the normal impulse would pull.
  double rn = c.rn - un * c.normal_mass;
  double rt = 0.0;
  if (rn > 0.0) {
    rt = c.rt - ut * c.tangent_mass;
    // Clamp the tangential impulse to the Coulomb cone: the slip branch.
    const double limit = friction * rn;
    rt = std::clamp(rt, -limit, limit);
  } else {
    rn = 0.0;
  }

  const double dn = rn - c.rn;
  const double dt = rt - c.rt;
  c.rn = rn;
  c.rt = rt;
  apply(c, a, b, dn, dt);

  // Write back. A body that does not move is not written: the wall contacts of every strip
  // share the identity state, and two threads must not write it at once.
  states[c.a] = a;
  if (c.inv_mass_b != 0.0) states[c.b] = b;

  if constexpr (kCheck) {
    const double change_n = dn / c.normal_mass;
    const double change_t = dt / c.tangent_mass;
    const double change = change_n * change_n + change_t * change_t;
    sums.change_squared += change;
    sums.max_change_squared = std::max(sums.max_change_squared, change);
    if (rn > 0.0) {
      const double wn = rn / c.normal_mass;
      const double wt = rt / c.tangent_mass;
      sums.impulse_squared += wn * wn + wt * wt;
      ++sums.loaded;
    }
  }
}

// Adds to `sums` in solve order.
template <bool kCheck>
void sweep_range(std::span<ContactConstraint> contacts, std::span<BodyState> states, bool backward,
                 double friction, CheckSums& sums) {
  if (!backward) {
    for (ContactConstraint& c : contacts) solve_one<kCheck>(c, states, friction, sums);
  } else {
    for (auto c = contacts.rbegin(); c != contacts.rend(); ++c) {
      solve_one<kCheck>(*c, states, friction, sums);
    }
  }
}

void sweep_range(std::span<ContactConstraint> contacts, std::span<BodyState> states, bool backward,
                 double friction, CheckSums* sums) {
  if (sums != nullptr) {
    sweep_range<true>(contacts, states, backward, friction, *sums);
  } else {
    CheckSums unused;
    sweep_range<false>(contacts, states, backward, friction, unused);
  }
}

template <bool kCheck>
CheckSums sweep_order(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                      std::span<const std::int32_t> order, bool backward, double friction) {
  CheckSums sums;
  if (!backward) {
    for (const std::int32_t k : order) solve_one<kCheck>(contacts[k], states, friction, sums);
  } else {
    for (auto k = order.rbegin(); k != order.rend(); ++k) {
      solve_one<kCheck>(contacts[*k], states, friction, sums);
    }
  }
  return sums;
}

CheckSums& operator+=(CheckSums& total, const CheckSums& part) {
  total.change_squared += part.change_squared;
  total.max_change_squared = std::max(total.max_change_squared, part.max_change_squared);
  total.impulse_squared += part.impulse_squared;
  total.loaded += part.loaded;
  return total;
}

// The convergence test on one check's sums: true when the solve may stop.
bool converged(const CheckSums& sums, const SolverSettings& settings, SolveReport& report) {
  if (sums.loaded == 0 || sums.impulse_squared <= 0.0) {
    // Nothing carries load: converged once every contact is open and stays open.
    report.residual = 0.0;
    return sums.change_squared == 0.0;
  }
  const double max_bound = settings.norm == ConvergenceNorm::quad_and_maximum
                               ? settings.maximum_factor * settings.tolerance
                               : HUGE_VAL;
  const CheckSums::Relative change = sums.relative();
  report.residual = change.quad;
  return change.quad < settings.tolerance && change.maximum < max_bound;
}

}  // namespace

CheckSums::Relative CheckSums::relative() const {
  if (loaded == 0 || impulse_squared <= 0.0) return {};
  const double mean_impulse = std::sqrt(impulse_squared / loaded);
  return {std::sqrt(change_squared / loaded) / mean_impulse,
          std::sqrt(max_change_squared) / mean_impulse};
}

GaussSeidelSolver::GaussSeidelSolver(const SolverSettings& settings, int threads)
    : settings_(settings), random_(settings.order_seed) {
  if (threads > 1) team_ = std::make_unique<WorkerTeam>(threads);
}

GaussSeidelSolver::GaussSeidelSolver(const GaussSeidelSolver& other)
    : settings_(other.settings_), random_(other.random_), order_(other.order_) {
  if (other.team_ != nullptr) team_ = std::make_unique<WorkerTeam>(other.team_->size());
}

GaussSeidelSolver::~GaussSeidelSolver() = default;

void GaussSeidelSolver::apply_impulses(std::span<const ContactConstraint> contacts,
                                       std::span<BodyState> states) {
  for (const ContactConstraint& c : contacts) {
    if (c.rn == 0.0 && c.rt == 0.0) continue;
    BodyState a = states[c.a];
    BodyState b = states[c.b];
    apply(c, a, b, c.rn, c.rt);
    states[c.a] = a;
    states[c.b] = b;
  }
}

CheckSums GaussSeidelSolver::natural_residual(std::span<const ContactConstraint> contacts,
                                              std::span<const BodyState> states, double friction) {
  CheckSums sums;
  for (const ContactConstraint& c : contacts) {
    // The local solve on copies: the contact's two states as states 0 and 1.
    ContactConstraint local = c;
    local.a = 0;
    local.b = 1;
    std::array<BodyState, 2> pair{states[c.a], states[c.b]};
    solve_one<true>(local, pair, friction, sums);
  }
  return sums;
}

void GaussSeidelSolver::sweep_once(std::span<ContactConstraint> contacts,
                                   std::span<BodyState> states, double friction) {
  sweep_range(contacts, states, false, friction, nullptr);
}

SolveReport GaussSeidelSolver::solve(std::span<ContactConstraint> contacts, ContactLayout layout,
                                     std::span<BodyState> states, double friction) {
  if (contacts.empty()) {
    SolveReport report;
    report.converged = true;
    return report;
  }
  if (settings_.order == SweepOrder::shuffled) return solve_shuffled(contacts, states, friction);
  return solve_in_groups(contacts, layout, states, friction);
}

// Symmetric Gauss–Seidel, in both solves: every other sweep runs backward, so that force
// information crosses the packing as fast downward as upward whatever the list order is.

SolveReport GaussSeidelSolver::solve_shuffled(std::span<ContactConstraint> contacts,
                                              std::span<BodyState> states, double friction) {
  // Fisher–Yates with the project's own generator: the same permutation on every platform.
  order_.resize(contacts.size());
  for (std::size_t k = 0; k < order_.size(); ++k) order_[k] = static_cast<std::int32_t>(k);
  for (std::size_t k = order_.size() - 1; k > 0; --k) {
    const std::uint32_t j = random_.below(static_cast<std::uint32_t>(k + 1));
    std::swap(order_[k], order_[j]);
  }
  SolveReport report;
  while (report.sweeps < settings_.max_sweeps) {
    ++report.sweeps;
    const bool check =
        report.sweeps % settings_.check_every == 0 || report.sweeps == settings_.max_sweeps;
    const bool backward = settings_.symmetric && report.sweeps % 2 == 0;
    if (!check) {
      sweep_order<false>(contacts, states, order_, backward, friction);
    } else if (converged(sweep_order<true>(contacts, states, order_, backward, friction), settings_,
                         report)) {
      report.converged = true;
      break;
    }
  }
  return report;
}

SolveReport GaussSeidelSolver::solve_in_groups(std::span<ContactConstraint> contacts,
                                               ContactLayout layout, std::span<BodyState> states,
                                               double friction) {
  const std::span<const std::int32_t> group_start = layout.group_start;
  const int group_count = static_cast<int>(group_start.size()) - 1;
  const int strip_count = group_count - 1;
  for (std::vector<CheckSums>& sums : group_sums_) sums.assign(group_count, CheckSums{});
  // A team is worth its two barriers per sweep only with strips to share and work enough.
  const bool shared =
      team_ != nullptr && strip_count > 1 &&
      contacts.size() >= static_cast<std::size_t>(settings_.min_contacts_per_thread) *
                             static_cast<std::size_t>(team_->size());
  const bool vector = settings_.vector_sweep && vector_sweep_available();
  const bool accelerated = settings_.method == SolverMethod::nonsmooth_cg;

  // Sweeps from mine.sweeps on, up to `last`, as member `member` of `members`; returns true
  // when the solve is over (converged, or at max_sweeps).
  auto sweep_as = [&](int member, int members, SolveReport& mine, double& previous_step, int last) {
    auto sync = [&] {
      if (members > 1) team_->barrier();
    };
    while (mine.sweeps < last) {
      ++mine.sweeps;
      const bool check =
          mine.sweeps % settings_.check_every == 0 || mine.sweeps == settings_.max_sweeps;
      const bool backward = settings_.symmetric && mine.sweeps % 2 == 0;
      std::vector<CheckSums>& sums = group_sums_[mine.sweeps % 2];
      // A group is its batches, then the rest; backward, the reverse of that.
      auto sweep_group = [&](int g) {
        sums[g] = CheckSums{};
        CheckSums* group_sums = check ? &sums[g] : nullptr;
        const auto all = contacts.subspan(group_start[g], group_start[g + 1] - group_start[g]);
        if (!vector) {
          sweep_range(all, states, backward, friction, group_sums);
          return;
        }
        const auto batched_count = static_cast<std::size_t>(layout.batched_end[g] - group_start[g]);
        const auto batches = std::span(batches_).subspan(
            batch_start_[g], batched_count / static_cast<std::size_t>(kBatchLanes));
        const auto rest = all.subspan(batched_count);
        if (!backward) {
          sweep_batches(batches, states, false, friction, group_sums);
          sweep_range(rest, states, false, friction, group_sums);
        } else {
          sweep_range(rest, states, true, friction, group_sums);
          sweep_batches(batches, states, true, friction, group_sums);
        }
      };
      auto strips = [&] {
        for (int g = member; g < strip_count; g += members) sweep_group(g);
      };
      auto between_strips = [&] {
        if (member == 0) sweep_group(strip_count);
      };
      // Backward, the reverse of the forward order: the contacts between strips come first.
      if (!backward) {
        strips();
        sync();
        between_strips();
      } else {
        between_strips();
        sync();
        strips();
      }
      sync();
      // Every member reads the same sums in the same order and takes the same decision.
      if (check) {
        CheckSums total;
        for (const CheckSums& part : sums) total += part;
        if (converged(total, settings_, mine)) {
          mine.converged = true;
          return true;
        }
      }
      // A conjugate gradient step after each check that did not stop the solve, on the change
      // of the last check_every sweeps: a quiet step ends at its first check without the cost,
      // and the step's passes, which cost most of a sweep, come once per check.
      if (accelerated && check && mine.sweeps < settings_.max_sweeps) {
        if (mine.sweeps == settings_.check_every) {
          if (member == 0) start_acceleration(contacts, layout, states, vector);
          sync();
        }
        accelerate(contacts, layout, states, vector, member, members, previous_step, sync);
        sync();
      }
    }
    return mine.sweeps >= settings_.max_sweeps;
  };

  // The batches packed from the first sweep: packing and unpacking them costs about half a
  // scalar sweep (BM_PackBatches), which the vector update repays within the first two, and
  // even a quiet step takes five (measured on the quiet tilt of the paper-size bed: 12 % less
  // time than with five scalar sweeps first). On the calling thread alone for the first
  // sweeps: waking the team costs more than it saves in a short solve. The paths give the same
  // bits, so neither choice shows in the result.
  constexpr int kSweepsBeforeTheTeam = 16;
  if (vector) pack_groups(contacts, layout);
  SolveReport report;
  double previous_step = 0.0;
  const int single_part =
      shared ? std::min(kSweepsBeforeTheTeam, settings_.max_sweeps) : settings_.max_sweeps;
  const bool over = sweep_as(0, 1, report, previous_step, single_part);
  if (!over && shared) {
    const SolveReport so_far = report;
    const double step_so_far = previous_step;
    team_->run([&](int member) {
      SolveReport mine = so_far;
      double my_previous_step = step_so_far;
      sweep_as(member, team_->size(), mine, my_previous_step, settings_.max_sweeps);
      if (member == 0) report = mine;
    });
  }
  if (vector) unpack_groups(contacts, layout);
  return report;
}

template <typename Visit>
void GaussSeidelSolver::visit_impulses(std::span<ContactConstraint> contacts, ContactLayout layout,
                                       int group, bool vector, Visit visit) {
  const std::int32_t begin = layout.group_start[group];
  std::int32_t k = begin;
  if (vector) {
    for (; k < layout.batched_end[group]; ++k) {
      const auto offset = static_cast<std::size_t>(k - begin);
      ConstraintBatch& batch = batches_[batch_start_[group] + offset / kBatchLanes];
      const std::size_t lane = offset % kBatchLanes;
      visit(batch.rn[lane], batch.rt[lane], batch.normal_mass[lane], batch.tangent_mass[lane],
            static_cast<std::size_t>(k));
    }
  }
  for (; k < layout.group_start[group + 1]; ++k) {
    ContactConstraint& c = contacts[k];
    visit(c.rn, c.rt, c.normal_mass, c.tangent_mass, static_cast<std::size_t>(k));
  }
}

void GaussSeidelSolver::start_acceleration(std::span<ContactConstraint> contacts,
                                           ContactLayout layout, std::span<const BodyState> states,
                                           bool vector) {
  const auto group_count = layout.group_start.size() - 1;
  previous_impulses_.resize(2 * contacts.size());
  direction_impulses_.assign(2 * contacts.size(), 0.0);
  for (std::size_t g = 0; g < group_count; ++g) {
    visit_impulses(contacts, layout, static_cast<int>(g), vector,
                   [&](double rn, double rt, double, double, std::size_t k) {
                     previous_impulses_[2 * k] = rn;
                     previous_impulses_[2 * k + 1] = rt;
                   });
  }
  previous_states_.assign(states.begin(), states.end());
  direction_states_.assign(states.size(), BodyState{0.0, 0.0, 0.0, 0.0});
  group_step_squared_.assign(group_count, 0.0);
}

template <typename Sync>
void GaussSeidelSolver::accelerate(std::span<ContactConstraint> contacts, ContactLayout layout,
                                   std::span<BodyState> states, bool vector, int member,
                                   int members, double& previous_step, Sync sync) {
  const int strip_count = static_cast<int>(layout.group_start.size()) - 2;
  auto for_my_groups = [&](auto&& work) {
    for (int g = member; g < strip_count; g += members) work(g);
    if (member == 0) work(strip_count);
  };
  // The step |W (r - r_previous)|^2 since the last acceleration step (check_every sweeps; the
  // check's sums hold only the last sweep's change), group by group, added in group order
  // below so that every member, and every thread count, finds the same beta.
  for_my_groups([&](int g) {
    double squared = 0.0;
    visit_impulses(
        contacts, layout, g, vector,
        [&](double rn, double rt, double normal_mass, double tangent_mass, std::size_t k) {
          const double change_n = (rn - previous_impulses_[2 * k]) / normal_mass;
          const double change_t = (rt - previous_impulses_[2 * k + 1]) / tangent_mass;
          squared += change_n * change_n + change_t * change_t;
        });
    group_step_squared_[static_cast<std::size_t>(g)] = squared;
  });
  sync();
  double step = 0.0;
  for (const double part : group_step_squared_) step += part;
  // Fletcher–Reeves; a step longer than the last restarts the direction (the sweeps changed
  // stick, slip or contact somewhere, and the old direction no longer points down).
  const double beta = previous_step > 0.0 ? step / previous_step : 0.0;
  previous_step = step;
  const bool restart = beta > 1.0;
  for_my_groups([&](int g) {
    visit_impulses(contacts, layout, g, vector,
                   [&](double& rn, double& rt, double, double, std::size_t k) {
                     double* previous = &previous_impulses_[2 * k];
                     double* direction = &direction_impulses_[2 * k];
                     const double step_n = rn - previous[0];
                     const double step_t = rt - previous[1];
                     if (restart) {
                       direction[0] = direction[1] = 0.0;
                     } else {
                       rn += beta * direction[0];
                       rt += beta * direction[1];
                       direction[0] = beta * direction[0] + step_n;
                       direction[1] = beta * direction[1] + step_t;
                     }
                     previous[0] = rn;
                     previous[1] = rt;
                   });
  });
  // The bodies' velocities follow the impulses (v is linear in r): the same update on them,
  // each member on its share of the states.
  const std::size_t count = states.size();
  const std::size_t first = count * static_cast<std::size_t>(member) / members;
  const std::size_t last = count * static_cast<std::size_t>(member + 1) / members;
  for (std::size_t i = first; i < last; ++i) {
    BodyState& v = states[i];
    BodyState& previous = previous_states_[i];
    BodyState& direction = direction_states_[i];
    const BodyState step_v{v.vx - previous.vx, v.vy - previous.vy, v.w - previous.w, 0.0};
    if (restart) {
      direction = BodyState{0.0, 0.0, 0.0, 0.0};
    } else {
      v.vx += beta * direction.vx;
      v.vy += beta * direction.vy;
      v.w += beta * direction.w;
      direction.vx = beta * direction.vx + step_v.vx;
      direction.vy = beta * direction.vy + step_v.vy;
      direction.w = beta * direction.w + step_v.w;
    }
    previous = v;
  }
}

void GaussSeidelSolver::pack_groups(std::span<const ContactConstraint> contacts,
                                    ContactLayout layout) {
  const std::size_t group_count = layout.batched_end.size();
  batch_start_.resize(group_count);
  std::size_t batch_count = 0;
  for (std::size_t g = 0; g < group_count; ++g) {
    batch_start_[g] = batch_count;
    batch_count += static_cast<std::size_t>(layout.batched_end[g] - layout.group_start[g]) /
                   static_cast<std::size_t>(kBatchLanes);
  }
  batches_.resize(batch_count);
  for (std::size_t g = 0; g < group_count; ++g) {
    const auto begin = static_cast<std::size_t>(layout.group_start[g]);
    pack_batches(contacts.subspan(begin, static_cast<std::size_t>(layout.batched_end[g]) - begin),
                 std::span(batches_).subspan(batch_start_[g]));
  }
}

void GaussSeidelSolver::unpack_groups(std::span<ContactConstraint> contacts,
                                      ContactLayout layout) const {
  for (std::size_t g = 0; g < batch_start_.size(); ++g) {
    const auto begin = static_cast<std::size_t>(layout.group_start[g]);
    unpack_impulses(
        std::span(batches_).subspan(batch_start_[g]),
        contacts.subspan(begin, static_cast<std::size_t>(layout.batched_end[g]) - begin));
  }
}

}  // namespace nscd::detail
