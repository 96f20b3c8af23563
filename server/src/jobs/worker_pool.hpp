// The threads that run experiments: each claims the oldest queued run in the RunStore, runs
// jobs::run_experiment on it and records the outcome. HTTP threads never simulate; they queue
// a run in the store and notify() the pool.
//
// - Progress goes to the store at most every `progress_interval` (and at each change of
//   phase); a progress write that finds the run no longer running (cancelled, deleted) stops
//   the experiment too.
// - Cancellation: cancel(id) raises the run's flag, which the experiment polls every step
//   (TiltObserver::should_stop). The store's state is changed by the caller.
// - A run is marked succeeded only once its HDF5 file is in place (run_experiment writes it
//   under a temporary name and renames it); if the run was cancelled meanwhile, the file is
//   removed.
// - Runs a killed process left running are queued again at start(), or as soon as the store
//   can be written (the server serves a full disk); a final state the store cannot record is
//   retried every second; temporary files that a killed process left, and run files of
//   deleted runs, are removed at start().
// - Checkpoints: a run in its tilt writes <runs_dir>/<id>.checkpoint.h5 every
//   `checkpoint_interval` (jobs/experiment.hpp); a run claimed again after a kill or a
//   restart resumes from it, and the store records it (resumes, resumed_from_step, or why the
//   checkpoint was refused). The checkpoint goes once the run's final state is recorded; those
//   of deleted or finished runs that a kill left are removed at start().
// - stop(): running experiments write a checkpoint (in their tilt) and stop, and their runs go
//   back to queued (not cancelled), so the next start resumes them.
// - Beds: two runs with the same bed_cache_key do not rain it twice at once: the second waits
//   until the first has written the bed to the cache (the lock is released when the first run
//   leaves the bed phase), then finds it there.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "jobs/executor.hpp"
#include "storage/run_store.hpp"

namespace nscd::jobs {

struct WorkerOptions {
  int workers = 1;
  int threads_per_run = 1;         ///< ExperimentSetup::threads of every run
  std::filesystem::path runs_dir;  ///< run files: <runs_dir>/<id>.h5
  std::filesystem::path beds_dir;  ///< shared bed cache; empty: none
  std::chrono::milliseconds progress_interval{1000};
  /// Wall time between two checkpoints of a run's tilt.
  std::chrono::milliseconds checkpoint_interval{60000};
  /// How often an idle worker looks at the store even without notify().
  std::chrono::milliseconds poll_interval{1000};
  std::function<void(const std::string&)> log;
  /// Called with a run's id once its final state (succeeded, failed, cancelled) is recorded,
  /// on the worker's thread: the studies' summaries follow their runs through it.
  std::function<void(const std::string&)> on_run_finished;
};

class WorkerPool final : public Executor {
 public:
  WorkerPool(storage::RunStore& store, WorkerOptions options);
  ~WorkerPool() override;
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void start() override;
  /// A run was queued: wake an idle worker.
  void notify() override;
  /// Asks the experiment of run `id` to stop, if one of the workers runs it.
  void cancel(const std::string& id) override;
  /// Asks every experiment to stop, puts their runs back to queued and joins the threads,
  /// waiting at most `grace`. Returns false if a worker was still busy then (its run is
  /// requeued anyway; the caller should then end the process without destroying the pool).
  bool stop(std::chrono::milliseconds grace = std::chrono::seconds(5)) override;

  int busy() const override { return busy_.load(); }

 private:
  struct Active {
    std::atomic<bool> cancelled{false};
  };

  void work();
  /// Removes the run files whose run is not in the store (deleted, the process killed before
  /// the file went), and the checkpoints of runs deleted or finished.
  void remove_orphan_run_files();
  /// Queues again the runs a killed process left running; false (logged) while the database
  /// cannot be written (a full disk): the workers claim nothing until it has succeeded once.
  bool recover_interrupted();
  void execute(const storage::RunRecord& run, Active& active);
  /// Records a run's final state with `write`, retried every second while the database
  /// fails (a full disk) until it succeeds or the pool stops; `what` names it in the log.
  storage::Transition commit(const std::string& id, const char* what,
                             const std::function<storage::Transition()>& write);
  void log(const std::string& line) const;
  void finished(const std::string& id) const;

  storage::RunStore& store_;
  WorkerOptions options_;
  std::vector<std::thread> threads_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> busy_{0};
  std::atomic<int> exited_{0};

  std::mutex mutex_;  // guards active_, wake_ and the condition
  std::condition_variable wake_cv_;
  bool wake_ = false;
  std::map<std::string, std::shared_ptr<Active>> active_;

  std::mutex recovery_mutex_;  // guards recovered_
  bool recovered_ = false;

  std::mutex beds_mutex_;  // guards bed_locks_
  std::map<std::string, std::shared_ptr<std::timed_mutex>> bed_locks_;
};

}  // namespace nscd::jobs
