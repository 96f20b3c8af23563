// Runs a program (sbatch, scontrol, scancel) with its output captured and a bound on its time:
// the Slurm executor's only way to the scheduler, so that a hung controller never hangs the
// server.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace nscd::jobs {

struct CommandResult {
  int exit_code = -1;  ///< the program's status; -1 when it could not start or was killed
  std::string out;
  std::string err;
  bool timed_out = false;
  std::string spawn_error;  ///< why it could not start (not found, no permission)

  bool ok() const { return exit_code == 0; }
  /// "exit 1: <stderr>" or the spawn error, for logs and a run's error.
  std::string describe() const;
};

/// Runs argv[0] (looked up in PATH) with the server's environment, no standard input, and
/// kills it after `timeout`.
CommandResult run_command(const std::vector<std::string>& argv, std::chrono::milliseconds timeout);

}  // namespace nscd::jobs
