#include "app/application.hpp"

#include <algorithm>
#include <charconv>
#include <system_error>
#include <thread>
#include <utility>

#include "app/auth.hpp"
#include "app/study_routes.hpp"
#include "jobs/slurm_executor.hpp"
#include "jobs/worker_pool.hpp"
#include "storage/layout.hpp"
#include "storage/partial_files.hpp"
#include "storage/uploaded_beds.hpp"

namespace nscd::app {
namespace {

constexpr const char* kUsage =
    "usage: granular-server [--host H] [--port P] [--data DIR] [--web DIR] [--workers N]\n"
    "                       [--threads-per-run N] [--checkpoint-interval S]\n"
    "                       [--queue-limit N] [--max-disk BYTES] [--retain 30d|N]\n"
    "                       [--token T]\n"
    "                       [--reads open|token]\n"
    "                       [--executor pool|slurm] [--slurm-partition P] [--slurm-account A]\n"
    "                       [--slurm-time T] [--slurm-mem M] [--slurm-program FILE]\n"
    "       granular-server retain --retain 30d|N [--data DIR] [--dry-run]\n"
    "       granular-server backup DIR [--data DIR]\n"
    "       granular-server restore BACKUP DIR\n"
    "       granular-server --help\n"
    "\n"
    "Serves the REST API of granular-texture (POST /runs, GET /runs/{id}/texture, ...) and\n"
    "the static web page, and runs the queued tilt experiments on worker threads. Prints\n"
    "'listening on http://HOST:PORT' once it accepts connections. SIGTERM or SIGINT stop it;\n"
    "runs in progress write a checkpoint, are queued again and resume at the next start.\n"
    "\n"
    "Each flag can also be set by an environment variable (the flag wins):\n"
    "  --host H          GRANULAR_HOST         address to bind (default 127.0.0.1)\n"
    "  --port P          GRANULAR_PORT         TCP port (default 8080; 0: a free port)\n"
    "  --data DIR        GRANULAR_DATA         runs.sqlite3, runs/<id>.h5, beds/ (default ./data)\n"
    "  --web DIR         GRANULAR_WEB          the static page (default ./web)\n"
    "  --workers N       GRANULAR_WORKERS      runs at a time (default 1; 0: run none)\n"
    "  --threads-per-run N  GRANULAR_THREADS_PER_RUN  threads stepping one run, 1 to 64\n"
    "                                          (default: the cores over the workers); the\n"
    "                                          results are the same bits on any number\n"
    "  --checkpoint-interval S  GRANULAR_CHECKPOINT_INTERVAL  seconds of wall time between\n"
    "                                          two checkpoints of a run's tilt, 1 to 86400\n"
    "                                          (default 60): a crash loses at most that much\n"
    "  --queue-limit N   GRANULAR_QUEUE_LIMIT  queued runs before POST /runs answers 429\n"
    "                                          (default 64)\n"
    "  --max-disk B      GRANULAR_MAX_DISK     bytes the data folder may hold (a number, or\n"
    "                                          with K, M, G or T: powers of 1024); a POST\n"
    "                                          that would pass it is a 507. Default: none\n"
    "  --retain R        GRANULAR_RETAIN       delete the finished runs that no study holds\n"
    "                                          once older than R days (\"30d\") or beyond the\n"
    "                                          R newest (\"100\"); at start, after each run\n"
    "                                          and hourly. `retain --dry-run` lists them.\n"
    "                                          Default: keep every run\n"
    "  --token T         GRANULAR_TOKEN        if set, POST and DELETE need\n"
    "                                          'Authorization: Bearer T' (prefer the\n"
    "                                          variable: a flag shows in the process list)\n"
    "  --reads R         GRANULAR_READS        'open' (default) or 'token': the GETs of\n"
    "                                          runs need the token too\n"
    "  --executor E      GRANULAR_EXECUTOR     'pool' (default): the runs on the server's\n"
    "                                          worker threads; 'slurm': each run a Slurm batch\n"
    "                                          job (sbatch) running `granular run` on the data\n"
    "                                          folder, which the compute nodes must share\n"
    "                                          (docs/studies.md); --workers is then unused\n"
    "  --slurm-partition P  GRANULAR_SLURM_PARTITION  sbatch --partition (default: Slurm's)\n"
    "  --slurm-account A    GRANULAR_SLURM_ACCOUNT    sbatch --account\n"
    "  --slurm-time T       GRANULAR_SLURM_TIME       sbatch --time per run (\"2:00:00\")\n"
    "  --slurm-mem M        GRANULAR_SLURM_MEM        sbatch --mem per run (\"2G\")\n"
    "  --slurm-program F    GRANULAR_SLURM_PROGRAM    the granular program the jobs run, as\n"
    "                                          the nodes see it (default: the one beside\n"
    "                                          this server); its cores: --threads-per-run\n"
    "  --slurm-poll-ms N    GRANULAR_SLURM_POLL_MS    how often the jobs are looked at\n"
    "                                          (default 2000)\n";

struct Flag {
  const char* name;  // without the leading "--"
  const char* env;
};
constexpr Flag kFlags[] = {
    {"host", "GRANULAR_HOST"},
    {"port", "GRANULAR_PORT"},
    {"data", "GRANULAR_DATA"},
    {"web", "GRANULAR_WEB"},
    {"workers", "GRANULAR_WORKERS"},
    {"queue-limit", "GRANULAR_QUEUE_LIMIT"},
    {"max-disk", "GRANULAR_MAX_DISK"},
    {"retain", "GRANULAR_RETAIN"},
    {"token", "GRANULAR_TOKEN"},
    {"reads", "GRANULAR_READS"},
    {"threads-per-run", "GRANULAR_THREADS_PER_RUN"},
    {"checkpoint-interval", "GRANULAR_CHECKPOINT_INTERVAL"},
    {"executor", "GRANULAR_EXECUTOR"},
    {"slurm-partition", "GRANULAR_SLURM_PARTITION"},
    {"slurm-account", "GRANULAR_SLURM_ACCOUNT"},
    {"slurm-time", "GRANULAR_SLURM_TIME"},
    {"slurm-mem", "GRANULAR_SLURM_MEM"},
    {"slurm-program", "GRANULAR_SLURM_PROGRAM"},
    {"slurm-poll-ms", "GRANULAR_SLURM_POLL_MS"},
};

// "5000000", "512M", "2G": bytes, the suffixes in powers of 1024. nullopt when malformed, 0 or
// beyond 2^63.
std::optional<std::uintmax_t> parse_bytes(const std::string& text) {
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end == text.data()) return std::nullopt;
  const std::string_view suffix(end, static_cast<std::size_t>(text.data() + text.size() - end));
  int shift = 0;
  if (suffix == "K" || suffix == "k") {
    shift = 10;
  } else if (suffix == "M") {
    shift = 20;
  } else if (suffix == "G") {
    shift = 30;
  } else if (suffix == "T") {
    shift = 40;
  } else if (!suffix.empty()) {
    return std::nullopt;
  }
  if (value == 0 || value > (std::uint64_t{1} << (63 - shift))) return std::nullopt;
  return value << shift;
}

std::optional<int> parse_int(const std::string& text) {
  int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

Status apply(ServerConfig& config, const std::string& name, const std::string& value) {
  auto integer = [&](int& target, int low, int high) {
    const auto parsed = parse_int(value);
    if (!parsed || *parsed < low || *parsed > high) {
      return Status::failure("--" + name, "must be an integer in [" + std::to_string(low) + ", " +
                                              std::to_string(high) + "], not '" + value + "'");
    }
    target = *parsed;
    return Status();
  };
  if (name == "host") {
    if (value.empty()) return Status::failure("--host", "must not be empty");
    config.host = value;
  } else if (name == "port") {
    return integer(config.port, 0, 65535);
  } else if (name == "data") {
    if (value.empty()) return Status::failure("--data", "must not be empty");
    config.data_dir = value;
  } else if (name == "web") {
    config.web_dir = value;
  } else if (name == "workers") {
    return integer(config.workers, 0, 256);
  } else if (name == "threads-per-run") {
    return integer(config.threads_per_run, 1, 64);
  } else if (name == "checkpoint-interval") {
    int seconds = 0;
    Status parsed = integer(seconds, 1, 86400);
    config.checkpoint_interval = std::chrono::seconds(seconds);
    return parsed;
  } else if (name == "queue-limit") {
    return integer(config.queue_limit, 1, 1000000);
  } else if (name == "max-disk") {
    const auto bytes = parse_bytes(value);
    if (!bytes) {
      return Status::failure("--max-disk",
                             "must be a positive number of bytes, optionally "
                             "with K, M, G or T (\"500G\"), not '" +
                                 value + "'");
    }
    config.max_disk_bytes = *bytes;
  } else if (name == "retain") {
    Result<RetentionPolicy> policy = parse_retention(value, "--retain");
    if (!policy.ok()) return policy.status();
    config.retain = policy.value();
  } else if (name == "token") {
    config.token = value;
  } else if (name == "reads") {
    if (value != "open" && value != "token") {
      return Status::failure("--reads", "must be 'open' or 'token', not '" + value + "'");
    }
    config.private_reads = value == "token";
  } else if (name == "executor") {
    if (value != "pool" && value != "slurm") {
      return Status::failure("--executor", "must be 'pool' or 'slurm', not '" + value + "'");
    }
    config.executor = value;
  } else if (name == "slurm-partition") {
    config.slurm.partition = value;
  } else if (name == "slurm-account") {
    config.slurm.account = value;
  } else if (name == "slurm-time") {
    config.slurm.time_limit = value;
  } else if (name == "slurm-mem") {
    config.slurm.memory = value;
  } else if (name == "slurm-program") {
    if (value.empty()) return Status::failure("--slurm-program", "must not be empty");
    config.slurm.granular_program = value;
  } else if (name == "slurm-poll-ms") {
    int ms = 0;
    Status parsed = integer(ms, 50, 600000);
    config.slurm.poll_interval = std::chrono::milliseconds(ms);
    return parsed;
  }
  return Status();
}

// The cores of the machine shared by the workers: each run gets its share, at least one.
int shared_cores(int workers) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::clamp(cores / std::max(1, workers), 1, 64);
}

}  // namespace

