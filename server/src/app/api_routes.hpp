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

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

/// Registers every route of the API on `server`; `context` must outlive it.
void register_api_routes(http::HttpServer& server, const ApiContext& context);

}  // namespace nscd::app
