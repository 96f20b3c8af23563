// A fixed team of threads that runs one job at a time, all members together (fork-join), and a
// barrier for the job's phases. The solver runs a whole Gauss–Seidel solve as one job: the
// members sweep their strips, meet at the barrier, and every member reads the same shared
// decision to stop, so a solve costs one wake-up, not one per sweep.
//
// Waiting spins briefly, then sleeps on the atomic (a futex on Linux): several runs may share
// the cores, and a member spinning for a descheduled partner would steal its time.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace nscd::detail {

class WorkerTeam {
 public:
  /// A team of `size` members: the calling thread and size - 1 threads of its own.
  explicit WorkerTeam(int size);
  ~WorkerTeam();
  WorkerTeam(const WorkerTeam&) = delete;
  WorkerTeam& operator=(const WorkerTeam&) = delete;

  int size() const { return size_; }

  /// Runs job(member) on every member, the caller being member 0, and returns when all are done.
  void run(const std::function<void(int member)>& job);

  /// Blocks the calling member until every member has reached it; only inside a job.
  void barrier();

 private:
  void serve(int member);

  const int size_;
  std::vector<std::thread> threads_;
  const std::function<void(int)>* job_ = nullptr;
  std::atomic<std::uint32_t> job_generation_{0};
  std::atomic<int> job_pending_{0};
  std::atomic<int> barrier_arrived_{0};
  std::atomic<std::uint32_t> barrier_generation_{0};
  std::atomic<bool> stopping_{false};
};

}  // namespace nscd::detail
