#include "jobs/slurm_executor.hpp"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>
#include <utility>

#include "jobs/experiment.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/partial_files.hpp"
#include "storage/run_file.hpp"

namespace nscd::jobs {
namespace {

constexpr const char* kMarker = "submitting";

std::optional<std::string> read_file(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return std::nullopt;
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

// The last lines of a job's stderr, for the run's error.
std::string tail_of(const std::filesystem::path& path, std::size_t lines) {
  const std::optional<std::string> text = read_file(path);
  if (!text || text->empty()) return "";
  std::size_t start = text->size();
  std::size_t seen = 0;
  while (start > 0 && seen <= lines) {
    --start;
    if ((*text)[start] == '\n' && start + 1 < text->size()) ++seen;
  }
  std::string tail = text->substr(seen > lines ? start + 1 : 0);
  while (!tail.empty() && tail.back() == '\n') tail.pop_back();
  return tail;
}

}  // namespace

std::vector<SlurmJob> parse_scontrol_jobs(const std::string& text) {
  std::vector<SlurmJob> jobs;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    // Fields are "Key=value" separated by spaces; a value with spaces (a Command) goes on
    // until the next word that holds a '='.
    std::map<std::string, std::string> fields;
    std::string key;
    std::istringstream words(line);
    std::string word;
    while (words >> word) {
      const std::size_t equals = word.find('=');
      if (equals != std::string::npos && equals > 0) {
        key = word.substr(0, equals);
        fields[key] = word.substr(equals + 1);
      } else if (!key.empty()) {
        fields[key] += " " + word;
      }
    }
    if (fields.count("JobId") == 0) continue;
    jobs.push_back({fields["JobId"], fields["JobName"], fields["JobState"], fields["Reason"],
                    fields["ExitCode"]});
  }
  return jobs;
}

std::optional<std::string> parse_sbatch_job_id(const std::string& text) {
  std::string id = text.substr(0, text.find_first_of(";\n"));
  while (!id.empty() && (id.back() == ' ' || id.back() == '\r')) id.pop_back();
  if (id.empty() || id.find_first_not_of("0123456789_") != std::string::npos) return std::nullopt;
  return id;
}

std::string shell_quote(const std::string& text) {
  std::string quoted = "'";
  for (const char c : text) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

std::string slurm_job_name(const std::string& run_id) {
  return "granular-" + run_id;
}

SlurmPhase slurm_phase(const std::string& state) {
  // Slurm appends flags to some states ("CANCELLED by 0"); the first word decides.
  const std::string word = state.substr(0, state.find(' '));
  if (word == "RUNNING" || word == "COMPLETING" || word == "STAGE_OUT") return SlurmPhase::running;
  if (word == "COMPLETED") return SlurmPhase::completed;
  if (word == "PENDING" || word == "CONFIGURING" || word == "REQUEUED" || word == "REQUEUE_HOLD" ||
      word == "REQUEUE_FED" || word == "RESIZING" || word == "SUSPENDED" || word == "STOPPED" ||
      word == "SIGNALING" || word == "RESV_DEL_HOLD") {
    return SlurmPhase::waiting;
  }
  // FAILED, TIMEOUT, NODE_FAIL, OUT_OF_MEMORY, BOOT_FAIL, DEADLINE, PREEMPTED, CANCELLED, ...
  return SlurmPhase::ended_badly;
}

bool is_transient_slurm_error(const std::string& message) {
  for (const char* sign :
       {"Unable to contact slurm controller", "Socket timed out", "Connection refused",
        "Zero Bytes were transmitted", "Slurm backup controller in standby mode",
        "temporarily unavailable", "Communication connection failure", "timed out"}) {
    if (message.find(sign) != std::string::npos) return true;
  }
  return false;
}

std::vector<std::string> sbatch_command(const SlurmOptions& options, const std::string& run_id) {
  const std::filesystem::path dir = options.data_dir / "slurm" / run_id;
  const std::string threads = std::to_string(options.cpus_per_run);
  char checkpoint_every[32];
  std::snprintf(checkpoint_every, sizeof checkpoint_every, "%g",
                std::chrono::duration<double>(options.checkpoint_interval).count());
  const std::string script =
      "exec " + shell_quote(options.granular_program.string()) + " run " +
      shell_quote((dir / "params.json").string()) + " --out " +
      shell_quote(storage::run_file_path(options.data_dir / "runs", run_id).string()) +
      " --texture " + shell_quote((dir / "texture.json").string()) + " --result " +
      shell_quote((dir / "result.json").string()) + " --progress " +
      shell_quote((dir / "progress.json").string()) + " --bed-cache " +
      shell_quote((options.data_dir / "beds").string()) + " --threads " + threads +
      // A requeued job (a node lost, a preemption, scontrol requeue) goes on from its
      // checkpoint: Slurm's SIGTERM makes it write one first.
      " --resume --checkpoint-every " + checkpoint_every;
  std::vector<std::string> argv = {"sbatch",
                                   "--parsable",
                                   "--job-name=" + slurm_job_name(run_id),
                                   "--chdir=" + dir.string(),
                                   "--output=" + (dir / "job.out").string(),
                                   "--error=" + (dir / "job.err").string(),
                                   "--cpus-per-task=" + threads,
                                   "--ntasks=1",
                                   "--requeue"};
  if (!options.partition.empty()) argv.push_back("--partition=" + options.partition);
  if (!options.account.empty()) argv.push_back("--account=" + options.account);
  if (!options.time_limit.empty()) argv.push_back("--time=" + options.time_limit);
  if (!options.memory.empty()) argv.push_back("--mem=" + options.memory);
  argv.push_back("--wrap=" + script);
  return argv;
}

SlurmExecutor::SlurmExecutor(storage::RunStore& store, SlurmOptions options)
    : store_(store), options_(std::move(options)) {
  options_.data_dir = std::filesystem::absolute(options_.data_dir);
}

SlurmExecutor::~SlurmExecutor() {
  stop(std::chrono::seconds(5));
}

void SlurmExecutor::log(const std::string& line) const {
  if (options_.log) options_.log(line);
}

std::filesystem::path SlurmExecutor::job_dir(const std::string& run_id) const {
  return options_.data_dir / "slurm" / run_id;
}

std::filesystem::path SlurmExecutor::run_file(const std::string& run_id) const {
  return storage::run_file_path(options_.data_dir / "runs", run_id);
}

CommandResult SlurmExecutor::command(const std::vector<std::string>& argv) const {
  return run_command(argv, options_.command_timeout);
}

void SlurmExecutor::start() {
  std::error_code error;
  std::filesystem::create_directories(options_.data_dir / "runs", error);
  std::filesystem::create_directories(options_.data_dir / "slurm", error);
  // A run a worker pool left running (no job holds it) starts again from the queue; the runs
  // with a job are Slurm's, and are followed.
  (void)store_.requeue_all_running();
  {
    std::lock_guard lock(mutex_);
    stopping_ = false;
  }
  thread_ = std::thread([this] { loop(); });
}

void SlurmExecutor::notify() {
  {
    std::lock_guard lock(mutex_);
    notified_ = true;
  }
  wake_.notify_one();
}

void CancelRetries::failed(const std::string& job, Clock::time_point now) {
  Entry& entry = entries_[job];
  ++entry.failures;
  entry.next = now + delay(job);
}

std::vector<std::string> CancelRetries::due(Clock::time_point now) const {
  std::vector<std::string> jobs;
  for (const auto& [job, entry] : entries_) {
    if (entry.next <= now) jobs.push_back(job);
  }
  return jobs;
}

std::chrono::milliseconds CancelRetries::delay(const std::string& job) const {
  const auto found = entries_.find(job);
  const int failures = found == entries_.end() ? 0 : found->second.failures;
  std::chrono::milliseconds wait = kFirstDelay;
  for (int i = 1; i < failures && wait < kLongestDelay; ++i) wait *= 2;
  return std::min(wait, kLongestDelay);
}

void SlurmExecutor::cancel(const std::string& id) {
  Result<std::optional<storage::RunRecord>> run = store_.get(id);
  if (!run.ok() || !run.value() || run.value()->executor_job.empty()) return;
  cancel_job(run.value()->executor_job, "run " + id + " cancelled");
}

void SlurmExecutor::cancel_job(const std::string& job, const std::string& why) {
  const CommandResult cancelled = command({"scancel", job});
  std::lock_guard lock(mutex_);
  if (cancelled.ok()) {
    cancel_retries_.forget(job);
    return;
  }
  cancel_retries_.failed(job, CancelRetries::Clock::now());
  log("scancel of job " + job + " (" + why + ") failed, retried in " +
      std::to_string(cancel_retries_.delay(job).count()) + " ms: " + cancelled.describe());
}

void SlurmExecutor::retry_cancels(const std::vector<SlurmJob>& jobs) {
  std::vector<std::string> due;
  {
    std::lock_guard lock(mutex_);
    due = cancel_retries_.due(CancelRetries::Clock::now());
  }
  for (const std::string& job : due) {
    bool live = false;
    for (const SlurmJob& listed : jobs) {
      const SlurmPhase phase = slurm_phase(listed.state);
      if (listed.id == job && (phase == SlurmPhase::waiting || phase == SlurmPhase::running)) {
        live = true;
      }
    }
    if (!live) {
      std::lock_guard lock(mutex_);
      cancel_retries_.forget(job);  // it has ended: nothing left to cancel
      continue;
    }
    cancel_job(job, "a retry");
  }
}

bool SlurmExecutor::stop(std::chrono::milliseconds /*grace*/) {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  // The loop waits on no job, only on commands bounded by command_timeout.
  if (thread_.joinable()) thread_.join();
  return true;
}

void SlurmExecutor::loop() {
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      if (stopping_) return;
      notified_ = false;
    }
    // One listing of Slurm's jobs serves both halves of the round.
    const CommandResult listing = command({"scontrol", "show", "job", "-o"});
    if (listing.ok()) {
      const std::vector<SlurmJob> jobs = parse_scontrol_jobs(listing.out);
      retry_cancels(jobs);
      follow_submitted(jobs);
      submit_queued(jobs);
    } else {
      log("scontrol show job failed (retrying): " + listing.describe());
    }
    std::unique_lock lock(mutex_);
    wake_.wait_for(lock, options_.poll_interval, [this] { return stopping_ || notified_; });
    if (stopping_) return;
  }
}