const char* server_usage() {
  return kUsage;
}

Result<CommandLine> parse_command_line(
    const std::vector<std::string>& args,
    const std::function<std::optional<std::string>(const std::string&)>& getenv) {
  CommandLine line;
  Status status;
  for (const Flag& flag : kFlags) {
    if (const auto value = getenv(flag.env)) {
      Status applied = apply(line.config, flag.name, *value);
      for (const FieldError& error : applied.errors()) {
        status.add(std::string(flag.env), error.message);
      }
    }
  }
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      line.help = true;
      return line;
    }
    bool known = false;
    for (const Flag& flag : kFlags) {
      const std::string name = std::string("--") + flag.name;
      if (arg == name) {
        known = true;
        if (i + 1 >= args.size()) {
          status.add(name, "needs a value");
        } else {
          status.merge(apply(line.config, flag.name, args[++i]));
        }
      } else if (arg.rfind(name + "=", 0) == 0) {
        known = true;
        status.merge(apply(line.config, flag.name, arg.substr(name.size() + 1)));
      }
      if (known) break;
    }
    if (!known) status.add(arg, "unknown argument");
  }
  if (line.config.private_reads && line.config.token.empty()) {
    status.add("--reads", "'token' needs a token (--token or GRANULAR_TOKEN)");
  }
  if (!status.ok()) return status;
  return line;
}

