// The routes of studies (SPEC section 4): sets of ordinary runs varied along axes, and the
// aggregates of their texture documents.
//
//   POST   /studies                 create a study and queue its runs: 202 + Location
//   GET    /studies                 newest first, ?limit=&page_token=
//   GET    /studies/{id}            the study resource: state, counts, progress, its runs
//   GET    /studies/{id}/summary    per point of the non-seed axes: mean, sd, 95 % interval
//   GET    /studies/{id}/runs.csv   the per-run table
//   POST   /studies/{id}/cancel     cancels its queued and running runs
//   DELETE /studies/{id}            a finished study with its runs and their files
//
// The summary is stored with the study and recomputed when one of its runs finishes
// (refresh_study_summary, called by the worker pool) or when a GET finds it out of date.
#pragma once

#include <string>

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

void register_study_routes(http::HttpServer& server, const ApiContext& context);

/// Recomputes and stores the summary of the study that owns run `run_id`, if any, unless it
/// is current. Errors are left for the next GET to meet again.
void refresh_study_summary(const ApiContext& context, const std::string& run_id);

}  // namespace nscd::app
