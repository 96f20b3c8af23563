#include "nscd/api/run_resource.hpp"

#include <utility>

#include "nscd/api/stored_json.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

json text_or_null(const std::string& text) {
  return text.empty() ? json(nullptr) : json(text);
}

template <class T>
json optional_or_null(const std::optional<T>& value) {
  return value ? json(*value) : json(nullptr);
}

}  // namespace

json run_resource_json(const StoredRun& run) {
  json progress = {{"phase", text_or_null(run.progress.phase)},
                   {"fraction", run.progress.fraction},
                   {"step", run.progress.step},
                   {"theta", run.progress.theta}};
  const std::string self = "/runs/" + run.id;
  json links = {{"self", self}, {"page", "/?run=" + run.id}};
  // Only a succeeded run has results: their routes answer 409 for any other.
  if (run.status == "succeeded") {
    links["texture"] = self + "/texture";
    links["series"] = self + "/series";
    links["network"] = self + "/network";
    links["clusters"] = self + "/clusters";
    links["data"] = self + "/data.h5";
    links["xdmf"] = self + "/data.xmf";
  }
  if (!run.study.empty()) links["study"] = "/studies/" + run.study;
  return {{"id", run.id},
          {"name", run.name},
          {"status", run.status},
          {"params", parse_or_null(run.params_json)},
          {"created_at", run.created_at},
          {"started_at", optional_or_null(run.started_at)},
          {"finished_at", optional_or_null(run.finished_at)},
          {"progress", std::move(progress)},
          {"result", parse_or_null(run.result_json)},
          {"error", text_or_null(run.error)},
          {"study", text_or_null(run.study)},
          {"attempts", run.attempts},
          {"checkpoint",
           {{"resumes", run.resumes},
            {"resumed_from_step", optional_or_null(run.resumed_from_step)},
            {"refused", text_or_null(run.checkpoint_note)}}},
          {"links", std::move(links)}};
}

}  // namespace nscd::api