Application::Application(ServerConfig config) : config_(std::move(config)) {
  http::HttpOptions options;
  options.host = config_.host;
  options.port = config_.port;
  options.max_body_bytes = config_.max_body_bytes;
  options.static_dir = config_.web_dir;
  options.threads = config_.http_threads;
  options.log = config_.log;
  options.observe = [metrics = context_.metrics](const http::RequestRecord& request) {
    metrics->observe_request(request.method, request.route, request.status, request.seconds);
  };
  // context_ is a member of this Application, which outlives its HTTP server.
  options.guard = [this](const http::Request& request, const http::RouteInfo& route) {
    return guard_writes(context_, request, route);
  };
  http_ = std::make_unique<http::HttpServer>(std::move(options));

  context_.data_dir = config_.data_dir;
  context_.runs_dir = config_.data_dir / "runs";
  context_.uploaded_beds_dir = storage::uploaded_beds_dir(config_.data_dir / "beds");
  context_.token = config_.token;
  context_.private_reads = config_.private_reads;
  context_.queue_limit = config_.queue_limit;
  context_.max_disk_bytes = config_.max_disk_bytes;
  context_.workers = config_.workers;
  register_api_routes(*http_, context_);
}

Application::~Application() {
  stop(std::chrono::hours(24));
}

