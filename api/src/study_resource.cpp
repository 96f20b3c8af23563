#include "nscd/api/study_resource.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <utility>

#include "nscd/api/stored_json.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

constexpr std::array<std::string_view, 5> kStatuses{"queued", "running", "succeeded", "failed",
                                                    "cancelled"};

bool is_finished(const std::string& status) {
  return status == "succeeded" || status == "failed" || status == "cancelled";
}

double progress_of(const StoredStudyRun& run) {
  if (is_finished(run.status)) return 1.0;
  return run.status == "running" ? run.fraction : 0.0;
}

json theta_c_of(const StoredStudyRun& run) {
  const json result = parse_or_null(run.result_json);
  return result.is_object() ? result.value("theta_c", json(nullptr)) : json(nullptr);
}

json run_entry(const StoredStudyRun& run) {
  return {{"id", run.id},
          {"status", run.status},
          {"point", parse_or_null(run.point_json)},
          {"progress", progress_of(run)},
          {"theta_c", theta_c_of(run)},
          {"links", {{"self", "/runs/" + run.id}, {"page", "/?run=" + run.id}}}};
}

}  // namespace

json study_resource_json(const StoredStudy& study, std::span<const StoredStudyRun> runs,
                         bool with_runs) {
  std::array<std::int64_t, kStatuses.size()> tally{};
  double progress = 0.0;
  json entries = json::array();
  for (const StoredStudyRun& run : runs) {
    for (std::size_t k = 0; k < kStatuses.size(); ++k) tally[k] += kStatuses[k] == run.status;
    progress += progress_of(run);
    if (with_runs) entries.push_back(run_entry(run));
  }
  json counts = json::object();
  for (std::size_t k = 0; k < kStatuses.size(); ++k) counts[std::string(kStatuses[k])] = tally[k];
  const std::string self = "/studies/" + study.id;
  json out = {{"id", study.id},
              {"name", study.name},
              {"status", study.status},
              {"spec", parse_or_null(study.spec_json)},
              {"axes", parse_or_null(study.axes_json)},
              {"created_at", study.created_at},
              {"runs_total", runs.size()},
              {"counts", std::move(counts)},
              {"progress", runs.empty() ? 0.0 : progress / static_cast<double>(runs.size())},
              {"links",
               {{"self", self},
                {"summary", self + "/summary"},
                {"table", self + "/runs.csv"},
                {"page", "/?study=" + study.id}}}};
  if (with_runs) out["runs"] = std::move(entries);
  return out;
}

}  // namespace nscd::api
