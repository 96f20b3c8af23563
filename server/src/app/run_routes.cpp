#include "app/run_routes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "app/cluster_routes.hpp"
#include "app/resource_ids.hpp"
#include "app/route_helpers.hpp"
#include "nscd/analysis/clusters.hpp"
#include "nscd/analysis/texture.hpp"
#include "nscd/api/csv.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/api/run_resource.hpp"
#include "nscd/api/texture_json.hpp"
#include "storage/layout.hpp"
#include "storage/run_file.hpp"
#include "storage/uploaded_beds.hpp"
#include "storage/xdmf.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;
using nlohmann::json;
using storage::RunRecord;
using storage::RunStatus;
using storage::Transition;

constexpr int kMaxEvery = 1000000;

std::optional<std::string> optional_time(const std::optional<std::int64_t>& ms) {
  if (!ms) return std::nullopt;
  return storage::format_rfc3339(*ms);
}

// The record in the wire's types; api/ shapes the resource from them.
json run_to_json(const RunRecord& run) {
  api::StoredRun stored;
  stored.id = run.id;
  stored.name = run.name;
  stored.status = std::string(storage::to_string(run.status));
  stored.params_json = run.params_json;
  stored.created_at = storage::format_rfc3339(run.created_ms);
  stored.started_at = optional_time(run.started_ms);
  stored.finished_at = optional_time(run.finished_ms);
  stored.progress = {run.progress.phase, run.progress.fraction, run.progress.step,
                     run.progress.theta};
  stored.result_json = run.result_json;
  stored.error = run.error;
  stored.attempts = run.attempts;
  stored.resumes = run.resumes;
  stored.resumed_from_step = run.resumed_from_step;
  stored.study = run.study_id;
  stored.checkpoint_note = run.checkpoint_note;
  return api::run_resource_json(stored);
}

// A run's resource as JSON text. A finished run's row never changes again (the store updates
// only queued and running runs), so its text is made once and kept with the run's other answers
// (ResponseCache, forgotten when the run is deleted): a list of finished runs costs no JSON
// parsing. A queued or running run's is made for each request.
std::string run_resource_text(const ApiContext& context, const RunRecord& run) {
  if (!storage::is_finished(run.status)) return run_to_json(run).dump();
  return context.responses->get(run.id, "resource", [&] { return json_ok(run_to_json(run)); }).body;
}

bool etag_matches(const std::string& if_none_match, const std::string& etag) {
  std::size_t start = 0;
  while (start <= if_none_match.size()) {
    std::size_t end = if_none_match.find(',', start);
    if (end == std::string::npos) end = if_none_match.size();
    std::string tag = if_none_match.substr(start, end - start);
    tag.erase(0, tag.find_first_not_of(" \t"));
    tag.erase(tag.find_last_not_of(" \t") + 1);
    if (tag.rfind("W/", 0) == 0) tag.erase(0, 2);
    if (tag == "*" || tag == etag) return true;
    start = end + 1;
  }
  return false;
}

