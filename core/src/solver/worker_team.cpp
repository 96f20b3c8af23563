#include "solver/worker_team.hpp"

#include <chrono>

namespace nscd::detail {
namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Polls for up to a quarter of a millisecond (a phase of a sweep lasts tens of microseconds,
// so a partner is usually that close: measured, sleeping sooner costs a wake-up per phase and
// loses the second thread's gain), then sleeps until the value changes.
template <typename T>
void wait_while_equal(const std::atomic<T>& value, T old) {
  using Clock = std::chrono::steady_clock;
  constexpr auto kSpinTime = std::chrono::microseconds(250);
  const auto deadline = Clock::now() + kSpinTime;
  for (int spin = 1;; ++spin) {
    if (value.load(std::memory_order_acquire) != old) return;
    cpu_relax();
    if (spin % 64 == 0 && Clock::now() > deadline) break;
  }
  while (value.load(std::memory_order_acquire) == old) value.wait(old, std::memory_order_acquire);
}

}  // namespace

WorkerTeam::WorkerTeam(int size) : size_(size < 1 ? 1 : size) {
  threads_.reserve(static_cast<std::size_t>(size_ - 1));
  for (int member = 1; member < size_; ++member) {
    threads_.emplace_back([this, member] { serve(member); });
  }
}

WorkerTeam::~WorkerTeam() {
  stopping_.store(true, std::memory_order_release);
  job_generation_.fetch_add(1, std::memory_order_release);
  job_generation_.notify_all();
  for (std::thread& thread : threads_) thread.join();
}

void WorkerTeam::run(const std::function<void(int)>& job) {
  if (size_ == 1) {
    job(0);
    return;
  }
  job_ = &job;
  job_pending_.store(size_ - 1, std::memory_order_relaxed);
  job_generation_.fetch_add(1, std::memory_order_release);
  job_generation_.notify_all();
  job(0);
  for (int pending = job_pending_.load(std::memory_order_acquire); pending != 0;
       pending = job_pending_.load(std::memory_order_acquire)) {
    wait_while_equal(job_pending_, pending);
  }
  job_ = nullptr;
}

void WorkerTeam::barrier() {
  if (size_ == 1) return;
  const std::uint32_t generation = barrier_generation_.load(std::memory_order_acquire);
  if (barrier_arrived_.fetch_add(1, std::memory_order_acq_rel) == size_ - 1) {
    barrier_arrived_.store(0, std::memory_order_relaxed);
    barrier_generation_.fetch_add(1, std::memory_order_release);
    barrier_generation_.notify_all();
    return;
  }
  wait_while_equal(barrier_generation_, generation);
}

void WorkerTeam::serve(int member) {
  std::uint32_t seen = 0;
  while (true) {
    wait_while_equal(job_generation_, seen);
    seen = job_generation_.load(std::memory_order_acquire);
    if (stopping_.load(std::memory_order_acquire)) return;
    (*job_)(member);
    if (job_pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) job_pending_.notify_all();
  }
}

}  // namespace nscd::detail
