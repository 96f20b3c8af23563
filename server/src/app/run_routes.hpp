// The routes of runs (SPEC section 4):
//
//   POST   /runs                    queue a run: 202 + Location
//   GET    /runs                    newest first, ?limit=&page_token=&status=
//   GET    /runs/{id}               the run resource (api/run_resource.hpp)
//   GET    /runs/{id}/texture       the texture document (ETag, If-None-Match -> 304), ?format=
//   GET    /runs/{id}/series        the series, ?every=&format=
//   GET    /runs/{id}/network       a snapshot of the window (Fig. 6), ?theta=&xi=
//   GET    /runs/{id}/data.h5       the run file
//   GET    /runs/{id}/data.xmf      its XDMF description (docs/paraview.md)
//   POST   /runs/{id}/cancel        queued | running -> cancelled
//   DELETE /runs/{id}               a finished run and its file
//
// A run's clusters (GET /runs/{id}/clusters) are in cluster_routes.hpp.
#pragma once

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

void register_run_routes(http::HttpServer& server, const ApiContext& context);

}  // namespace nscd::app
