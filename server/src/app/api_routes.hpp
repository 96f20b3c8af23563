// The REST API of SPEC section 4 as handlers on the HTTP layer. Each handler validates its
// input, talks to the RunStore (and the executor for cancellation) and returns a value; none
// simulates, none throws (the HTTP layer turns a stray exception into a 500 anyway).
//
//   GET    /healthz                 liveness and queue counts
//   GET    /params                  {defaults, schema} of the run parameters (for the page)
//   /runs...                        run_routes.hpp
//   /beds...                        bed_routes.hpp
//   GET    /runs/{id}/clusters      cluster_routes.hpp
//   /studies...                     study_routes.hpp
//   GET    /                        the static page (from --web), ?run= opens a run
// With a token configured, the mutating endpoints need `Authorization: Bearer <token>`;
// with private_reads too, so do the GETs of runs (not /healthz, /params nor the page):
// auth.hpp.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "app/response_cache.hpp"
#include "app/texture_cache.hpp"
#include "http/http_server.hpp"
#include "jobs/executor.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {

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
  /// The series and network answers of finished runs.
  std::shared_ptr<ResponseCache> responses = std::make_shared<ResponseCache>();
};

/// Registers every route of the API on `server`; `context` must outlive it.
void register_api_routes(http::HttpServer& server, const ApiContext& context);

}  // namespace nscd::app
