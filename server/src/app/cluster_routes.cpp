#include "app/cluster_routes.hpp"

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/route_helpers.hpp"
#include "nscd/analysis/clusters.hpp"
#include "nscd/api/cluster_json.hpp"
#include "nscd/api/run_params.hpp"
#include "storage/layout.hpp"
#include "storage/run_file.hpp"
#include "storage/uploaded_beds.hpp"

namespace nscd::app {
namespace {

using http::Request;
using http::Response;
using nlohmann::json;

/// More slopes than a page would ask for is a mistake, not a request.
constexpr std::size_t kMaxThetas = 100;

/// The analysis again, from the run file.
Result<json> analyse_file(const storage::RunRecord& run, const std::filesystem::path& file,
                          const ClusterSettings& settings) {
  Result<std::vector<Snapshot>> window = storage::read_snapshots(file);
  if (!window.ok()) return window.status();
  Result<std::vector<Snapshot>> survey =
      storage::read_snapshots(file, storage::SnapshotGroup::survey);
  if (!survey.ok()) return survey.status();
  Result<std::vector<SeriesPoint>> series = storage::read_series(file);
  if (!series.ok()) return series.status();
  const json result = json::parse(run.result_json, nullptr, false);
  std::optional<double> theta_c;
  double window_low = 0.0;
  double window_high = 0.0;
  if (result.is_object()) {
    if (result.contains("theta_c") && result["theta_c"].is_number()) {
      theta_c = result["theta_c"].get<double>();
    }
    const json& bounds = result.value("window", json());
    if (bounds.is_array() && bounds.size() == 2 && bounds[0].is_number() && bounds[1].is_number()) {
      window_low = bounds[0].get<double>();
      window_high = bounds[1].get<double>();
    }
  }
  std::vector<const Snapshot*> all;
  for (const Snapshot& snapshot : survey.value()) all.push_back(&snapshot);
  for (const Snapshot& snapshot : window.value()) all.push_back(&snapshot);
  Result<ClusterReport> report = analyse_run_clusters(all, series.value(), theta_c, settings);
  if (!report.ok()) return report.status();
  return api::clusters_to_json(report.value(), window_low, window_high);
}

Response handle_clusters(const ApiContext& context, const Request& request) {
  Status errors = check_query(request, {"xi", "theta"});
  const std::optional<double> xi = read_xi_query(request, errors);
  std::vector<double> thetas;
  if (const auto text = request.query_param("theta")) {
    for (const std::string& item : split_list(*text)) {
      const auto theta = parse_number(item);
      if (!theta) {
        errors.add("theta", "must be a comma-separated list of slopes in degrees");
        break;
      }
      thetas.push_back(*theta);
    }
    if (thetas.size() > kMaxThetas) {
      errors.add("theta", "must list at most " + std::to_string(kMaxThetas) + " slopes");
    }
  }
  if (!errors.ok()) return validation_problem(errors);
  Lookup lookup = find_finished_run(context, request);
  if (lookup.failure) return *lookup.failure;
  const storage::RunRecord& run = *lookup.run;
  const std::filesystem::path file = storage::run_file_path(context.runs_dir, run.id);

  ClusterSettings settings = run_cluster_settings(run);
  json document;
  if (!xi || *xi == settings.xi) {
    Result<std::optional<std::string>> stored = storage::read_clusters_json(file);
    if (!stored.ok()) return problem(500, "the run file: " + stored.status().to_string());
    if (stored.value()) document = json::parse(*stored.value(), nullptr, false);
  }
  if (document.is_null() || document.is_discarded()) {
    if (xi) settings.xi = *xi;
    Result<json> analysed = analyse_file(run, file, settings);
    if (!analysed.ok()) return problem(500, "the run file: " + analysed.status().to_string());
    document = std::move(analysed).value();
  }
  api::keep_nearest_distributions(document, thetas);
  return json_ok(document);
}

}  // namespace

std::optional<double> read_xi_query(const Request& request, Status& errors) {
  const auto text = request.query_param("xi");
  if (!text) return std::nullopt;
  const std::optional<double> xi = parse_number(*text);
  if (!xi || !(*xi >= 0.0 && *xi <= 1.0)) {
    errors.add("xi", "must be a number in [0, 1]");
    return std::nullopt;
  }
  return xi;
}

ClusterSettings run_cluster_settings(const storage::RunRecord& run) {
  const Result<api::RunParams> params =
      api::parse_run_params(json::parse(run.params_json, nullptr, false));
  return params.ok() ? api::to_cluster_settings(params.value()) : ClusterSettings{};
}

void register_cluster_routes(http::HttpServer& server, const ApiContext& context) {
  server.add_route("GET", "/runs/([^/]+)/clusters", "/runs/{id}/clusters",
                   bind_read_handler(context, handle_clusters));
}

}  // namespace nscd::app