Response handle_create(const ApiContext& context, const Request& request) {
  if (auto refused = check_json_type(request)) return *refused;
  Result<json> body = api::parse_json_text(request.body);
  if (!body.ok()) return problem(400, "the body " + body.status().errors().front().message);
  Result<api::RunParams> parsed = api::parse_run_params(body.value());
  if (!parsed.ok()) return validation_problem(parsed.status());
  const api::RunParams& params = parsed.value();
  if (!params.bed.empty()) {
    Result<std::optional<json>> bed =
        storage::read_uploaded_bed_summary(context.uploaded_beds_dir, params.bed);
    if (!bed.ok()) {
      return validation_problem(Status::failure(
          "bed",
          "the uploaded bed " + params.bed + " cannot be read: " + bed.status().to_string()));
    }
    if (!bed.value()) {
      return validation_problem(
          Status::failure("bed", "no uploaded bed with id " + params.bed + " (POST /beds)"));
    }
  }
  const std::string params_json = api::to_json(params).dump();
  KeyRead key = read_idempotency_key(request, "POST /runs", params_json);
  if (key.failure) return *key.failure;
  if (auto refused = refuse_over_quota(context, 1)) return *refused;

  std::string id;
  for (int attempt = 0; attempt < 4; ++attempt) {
    id = new_resource_id();
    std::string replayed;
    const auto outcome = context.store->create(id, params.name, params_json, context.queue_limit,
                                               key.key ? &*key.key : nullptr, &replayed);
    if (outcome == storage::RunStore::CreateOutcome::created) break;
    if (outcome == storage::RunStore::CreateOutcome::replayed) {
      return replay(replayed, "/runs/", [&](const std::string& run_id) {
        Result<std::optional<RunRecord>> run = context.store->get(run_id);
        return run.ok() && run.value() ? std::optional<json>(run_to_json(*run.value()))
                                       : std::nullopt;
      });
    }
    if (outcome == storage::RunStore::CreateOutcome::key_reused) {
      return validation_problem(Status::failure(
          "Idempotency-Key", "was used for another body; a retry must send the same body"));
    }
    if (outcome == storage::RunStore::CreateOutcome::queue_full) {
      Response response = problem(429, "the queue holds " + std::to_string(context.queue_limit) +
                                           " runs already; retry later");
      response.headers.emplace_back("Retry-After", std::to_string(context.retry_after_seconds));
      return response;
    }
    if (outcome == storage::RunStore::CreateOutcome::error) {
      Response response =
          problem(503, "the run could not be recorded (is the data directory's disk full?)");
      response.headers.emplace_back("Retry-After", std::to_string(context.retry_after_seconds));
      return response;
    }
    id.clear();  // a duplicate id: draw another
  }
  if (id.empty()) return problem(500, "could not draw a fresh run id");
  context.executor->notify();

  Result<std::optional<RunRecord>> created = context.store->get(id);
  if (!created.ok() || !created.value()) return problem(503, "the run could not be read back");
  Response response = json_ok(run_to_json(*created.value()), 202);
  response.headers.emplace_back("Location", "/runs/" + id);
  return response;
}

Response handle_list(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"limit", "page_token", "status", "study"});
  const PageQuery page_query = read_page_query(request, errors);
  const int limit = page_query.limit;
  const std::optional<std::int64_t> before = page_query.before;
  std::vector<RunStatus> statuses;
  if (const auto text = request.query_param("status")) {
    for (const std::string& item : split_list(*text)) {
      if (const auto status = storage::parse_run_status(item)) {
        statuses.push_back(*status);
      } else {
        errors.add("status",
                   "must be queued, running, succeeded, failed or cancelled (or a comma-"
                   "separated list of them), not '" +
                       item + "'");
        break;
      }
    }
  }
  if (!errors.ok()) return validation_problem(errors);
  const std::optional<std::string> study = request.query_param("study");
  if (study) {
    Result<std::optional<storage::StudyRecord>> found = context.store->get_study(*study);
    if (!found.ok()) return problem(503, found.status().to_string());
    if (!found.value()) return problem(404, "no study '" + *study + "'");
  }

  Result<storage::RunPage> page = context.store->list(statuses, limit, before, study);
  if (!page.ok()) return problem(503, page.status().to_string());
  // The page's text is assembled from the runs' texts, in the key order json_ok would give.
  const auto& next = page.value().next_before;
  std::string body = "{\"next_page_token\":";
  body += next ? json(encode_page_token(*next)).dump() : "null";
  body += ",\"runs\":[";
  for (std::size_t k = 0; k < page.value().runs.size(); ++k) {
    if (k > 0) body += ',';
    body += run_resource_text(context, page.value().runs[k]);
  }
  body += "]}";
  return http::json_response(200, std::move(body));
}

