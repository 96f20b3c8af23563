#include "app/metrics.hpp"

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>
#include <nlohmann/json.hpp>
#include <set>
#include <string_view>
#include <system_error>
#include <vector>

#include "storage/run_store.hpp"

namespace nscd::app {
namespace {

using prometheus::Histogram;

// Request latencies, from a cached texture (tens of microseconds) to a run file streamed to a
// slow client.
const Histogram::BucketBoundaries kRequestBuckets = {
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30};
// A phase of a run: from a cached bed (milliseconds) to an hour-long deep bed at 1e-5.
const Histogram::BucketBoundaries kPhaseBuckets = {0.1, 0.5, 1,   2.5, 5,    10,  30,
                                                   60,  120, 300, 600, 1200, 3600};

// The phases of a run's result (jobs::run_result_json), by their *_seconds key.
constexpr std::string_view kPhases[] = {"bed", "relax", "tilt", "avalanche", "analysis", "write"};

constexpr storage::RunStatus kStatuses[] = {
    storage::RunStatus::queued, storage::RunStatus::running, storage::RunStatus::succeeded,
    storage::RunStatus::failed, storage::RunStatus::cancelled};

std::uintmax_t file_bytes(const std::filesystem::path& file) {
  std::error_code error;
  const std::uintmax_t bytes = std::filesystem::file_size(file, error);
  return error ? 0 : bytes;
}

std::uintmax_t folder_bytes(const std::filesystem::path& folder) {
  std::uintmax_t bytes = 0;
  std::error_code error;
  for (auto it = std::filesystem::recursive_directory_iterator(folder, error);
       !error && it != std::filesystem::recursive_directory_iterator(); it.increment(error)) {
    if (it->is_regular_file(error)) bytes += file_bytes(it->path());
  }
  return bytes;
}

}  // namespace

DiskUse measure_disk_use(const std::filesystem::path& data_dir) {
  DiskUse use;
  std::error_code error;
  for (auto it = std::filesystem::directory_iterator(data_dir / "runs", error);
       !error && it != std::filesystem::directory_iterator(); it.increment(error)) {
    const std::string name = it->path().filename().string();
    if (name.ends_with(".checkpoint.h5")) {
      use.checkpoints += file_bytes(it->path());
    } else if (name.ends_with(".checkpoint.snapshots")) {
      use.checkpoints += folder_bytes(it->path());
    } else {
      use.run_files += file_bytes(it->path());
      if (it->path().extension() == ".h5") ++use.run_file_count;
    }
  }
  use.beds = folder_bytes(data_dir / "beds");
  for (const char* suffix : {"", "-wal", "-shm", "-journal"}) {
    use.database += file_bytes(data_dir / (std::string("runs.sqlite3") + suffix));
  }
  return use;
}

ServiceMetrics::ServiceMetrics() : registry_(std::make_shared<prometheus::Registry>()) {
  prometheus::Registry& registry = *registry_;
  requests_ = &prometheus::BuildCounter()
                   .Name("granular_http_requests_total")
                   .Help("HTTP requests answered, by route (its OpenAPI path), method and status")
                   .Register(registry);
  request_seconds_ = &prometheus::BuildHistogram()
                          .Name("granular_http_request_duration_seconds")
                          .Help("Time from the request's headers to the answer's last byte")
                          .Register(registry);
  finished_runs_ = &prometheus::BuildCounter()
                        .Name("granular_runs_finished_total")
                        .Help("Runs that ended since the server started, by status")
                        .Register(registry);
  phase_seconds_ = &prometheus::BuildHistogram()
                        .Name("granular_run_phase_seconds")
                        .Help("Wall time of the succeeded runs, by phase of the run")
                        .Register(registry);
  reclaimed_bytes_ = &prometheus::BuildCounter()
                          .Name("granular_reclaimed_bytes_total")
                          .Help("Bytes of run files deleted (DELETE, a study's deletion, --retain)")
                          .Register(registry)
                          .Add({});
  runs_ = &prometheus::BuildGauge()
               .Name("granular_runs")
               .Help("Runs in the store, by status")
               .Register(registry);
  queue_depth_ = &prometheus::BuildGauge()
                      .Name("granular_queue_depth")
                      .Help("Runs waiting for a worker")
                      .Register(registry)
                      .Add({});
  busy_workers_ = &prometheus::BuildGauge()
                       .Name("granular_workers_busy")
                       .Help("Runs in progress on the executor")
                       .Register(registry)
                       .Add({});
  workers_ = &prometheus::BuildGauge()
                  .Name("granular_workers")
                  .Help("Worker threads of the pool (--workers)")
                  .Register(registry)
                  .Add({});
  run_steps_ = &prometheus::BuildGauge()
                    .Name("granular_run_step")
                    .Help("The step a running run has reached in its phase")
                    .Register(registry);
  run_step_rate_ = &prometheus::BuildGauge()
                        .Name("granular_run_steps_per_second")
                        .Help(
                            "Steps per second of a running run, between the last two scrapes "
                            "that saw its step move (since its start at the first)")
                        .Register(registry);
  disk_bytes_ = &prometheus::BuildGauge()
                     .Name("granular_disk_bytes")
                     .Help("Bytes of the data folder, by kind")
                     .Register(registry);
  for (const storage::RunStatus status : kStatuses) {
    runs_->Add({{"status", std::string(storage::to_string(status))}});
  }
}

ServiceMetrics::~ServiceMetrics() = default;

void ServiceMetrics::observe_request(const std::string& method, const std::string& route,
                                     int status, double seconds) {
  requests_->Add({{"route", route}, {"method", method}, {"status", std::to_string(status)}})
      .Increment();
  request_seconds_->Add({{"route", route}, {"method", method}}, kRequestBuckets).Observe(seconds);
}

void ServiceMetrics::observe_finished_run(const storage::RunRecord& run) {
  finished_runs_->Add({{"status", std::string(storage::to_string(run.status))}}).Increment();
  if (run.status != storage::RunStatus::succeeded) return;
  const nlohmann::json result = nlohmann::json::parse(run.result_json, nullptr, false);
  if (!result.is_object()) return;
  for (const std::string_view phase : kPhases) {
    const std::string key = std::string(phase) + "_seconds";
    if (result.contains(key) && result[key].is_number()) {
      phase_seconds_->Add({{"phase", std::string(phase)}}, kPhaseBuckets)
          .Observe(result[key].get<double>());
    }
  }
  if (result.contains("wall_seconds") && result["wall_seconds"].is_number()) {
    phase_seconds_->Add({{"phase", "total"}}, kPhaseBuckets)
        .Observe(result["wall_seconds"].get<double>());
  }
}

void ServiceMetrics::observe_reclaimed(std::uintmax_t bytes) {
  reclaimed_bytes_->Increment(static_cast<double>(bytes));
}

std::string ServiceMetrics::expose(storage::RunStore& store, int busy_workers, int workers,
                                   const std::filesystem::path& data_dir) {
  const std::lock_guard lock(mutex_);
  if (Result<storage::StatusCounts> counts = store.counts(); counts.ok()) {
    const storage::StatusCounts& c = counts.value();
    const std::int64_t by_status[] = {c.queued, c.running, c.succeeded, c.failed, c.cancelled};
    for (std::size_t i = 0; i < std::size(kStatuses); ++i) {
      runs_->Add({{"status", std::string(storage::to_string(kStatuses[i]))}})
          .Set(static_cast<double>(by_status[i]));
    }
    queue_depth_->Set(static_cast<double>(c.queued));
  }
  busy_workers_->Set(busy_workers);
  workers_->Set(workers);

  // The running runs' gauges: those of runs that have ended since the last scrape go.
  const auto now = std::chrono::steady_clock::now();
  const std::int64_t now_ms = storage::now_ms();
  std::set<std::string> running;
  if (Result<storage::RunPage> page = store.list({storage::RunStatus::running}, 1000, std::nullopt);
      page.ok()) {
    for (const storage::RunRecord& run : page.value().runs) {
      running.insert(run.id);
      const std::int64_t step = run.progress.step;
      run_steps_->Add({{"run", run.id}}).Set(static_cast<double>(step));
      auto [sample, first] = step_samples_.try_emplace(run.id);
      if (first) {
        const double elapsed =
            run.started_ms ? static_cast<double>(now_ms - *run.started_ms) / 1000.0 : 0.0;
        sample->second = {step, now, elapsed > 0 ? static_cast<double>(step) / elapsed : 0.0};
      } else if (step != sample->second.step) {
        const double elapsed = std::chrono::duration<double>(now - sample->second.at).count();
        // A new phase counts its steps from 0 again: its rate is taken at the next change.
        const double rate = step > sample->second.step && elapsed > 0
                                ? static_cast<double>(step - sample->second.step) / elapsed
                                : sample->second.rate;
        sample->second = {step, now, rate};
      }
      run_step_rate_->Add({{"run", run.id}}).Set(sample->second.rate);
    }
  }
  for (auto it = step_samples_.begin(); it != step_samples_.end();) {
    if (running.contains(it->first)) {
      ++it;
      continue;
    }
    run_steps_->Remove(&run_steps_->Add({{"run", it->first}}));
    run_step_rate_->Remove(&run_step_rate_->Add({{"run", it->first}}));
    it = step_samples_.erase(it);
  }

  const DiskUse use = measure_disk_use(data_dir);
  disk_bytes_->Add({{"kind", "run_files"}}).Set(static_cast<double>(use.run_files));
  disk_bytes_->Add({{"kind", "checkpoints"}}).Set(static_cast<double>(use.checkpoints));
  disk_bytes_->Add({{"kind", "beds"}}).Set(static_cast<double>(use.beds));
  disk_bytes_->Add({{"kind", "database"}}).Set(static_cast<double>(use.database));

  return prometheus::TextSerializer().Serialize(registry_->Collect());
}

}  // namespace nscd::app
