// The runs of the RunStore as Slurm batch jobs (`granular-server --executor slurm`): each
// queued run is submitted with sbatch as a job that executes `granular run` on the data
// folder, which the compute nodes share; the job's id is recorded in the store; the jobs are
// followed with `scontrol show job` (accounting, and with it sacct, may be off) and their
// states mapped onto the runs':
//
//   PENDING (and the other waiting states)        queued (submitted)
//   RUNNING, COMPLETING                           running; progress from the job's file
//   COMPLETED                                     succeeded, once the run file is in place and
//                                                 valid; failed otherwise
//   FAILED, TIMEOUT, NODE_FAIL, OUT_OF_MEMORY,    failed, with Slurm's state, reason and exit
//   CANCELLED (not by us), ...                    code and the end of the job's stderr
//   unknown to Slurm (aged out)                   succeeded if the run file is valid, else failed
//
// Jobs are submitted with --requeue and run `granular run --resume`: a requeued job resumes
// from the run's checkpoint (recorded from progress.json's resumed_from_step).
//
// Exactly once: the run's job is named granular-<run id>, and a marker file is written before
// sbatch; a run with a marker but no recorded job (the server died between the two) is first
// looked for among Slurm's jobs by that name. After a restart the server follows the jobs it
// had submitted instead of submitting them again. No scheduler of its own, no ssh.
//
// Per run, in <data>/slurm/<run id>/: params.json, the marker, the job's stdout and stderr,
// progress.json and result.json (written by the job); removed once the run has succeeded.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "jobs/command.hpp"
#include "jobs/executor.hpp"
#include "storage/run_store.hpp"

namespace nscd::jobs {

struct SlurmOptions {
  std::string partition;   ///< --partition; empty: the cluster's default
  std::string account;     ///< --account; empty: none
  std::string time_limit;  ///< --time per run (Slurm's syntax, "30", "2:00:00"); empty: none
  std::string memory;      ///< --mem per run ("2G"); empty: the partition's default
  int cpus_per_run = 1;    ///< --cpus-per-task, and the run's threads
  /// The `granular` program as the compute nodes see it.
  std::filesystem::path granular_program;
  /// The data folder (runs, beds, job folders), shared with the compute nodes.
  std::filesystem::path data_dir;
  std::chrono::milliseconds poll_interval{2000};
  std::chrono::milliseconds command_timeout{30000};
  /// granular run --checkpoint-every: a requeued job resumes from its checkpoint.
  std::chrono::milliseconds checkpoint_interval{60000};
  std::function<void(const std::string&)> log;
  std::function<void(const std::string&)> on_run_finished;
};

/// One job as `scontrol show job -o` describes it.
struct SlurmJob {
  std::string id;
  std::string name;
  std::string state;      ///< JobState, e.g. RUNNING
  std::string reason;     ///< Reason, e.g. None or NonZeroExitCode
  std::string exit_code;  ///< ExitCode, "status:signal"
};

/// The jobs of `scontrol show job -o` output (one line per job; "No jobs in the system" and
/// blank lines give none).
std::vector<SlurmJob> parse_scontrol_jobs(const std::string& text);

/// The job id of `sbatch --parsable` output ("123" or "123;cluster"); nullopt if none.
std::optional<std::string> parse_sbatch_job_id(const std::string& text);

/// `text` in single quotes for sh, a quote inside as '\''.
std::string shell_quote(const std::string& text);

/// The name of the job of run `run_id`.
std::string slurm_job_name(const std::string& run_id);

/// What a job's state means for its run.
enum class SlurmPhase : std::uint8_t { waiting, running, completed, ended_badly };
SlurmPhase slurm_phase(const std::string& state);

/// sbatch's and scontrol's complaints that the controller could not be reached (retry later),
/// as against a refusal (a bad partition: the run fails).
bool is_transient_slurm_error(const std::string& message);

/// The sbatch command line of run `run_id`: `granular run` on <data_dir>/slurm/<run_id>/.
std::vector<std::string> sbatch_command(const SlurmOptions& options, const std::string& run_id);

/// The scancels that failed (the controller down, a timeout), tried again with backoff: 1 s
/// after the first failure, doubling up to 60 s, until one succeeds or Slurm no longer lists
/// the job as waiting or running. Plain data; the executor holds it under its mutex.
class CancelRetries {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::chrono::milliseconds kFirstDelay{1000};
  static constexpr std::chrono::milliseconds kLongestDelay{60000};

  /// The scancel of `job` failed at `now`: the next try is due after the backoff.
  void failed(const std::string& job, Clock::time_point now);
  /// The jobs whose next try is due at `now`.
  std::vector<std::string> due(Clock::time_point now) const;
  void forget(const std::string& job) { entries_.erase(job); }
  bool pending(const std::string& job) const { return entries_.contains(job); }
  /// The wait before the next try of `job` after its failures so far.
  std::chrono::milliseconds delay(const std::string& job) const;

 private:
  struct Entry {
    int failures = 0;
    Clock::time_point next;
  };
  std::map<std::string, Entry> entries_;
};

class SlurmExecutor final : public Executor {
 public:
  SlurmExecutor(storage::RunStore& store, SlurmOptions options);
  ~SlurmExecutor() override;
  SlurmExecutor(const SlurmExecutor&) = delete;
  SlurmExecutor& operator=(const SlurmExecutor&) = delete;

  void start() override;
  void notify() override;
  void cancel(const std::string& id) override;
  /// Stops following; the jobs go on in Slurm and are followed again after the next start.
  bool stop(std::chrono::milliseconds grace) override;
  int busy() const override { return busy_.load(); }

 private:
  void loop();
  void submit_queued(const std::vector<SlurmJob>& jobs);
  void follow_submitted(const std::vector<SlurmJob>& jobs);
  void settle(const storage::RunRecord& run, const std::optional<SlurmJob>& job);
  /// Records the success of a run whose file read back as `texture_json`.
  void succeed(const storage::RunRecord& run, const std::string& texture_json);
  void fail(const storage::RunRecord& run, const std::string& error);
  std::filesystem::path job_dir(const std::string& run_id) const;
  std::filesystem::path run_file(const std::string& run_id) const;
  CommandResult command(const std::vector<std::string>& argv) const;
  /// scancel of `job`; a failure is tried again by retry_cancels() with backoff.
  void cancel_job(const std::string& job, const std::string& why);
  /// The failed scancels that are due, for the jobs of `jobs` still waiting or running.
  void retry_cancels(const std::vector<SlurmJob>& jobs);
  void log(const std::string& line) const;

  storage::RunStore& store_;
  SlurmOptions options_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  bool notified_ = false;
  CancelRetries cancel_retries_;  ///< under mutex_
  std::atomic<int> busy_{0};
};

}  // namespace nscd::jobs
