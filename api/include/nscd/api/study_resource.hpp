// The study resource (api/openapi.yaml, components.schemas.Study): what GET /studies/{id}
// returns, and each study of GET /studies (without its runs), POST /studies (202 and its
// replays) and POST /studies/{id}/cancel.
//
// Wire contract:
//   {"id", "name", "status", "spec", "axes", "created_at", "runs_total",
//    "counts": {"queued", "running", "succeeded", "failed", "cancelled"}, "progress", "links",
//    "runs": [{"id", "status", "point", "progress", "theta_c", "links"}]}
// - "spec" and "axes" are the stored documents (null when one does not parse); a run's
//   "point" is its values of the axes, and "theta_c" its result's (null until it succeeded).
// - A run's progress is 1 once it has finished (succeeded, failed or cancelled), its worker's
//   fraction while it runs and 0 while it is queued; the study's is their mean (0 without runs).
// - "links": self (/studies/{id}), summary, table (runs.csv) and page (/?study={id}).
#pragma once

#include <nlohmann/json.hpp>
#include <span>
#include <string>

namespace nscd::api {

/// One run of a study, in the wire's types.
struct StoredStudyRun {
  std::string id;
  std::string status;       ///< queued, running, succeeded, failed or cancelled
  double fraction = 0.0;    ///< its worker's last reported progress
  std::string point_json;   ///< {axis: value} of this run, as stored
  std::string result_json;  ///< empty unless succeeded
};

/// A study as the server's store records it, in the wire's types.
struct StoredStudy {
  std::string id;
  std::string name;
  std::string status;      ///< the study's (from its runs' statuses, by the store)
  std::string spec_json;   ///< the body it was created with, as stored
  std::string axes_json;   ///< the names of its axes, as stored
  std::string created_at;  ///< RFC 3339
};

/// The study resource of `study` and its runs; with `with_runs` false, without "runs".
nlohmann::json study_resource_json(const StoredStudy& study, std::span<const StoredStudyRun> runs,
                                   bool with_runs);

}  // namespace nscd::api
