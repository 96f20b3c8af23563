// What an operator watches (GET /metrics, SPEC section 4): the service's counters, gauges and
// histograms in Prometheus's text exposition format, kept with Debian's prometheus-cpp.
//
// Counters and histograms (requests, finished runs, reclaimed bytes) live from the process's
// start, as Prometheus expects of a target that restarts; the gauges (runs by status, the
// queue, the busy workers, the running runs' steps, the bytes on disk) are read afresh at every
// scrape from the store and the data folder.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace prometheus {
class Registry;
class Counter;
class Gauge;
class Histogram;
template <typename T>
class Family;
}  // namespace prometheus

namespace nscd::storage {
class RunStore;
struct RunRecord;
}  // namespace nscd::storage

namespace nscd::app {

/// The bytes of the data folder (--data DIR), by kind.
struct DiskUse {
  std::uintmax_t run_files = 0;    ///< runs/<id>.h5 and their runs/<id>.xmf
  int run_file_count = 0;          ///< the runs/<id>.h5
  std::uintmax_t checkpoints = 0;  ///< runs/<id>.checkpoint.h5 and .checkpoint.snapshots/
  std::uintmax_t beds = 0;         ///< beds/, with the uploaded ones
  std::uintmax_t database = 0;     ///< runs.sqlite3 and its journal
  std::uintmax_t total() const { return run_files + checkpoints + beds + database; }
};

/// Walks `data_dir` (its layout: storage/layout.hpp). Files that vanish meanwhile count 0.
DiskUse measure_disk_use(const std::filesystem::path& data_dir);

class ServiceMetrics {
 public:
  ServiceMetrics();
  ~ServiceMetrics();
  ServiceMetrics(const ServiceMetrics&) = delete;
  ServiceMetrics& operator=(const ServiceMetrics&) = delete;

  /// One answered request: `route` is its OpenAPI path ("/runs/{id}"), or "static" or
  /// "unmatched" for requests no route served.
  void observe_request(const std::string& method, const std::string& route, int status,
                       double seconds);
  /// A run that ended: counted by status; a succeeded run's wall time by phase, from its
  /// result's *_seconds.
  void observe_finished_run(const storage::RunRecord& run);
  /// Bytes deleted with runs (DELETE, a study's deletion, retention).
  void observe_reclaimed(std::uintmax_t bytes);

  /// The exposition: the counters above, and the gauges read now from the store, the workers
  /// and the data folder.
  std::string expose(storage::RunStore& store, int busy_workers, int workers,
                     const std::filesystem::path& data_dir);

 private:
  struct StepSample {
    std::int64_t step = 0;
    std::chrono::steady_clock::time_point at;
    double rate = 0;
  };

  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>* requests_ = nullptr;
  prometheus::Family<prometheus::Histogram>* request_seconds_ = nullptr;
  prometheus::Family<prometheus::Counter>* finished_runs_ = nullptr;
  prometheus::Family<prometheus::Histogram>* phase_seconds_ = nullptr;
  prometheus::Counter* reclaimed_bytes_ = nullptr;
  prometheus::Family<prometheus::Gauge>* runs_ = nullptr;
  prometheus::Gauge* queue_depth_ = nullptr;
  prometheus::Gauge* busy_workers_ = nullptr;
  prometheus::Gauge* workers_ = nullptr;
  prometheus::Family<prometheus::Gauge>* run_steps_ = nullptr;
  prometheus::Family<prometheus::Gauge>* run_step_rate_ = nullptr;
  prometheus::Family<prometheus::Gauge>* disk_bytes_ = nullptr;

  std::mutex mutex_;  ///< expose() against itself: the running runs' gauges come and go
  /// The last step seen of each running run, when it changed, and the rate it gave.
  std::map<std::string, StepSample> step_samples_;
};

}  // namespace nscd::app
