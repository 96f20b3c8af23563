#include "jobs/experiment.hpp"

#include <chrono>
#include <system_error>

#include "nscd/api/texture_json.hpp"
#include "storage/run_file.hpp"

namespace nscd::jobs {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

std::string program_version() {
  return "granular-texture " GRANULAR_VERSION;
}

Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const ExperimentPaths& paths,
                                         const TiltObserver& observer) {
  Status status = api::validate(params);
  if (!status.ok()) return status;
  const TiltSettings settings = api::to_tilt_settings(params);

  ExperimentOutcome outcome;
  const auto bed_start = Clock::now();
  std::optional<BedState> bed;
  std::filesystem::path bed_file;
  const std::string key = api::bed_cache_key(params);
  if (!paths.bed_cache.empty()) {
    bed_file = paths.bed_cache / ("bed-" + key + ".h5");
    Result<BedState> cached = storage::read_bed_file(bed_file, key);
    if (cached.ok()) {
      bed = std::move(cached).value();
      outcome.bed_from_cache = true;
    }
  }
  if (!bed) {
    Result<BedState> prepared = prepare_tilt_bed(settings, observer);
    if (!prepared.ok()) return prepared.status();
    bed = std::move(prepared).value();
    if (!bed_file.empty()) {
      // A cache that cannot be written (full disk) costs the next run the rain, nothing more.
      std::error_code error;
      std::filesystem::create_directories(paths.bed_cache, error);
      (void)storage::write_bed_file(bed_file, *bed, key);
    }
  }
  const double bed_seconds = outcome.bed_from_cache ? 0.0 : seconds_since(bed_start);

  Result<TiltResult> tilted = run_tilt(settings, *bed, observer);
  if (!tilted.ok()) return tilted.status();
  outcome.result = std::move(tilted).value();
  outcome.result.bed_seconds = bed_seconds;

  const auto analysis_start = Clock::now();
  Result<TextureReport> texture =
      analyse_texture(outcome.result.snapshots, outcome.result.theta_c, outcome.result.window_low,
                      outcome.result.window_high);
  if (!texture.ok()) return texture.status();
  outcome.texture = std::move(texture).value();
  outcome.texture_json = api::texture_to_json(outcome.texture).dump();
  outcome.analysis_seconds = seconds_since(analysis_start);

  const auto write_start = Clock::now();
  storage::RunFileContent content;
  content.params_json = api::to_json(params).dump();
  content.program_version = program_version();
  content.result = &outcome.result;
  content.texture = &outcome.texture;
  content.texture_json = outcome.texture_json;
  status = storage::write_run_file(paths.run_file, content);
  if (!status.ok()) return status;
  outcome.write_seconds = seconds_since(write_start);
  return outcome;
}

}  // namespace nscd::jobs
