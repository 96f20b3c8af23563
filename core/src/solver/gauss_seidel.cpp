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
  const double mean_impulse = std::sqrt(sums.impulse_squared / sums.loaded);
  report.residual = std::sqrt(sums.change_squared / sums.loaded) / mean_impulse;
  const double max_residual = std::sqrt(sums.max_change_squared) / mean_impulse;
  return report.residual < settings.tolerance && max_residual < max_bound;
}

}  // namespace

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

  // Sweeps from mine.sweeps on, up to `last`, as member `member` of `members`; returns true
  // when the solve is over (converged, or at max_sweeps).
  auto sweep_as = [&](int member, int members, SolveReport& mine, int last) {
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
  const int single_part =
      shared ? std::min(kSweepsBeforeTheTeam, settings_.max_sweeps) : settings_.max_sweeps;
  const bool over = sweep_as(0, 1, report, single_part);
  if (!over && shared) {
    const SolveReport so_far = report;
    team_->run([&](int member) {
      SolveReport mine = so_far;
      sweep_as(member, team_->size(), mine, settings_.max_sweeps);
      if (member == 0) report = mine;
    });
  }
  if (vector) unpack_groups(contacts, layout);
  return report;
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
