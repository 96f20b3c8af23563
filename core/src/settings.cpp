#include "nscd/settings.hpp"

#include <cmath>
#include <string>

#include "range_check.hpp"

namespace nscd {
using detail::check_range;

Status validate(const WorldSettings& settings) {
  Status status;
  check_range(status, "time_step", settings.time_step, 0.0, 1.0, true);
  check_range(status, "theta", settings.theta, 0.5, 1.0, false);
  if (!settings.gravity.allFinite() || settings.gravity.norm() > 1e3) {
    status.add("gravity", "must be a finite vector of norm at most 1000 g");
  }
  if (!std::isfinite(settings.periodic_width) || settings.periodic_width < 0.0 ||
      settings.periodic_width > 1e6) {
    status.add("periodic_width", "must be 0 (not periodic) or a finite width in (0, 1e6] D");
  }
  check_range(status, "alert_distance", settings.alert_distance, 0.0, 1.0, true);
  check_range(status, "rebuild_every", settings.rebuild_every, 1, 10000);
  check_range(status, "friction", settings.friction, 0.0, 10.0, false);

  const SolverSettings& solver = settings.solver;
  check_range(status, "solver.tolerance", solver.tolerance, 0.0, 0.1, true);
  check_range(status, "solver.maximum_factor", solver.maximum_factor, 1.0, 1e3, false);
  check_range(status, "solver.max_sweeps", solver.max_sweeps, 1, 1000000);
  check_range(status, "solver.check_every", solver.check_every, 1, std::max(1, solver.max_sweeps));
  check_range(status, "solver.strip_width", solver.strip_width, 1.0, 1e6, false);
  check_range(status, "solver.min_contacts_per_thread", solver.min_contacts_per_thread, 0,
              1000000000);
  if (solver.method == SolverMethod::nonsmooth_cg && solver.order == SweepOrder::shuffled) {
    status.add("solver.method", "nonsmooth_cg accelerates the ordered sweep only");
  }
  check_range(status, "threads", settings.threads, 1, 64);
  return status;
}

}  // namespace nscd
