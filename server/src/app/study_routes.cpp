#include "app/study_routes.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "app/resource_ids.hpp"
#include "app/route_helpers.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/api/stored_json.hpp"
#include "nscd/api/study.hpp"
#include "nscd/api/study_resource.hpp"
#include "storage/layout.hpp"
#include "storage/uploaded_beds.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;
using nlohmann::json;
using storage::RunStatus;
using storage::StudyMember;
using storage::StudyRecord;
using storage::Transition;

using api::parse_or_null;

std::vector<std::string> axes_of(const StudyRecord& study) {
  const json axes = parse_or_null(study.axes_json);
  std::vector<std::string> out;
  if (axes.is_array()) {
    for (const json& axis : axes) {
      if (axis.is_string()) out.push_back(axis.get<std::string>());
    }
  }
  return out;
}

// The records in the wire's types; api/ shapes the resource from them.
json study_to_json(const StudyRecord& study, const std::vector<StudyMember>& members,
                   bool with_runs) {
  api::StoredStudy stored;
  stored.id = study.id;
  stored.name = study.name;
  stored.status = std::string(storage::to_string(storage::study_status(study, members)));
  stored.spec_json = study.spec_json;
  stored.axes_json = study.axes_json;
  stored.created_at = storage::format_rfc3339(study.created_ms);
  std::vector<api::StoredStudyRun> runs;
  runs.reserve(members.size());
  for (const StudyMember& member : members) {
    runs.push_back({member.run.id, std::string(storage::to_string(member.run.status)),
                    member.run.progress.fraction, member.point_json, member.run.result_json});
  }
  return api::study_resource_json(stored, runs, with_runs);
}

// The study of the path and its runs, or the response that explains why there are none.
struct StudyLookup {
  std::optional<StudyRecord> study;
  std::vector<StudyMember> members;
  std::optional<Response> failure;
};

StudyLookup find_study(const ApiContext& context, const std::string& id) {
  StudyLookup lookup;
  Result<std::optional<StudyRecord>> found = context.store->get_study(id);
  if (!found.ok()) {
    lookup.failure = problem(503, found.status().to_string());
  } else if (!found.value()) {
    lookup.failure = problem(404, "no study '" + id + "'");
  } else {
    Result<std::vector<StudyMember>> members = context.store->study_members(id);
    if (!members.ok()) {
      lookup.failure = problem(503, members.status().to_string());
    } else {
      lookup.study = std::move(*found.value());
      lookup.members = std::move(members).value();
    }
  }
  return lookup;
}

// The stored summary if it was computed from the runs as they are now; else a new one,
// stored.
Result<json> current_summary(const ApiContext& context, const StudyRecord& study,
                             const std::vector<StudyMember>& members) {
  const std::string key = storage::study_summary_key(members);
  if (key == study.summary_key && !study.summary_json.empty()) {
    json stored = parse_or_null(study.summary_json);
    if (stored.is_object()) return stored;
  }
  std::vector<api::StudyRunResult> results;
  for (const StudyMember& member : members) {
    api::StudyRunResult result;
    result.id = member.run.id;
    result.status = std::string(storage::to_string(member.run.status));
    result.point = parse_or_null(member.point_json);
    if (member.run.status == RunStatus::succeeded) {
      Result<std::shared_ptr<const std::string>> texture = load_texture(context, member.run);
      if (!texture.ok()) {
        return Status::failure(
            "summary", "the texture of run " + member.run.id + ": " + texture.status().to_string());
      }
      result.texture = parse_or_null(*texture.value());
      result.result = parse_or_null(member.run.result_json);
    }
    results.push_back(std::move(result));
  }
  json summary = api::summarise_study(axes_of(study), results);
  summary["study"] = study.id;
  summary["updated_at"] = storage::format_rfc3339(storage::now_ms());
  // A summary that cannot be stored is still the right answer; the next request tries again.
  (void)context.store->store_study_summary(study.id, key, summary.dump());
  return summary;
}

