#include "jobs/experiment.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <span>
#include <sstream>
#include <system_error>
#include <thread>
#include <utility>

#include "nscd/api/avalanche_json.hpp"
#include "nscd/api/cluster_json.hpp"
#include "nscd/api/hash.hpp"
#include "nscd/api/stored_json.hpp"
#include "nscd/api/texture_json.hpp"
#include "nscd/api/version.hpp"
#include "storage/bed_file.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/partial_files.hpp"
#include "storage/run_file.hpp"
#include "storage/uploaded_beds.hpp"

namespace nscd::jobs {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The checkpoints of one attempt of a run (ExperimentSetup::checkpoint_file): it decides when
// one is due and writes it on a thread of its own, so that the tilt waits only for the copy
// of its state. One write at a time: a checkpoint falls due only once the last is written,
// except the one asked for by checkpoint_now, which waits for it and is written at once.
class CheckpointWriter {
 public:
  CheckpointWriter(const ExperimentSetup& setup, std::string params_json, std::string outcome_json)
      : setup_(setup),
        params_json_(std::move(params_json)),
        outcome_json_(std::move(outcome_json)),
        last_(Clock::now()) {}
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;
  ~CheckpointWriter() { finish(); }

  /// `observer` with checkpoints added (none without a checkpoint file).
  TiltObserver observe(const TiltObserver& observer) {
    TiltObserver observed = observer;
    if (setup_.checkpoint_file.empty()) return observed;
    observed.checkpoint_due = [this] { return due(); };
    observed.on_checkpoint = [this](TiltCheckpoint&& checkpoint) { write(std::move(checkpoint)); };
    return observed;
  }

  /// Waits for the write under way; returns the costs of every write.
  const CheckpointCosts& finish() {
    if (pending_.joinable()) pending_.join();
    return costs_;
  }

 private:
  bool due() {
    urgent_ = setup_.checkpoint_now && setup_.checkpoint_now();
    // The urgent one once per attempt; last_ is read only once the writer is done with it.
    const bool wait = urgent_ ? written_urgently_
                              : busy_.load() || Clock::now() - last_ < setup_.checkpoint_interval;
    if (wait) return false;
    asked_ = Clock::now();
    return true;
  }

  void write(TiltCheckpoint&& checkpoint) {
    costs_.max_capture_seconds = std::max(costs_.max_capture_seconds, seconds_since(asked_));
    storage::CheckpointContent content{params_json_, api::program_version(), outcome_json_,
                                       std::move(checkpoint)};
    if (pending_.joinable()) pending_.join();
    if (urgent_) {
      written_urgently_ = true;
      save(content);
      return;
    }
    busy_ = true;
    pending_ = std::thread([this, content = std::move(content)] { save(content); });
  }

  // On the writer's thread, or on the tilt's for an urgent one (never both at once).
  void save(const storage::CheckpointContent& content) {
    const auto start = Clock::now();
    const Status status = storage::write_checkpoint_file(setup_.checkpoint_file, content);
    const double seconds = seconds_since(start);
    costs_.max_write_seconds = std::max(costs_.max_write_seconds, seconds);
    if (status.ok()) {
      ++costs_.written;
      costs_.last_bytes = storage::checkpoint_bytes(setup_.checkpoint_file);
    } else {
      ++costs_.failed;
    }
    last_ = Clock::now();
    busy_ = false;
  }

