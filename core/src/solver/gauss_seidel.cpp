#include "solver/gauss_seidel.hpp"

#include <algorithm>
#include <cmath>

namespace nscd::detail {
namespace {

struct CheckSums {
  double change_squared = 0.0;  // sum |W dr|^2
  double max_change_squared = 0.0;
  double impulse_squared = 0.0;  // sum |W r|^2
  int loaded = 0;                // contacts with r != 0
};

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

  // Write back; a and b are distinct except for two wall contacts sharing the identity state,
  // whose inverse masses are zero so neither write changes it.
  states[c.a] = a;
  states[c.b] = b;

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

template <bool kCheck>
CheckSums sweep(std::span<ContactConstraint> contacts, std::span<BodyState> states,
                std::span<const std::int32_t> order, bool backward, double friction) {
  CheckSums sums;
  if (order.empty() && !backward) {
    for (ContactConstraint& c : contacts) solve_one<kCheck>(c, states, friction, sums);
  } else if (order.empty()) {
    for (auto c = contacts.rbegin(); c != contacts.rend(); ++c) {
      solve_one<kCheck>(*c, states, friction, sums);
    }
  } else if (!backward) {
    for (const std::int32_t k : order) solve_one<kCheck>(contacts[k], states, friction, sums);
  } else {
    for (auto k = order.rbegin(); k != order.rend(); ++k) {
      solve_one<kCheck>(contacts[*k], states, friction, sums);
    }
  }
  return sums;
}

}  // namespace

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

void GaussSeidelSolver::sweep_once(std::span<ContactConstraint> contacts,
                                   std::span<BodyState> states, double friction) {
  sweep<false>(contacts, states, {}, false, friction);
}

SolveReport GaussSeidelSolver::solve(std::span<ContactConstraint> contacts,
                                     std::span<BodyState> states, double friction) {
  SolveReport report;
  if (contacts.empty()) {
    report.converged = true;
    return report;
  }

  order_.clear();
  if (settings_.order == SweepOrder::shuffled) {
    // Fisher–Yates with the project's own generator: the same permutation on every platform.
    order_.resize(contacts.size());
    for (std::size_t k = 0; k < order_.size(); ++k) order_[k] = static_cast<std::int32_t>(k);
    for (std::size_t k = order_.size() - 1; k > 0; --k) {
      const std::uint32_t j = random_.below(static_cast<std::uint32_t>(k + 1));
      std::swap(order_[k], order_[j]);
    }
  }

  const double tolerance = settings_.tolerance;
  const double max_bound = settings_.norm == ConvergenceNorm::quad_and_maximum
                               ? settings_.maximum_factor * tolerance
                               : HUGE_VAL;
  while (report.sweeps < settings_.max_sweeps) {
    ++report.sweeps;
    const bool check =
        report.sweeps % settings_.check_every == 0 || report.sweeps == settings_.max_sweeps;
    // Symmetric Gauss–Seidel: every other sweep runs backward, so that force information
    // crosses the packing as fast downward as upward whatever the list order is.
    const bool backward = settings_.symmetric && report.sweeps % 2 == 0;
    if (!check) {
      sweep<false>(contacts, states, order_, backward, friction);
      continue;
    }
    const CheckSums sums = sweep<true>(contacts, states, order_, backward, friction);
    if (sums.loaded == 0 || sums.impulse_squared <= 0.0) {
      // Nothing carries load: every contact is open and stays open under this sweep.
      report.residual = 0.0;
      if (sums.change_squared == 0.0) {
        report.converged = true;
        break;
      }
      continue;
    }
    const double mean_impulse = std::sqrt(sums.impulse_squared / sums.loaded);
    report.residual = std::sqrt(sums.change_squared / sums.loaded) / mean_impulse;
    const double max_residual = std::sqrt(sums.max_change_squared) / mean_impulse;
    if (report.residual < tolerance && max_residual < max_bound) {
      report.converged = true;
      break;
    }
  }
  return report;
}

}  // namespace nscd::detail
