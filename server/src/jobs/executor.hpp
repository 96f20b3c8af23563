// What runs the queued runs of the RunStore: the embedded WorkerPool (the default) or a batch
// scheduler (SlurmExecutor). The HTTP layer queues a run in the store and notifies it; it
// never simulates.
#pragma once

#include <chrono>
#include <string>

namespace nscd::jobs {

class Executor {
 public:
  virtual ~Executor() = default;

  /// Takes up the runs the store holds (queued, and those a previous process left in flight).
  virtual void start() = 0;
  /// A run was queued.
  virtual void notify() = 0;
  /// Run `id` was cancelled in the store: stop what runs it.
  virtual void cancel(const std::string& id) = 0;
  /// Stops taking runs, waiting at most `grace`; false if something was still busy then.
  virtual bool stop(std::chrono::milliseconds grace) = 0;
  /// Runs in progress now.
  virtual int busy() const = 0;
};

}  // namespace nscd::jobs
