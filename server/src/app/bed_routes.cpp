#include "app/bed_routes.hpp"

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "app/route_helpers.hpp"
#include "nscd/api/bed_document.hpp"
#include "nscd/api/run_params.hpp"
#include "storage/layout.hpp"
#include "storage/uploaded_beds.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;
using nlohmann::json;

// The longest body of POST /beds: a bed document of 20000 free grains (the most a bed may
// have) takes about 1.3 MB printed compactly, 2 to 3 MB indented; every other route keeps the
// server's 64 KiB.
constexpr std::size_t kMaxBedBodyBytes = 8u << 20;

Response handle_create_bed(const ApiContext& context, const Request& request) {
  if (auto refused = check_json_type(request)) return *refused;
  Result<json> body = api::parse_json_text(request.body);
  if (!body.ok()) return problem(400, "the body " + body.status().errors().front().message);
  Result<api::ImportedBed> parsed = api::parse_bed_document(body.value());
  if (!parsed.ok()) return validation_problem(parsed.status());
  const api::ImportedBed& bed = parsed.value();
  // A bed is named by its content, so a retry stores nothing new; the key is still checked,
  // so that the same key with another bed is refused as on the other routes.
  KeyRead key = read_idempotency_key(request, "POST /beds", bed.id);
  if (key.failure) return *key.failure;
  if (key.key && context.store->remember_key(*key.key, bed.id) ==
                     storage::RunStore::CreateOutcome::key_reused) {
    return validation_problem(Status::failure(
        "Idempotency-Key", "was used for another body; a retry must send the same body"));
  }

  // The id is the hash of the content: a bed uploaded before is the same bed (a damaged copy
  // is written again).
  Result<std::optional<json>> known =
      storage::read_uploaded_bed_summary(context.uploaded_beds_dir, bed.id);
  int status = 200;
  json summary;
  if (known.ok() && known.value()) {
    summary = *known.value();
  } else {
    if (auto refused = refuse_over_quota(context, 0, request.body.size())) return *refused;
    Result<json> stored = storage::store_uploaded_bed(context.uploaded_beds_dir, bed);
    if (!stored.ok()) {
      Response response =
          problem(503, "the bed could not be stored (is the data directory's disk full?): " +
                           stored.status().to_string());
      response.headers.emplace_back("Retry-After", std::to_string(context.retry_after_seconds));
      return response;
    }
    summary = std::move(stored).value();
    status = 201;
  }
  Response response = json_ok(summary, status);
  response.headers.emplace_back("Location", "/beds/" + bed.id);
  return response;
}

Response handle_get_bed(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  Result<std::optional<json>> summary =
      storage::read_uploaded_bed_summary(context.uploaded_beds_dir, id);
  if (!summary.ok()) return problem(500, summary.status().to_string());
  if (!summary.value()) return problem(404, "no bed '" + id + "'");
  return json_ok(*summary.value());
}

Response handle_bed_data(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  Result<std::optional<json>> summary =
      storage::read_uploaded_bed_summary(context.uploaded_beds_dir, id);
  if (summary.ok() && !summary.value()) return problem(404, "no bed '" + id + "'");
  Result<api::ImportedBed> bed = storage::load_uploaded_bed(context.uploaded_beds_dir, id);
  if (!bed.ok()) return problem(500, bed.status().to_string());
  return json_ok(api::bed_to_json(bed.value().bed, bed.value().width));
}

}  // namespace

void register_bed_routes(http::HttpServer& server, const ApiContext& context) {
  auto bind = [&context](ApiHandler handler) { return bind_handler(context, handler); };
  auto bind_read = [&context](ApiHandler handler) { return bind_read_handler(context, handler); };
  const std::string bed = "/beds/([^/]+)";
  server.add_route("POST", "/beds", "/beds", bind(handle_create_bed), kMaxBedBodyBytes);
  server.add_route("GET", bed, "/beds/{id}", bind_read(handle_get_bed));
  server.add_route("GET", bed + "/data\\.json", "/beds/{id}/data.json", bind_read(handle_bed_data));
}

}  // namespace nscd::app