void SlurmExecutor::submit_queued(const std::vector<SlurmJob>& jobs) {
  Result<std::vector<storage::RunRecord>> queued = store_.unsubmitted_runs();
  if (!queued.ok()) return;
  for (const storage::RunRecord& run : queued.value()) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
    }
    const std::filesystem::path dir = job_dir(run.id);
    // A marker without a recorded job: this server died between sbatch and the store.
    std::error_code error;
    if (std::filesystem::exists(dir / kMarker, error)) {
      const std::string name = slurm_job_name(run.id);
      std::optional<std::string> found;
      for (const SlurmJob& job : jobs) {
        if (job.name == name) found = job.id;
      }
      if (found) {
        log("run " + run.id + ": found its job " + *found + " from before a restart");
        (void)store_.record_submission(run.id, *found);
        continue;
      }
      if (const Result<std::string> texture = storage::read_texture_json(run_file(run.id));
          texture.ok()) {
        // Its job ran and left a valid file, then aged out of Slurm's memory.
        storage::RunRecord submitted = run;
        submitted.executor_job = "unknown";
        if (store_.record_submission(run.id, submitted.executor_job) == storage::Transition::done &&
            store_.mark_started(run.id) == storage::Transition::done) {
          succeed(submitted, texture.value());
        }
        continue;
      }
    }

    std::filesystem::create_directories(dir, error);
    const Status written =
        storage::write_text_atomically(dir / "params.json", run.params_json + "\n");
    const Status marked = storage::write_text_atomically(
        dir / kMarker, storage::format_rfc3339(storage::now_ms()) + "\n");
    if (!written.ok() || !marked.ok()) {
      log("run " + run.id + ": cannot write its job folder (retrying): " +
          (written.ok() ? marked : written).to_string());
      return;
    }
    const CommandResult submitted = command(sbatch_command(options_, run.id));
    const std::optional<std::string> job =
        submitted.ok() ? parse_sbatch_job_id(submitted.out) : std::nullopt;
    if (!job) {
      const std::string why = submitted.describe();
      if (submitted.ok() || is_transient_slurm_error(why) || !submitted.spawn_error.empty() ||
          submitted.timed_out) {
        // The controller may have taken it anyway: the marker makes the next round look.
        log("sbatch of run " + run.id + " failed (retrying): " + why);
        return;
      }
      std::filesystem::remove(dir / kMarker, error);
      if (store_.mark_failed(run.id, "sbatch refused the job: " + why) ==
          storage::Transition::done) {
        log("run " + run.id + " failed: sbatch refused it: " + why);
        if (options_.on_run_finished) options_.on_run_finished(run.id);
      }
      continue;
    }
    if (store_.record_submission(run.id, *job) != storage::Transition::done) {
      // Cancelled between the listing and now: its job goes too.
      cancel_job(*job, "run " + run.id + " cancelled while submitted");
      continue;
    }
    log("run " + run.id + " submitted as Slurm job " + *job);
  }
}