Response handle_create_study(const ApiContext& context, const Request& request) {
  if (auto refused = check_json_type(request)) return *refused;
  Result<json> body = api::parse_json_text(request.body);
  if (!body.ok()) return problem(400, "the body " + body.status().errors().front().message);
  Result<api::StudySpec> spec = api::parse_study_spec(body.value());
  if (!spec.ok()) return validation_problem(spec.status());
  Result<std::vector<api::StudyRun>> runs = api::expand_study(spec.value());
  if (!runs.ok()) return validation_problem(runs.status());

  std::set<std::string> beds;
  for (const api::StudyRun& run : runs.value()) {
    if (!run.params.bed.empty()) beds.insert(run.params.bed);
  }
  for (const std::string& bed : beds) {
    Result<std::optional<json>> found =
        storage::read_uploaded_bed_summary(context.uploaded_beds_dir, bed);
    if (!found.ok() || !found.value()) {
      return validation_problem(
          Status::failure("bed", "no readable uploaded bed with id " + bed + " (POST /beds)"));
    }
  }

  StudyRecord study;
  study.name = spec.value().name;
  study.spec_json = api::to_json(spec.value()).dump();
  study.axes_json = json(spec.value().axes).dump();
  std::vector<storage::NewStudyRun> new_runs;
  for (const api::StudyRun& run : runs.value()) {
    new_runs.push_back({"", run.params.name, api::to_json(run.params).dump(), run.point.dump()});
  }
  KeyRead key = read_idempotency_key(request, "POST /studies", study.spec_json);
  if (key.failure) return *key.failure;
  if (auto refused = refuse_over_quota(context, static_cast<std::int64_t>(new_runs.size()))) {
    return *refused;
  }
  auto outcome = storage::RunStore::CreateOutcome::duplicate_id;
  std::string replayed;
  for (int attempt = 0; attempt < 4 && outcome == storage::RunStore::CreateOutcome::duplicate_id;
       ++attempt) {
    study.id = new_resource_id();
    for (storage::NewStudyRun& run : new_runs) run.run_id = new_resource_id();
    outcome = context.store->create_study(study, new_runs, context.queue_limit,
                                          key.key ? &*key.key : nullptr, &replayed);
  }
  if (outcome == storage::RunStore::CreateOutcome::replayed) {
    return replay(replayed, "/studies/", [&](const std::string& study_id) {
      StudyLookup found = find_study(context, study_id);
      return found.study ? std::optional<json>(study_to_json(*found.study, found.members, true))
                         : std::nullopt;
    });
  }
  if (outcome == storage::RunStore::CreateOutcome::key_reused) {
    return validation_problem(Status::failure(
        "Idempotency-Key", "was used for another body; a retry must send the same body"));
  }
  if (outcome == storage::RunStore::CreateOutcome::queue_full) {
    Response response = problem(429, "the queue holds " + std::to_string(context.queue_limit) +
                                         " runs already (the server's --queue-limit); a study is "
                                         "taken whole once it has room: retry later");
    response.headers.emplace_back("Retry-After", std::to_string(context.retry_after_seconds));
    return response;
  }
  if (outcome == storage::RunStore::CreateOutcome::error) {
    Response response =
        problem(503, "the study could not be recorded (is the data directory's disk full?)");
    response.headers.emplace_back("Retry-After", std::to_string(context.retry_after_seconds));
    return response;
  }
  if (outcome != storage::RunStore::CreateOutcome::created) {
    return problem(500, "could not draw fresh ids");
  }
  context.executor->notify();

  StudyLookup created = find_study(context, study.id);
  if (created.failure) return *created.failure;
  Response response = json_ok(study_to_json(*created.study, created.members, true), 202);
  response.headers.emplace_back("Location", "/studies/" + study.id);
  return response;
}

Response handle_list_studies(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"limit", "page_token"});
  const PageQuery page_query = read_page_query(request, errors);
  const int limit = page_query.limit;
  const std::optional<std::int64_t> before = page_query.before;
  if (!errors.ok()) return validation_problem(errors);
  Result<storage::StudyPage> page = context.store->list_studies(limit, before);
  if (!page.ok()) return problem(503, page.status().to_string());
  json studies = json::array();
  for (const StudyRecord& study : page.value().studies) {
    Result<std::vector<StudyMember>> members = context.store->study_members(study.id);
    if (!members.ok()) return problem(503, members.status().to_string());
    studies.push_back(study_to_json(study, members.value(), false));
  }
  const auto& next = page.value().next_before;
  return json_ok({{"studies", std::move(studies)},
                  {"next_page_token", next ? json(encode_page_token(*next)) : json(nullptr)}});
}

Response handle_get_study(const ApiContext& context, const Request& request) {
  if (Status errors = check_query(request, {}); !errors.ok()) return validation_problem(errors);
  StudyLookup lookup = find_study(context, request.path_params.at(0));
  if (lookup.failure) return *lookup.failure;
  return json_ok(study_to_json(*lookup.study, lookup.members, true));
}

