// What every route of the API works with: the store, the executor, the folders, the settings
// of access and of the queue, and the caches of answers. One per server, built by
// Application, outliving the routes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "app/metrics.hpp"
#include "app/response_cache.hpp"
#include "app/texture_cache.hpp"
#include "jobs/executor.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {

struct ApiContext {
  storage::RunStore* store = nullptr;
  jobs::Executor* executor = nullptr;
  std::filesystem::path data_dir;  ///< --data (storage/layout.hpp)
  std::filesystem::path runs_dir;
  std::filesystem::path uploaded_beds_dir;  ///< beds of POST /beds (storage::store_uploaded_bed)
  std::string token;                        ///< empty: no authentication
  bool private_reads = false;               ///< the GETs but /healthz need the token too
  int queue_limit = 64;
  /// --max-disk: the bytes the data folder may hold before the POSTs that add to it are
  /// refused (507); 0: no limit.
  std::uintmax_t max_disk_bytes = 0;
  int workers = 1;
  /// Seconds a client is told to wait (Retry-After) when the queue is full.
  int retry_after_seconds = 30;
  std::shared_ptr<TextureCache> textures = std::make_shared<TextureCache>();
  /// The answers of finished runs: their resources, series and network.
  std::shared_ptr<ResponseCache> responses = std::make_shared<ResponseCache>();
  /// GET /metrics; fed by the HTTP layer's observer and the executor's finished runs.
  std::shared_ptr<ServiceMetrics> metrics = std::make_shared<ServiceMetrics>();
};

}  // namespace nscd::app