void SlurmExecutor::follow_submitted(const std::vector<SlurmJob>& jobs) {
  Result<std::vector<storage::RunRecord>> submitted = store_.submitted_runs();
  if (!submitted.ok()) return;
  int running = 0;
  for (const storage::RunRecord& run : submitted.value()) {
    std::optional<SlurmJob> job;
    for (const SlurmJob& candidate : jobs) {
      if (candidate.id == run.executor_job) job = candidate;
    }
    if (job && slurm_phase(job->state) == SlurmPhase::waiting) continue;
    if (job && slurm_phase(job->state) == SlurmPhase::running) {
      ++running;
      if (run.status == storage::RunStatus::queued) {
        (void)store_.mark_started(run.id);
        log("run " + run.id + " started as Slurm job " + job->id);
      }
      const std::optional<std::string> text = read_file(job_dir(run.id) / "progress.json");
      const nlohmann::json progress =
          text ? nlohmann::json::parse(*text, nullptr, false) : nlohmann::json();
      if (progress.is_object() && progress.contains("resumed_from_step") &&
          progress["resumed_from_step"].is_number_integer() &&
          run.resumed_from_step != progress["resumed_from_step"].get<std::int64_t>() &&
          run.status == storage::RunStatus::running) {
        const auto step = progress["resumed_from_step"].get<std::int64_t>();
        (void)store_.record_resume(run.id, step);
        log("run " + run.id + " resumed from its checkpoint after tilt step " +
            std::to_string(step) + " (Slurm job " + job->id + ")");
      }
      if (progress.is_object()) {
        const storage::Transition written = store_.update_progress(
            run.id, {progress.value("phase", ""), progress.value("fraction", 0.0),
                     progress.value("step", std::int64_t{0}), progress.value("theta", 0.0)});
        if (written == storage::Transition::conflict) {
          cancel_job(job->id, "run " + run.id + " no longer running");
        }
      }
      continue;
    }
    settle(run, job);
  }
  busy_ = running;
}