  const ExperimentSetup& setup_;
  const std::string params_json_;
  const std::string outcome_json_;
  std::thread pending_;
  std::atomic<bool> busy_{false};
  Clock::time_point last_;  // when the last write ended (or the attempt began)
  Clock::time_point asked_;
  bool urgent_ = false;
  bool written_urgently_ = false;
  CheckpointCosts costs_;
};

// What a resumed attempt needs of the first one besides the tilt's state.
std::string outcome_json(const ExperimentOutcome& outcome, double bed_seconds) {
  return nlohmann::json{{"bed_from_cache", outcome.bed_from_cache},
                        {"bed_seconds", bed_seconds},
                        {"bed_fabric", api::parse_or_null(outcome.bed_fabric_json)}}
      .dump();
}

// The bed's fabric at the run's friction before its tilt (a failure leaves it null: the run
// does not depend on it).
std::string measured_bed_fabric(const TiltSettings& settings, const BedState& bed) {
  Result<BedFabric> fabric = measure_bed_fabric(bed, settings.bed.width, settings.world);
  if (!fabric.ok()) return "null";
  return api::bed_fabric_to_json(fabric.value()).dump();
}

// Every snapshot of a tilt, the window's and the survey's.
std::vector<const Snapshot*> run_snapshots(const TiltResult& result) {
  std::vector<const Snapshot*> all;
  for (const Snapshot& snapshot : result.survey) all.push_back(&snapshot);
  for (const Snapshot& snapshot : result.snapshots) all.push_back(&snapshot);
  return all;
}

// The series of the first rise, up to the first avalanche's onset and its hold: the precursors
// are looked for there, not in the tilt back and the later rises of a run with cycles. The whole
// series of a run without cycles.
std::span<const SeriesPoint> first_rise(const std::vector<SeriesPoint>& series) {
  std::size_t end = std::min<std::size_t>(1, series.size());
  while (end < series.size() && series[end].theta >= series[end - 1].theta) ++end;
  return {series.data(), end};
}

// The analyses and the run file, from a finished tilt.
Result<ExperimentOutcome> analyse_and_record(const api::RunParams& params,
                                             ExperimentOutcome outcome,
                                             const ExperimentSetup& setup) {
  const auto analysis_start = Clock::now();
  Result<TextureReport> texture =
      analyse_texture(outcome.result.snapshots, outcome.result.theta_c, outcome.result.window_low,
                      outcome.result.window_high);
  if (!texture.ok()) return texture.status();
  outcome.texture = std::move(texture).value();
  outcome.texture_json = api::texture_to_json(outcome.texture).dump();
  Result<ClusterReport> clusters =
      analyse_run_clusters(run_snapshots(outcome.result), first_rise(outcome.result.series),
                           outcome.result.theta_c, api::to_cluster_settings(params));
  if (!clusters.ok()) return clusters.status();
  outcome.clusters = std::move(clusters).value();
  outcome.clusters_json =
      api::clusters_to_json(outcome.clusters, outcome.result.window_low, outcome.result.window_high)
          .dump();
  outcome.avalanches_json =
      api::avalanches_to_json(outcome.result.avalanches, outcome.result.end).dump();
  outcome.analysis_seconds = seconds_since(analysis_start);

  const auto write_start = Clock::now();
  storage::RunFileContent content;
  content.params_json = api::to_json(params).dump();
  content.program_version = api::program_version();
  content.result = &outcome.result;
  content.texture = &outcome.texture;
  content.texture_json = outcome.texture_json;
  content.clusters = &outcome.clusters;
  content.clusters_json = outcome.clusters_json;
  content.avalanches_json = outcome.avalanches_json;
  const Status status = storage::write_run_file(setup.run_file, content);
  if (!status.ok()) return status;
  outcome.write_seconds = seconds_since(write_start);
  return outcome;
}

// A finished tilt into the outcome, then the analysis and the run file.
Result<ExperimentOutcome> record_tilt(const api::RunParams& params, const TiltSettings& settings,
                                      Result<TiltResult> tilted, ExperimentOutcome outcome,
                                      double bed_seconds, const ExperimentSetup& setup) {
  if (!tilted.ok()) return tilted.status();
  outcome.result = std::move(tilted).value();
  outcome.result.bed_seconds = bed_seconds;
  outcome.tilt_rate_per_time = physical_tilt_rate(settings);
  return analyse_and_record(params, std::move(outcome), setup);
}

// The tilt, the texture analysis and the run file, from the bed in hand.
Result<ExperimentOutcome> tilt_and_record(const api::RunParams& params,
                                          const TiltSettings& settings, const BedState& bed,
                                          ExperimentOutcome outcome, double bed_seconds,
                                          const ExperimentSetup& setup,
                                          const TiltObserver& observer) {
  TiltSettings threaded = settings;
  threaded.world.threads = setup.threads;
  outcome.bed_fabric_json = measured_bed_fabric(threaded, bed);
  CheckpointWriter checkpoints(setup, api::to_json(params).dump(),
                               outcome_json(outcome, bed_seconds));
  Result<TiltResult> tilted = run_tilt(threaded, bed, checkpoints.observe(observer));
  outcome.checkpoints = checkpoints.finish();
  return record_tilt(params, settings, std::move(tilted), std::move(outcome), bed_seconds, setup);
}

// The checkpoint of setup.checkpoint_file if there is one this run may resume from. One that
// cannot be read or was written for other parameters is refused (said, and removed).
std::optional<storage::CheckpointContent> usable_checkpoint(const api::RunParams& params,
                                                            const ExperimentSetup& setup) {
  std::error_code error;
  if (setup.checkpoint_file.empty() || !std::filesystem::exists(setup.checkpoint_file, error)) {
    return std::nullopt;
  }
  Result<storage::CheckpointContent> read = storage::read_checkpoint_file(setup.checkpoint_file);
  std::string refusal;
  if (!read.ok()) {
    refusal = read.status().errors().front().message;
  } else if (read.value().params_json != api::to_json(params).dump()) {
    refusal = "the checkpoint was written for other parameters";
  } else if (!nlohmann::json::accept(read.value().outcome_json)) {
    refusal = "the checkpoint's outcome_json is damaged";
  }
  if (refusal.empty()) return std::move(read).value();
  (void)storage::remove_checkpoint(setup.checkpoint_file);
  if (setup.on_checkpoint_refused) setup.on_checkpoint_refused(refusal);
  return std::nullopt;
}

// The tilt resumed from `checkpoint`, then the analysis and the run file. A failure under the
// field "checkpoint" means that the checkpoint did not fit: nothing was run.
Result<ExperimentOutcome> resume_and_record(const api::RunParams& params,
                                            const TiltSettings& settings,
                                            storage::CheckpointContent checkpoint,
                                            const ExperimentSetup& setup,
                                            const TiltObserver& observer) {
  const nlohmann::json first = nlohmann::json::parse(checkpoint.outcome_json);
  ExperimentOutcome outcome;
  outcome.bed_from_cache = first.value("bed_from_cache", false);
  outcome.bed_fabric_json = first.value("bed_fabric", nlohmann::json()).dump();
  const double bed_seconds = first.value("bed_seconds", 0.0);
  outcome.resumed_from_step = checkpoint.tilt.step;
  TiltSettings threaded = settings;
  threaded.world.threads = setup.threads;
  CheckpointWriter checkpoints(setup, checkpoint.params_json, checkpoint.outcome_json);
  const std::int64_t step = checkpoint.tilt.step;
  bool announced = false;
  TiltObserver observed = checkpoints.observe(observer);
  // Said once the checkpoint has been accepted and the first step is under way.
  const auto should_stop = observer.should_stop;
  observed.should_stop = [&] {
    if (!announced) {
      announced = true;
      if (setup.on_resume) setup.on_resume(step);
    }
    return should_stop && should_stop();
  };
  Result<TiltResult> tilted = resume_tilt(threaded, std::move(checkpoint.tilt), observed);
  outcome.checkpoints = checkpoints.finish();
  return record_tilt(params, settings, std::move(tilted), std::move(outcome), bed_seconds, setup);
}

bool checkpoint_refused(const Status& status) {
  return !status.ok() && status.errors().front().field == "checkpoint";
}

// Resumes from the run's checkpoint when it has a usable one; nullopt when it has none or it
// was refused (then said through setup.on_checkpoint_refused): start from the bed.
std::optional<Result<ExperimentOutcome>> try_resume(const api::RunParams& params,
                                                    const TiltSettings& settings,
                                                    const ExperimentSetup& setup,
                                                    const TiltObserver& observer) {
  std::optional<storage::CheckpointContent> checkpoint = usable_checkpoint(params, setup);
  if (!checkpoint) return std::nullopt;
  Result<ExperimentOutcome> resumed =
      resume_and_record(params, settings, std::move(*checkpoint), setup, observer);
  if (!checkpoint_refused(resumed.status())) return resumed;
  (void)storage::remove_checkpoint(setup.checkpoint_file);
  if (setup.on_checkpoint_refused) {
    setup.on_checkpoint_refused(resumed.status().errors().front().message);
  }
  return std::nullopt;
}

nlohmann::json optional_number(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

nlohmann::json precursors_json(const std::vector<Precursor>& precursors) {
  nlohmann::json list = nlohmann::json::array();
  for (const Precursor& p : precursors) {
    list.push_back({{"theta_start", p.theta_start},
                    {"theta_end", p.theta_end},
                    {"theta_peak", p.theta_peak},
                    {"peak_energy", p.peak_energy}});
  }
  return list;
}

}  // namespace

// A strong ETag of a document: the quoted 64-bit FNV-1a of its bytes.
std::string texture_etag(const std::string& document) {
  return "\"" + api::fnv1a_hex(document) + "\"";
}

// The `result` of the run resource: the headline numbers, the solver's record and where the
// time went.
nlohmann::json run_result_json(const ExperimentOutcome& outcome, double wall_seconds) {
  const TiltResult& r = outcome.result;
  return {
      {"theta_c", optional_number(r.theta_c)},
      {"avalanched", r.avalanched},
      {"window", {r.window_low, r.window_high}},
      {"onset_step", r.onset_step},
      {"contacts", outcome.texture.contacts},
      {"snapshots", outcome.texture.snapshots},
      {"mean_eta", optional_number(outcome.texture.mean_eta)},
      {"bed_from_cache", outcome.bed_from_cache},
      {"bed",
       {{"free_grains", r.bed.free_grains},
        {"base_grains", r.bed.base_grains},
        {"height", r.bed.height},
        {"solid_fraction", r.bed.solid_fraction},
        {"settled", r.bed.settled},
        {"settle_steps", r.bed.settle_steps},
        {"fabric", api::parse_or_null(outcome.bed_fabric_json)}}},
      {"end", std::string(to_string(r.end))},
      // Without their profiles: GET /runs/{id}/avalanches has them.
      {"avalanches",
       api::avalanches_to_json(r.avalanches, r.end, api::AvalancheProfiles::without)["avalanches"]},
      {"precursors", precursors_json(r.precursors)},
      {"precursor_bursts", api::precursor_bursts_to_json(outcome.clusters.precursors)},
      {"survey_snapshots", r.survey.size()},
      {"susceptibility_peak", optional_number(outcome.clusters.susceptibility_peak)},
      {"cluster_exponent", outcome.clusters.fit ? optional_number(outcome.clusters.fit->exponent)
                                                : nlohmann::json(nullptr)},
      {"relax_steps", r.relax_steps},
      {"tilt_steps", r.tilt_steps},
      {"unconverged_steps", r.unconverged_steps},
      {"fallback_steps", r.fallback_steps},
      {"episodes_rerun", r.episodes_rerun},
      {"max_penetration", r.max_penetration},
      {"tilt_rate_per_time", outcome.tilt_rate_per_time},
      {"wall_seconds", wall_seconds},
      {"bed_seconds", r.bed_seconds},
      {"relax_seconds", r.relax_seconds},
      {"tilt_seconds", r.tilt_seconds},
      {"avalanche_seconds", r.avalanche_seconds},
      {"analysis_seconds", outcome.analysis_seconds},
      {"write_seconds", outcome.write_seconds},
      {"resumed_from_step", outcome.resumed_from_step ? nlohmann::json(*outcome.resumed_from_step)
                                                      : nlohmann::json(nullptr)},
      {"checkpoints",
       {{"written", outcome.checkpoints.written},
        {"failed", outcome.checkpoints.failed},
        {"max_capture_seconds", outcome.checkpoints.max_capture_seconds},
        {"max_write_seconds", outcome.checkpoints.max_write_seconds},
        {"last_bytes", outcome.checkpoints.last_bytes}}},
      {"program_version", api::program_version()},
  };
}

Result<RainedBed> rained_bed(const api::RunParams& params, const std::filesystem::path& bed_cache,
                             int threads, const TiltObserver& observer) {
  api::RunParams rain = params;
  rain.bed.clear();
  Status status = api::validate(rain);
  if (!status.ok()) return status;
  TiltSettings settings = api::to_tilt_settings(rain);
  settings.world.threads = threads;

  RainedBed rained;
  const auto start = Clock::now();
  std::filesystem::path bed_file;
  const std::string key = api::bed_cache_key(rain);
  if (!bed_cache.empty()) {
    bed_file = bed_cache / ("bed-" + key + ".h5");
    Result<BedState> cached = storage::read_bed_file(bed_file, key);
    if (cached.ok()) {
      rained.bed = std::move(cached).value();
      rained.from_cache = true;
      return rained;
    }
  }
  Result<BedState> prepared = prepare_tilt_bed(settings, observer);
  if (!prepared.ok()) return prepared.status();
  rained.bed = std::move(prepared).value();
  if (!bed_file.empty()) {
    // A cache that cannot be written (full disk) costs the next run the rain, nothing more.
    std::error_code error;
    std::filesystem::create_directories(bed_cache, error);
    (void)storage::write_bed_file(bed_file, rained.bed, key);
  }
  rained.seconds = seconds_since(start);
  return rained;
}

Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const ExperimentSetup& setup,
                                         const TiltObserver& observer) {
  Status status = api::validate(params);
  if (!status.ok()) return status;
  ExperimentOutcome outcome;
  if (!params.bed.empty()) {
    // An uploaded bed: no rain, no cache.
    const auto start = Clock::now();
    Result<api::ImportedBed> uploaded = storage::load_uploaded_bed(setup.uploaded_beds, params.bed);
    if (!uploaded.ok()) return uploaded.status();
    const TiltSettings settings = tilt_settings_for(params, uploaded.value());
    if (auto resumed = try_resume(params, settings, setup, observer)) return std::move(*resumed);
    return tilt_and_record(params, settings, uploaded.value().bed, std::move(outcome),
                           seconds_since(start), setup, observer);
  }
  if (auto resumed = try_resume(params, api::to_tilt_settings(params), setup, observer)) {
    return std::move(*resumed);
  }
  Result<RainedBed> rained = rained_bed(params, setup.bed_cache, setup.threads, observer);
  if (!rained.ok()) return rained.status();
  outcome.bed_from_cache = rained.value().from_cache;
  return tilt_and_record(params, api::to_tilt_settings(params), rained.value().bed,
                         std::move(outcome), rained.value().seconds, setup, observer);
}

Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const api::ImportedBed& bed,
                                         const ExperimentSetup& setup,
                                         const TiltObserver& observer) {
  Status status = api::validate(params);
  if (!status.ok()) return status;
  if (params.bed != bed.id) {
    return Status::failure("bed", "must be the id of the bed given, " + bed.id);
  }
  const TiltSettings settings = tilt_settings_for(params, bed);
  if (auto resumed = try_resume(params, settings, setup, observer)) return std::move(*resumed);
  return tilt_and_record(params, settings, bed.bed, ExperimentOutcome{}, 0.0, setup, observer);
}

TiltSettings tilt_settings_for(const api::RunParams& params, const api::ImportedBed& bed) {
  TiltSettings settings = api::to_tilt_settings(params);
  settings.bed.width = bed.width;
  settings.world.periodic_width = bed.width;
  settings.bed.grains = bed.bed.report.free_grains;
  return settings;
}

}  // namespace nscd::jobs