void Application::log(const std::string& line) const {
  if (config_.log) config_.log(line);
}

const std::vector<http::RouteInfo>& Application::routes() const {
  return http_->routes();
}

int Application::port() const {
  return http_->port();
}

Status Application::start() {
  std::error_code error;
  std::filesystem::create_directories(config_.data_dir / "runs", error);
  if (error) {
    return Status::failure(
        "--data", "cannot create " + (config_.data_dir / "runs").string() + ": " + error.message());
  }
  // Uploads a killed process left half-written (before this process writes any).
  std::filesystem::create_directories(context_.uploaded_beds_dir, error);
  (void)storage::remove_abandoned_partials(context_.uploaded_beds_dir);
  Result<std::unique_ptr<storage::RunStore>> store =
      storage::RunStore::open(config_.data_dir / "runs.sqlite3");
  if (!store.ok()) return store.status();
  store_ = std::move(store).value();

  const int threads_per_run =
      config_.threads_per_run > 0 ? config_.threads_per_run : shared_cores(config_.workers);
  auto finished = [this](const std::string& id) {
    if (Result<std::optional<storage::RunRecord>> run = store_->get(id); run.ok() && run.value()) {
      context_.metrics->observe_finished_run(*run.value());
    }
    refresh_study_summary(context_, id);
    apply_retention();
  };
  if (config_.executor == "slurm") {
    jobs::SlurmOptions options = config_.slurm;
    options.cpus_per_run = config_.threads_per_run > 0 ? config_.threads_per_run : 1;
    options.checkpoint_interval = config_.checkpoint_interval;
    options.data_dir = config_.data_dir;
    if (options.granular_program.empty()) {
      // The `granular` installed beside this server.
      std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
      options.granular_program = self.parent_path() / "granular";
    }
    options.log = config_.log;
    options.on_run_finished = finished;
    executor_ = std::make_unique<jobs::SlurmExecutor>(*store_, std::move(options));
  } else {
    jobs::WorkerOptions options;
    options.workers = config_.workers;
    options.threads_per_run = threads_per_run;
    options.runs_dir = config_.data_dir / "runs";
    options.beds_dir = config_.data_dir / "beds";
    options.progress_interval = config_.progress_interval;
    options.checkpoint_interval = config_.checkpoint_interval;
    options.log = config_.log;
    options.on_run_finished = finished;
    executor_ = std::make_unique<jobs::WorkerPool>(*store_, std::move(options));
  }
  context_.store = store_.get();
  context_.executor = executor_.get();
  apply_retention();
  if (config_.retain.active()) {
    retention_thread_ = std::thread([this] {
      std::unique_lock lock(retention_mutex_);
      while (!retention_wake_.wait_for(lock, std::chrono::hours(1), [this] { return stopping_; })) {
        lock.unlock();
        apply_retention();
        lock.lock();
      }
    });
  }
  executor_->start();

  Result<int> bound = http_->bind();
  if (!bound.ok()) return bound.status();
  http_thread_ = std::thread([this] { http_->run(); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!http_->is_running()) {
    if (std::chrono::steady_clock::now() > deadline) {
      return Status::failure("http", "the server did not start accepting connections");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return Status();
}

void Application::apply_retention() {
  if (!config_.retain.active() || !store_) return;
  Result<std::vector<ExpiredRun>> expired =
      expired_runs(context_, config_.retain, storage::now_ms());
  if (!expired.ok()) {
    log("retention: " + expired.status().to_string());
    return;
  }
  if (expired.value().empty()) return;
  const std::vector<ExpiredRun> deleted = delete_expired(context_, expired.value());
  log("retention (--retain) deleted " + describe_expired(deleted));
}

bool Application::stop(std::chrono::milliseconds grace) {
  if (stopped_) return true;
  stopped_ = true;
  {
    const std::lock_guard lock(retention_mutex_);
    stopping_ = true;
  }
  retention_wake_.notify_all();
  if (retention_thread_.joinable()) retention_thread_.join();
  // Stop accepting first, so no run is queued behind the workers' backs; then the workers.
  http_->stop();
  if (http_thread_.joinable()) http_thread_.join();
  return executor_ ? executor_->stop(grace) : true;
}

}  // namespace nscd::app
