#include "jobs/worker_pool.hpp"

#include <cstdint>
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <system_error>
#include <utility>

#include "jobs/experiment.hpp"
#include "nscd/api/run_params.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/partial_files.hpp"

namespace nscd::jobs {
namespace {

using Clock = std::chrono::steady_clock;

void remove_run_file(const std::filesystem::path& file) {
  std::error_code error;
  std::filesystem::remove(file, error);
}

// A run that has ended (succeeded, failed, cancelled) will not resume.
void remove_checkpoint(const std::filesystem::path& run_file) {
  (void)storage::remove_checkpoint(storage::checkpoint_path(run_file));
}

constexpr std::string_view kCheckpointSuffix = ".checkpoint.h5";
constexpr std::string_view kSnapshotsSuffix = ".checkpoint.snapshots";

}  // namespace

WorkerPool::WorkerPool(storage::RunStore& store, WorkerOptions options)
    : store_(store), options_(std::move(options)) {}

WorkerPool::~WorkerPool() {
  stop(std::chrono::hours(24));
}

void WorkerPool::log(const std::string& line) const {
  if (options_.log) options_.log(line);
}

void WorkerPool::finished(const std::string& id) const {
  if (options_.on_run_finished) options_.on_run_finished(id);
}

void WorkerPool::start() {
  std::error_code error;
  std::filesystem::create_directories(options_.runs_dir, error);
  if (!options_.beds_dir.empty()) std::filesystem::create_directories(options_.beds_dir, error);
  int abandoned = storage::remove_abandoned_partials(options_.runs_dir);
  if (!options_.beds_dir.empty())
    abandoned += storage::remove_abandoned_partials(options_.beds_dir);
  if (abandoned > 0) {
    log(std::to_string(abandoned) + " temporary file(s) of an interrupted write removed");
  }
  remove_orphan_run_files();
  recover_interrupted();
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this] { work(); });
}

void WorkerPool::remove_orphan_run_files() {
  // DELETE removes the row, then the file: a kill between the two leaves a file of no run.
  std::error_code error;
  int removed = 0;
  int checkpoints = 0;
  for (const auto& entry : std::filesystem::directory_iterator(options_.runs_dir, error)) {
    const std::filesystem::path& file = entry.path();
    const std::string name = file.filename().string();
    // A checkpoint's snapshots go with their checkpoint.
    const bool snapshots = name.ends_with(kSnapshotsSuffix) && entry.is_directory(error);
    if (file.extension() != ".h5" && !snapshots) continue;
    const bool checkpoint =
        name.size() > kCheckpointSuffix.size() && name.ends_with(kCheckpointSuffix);
    const std::string id = snapshots    ? name.substr(0, name.size() - kSnapshotsSuffix.size())
                           : checkpoint ? name.substr(0, name.size() - kCheckpointSuffix.size())
                                        : file.stem().string();
    const Result<std::optional<storage::RunRecord>> run = store_.get(id);
    if (!run.ok()) continue;
    // A checkpoint outlives its run's final state only by a kill between the two.
    const bool stale =
        !run.value() || ((checkpoint || snapshots) && storage::is_finished(run.value()->status));
    std::error_code ignored;
    if (stale && snapshots) {
      std::filesystem::remove_all(file, ignored);
    } else if (stale && std::filesystem::remove(file, ignored)) {
      ++(checkpoint ? checkpoints : removed);
    }
  }
  if (removed > 0) log(std::to_string(removed) + " run file(s) of deleted runs removed");
  if (checkpoints > 0) {
    log(std::to_string(checkpoints) + " checkpoint(s) of deleted or finished runs removed");
  }
}

bool WorkerPool::recover_interrupted() {
  std::lock_guard lock(recovery_mutex_);
  if (recovered_) return true;
  // Nothing accepted is lost: runs that were running when the last process died start over.
  // Before any claim of this process, so that none of its own runs is taken for one of them.
  Result<int> requeued = store_.requeue_all_running();
  if (!requeued.ok()) {
    log("worker: " + requeued.status().to_string() + " (disk full?); runs start once it works");
    return false;
  }
  if (requeued.value() > 0) {
    log(std::to_string(requeued.value()) + " interrupted run(s) queued again");
  }
  recovered_ = true;
  return true;
}

void WorkerPool::notify() {
  {
    std::lock_guard lock(mutex_);
    wake_ = true;
  }
  wake_cv_.notify_one();
}