// The job has ended (or Slurm no longer knows it): the run's final state.
void SlurmExecutor::settle(const storage::RunRecord& run, const std::optional<SlurmJob>& job) {
  if (run.status == storage::RunStatus::queued &&
      store_.mark_started(run.id) != storage::Transition::done) {
    return;
  }
  const bool completed = job && slurm_phase(job->state) == SlurmPhase::completed;
  const Result<std::string> texture = storage::read_texture_json(run_file(run.id));
  if ((completed || !job) && texture.ok()) {
    succeed(run, texture.value());
    return;
  }
  std::string error;
  if (!job) {
    error = "Slurm no longer knows job " + run.executor_job + " and it left no valid run file";
  } else if (completed) {
    error = "Slurm job " + job->id +
            " completed but left no valid run file: " + texture.status().to_string();
  } else {
    error = "Slurm job " + job->id + " ended " + job->state + " (reason " + job->reason +
            ", exit code " + job->exit_code + ")";
  }
  const std::string stderr_tail = tail_of(job_dir(run.id) / "job.err", 5);
  if (!stderr_tail.empty()) error += ": " + stderr_tail;
  fail(run, error);
}

void SlurmExecutor::succeed(const storage::RunRecord& run, const std::string& texture_json) {
  const std::optional<std::string> result = read_file(job_dir(run.id) / "result.json");
  const nlohmann::json parsed =
      result ? nlohmann::json::parse(*result, nullptr, false) : nlohmann::json();
  // A job that aged out of Slurm before its result was read still has its file's texture.
  const std::string result_json = parsed.is_object() ? parsed.dump() : std::string("{}");
  const storage::Transition marked =
      store_.mark_succeeded(run.id, result_json, texture_etag(texture_json));
  if (marked != storage::Transition::done) return;
  std::error_code error;
  std::filesystem::remove_all(job_dir(run.id), error);
  log("run " + run.id + " succeeded (Slurm job " + run.executor_job + ")");
  if (options_.on_run_finished) options_.on_run_finished(run.id);
}

void SlurmExecutor::fail(const storage::RunRecord& run, const std::string& error) {
  if (store_.mark_failed(run.id, error) != storage::Transition::done) return;
  std::error_code ignored;
  std::filesystem::remove(run_file(run.id), ignored);
  (void)storage::remove_checkpoint(storage::checkpoint_path(run_file(run.id)));
  log("run " + run.id + " failed: " + error);
  if (options_.on_run_finished) options_.on_run_finished(run.id);
}

}  // namespace nscd::jobs
