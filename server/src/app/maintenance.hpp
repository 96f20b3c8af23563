// The commands of granular-server beside serving: `retain`, `backup` and `restore` (their usage
// is in server_usage()). They work on a data folder, with or without its server running.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace nscd::app {

/// Runs the maintenance command `args` starts with and returns its exit code (0 done, 1
/// failed, 2 bad usage); nullopt when `args` names none (the server's own flags). Messages go
/// to standard error, listings to standard output.
std::optional<int> run_maintenance_command(
    const std::vector<std::string>& args,
    const std::function<std::optional<std::string>(const std::string&)>& getenv);

}  // namespace nscd::app