Response handle_summary(const ApiContext& context, const Request& request) {
  if (Status errors = check_query(request, {}); !errors.ok()) return validation_problem(errors);
  StudyLookup lookup = find_study(context, request.path_params.at(0));
  if (lookup.failure) return *lookup.failure;
  Result<json> summary = current_summary(context, *lookup.study, lookup.members);
  if (!summary.ok()) return problem(500, summary.status().to_string());
  return json_ok(summary.value());
}

Response handle_table(const ApiContext& context, const Request& request) {
  if (Status errors = check_query(request, {}); !errors.ok()) return validation_problem(errors);
  StudyLookup lookup = find_study(context, request.path_params.at(0));
  if (lookup.failure) return *lookup.failure;
  Result<json> summary = current_summary(context, *lookup.study, lookup.members);
  if (!summary.ok()) return problem(500, summary.status().to_string());
  Response response;
  response.content_type = "text/csv; charset=utf-8";
  response.body = api::study_table_csv(summary.value(), axes_of(*lookup.study));
  response.headers.emplace_back("Content-Disposition",
                                "attachment; filename=\"study-" + lookup.study->id + ".csv\"");
  return response;
}

Response handle_cancel_study(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  StudyLookup lookup = find_study(context, id);
  if (lookup.failure) return *lookup.failure;
  bool open = false;
  for (const StudyMember& member : lookup.members) {
    open = open || !storage::is_finished(member.run.status);
  }
  if (!open) {
    return problem(409, "study '" + id + "' is finished; only a study with queued or running " +
                            "runs can be cancelled");
  }
  if (context.store->mark_study_cancelled(id) == Transition::error) {
    return problem(503, "the database failed");
  }
  for (const StudyMember& member : lookup.members) {
    if (storage::is_finished(member.run.status)) continue;
    // A run that finished meanwhile keeps its state (conflict).
    const Transition outcome = context.store->cancel(member.run.id);
    if (outcome == Transition::done) {
      context.executor->cancel(member.run.id);
      remove_run_files(context, member.run.id);
    }
    if (outcome == Transition::error) return problem(503, "the database failed");
  }
  StudyLookup cancelled = find_study(context, id);
  if (cancelled.failure) return *cancelled.failure;
  return json_ok(study_to_json(*cancelled.study, cancelled.members, true));
}

Response handle_delete_study(const ApiContext& context, const Request& request) {
  const std::string& id = request.path_params.at(0);
  std::vector<std::string> removed;
  const Transition outcome = context.store->remove_study(id, removed);
  if (outcome == Transition::not_found) return problem(404, "no study '" + id + "'");
  if (outcome == Transition::error) return problem(503, "the database failed");
  if (outcome == Transition::conflict) {
    return problem(409, "study '" + id + "' has queued or running runs; cancel it first");
  }
  for (const std::string& run_id : removed) {
    remove_run_files(context, run_id);
    context.textures->erase(run_id);
    context.responses->erase(run_id);
  }
  Response response;
  response.status = 204;
  return response;
}

}  // namespace

void refresh_study_summary(const ApiContext& context, const std::string& run_id) {
  Result<std::optional<std::string>> study = context.store->study_of_run(run_id);
  if (!study.ok() || !study.value()) return;
  StudyLookup lookup = find_study(context, *study.value());
  if (lookup.failure) return;
  (void)current_summary(context, *lookup.study, lookup.members);
}

void register_study_routes(http::HttpServer& server, const ApiContext& context) {
  auto bind = [&context](ApiHandler handler) { return bind_handler(context, handler); };
  auto bind_read = [&context](ApiHandler handler) { return bind_read_handler(context, handler); };
  const std::string id = "/studies/([^/]+)";
  server.add_route("POST", "/studies", "/studies", bind(handle_create_study));
  server.add_route("GET", "/studies", "/studies", bind_read(handle_list_studies));
  server.add_route("GET", id, "/studies/{id}", bind_read(handle_get_study));
  server.add_route("DELETE", id, "/studies/{id}", bind(handle_delete_study));
  server.add_route("GET", id + "/summary", "/studies/{id}/summary", bind_read(handle_summary));
  server.add_route("GET", id + "/runs\\.csv", "/studies/{id}/runs.csv", bind_read(handle_table));
  server.add_route("POST", id + "/cancel", "/studies/{id}/cancel", bind(handle_cancel_study));
}

}  // namespace nscd::app