Response handle_get(const ApiContext& context, const Request& request) {
  Lookup lookup = find_run(context, request);
  if (lookup.failure) return *lookup.failure;
  return http::json_response(200, run_resource_text(context, *lookup.run));
}

// ?format= of the documents that also come as CSV: json (the default) or csv.
bool wants_csv(const Request& request, Status& errors) {
  const auto format = request.query_param("format");
  if (!format || *format == "json") return false;
  if (*format == "csv") return true;
  errors.add("format", "must be json or csv");
  return false;
}

Response csv_download(std::string body, const std::string& file_name) {
  Response response;
  response.content_type = "text/csv; charset=utf-8";
  response.body = std::move(body);
  response.headers.emplace_back("Content-Disposition",
                                "attachment; filename=\"" + file_name + "\"");
  return response;
}

Response handle_texture(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"format"});
  const bool csv = wants_csv(request, errors);
  if (!errors.ok()) return validation_problem(errors);
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const RunRecord& run = *lookup.run;
  if (csv) {
    Result<std::shared_ptr<const std::string>> document = load_texture(context, run);
    if (!document.ok()) return problem(500, "the run file: " + document.status().to_string());
    return csv_download(api::texture_to_csv(json::parse(*document.value(), nullptr, false)),
                        run.id + "-texture.csv");
  }
  if (!run.texture_etag.empty()) {
    if (const auto tags = request.header("if-none-match");
        tags && etag_matches(*tags, run.texture_etag)) {
      Response response;
      response.status = 304;
      response.headers.emplace_back("ETag", run.texture_etag);
      return response;
    }
  }
  Result<std::shared_ptr<const std::string>> document = load_texture(context, run);
  if (!document.ok()) return problem(500, "the run file: " + document.status().to_string());
  Response response = http::json_response(200, *document.value());
  if (!run.texture_etag.empty()) response.headers.emplace_back("ETag", run.texture_etag);
  response.headers.emplace_back("Cache-Control", "no-cache");
  return response;
}

Response handle_series(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"every", "format"});
  const bool csv = wants_csv(request, errors);
  int every = 1;
  if (const auto text = request.query_param("every")) {
    const auto value = parse_integer(*text);
    if (!value || *value < 1 || *value > kMaxEvery) {
      errors.add("every", "must be an integer in [1, " + std::to_string(kMaxEvery) + "]");
    } else {
      every = static_cast<int>(*value);
    }
  }
  if (!errors.ok()) return validation_problem(errors);
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const std::string& id = lookup.run->id;
  const std::string key = "series?every=" + std::to_string(every) + (csv ? "&format=csv" : "");
  return context.responses->get(id, key, [&] {
    Result<std::vector<SeriesPoint>> series =
        storage::read_series(storage::run_file_path(context.runs_dir, id));
    if (!series.ok()) return problem(500, "the run file: " + series.status().to_string());
    json document = api::series_to_json(series.value(), every);
    if (csv) return csv_download(api::series_to_csv(document), id + "-series.csv");
    return json_ok(document);
  });
}

// The avalanches of a run with cycles, to their arrest; a run without cycles has none, and a run
// file written before them gives the same empty document with end null.
Response handle_avalanches(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"format"});
  const bool csv = wants_csv(request, errors);
  if (!errors.ok()) return validation_problem(errors);
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const std::string& id = lookup.run->id;
  Result<std::optional<std::string>> stored =
      storage::read_avalanches_json(storage::run_file_path(context.runs_dir, id));
  if (!stored.ok()) return problem(500, "the run file: " + stored.status().to_string());
  json document = stored.value() ? json::parse(*stored.value(), nullptr, false)
                                 : json{{"end", nullptr}, {"avalanches", json::array()}};
  if (document.is_discarded()) return problem(500, "the run file's avalanches are damaged");
  if (csv) return csv_download(api::avalanches_to_csv(document), id + "-avalanches.csv");
  return json_ok(document);
}