void WorkerPool::cancel(const std::string& id) {
  std::lock_guard lock(mutex_);
  const auto it = active_.find(id);
  if (it != active_.end()) it->second->cancelled = true;
}

bool WorkerPool::stop(std::chrono::milliseconds grace) {
  stopping_ = true;
  {
    std::lock_guard lock(mutex_);
    wake_ = true;
  }
  wake_cv_.notify_all();
  const int workers = static_cast<int>(threads_.size());
  {
    std::unique_lock lock(mutex_);
    wake_cv_.wait_for(lock, grace, [&] { return exited_.load() >= workers; });
    if (exited_.load() < workers) {
      // A worker is still inside one long step (a step of a big rain can take seconds); it
      // polls should_stop between steps. Put its run back now: the process is about to end.
      for (const auto& [id, active] : active_) {
        (void)store_.requeue(id);
        log("run " + id + " requeued (its worker did not stop within the grace period)");
      }
      return false;
    }
  }
  for (std::thread& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
  threads_.clear();
  return true;
}

storage::Transition WorkerPool::commit(const std::string& id, const char* what,
                                       const std::function<storage::Transition()>& write) {
  storage::Transition outcome = write();
  // A full disk or a locked database: the outcome is not lost while the process lives, and if
  // it ends first the run is still "running" in the store, so the next start runs it again.
  for (int attempt = 1; outcome == storage::Transition::error && !stopping_; ++attempt) {
    if (attempt == 1) log("run " + id + ": could not record " + what + "; retrying every second");
    std::unique_lock lock(mutex_);
    wake_cv_.wait_for(lock, std::chrono::seconds(1), [&] { return stopping_.load(); });
    lock.unlock();
    outcome = write();
  }
  return outcome;
}

void WorkerPool::work() {
  while (!stopping_) {
    if (!recover_interrupted()) {
      std::unique_lock lock(mutex_);
      wake_cv_.wait_for(lock, options_.poll_interval, [&] { return stopping_.load(); });
      continue;
    }
    Result<std::optional<storage::RunRecord>> claimed = store_.claim_next();
    if (!claimed.ok() || !claimed.value()) {
      if (!claimed.ok()) log("worker: " + claimed.status().to_string());
      std::unique_lock lock(mutex_);
      wake_cv_.wait_for(lock, options_.poll_interval, [&] { return wake_ || stopping_.load(); });
      wake_ = false;
      continue;
    }
    const storage::RunRecord run = std::move(*claimed.value());
    auto active = std::make_shared<Active>();
    {
      std::lock_guard lock(mutex_);
      active_[run.id] = active;
    }
    ++busy_;
    try {
      execute(run, *active);
    } catch (const std::exception& error) {
      const std::string message = std::string("internal error: ") + error.what();
      commit(run.id, "the failure", [&] { return store_.mark_failed(run.id, message); });
      log("run " + run.id + " failed: " + message);
    } catch (...) {
      commit(run.id, "the failure", [&] { return store_.mark_failed(run.id, "internal error"); });
      log("run " + run.id + " failed: internal error");
    }
    --busy_;
    std::lock_guard lock(mutex_);
    active_.erase(run.id);
  }
  {
    std::lock_guard lock(mutex_);
    ++exited_;
  }
  wake_cv_.notify_all();
}

void WorkerPool::execute(const storage::RunRecord& run, Active& active) {
  const nlohmann::json body = nlohmann::json::parse(run.params_json, nullptr, false);
  Result<api::RunParams> parsed = api::parse_run_params(body);
  if (!parsed.ok()) {
    const std::string message = "the stored parameters are invalid: " + parsed.status().to_string();
    commit(run.id, "the failure", [&] { return store_.mark_failed(run.id, message); });
    return;
  }
  const api::RunParams& params = parsed.value();
  ExperimentSetup setup;
  setup.threads = options_.threads_per_run;
  setup.bed_cache = options_.beds_dir;
  if (!options_.beds_dir.empty())
    setup.uploaded_beds = storage::uploaded_beds_dir(options_.beds_dir);
  setup.run_file = storage::run_file_path(options_.runs_dir, run.id);
  setup.checkpoint_file = storage::checkpoint_path(setup.run_file);
  setup.checkpoint_interval = options_.checkpoint_interval;
  setup.checkpoint_now = [this] { return stopping_.load(std::memory_order_relaxed); };
  setup.on_resume = [&](std::int64_t step) {
    (void)store_.record_resume(run.id, step);
    log("run " + run.id + " resumed from its checkpoint after tilt step " + std::to_string(step));
  };
  setup.on_checkpoint_refused = [&](const std::string& why) {
    (void)store_.record_checkpoint_note(run.id, why);
    log("run " + run.id + ": checkpoint refused (" + why + "); it starts from its bed");
  };
  log("run " + run.id + " started (attempt " + std::to_string(run.attempts) + ")");

  auto should_stop = [&] {
    return stopping_.load(std::memory_order_relaxed) ||
           active.cancelled.load(std::memory_order_relaxed);
  };

  // One rain per bed at a time: a second run of the same bed waits, then reads the cache.
  // An uploaded bed is not rained.
  std::shared_ptr<std::timed_mutex> bed_lock;
  std::unique_lock<std::timed_mutex> bed_guard;
  if (!setup.bed_cache.empty() && params.bed.empty()) {
    const std::string key = api::bed_cache_key(params);
    {
      std::lock_guard lock(beds_mutex_);
      auto& slot = bed_locks_[key];
      if (!slot) slot = std::make_shared<std::timed_mutex>();
      bed_lock = slot;
    }
    bed_guard = std::unique_lock<std::timed_mutex>(*bed_lock, std::defer_lock);
    while (!should_stop() && !bed_guard.try_lock_for(std::chrono::milliseconds(100))) {
    }
  }

  auto last_write = Clock::now();
  std::string last_phase;
  TiltObserver observer;
  observer.progress_every = 50;
  observer.should_stop = should_stop;
  observer.on_progress = [&](const TiltProgress& progress) {
    if (progress.phase != TiltPhase::bed && bed_guard.owns_lock()) bed_guard.unlock();
    const std::string phase(to_string(progress.phase));
    const auto now = Clock::now();
    if (phase == last_phase && now - last_write < options_.progress_interval) return;
    last_phase = phase;
    last_write = now;
    const storage::Transition written =
        store_.update_progress(run.id, {phase, progress.fraction, progress.step, progress.theta});
    // Cancelled behind our back (by another process on the same file): stop too.
    if (written == storage::Transition::conflict) active.cancelled = true;
  };

  const auto start = Clock::now();
  std::optional<Result<ExperimentOutcome>> outcome;
  if (!should_stop()) outcome.emplace(run_experiment(params, setup, observer));
  if (bed_guard.owns_lock()) bed_guard.unlock();
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  {
    std::lock_guard lock(beds_mutex_);
    for (auto it = bed_locks_.begin(); it != bed_locks_.end();) {
      it = it->second.use_count() == 1 ? bed_locks_.erase(it) : std::next(it);
    }
  }

  if (!outcome || !outcome->ok()) {
    if (active.cancelled) {
      // Already cancelled by the caller; idempotent.
      commit(run.id, "the cancellation", [&] { return store_.cancel(run.id); });
      remove_run_file(setup.run_file);
      remove_checkpoint(setup.run_file);
      log("run " + run.id + " cancelled");
      finished(run.id);
    } else if (stopping_) {
      (void)store_.requeue(run.id);
      log("run " + run.id + " interrupted by the shutdown; queued again");
    } else {
      const std::string error = outcome->status().to_string();
      commit(run.id, "the failure", [&] { return store_.mark_failed(run.id, error); });
      remove_run_file(setup.run_file);
      remove_checkpoint(setup.run_file);
      log("run " + run.id + " failed: " + error);
      finished(run.id);
    }
    return;
  }

  // The run file is in place (run_experiment renames it there): only now is it succeeded.
  const ExperimentOutcome& done = outcome->value();
  const std::string result = run_result_json(done, wall).dump();
  const std::string etag = texture_etag(done.texture_json);
  const storage::Transition marked =
      commit(run.id, "the success", [&] { return store_.mark_succeeded(run.id, result, etag); });
  if (marked == storage::Transition::error) return;  // stopping: the next start runs it again
  remove_checkpoint(setup.run_file);
  if (marked != storage::Transition::done) {
    remove_run_file(setup.run_file);
    log("run " + run.id + " finished but was cancelled meanwhile; its file is removed");
    finished(run.id);
    return;
  }
  log("run " + run.id + " succeeded in " + std::to_string(wall) + " s");
  finished(run.id);
}

}  // namespace nscd::jobs
