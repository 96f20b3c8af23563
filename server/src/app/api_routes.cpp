#include "app/api_routes.hpp"

#include <nlohmann/json.hpp>
#include <string>

#include "app/auth.hpp"
#include "app/bed_routes.hpp"
#include "app/cluster_routes.hpp"
#include "app/route_helpers.hpp"
#include "app/run_routes.hpp"
#include "app/study_routes.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/api/version.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;

Response handle_healthz(const ApiContext& context, const Request&) {
  Result<storage::StatusCounts> counts = context.store->counts();
  if (!counts.ok()) {
    return json_ok({{"status", "error"}, {"detail", counts.status().to_string()}}, 503);
  }
  const storage::StatusCounts& c = counts.value();
  return json_ok({{"status", "ok"},
                  {"version", api::program_version()},
                  {"schema_version", context.store->schema_version()},
                  {"workers", context.workers},
                  {"busy_workers", context.executor->busy()},
                  {"queue_limit", context.queue_limit},
                  {"runs",
                   {{"queued", c.queued},
                    {"running", c.running},
                    {"succeeded", c.succeeded},
                    {"failed", c.failed},
                    {"cancelled", c.cancelled}}}});
}

Response handle_params(const Request&) {
  return json_ok({{"defaults", api::default_params_json()}, {"schema", api::params_schema_json()}});
}

// Operators' data (disk use, the running runs): behind the token whenever one is set.
Response handle_metrics(const ApiContext& context, const Request& request) {
  if (auto denied = check_token(context, request)) return *std::move(denied);
  Response response;
  // The exposition format's media type (Prometheus text format 0.0.4).
  response.content_type = "text/plain; version=0.0.4; charset=utf-8";
  response.body = context.metrics->expose(*context.store, context.executor->busy(), context.workers,
                                          context.data_dir);
  return response;
}

Response handle_no_page(const Request&) {
  return problem(404, "no web page is installed (start the server with --web DIR)");
}

}  // namespace

void register_api_routes(http::HttpServer& server, const ApiContext& context) {
  // Routes are tried in registration order (HttpServer::add_route).
  server.add_route("GET", "/healthz", "/healthz", bind_handler(context, handle_healthz));
  server.add_route("GET", "/params", "/params", handle_params);
  server.add_route("GET", "/metrics", "/metrics", bind_handler(context, handle_metrics));
  register_run_routes(server, context);
  register_bed_routes(server, context);
  register_cluster_routes(server, context);
  register_study_routes(server, context);
  // Reached only when the static folder has no index.html.
  server.add_route("GET", "/", "/", handle_no_page);
}

}  // namespace nscd::app
