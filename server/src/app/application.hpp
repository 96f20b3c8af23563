// granular-server assembled: its configuration (flags and GRANULAR_* environment variables,
// SPEC section 6) and the Application that wires the RunStore, the WorkerPool and the HTTP
// layer. main() and the in-process tests both use it.
//
// The data folder (--data DIR) is laid out as storage/layout.hpp says.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/api_routes.hpp"
#include "app/retention.hpp"
#include "http/http_server.hpp"
#include "jobs/executor.hpp"
#include "jobs/slurm_executor.hpp"
#include "nscd/status.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0: a free port
  std::filesystem::path data_dir = "data";
  std::filesystem::path web_dir = "web";
  /// Experiment threads. Range [0, 256]; 0 accepts runs without running them (maintenance).
  int workers = 1;
  /// Threads that step one run together. Range [1, 64]; 0: the cores shared by the workers,
  /// max(1, cores / workers). Speed only: a run gives the same bits on any number.
  int threads_per_run = 0;
  /// Queued runs beyond which POST /runs answers 429. Range [1, 1000000].
  int queue_limit = 64;
  /// --max-disk: bytes of the data folder past which the POSTs that add runs or beds are
  /// refused with 507; 0: no limit. A run accepted below it always completes.
  std::uintmax_t max_disk_bytes = 0;
  /// --retain: the finished runs outside studies to delete (at start, after each run that
  /// ends, hourly); inactive: keep everything.
  RetentionPolicy retain;
  /// Bearer token of the mutating endpoints; empty: none.
  std::string token;
  /// With a token: the GETs of runs need it too (not /healthz, /params nor the page).
  bool private_reads = false;
  std::size_t max_body_bytes = std::size_t{64} * 1024;
  /// httplib serves a kept-alive connection on one thread until it closes: fewer threads than
  /// clients and the others wait in its queue (p99 of seconds under 32 connections with 8).
  int http_threads = 48;
  std::chrono::milliseconds progress_interval{1000};
  /// Wall time between two checkpoints of a run's tilt (--checkpoint-interval).
  std::chrono::milliseconds checkpoint_interval{60000};
  /// "pool" (the worker threads) or "slurm" (SlurmExecutor, with the options below; its
  /// data_dir, log and cpus_per_run are the server's).
  std::string executor = "pool";
  jobs::SlurmOptions slurm;
  std::function<void(const std::string&)> log;
};

/// The result of reading the command line: a configuration, or a request for --help.
struct CommandLine {
  ServerConfig config;
  bool help = false;
};

/// The usage text of --help.
const char* server_usage();

/// Reads flags (`--port 8080` or `--port=8080`) over the environment (GRANULAR_HOST,
/// GRANULAR_PORT, GRANULAR_DATA, GRANULAR_WEB, GRANULAR_WORKERS, GRANULAR_QUEUE_LIMIT,
/// GRANULAR_TOKEN); a flag wins over its variable. `getenv` is injectable for tests.
Result<CommandLine> parse_command_line(
    const std::vector<std::string>& args,
    const std::function<std::optional<std::string>(const std::string&)>& getenv);

class Application {
 public:
  explicit Application(ServerConfig config);
  ~Application();
  Application(const Application&) = delete;
  Application& operator=(const Application&) = delete;

  /// Opens the store, puts interrupted runs back in the queue, starts the workers, binds the
  /// port and serves; returns once connections are accepted.
  Status start();
  /// The bound port (after start()).
  int port() const;
  /// Stops accepting, stops the workers (their runs go back to queued) and the HTTP server.
  /// Returns false if a worker did not stop within `grace` (see WorkerPool::stop).
  bool stop(std::chrono::milliseconds grace = std::chrono::seconds(5));

  const std::vector<http::RouteInfo>& routes() const;
  const ServerConfig& config() const { return config_; }

 private:
  void log(const std::string& line) const;
  /// Deletes what --retain lets go, and logs it.
  void apply_retention();

  ServerConfig config_;
  std::unique_ptr<storage::RunStore> store_;
  std::unique_ptr<jobs::Executor> executor_;
  ApiContext context_;
  std::unique_ptr<http::HttpServer> http_;
  std::thread http_thread_;
  /// Applies --retain every hour, until stop().
  std::thread retention_thread_;
  std::mutex retention_mutex_;
  std::condition_variable retention_wake_;
  bool stopping_ = false;
  bool stopped_ = false;
};

}  // namespace nscd::app