// The network document of the snapshot nearest `theta` (else the window's middle one), its
// contacts labelled with the critical clusters at `xi` (else the run's own).
Response read_network(const ApiContext& context, const RunRecord& run,
                      const std::optional<double>& theta, const std::optional<double>& xi) {
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, run.id);
  // Every snapshot, the window's and the survey's, in increasing theta.
  struct Entry {
    storage::SnapshotEntry where;
    storage::SnapshotGroup group;
  };
  std::vector<Entry> all;
  for (const storage::SnapshotGroup group :
       {storage::SnapshotGroup::window, storage::SnapshotGroup::survey}) {
    Result<std::vector<storage::SnapshotEntry>> entries = storage::list_snapshots(file, group);
    if (!entries.ok()) return problem(500, "the run file: " + entries.status().to_string());
    for (const storage::SnapshotEntry& entry : entries.value()) all.push_back({entry, group});
  }
  if (all.empty()) return problem(409, "run '" + run.id + "' kept no snapshot");
  std::stable_sort(all.begin(), all.end(), [](const Entry& a, const Entry& b) {
    return a.where.theta_degrees < b.where.theta_degrees;
  });
  // The snapshot nearest the asked slope, else the middle of the window's; only that one is
  // read.
  std::vector<std::size_t> window;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].group == storage::SnapshotGroup::window) window.push_back(i);
  }
  std::size_t chosen = window.empty() ? all.size() / 2 : window[window.size() / 2];
  if (theta) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (std::abs(all[i].where.theta_degrees - *theta) <
          std::abs(all[chosen].where.theta_degrees - *theta)) {
        chosen = i;
      }
    }
  }
  const Entry& entry = all[chosen];
  Result<Snapshot> snapshot = storage::read_snapshot(file, entry.where.step, entry.group);
  if (!snapshot.ok()) return problem(500, "the run file: " + snapshot.status().to_string());
  json document = api::network_to_json(network_view(snapshot.value()));
  ClusterSettings clusters = run_cluster_settings(run);
  if (xi) clusters.xi = *xi;
  // network_view keeps every contact, in the snapshot's order, like the labels.
  document["contacts"]["cluster"] = label_clusters(snapshot.value(), clusters);
  document["critical_xi"] = clusters.xi;
  document["step"] = entry.where.step;
  document["survey"] = entry.group == storage::SnapshotGroup::survey;
  json available = json::array();
  for (const Entry& one : all) available.push_back(one.where.theta_degrees);
  document["snapshot_thetas"] = std::move(available);
  return json_ok(document);
}

Response handle_network(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"theta", "xi"});
  std::optional<double> theta;
  if (const auto text = request.query_param("theta")) {
    theta = parse_number(*text);
    if (!theta) errors.add("theta", "must be a number (degrees)");
  }
  const std::optional<double> xi = read_xi_query(request, errors);
  if (!errors.ok()) return validation_problem(errors);
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  auto number_or_none = [](const std::optional<double>& value) {
    if (!value) return std::string("none");
    char text[32];
    std::snprintf(text, sizeof text, "%.17g", *value);
    return std::string(text);
  };
  const std::string key = "network?theta=" + number_or_none(theta) + "&xi=" + number_or_none(xi);
  return context.responses->get(lookup.run->id, key,
                                [&] { return read_network(context, *lookup.run, theta, xi); });
}

Response handle_data(const ApiContext& context, const Request& request) {
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, lookup.run->id);
  std::error_code error;
  if (!std::filesystem::is_regular_file(file, error)) {
    return problem(500, "the run file of '" + lookup.run->id + "' is missing");
  }
  Response response;
  response.content_type = "application/x-hdf5";
  response.file = file;
  response.headers.emplace_back("Content-Disposition",
                                "attachment; filename=\"" + lookup.run->id + ".h5\"");
  return response;
}

