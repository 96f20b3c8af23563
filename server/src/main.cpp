// granular-server: the long-running service (SPEC section 6). Everything but the process's
// signals and its exit code lives in app/application.*.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "app/application.hpp"
#include "app/maintenance.hpp"

namespace {

// One line per event on stderr, with a UTC time stamp; lines of several threads never mix.
void log_line(const std::string& line) {
  static std::mutex mutex;
  const std::string stamp = nscd::storage::format_rfc3339(nscd::storage::now_ms());
  std::lock_guard lock(mutex);
  std::fprintf(stderr, "%s %s\n", stamp.c_str(), line.c_str());
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  const auto getenv = [](const std::string& name) -> std::optional<std::string> {
    const char* value = std::getenv(name.c_str());
    if (!value) return std::nullopt;
    return std::string(value);
  };
  if (const std::optional<int> code = nscd::app::run_maintenance_command(args, getenv)) {
    return *code;
  }
  nscd::Result<nscd::app::CommandLine> line = nscd::app::parse_command_line(args, getenv);
  if (!line.ok()) {
    std::fprintf(stderr, "granular-server: %s\n%s", line.status().to_string().c_str(),
                 nscd::app::server_usage());
    return 2;
  }
  if (line.value().help) {
    std::fputs(nscd::app::server_usage(), stdout);
    return 0;
  }

  // SIGTERM and SIGINT are taken synchronously by this thread (sigwait below); every thread
  // started from here inherits the mask, so none of them is interrupted by them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  nscd::app::ServerConfig config = line.value().config;
  config.log = log_line;
  nscd::app::Application app(config);
  const nscd::Status started = app.start();
  if (!started.ok()) {
    log_line("granular-server: " + started.to_string());
    app.stop();
    return 1;
  }
  std::printf("listening on http://%s:%d\n", config.host.c_str(), app.port());
  std::fflush(stdout);
  const std::string executor = config.executor == "slurm"
                                   ? std::string("runs as Slurm jobs")
                                   : std::to_string(config.workers) + " worker(s)";
  log_line("data in " + config.data_dir.string() + ", " + executor + ", queue limit " +
           std::to_string(config.queue_limit) +
           (config.token.empty() ? ", no token" : ", token required for POST and DELETE"));

  int received = 0;
  sigwait(&signals, &received);
  log_line(std::string("received ") + (received == SIGTERM ? "SIGTERM" : "SIGINT") + "; stopping");
  if (!app.stop(std::chrono::seconds(4))) {
    // A worker is still inside one long step; its run is queued again already, and the
    // database is consistent at any instant: leave without waiting for it.
    log_line("stopped (a worker was still busy; its run will restart)");
    std::fflush(stdout);
    std::_Exit(0);
  }
  log_line("stopped");
  return 0;
}
