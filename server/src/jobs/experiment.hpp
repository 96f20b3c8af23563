// One experiment from parameters to files, shared by the command-line tool and the server's
// workers: the prepared bed (from the cache when one matches, or the uploaded bed the run
// names), the tilt, the texture analysis and the run's HDF5 file.
//
// Uploaded beds (POST /beds) live in one folder, two files per bed id:
//   <id>.h5    the grains and their report (storage::write_bed_file, key = the id)
//   <id>.json  its summary, api::bed_summary_json: {id, width, free_grains, ...}; it also
//              holds the width, which the bed file does not
// written in that order, each atomically; a bed exists once its summary does.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "nscd/analysis/clusters.hpp"
#include "nscd/analysis/texture.hpp"
#include "nscd/api/bed_document.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"

namespace nscd::jobs {

struct ExperimentSetup {
  std::filesystem::path bed_cache;  ///< folder of cached beds; empty: no cache
  std::filesystem::path run_file;   ///< where the run's HDF5 file goes
  /// Folder of uploaded beds: a run whose params.bed is set tilts <uploaded_beds>/<id>.h5
  /// (no rain, no cache). Last, so that {bed_cache, run_file} still reads as it did.
  std::filesystem::path uploaded_beds = {};
  /// Threads that step the run's world together (WorldSettings::threads): speed only, the
  /// result is the same bits on any number.
  int threads = 1;
  /// The run's checkpoint (storage/checkpoint_file.hpp); empty: none. A checkpoint found there
  /// that was written for the same parameters is resumed from (one that cannot be read, or
  /// of other parameters, is removed and the run starts from its bed); the tilt writes one
  /// every `checkpoint_interval` of wall time, in the background. The file stays when the run
  /// ends: the caller removes it once the run's final state is recorded.
  std::filesystem::path checkpoint_file = {};
  std::chrono::milliseconds checkpoint_interval{60000};
  /// Polled every tilt step: true when the run is about to be stopped to go on later (a
  /// shutdown, a requeue): a checkpoint is written at once, before should_stop ends the run.
  std::function<bool()> checkpoint_now = {};
  /// The run resumes after tilt step `step` of its checkpoint.
  std::function<void(std::int64_t step)> on_resume = {};
  /// The checkpoint was refused, for `why`; the run starts from its bed.
  std::function<void(const std::string& why)> on_checkpoint_refused = {};
};

/// What the checkpoints of one attempt cost (ExperimentSetup::checkpoint_file).
struct CheckpointCosts {
  int written = 0;
  int failed = 0;  ///< writes that failed (a full disk): the run goes on, the last one stays
  /// The longest time the tilt waited for a copy of its state, s (the write itself runs on
  /// another thread, except the last one at a shutdown).
  double max_capture_seconds = 0.0;
  double max_write_seconds = 0.0;
  std::uintmax_t last_bytes = 0;  ///< size of the last checkpoint, with its snapshots' files
};

struct ExperimentOutcome {
  TiltResult result;
  TextureReport texture;
  std::string texture_json;
  ClusterReport clusters;
  std::string clusters_json;
  /// The document of GET /runs/{id}/avalanches (api::avalanches_to_json).
  std::string avalanches_json;
  bool bed_from_cache = false;
  /// The bed's own state before the tilt at the run's friction, as the JSON text of
  /// api::bed_fabric_to_json; "null" when it could not be measured.
  std::string bed_fabric_json = "null";
  double tilt_rate_per_time = 0.0;  ///< degrees per sqrt(D/g): tilt_rate / time_step
  double analysis_seconds = 0.0;
  double write_seconds = 0.0;
  /// The tilt step of the checkpoint this attempt resumed from; nullopt: from the bed.
  std::optional<std::int64_t> resumed_from_step;
  CheckpointCosts checkpoints;
};

/// A strong ETag of a texture document: the quoted 64-bit FNV-1a of its bytes.
std::string texture_etag(const std::string& document);

/// The `result` of the run resource: the headline numbers, the solver's record and where the
/// time went (`granular run --result` writes it too).
nlohmann::json run_result_json(const ExperimentOutcome& outcome, double wall_seconds);

/// A rained bed, and whether it came from the cache.
struct RainedBed {
  BedState bed;
  bool from_cache = false;
  double seconds = 0.0;  ///< wall time of the rain; 0 from the cache
};

/// The rain of `params` (params.bed is ignored), read from the cache folder `bed_cache` when
/// it holds it, else rained and written there; an empty `bed_cache`: no cache.
/// `threads` as in ExperimentSetup.
Result<RainedBed> rained_bed(const api::RunParams& params, const std::filesystem::path& bed_cache,
                             int threads, const TiltObserver& observer = {});

/// Runs the experiment of `params`: on the uploaded bed params.bed if it is set, else on the
/// rain of the parameters (from setup.bed_cache when it holds it).
Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const ExperimentSetup& setup,
                                         const TiltObserver& observer = {});

/// Runs it on a bed already imported (granular run --bed FILE); params.bed must be its id.
Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const api::ImportedBed& bed,
                                         const ExperimentSetup& setup,
                                         const TiltObserver& observer = {});

/// The core's settings of a run on `bed`: those of `params`, with the bed's width
/// (bed.width and world.periodic_width) and its number of free grains.
TiltSettings tilt_settings_for(const api::RunParams& params, const api::ImportedBed& bed);

}  // namespace nscd::jobs