// The XDMF of the run file (docs/paraview.md), naming it as GET data.h5 names its download, so
// that the two files saved side by side open in ParaView. Runs that finished before the XDMF
// was written beside their file get one described on the spot.
Response handle_xdmf(const ApiContext& context, const Request& request) {
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, lookup.run->id);
  Response response;
  response.content_type = "application/xml; charset=utf-8";
  response.headers.emplace_back("Content-Disposition",
                                "attachment; filename=\"" + lookup.run->id + ".xmf\"");
  const std::filesystem::path xdmf = storage::xdmf_path(file);
  std::error_code error;
  if (std::filesystem::is_regular_file(xdmf, error)) {
    response.file = xdmf;
    return response;
  }
  Result<std::string> text = storage::describe_run_file(file, file.filename().string());
  if (!text.ok()) return problem(500, "the run file: " + text.status().to_string());
  response.body = std::move(text).value();
  return response;
}

Response handle_cancel(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  const Transition outcome = context.store->cancel(id);
  if (outcome == Transition::done) {
    context.executor->cancel(id);
    remove_run_files(context, id);
  }
  if (outcome == Transition::not_found) return problem(404, "no run '" + id + "'");
  if (outcome == Transition::error) return problem(503, "the database failed");
  Lookup lookup = find_run(context, request);
  if (lookup.failure) return *lookup.failure;
  if (outcome == Transition::conflict) {
    return problem(409, "run '" + id + "' is " +
                            std::string(storage::to_string(lookup.run->status)) +
                            "; only queued or running runs can be cancelled");
  }
  return json_ok(run_to_json(*lookup.run));
}

Response handle_delete(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  Result<std::optional<std::string>> study = context.store->study_of_run(id);
  if (!study.ok()) return problem(503, study.status().to_string());
  if (study.value()) {
    return problem(409, "run '" + id + "' belongs to study '" + *study.value() +
                            "'; DELETE /studies/" + *study.value() + " removes it with its study");
  }
  const Transition outcome = context.store->remove(id);
  if (outcome == Transition::not_found) return problem(404, "no run '" + id + "'");
  if (outcome == Transition::error) return problem(503, "the database failed");
  if (outcome == Transition::conflict) {
    return problem(409, "run '" + id + "' is not finished; cancel it first");
  }
  remove_run_files(context, id);
  context.textures->erase(id);
  context.responses->erase(id);
  Response response;
  response.status = 204;
  return response;
}

}  // namespace

void register_run_routes(http::HttpServer& server, const ApiContext& context) {
  auto bind = [&context](ApiHandler handler) { return bind_handler(context, handler); };
  auto bind_read = [&context](ApiHandler handler) { return bind_read_handler(context, handler); };
  const std::string id = "/runs/([^/]+)";
  server.add_route("POST", "/runs", "/runs", bind(handle_create));
  server.add_route("GET", "/runs", "/runs", bind_read(handle_list));
  server.add_route("GET", id, "/runs/{id}", bind_read(handle_get));
  server.add_route("DELETE", id, "/runs/{id}", bind(handle_delete));
  server.add_route("GET", id + "/texture", "/runs/{id}/texture", bind_read(handle_texture));
  server.add_route("GET", id + "/series", "/runs/{id}/series", bind_read(handle_series));
  server.add_route("GET", id + "/avalanches", "/runs/{id}/avalanches",
                   bind_read(handle_avalanches));
  server.add_route("GET", id + "/network", "/runs/{id}/network", bind_read(handle_network));
  server.add_route("GET", id + "/data\\.h5", "/runs/{id}/data.h5", bind_read(handle_data));
  server.add_route("GET", id + "/data\\.xmf", "/runs/{id}/data.xmf", bind_read(handle_xdmf));
  server.add_route("POST", id + "/cancel", "/runs/{id}/cancel", bind(handle_cancel));
}

}  // namespace nscd::app
