// The REST API of SPEC section 4 as handlers on the HTTP layer. Each handler validates its
// input, talks to the RunStore (and the WorkerPool for cancellation) and returns a value;
// none simulates, none throws (the HTTP layer turns a stray exception into a 500 anyway).
//
//   GET    /healthz                 liveness and queue counts
//   GET    /params                  {defaults, schema} of the run parameters (for the page)
//   POST   /runs                    queue a run: 202 + Location
//   GET    /runs                    newest first, ?limit=&page_token=&status=
//   GET    /runs/{id}               the run resource
//   GET    /runs/{id}/texture       the texture document (ETag, If-None-Match -> 304)
//   GET    /runs/{id}/series        the series, ?every=
//   GET    /runs/{id}/network       a snapshot of the window (Fig. 6), ?theta=
//   GET    /runs/{id}/data.h5       the run file
//   POST   /runs/{id}/cancel        queued | running -> cancelled
//   DELETE /runs/{id}               a finished run and its file
//   POST   /beds                    upload a bed document: 201 + Location (200 if known)
//   GET    /beds/{id}               the bed's summary
//   GET    /beds/{id}/data.json     the bed document
//   GET    /                        the static page (from --web), ?run= opens a run
// With a token configured, the four mutating endpoints need `Authorization: Bearer <token>`;
// with private_reads too, so do the GETs of runs (not /healthz, /params nor the page).
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "http/http_server.hpp"
#include "jobs/executor.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {

/// Texture documents of finished runs kept in memory, so that GET /runs/{id}/texture does not
/// open the HDF5 file (one at a time: the HDF5 library is serialised) on every request.
/// Entries carry the ETag they were read under; a bounded number is kept.
class TextureCache {
 public:
  std::shared_ptr<const std::string> find(const std::string& id, const std::string& etag) const;
  void put(const std::string& id, const std::string& etag,
           std::shared_ptr<const std::string> document);
  void erase(const std::string& id);

 private:
  static constexpr std::size_t kCapacity = 256;
  struct Entry {
    std::string etag;
    std::shared_ptr<const std::string> document;
  };
  mutable std::mutex mutex_;
  std::unordered_map<std::string, Entry> entries_;
};

struct ApiContext {
  storage::RunStore* store = nullptr;
  jobs::Executor* executor = nullptr;
  std::filesystem::path runs_dir;
  std::filesystem::path uploaded_beds_dir;  ///< beds of POST /beds (jobs::store_uploaded_bed)
  std::string token;                        ///< empty: no authentication
  bool private_reads = false;               ///< the GETs but /healthz need the token too
  int queue_limit = 64;
  int workers = 1;
  /// Seconds a client is told to wait (Retry-After) when the queue is full.
  int retry_after_seconds = 30;
  std::shared_ptr<TextureCache> textures = std::make_shared<TextureCache>();
};

/// Registers every route of the API on `server`; `context` must outlive it.
void register_api_routes(http::HttpServer& server, const ApiContext& context);

}  // namespace nscd::app
