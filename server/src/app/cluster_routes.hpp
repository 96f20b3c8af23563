// The route of a run's critical contacts and their clusters against theta:
//
//   GET /runs/{id}/clusters[?xi=X][&theta=a,b,...]
//
// The document the run stored (its /clusters, at the run's critical_xi) is served as it is;
// another xi, or a file written before the survey, is analysed again from the file's
// snapshots (the window's and the survey's) and series. `theta` keeps only the size
// distributions of the snapshots nearest those slopes.
#pragma once

#include <optional>

#include "app/api_context.hpp"
#include "http/http_server.hpp"
#include "nscd/analysis/clusters.hpp"
#include "nscd/status.hpp"
#include "storage/run_store.hpp"

namespace nscd::app {

void register_cluster_routes(http::HttpServer& server, const ApiContext& context);

/// The critical xi of a request's `?xi=` (nullopt when absent); a bad one is added to
/// `errors` under "xi".
std::optional<double> read_xi_query(const http::Request& request, Status& errors);

/// The cluster settings a run was made with (its critical_xi).
ClusterSettings run_cluster_settings(const storage::RunRecord& run);

}  // namespace nscd::app
