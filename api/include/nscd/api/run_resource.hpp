// The run resource (api/openapi.yaml, components.schemas.Run): what GET /runs/{id} returns,
// and each run of GET /runs, POST /runs (202 and its replays) and POST /runs/{id}/cancel.
//
// Wire contract:
//   {"id", "name", "status", "params", "created_at", "started_at", "finished_at",
//    "progress": {"phase", "fraction", "step", "theta"}, "result", "error", "attempts",
//    "checkpoint": {"resumes", "resumed_from_step", "refused"}, "links"}
// - "params" and "result" are the stored JSON documents; one that does not parse (or an
//   empty result) is null. An empty phase, error or refusal is null, as are the times of a
//   run that has not started or finished.
// - "links" always has self (/runs/{id}) and page (/?run={id}); a succeeded run also links
//   its results: texture, series, network, clusters, data (the HDF5 file) and xdmf.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace nscd::api {

/// The last progress a worker reported.
struct RunProgress {
  std::string phase;  ///< bed, relax, tilt, done; empty until the first report
  double fraction = 0.0;
  std::int64_t step = 0;
  double theta = 0.0;
};

/// A run as the server's store records it, in the wire's own types: the store's record stays
/// in server/, and this is all the resource is made of.
struct StoredRun {
  std::string id;
  std::string name;
  std::string status;       ///< queued, running, succeeded, failed or cancelled
  std::string params_json;  ///< the run's parameters as stored (api::to_json(RunParams))
  std::string created_at;   ///< RFC 3339
  std::optional<std::string> started_at;   ///< RFC 3339; nullopt until it starts
  std::optional<std::string> finished_at;  ///< RFC 3339; nullopt until it ends
  RunProgress progress;
  std::string result_json;  ///< empty unless succeeded
  std::string error;        ///< empty unless failed
  int attempts = 0;         ///< times a worker started it
  int resumes = 0;          ///< times it resumed from a checkpoint
  std::optional<std::int64_t> resumed_from_step;
  std::string checkpoint_note;  ///< why its last checkpoint was refused; empty when none was
  std::string study;            ///< the id of the study that holds it; empty: none
};

/// The run resource of `run`.
nlohmann::json run_resource_json(const StoredRun& run);

}  // namespace nscd::api
