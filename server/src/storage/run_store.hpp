// The server's record of runs, in one SQLite file (data/runs.sqlite3).
//
// - WAL journal, a busy timeout, synchronous=FULL: an accepted run survives a kill -9 and a
//   power cut; readers never wait for the writer.
// - A `schema_version` table and numbered migrations run at open (kMigrations in the .cpp);
//   a file from a newer program is refused.
// - One writer path: every write goes through one connection under one mutex; reads use a
//   second connection.
// - The state machine queued -> running -> succeeded | failed | cancelled (and running ->
//   queued when the server stops or restarts) is enforced in SQL: every transition is an
//   `UPDATE ... WHERE status IN (...)`, so two callers cannot both win it.
// - Runs are listed newest first by an insertion sequence number (ids are random).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nscd/status.hpp"

struct sqlite3;

namespace nscd::storage {

enum class RunStatus : std::uint8_t { queued, running, succeeded, failed, cancelled };

std::string_view to_string(RunStatus status);
std::optional<RunStatus> parse_run_status(std::string_view text);
/// succeeded, failed or cancelled.
bool is_finished(RunStatus status);

/// The last progress a worker reported. `phase` is empty until the first report.
struct RunProgress {
  std::string phase;
  double fraction = 0.0;
  std::int64_t step = 0;
  double theta = 0.0;
};

struct RunRecord {
  std::int64_t seq = 0;  ///< insertion order (internal; pages are keyed on it)
  std::string id;
  std::string name;
  RunStatus status = RunStatus::queued;
  std::string params_json;
  std::int64_t created_ms = 0;  ///< Unix time in milliseconds
  std::optional<std::int64_t> started_ms;
  std::optional<std::int64_t> finished_ms;
  RunProgress progress;
  std::string result_json;   ///< empty unless succeeded
  std::string error;         ///< empty unless failed
  std::string texture_etag;  ///< strong ETag of the texture document, quoted
  int attempts = 0;          ///< times a worker started it (restarts after a crash count)
  /// The batch job that runs it under an external executor (a Slurm job id); empty under the
  /// worker pool, and until it is submitted.
  std::string executor_job;
  /// Times it resumed from a checkpoint, and after which tilt step the last time.
  int resumes = 0;
  std::optional<std::int64_t> resumed_from_step;
  /// Why its last checkpoint was refused (it then started from its bed); empty when none was.
  std::string checkpoint_note;
  /// The study that holds the run; empty: none. Read by get() and list() only.
  std::string study_id;
};

struct RunPage {
  std::vector<RunRecord> runs;
  /// The seq below which the next page starts; nullopt on the last page.
  std::optional<std::int64_t> next_before;
};

struct StatusCounts {
  std::int64_t queued = 0;
  std::int64_t running = 0;
  std::int64_t succeeded = 0;
  std::int64_t failed = 0;
  std::int64_t cancelled = 0;
};

/// A study: its spec and the summary of its runs as last computed (SPEC section 4). Its
/// state is its runs' (study_status); `cancelled` records that a cancel was asked.
struct StudyRecord {
  std::int64_t seq = 0;
  std::string id;
  std::string name;
  std::string spec_json;  ///< api::to_json(StudySpec)
  std::string axes_json;  ///< the varied fields, in expansion order
  std::int64_t created_ms = 0;
  bool cancelled = false;
  std::string summary_json;  ///< empty until first computed
  std::string summary_key;   ///< what summary_json was computed from (study_summary_key)
};

/// One run of a study, in the study's order.
struct StudyMember {
  int position = 0;
  std::string point_json;  ///< the run's values of the varied fields
  RunRecord run;
};

/// A run of a study to create.
struct NewStudyRun {
  std::string run_id;
  std::string name;
  std::string params_json;
  std::string point_json;
};

struct StudyPage {
  std::vector<StudyRecord> studies;
  std::optional<std::int64_t> next_before;
};

/// The state of a study from its runs': queued while none has started, running while any is
/// queued or running, then cancelled (if asked), failed (if any run failed) or succeeded.
RunStatus study_status(const StudyRecord& study, const std::vector<StudyMember>& members);

/// A fingerprint of the members' states and texture ETags: the stored summary is current
/// while it is unchanged.
std::string study_summary_key(const std::vector<StudyMember>& members);

/// The Idempotency-Key of a POST that creates something (the IETF httpapi draft), with the
/// fingerprint of its body: a retry with the same key and body gets what the first made.
struct IdempotencyKey {
  std::string scope;  ///< the route, "POST /runs"
  std::string key;
  std::string fingerprint;
};

/// How long a key is remembered: a day.
inline constexpr std::int64_t kIdempotencyKeepMs = std::int64_t{24} * 3600 * 1000;

/// What a state transition did.
enum class Transition : std::uint8_t {
  done,       ///< the run was in an allowed state and moved
  not_found,  ///< no such run
  conflict,   ///< the run exists but is in a state the transition does not start from
  error,      ///< the database failed
};

/// Unix time now, in milliseconds.
std::int64_t now_ms();
/// RFC 3339 in UTC with milliseconds: "2026-05-01T12:34:56.789Z".
std::string format_rfc3339(std::int64_t unix_ms);

class RunStore {
 public:
  /// Opens (creating if needed) the database and migrates it to the current schema.
  static Result<std::unique_ptr<RunStore>> open(const std::filesystem::path& file);
  ~RunStore();
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;

  /// The schema version the file is at after open().
  int schema_version() const;

  enum class CreateOutcome : std::uint8_t {
    created,
    queue_full,
    duplicate_id,
    error,
    replayed,    ///< the key was used before with the same body: `replayed_id` is what it made
    key_reused,  ///< the key was used before with another body
  };
  /// Inserts a queued run unless `queue_limit` runs are already queued (the check and the
  /// insert are atomic). With a key, the key is recorded in the same transaction, and a key
  /// seen before (within kIdempotencyKeepMs) creates nothing.
  CreateOutcome create(const std::string& id, const std::string& name,
                       const std::string& params_json, int queue_limit,
                       const IdempotencyKey* key = nullptr, std::string* replayed_id = nullptr);

  /// Records `key` for `resource_id` unless it is known: created, replayed (the same
  /// fingerprint), key_reused (another one) or error. For routes whose resources are not rows
  /// here (POST /beds).
  CreateOutcome remember_key(const IdempotencyKey& key, const std::string& resource_id);

  /// nullopt in the value: no such run.
  Result<std::optional<RunRecord>> get(const std::string& id);

  /// Newest first; `statuses` empty: all; `before`: the next_before of the previous page;
  /// `study`: only that study's runs.
  Result<RunPage> list(const std::vector<RunStatus>& statuses, int limit,
                       std::optional<std::int64_t> before,
                       const std::optional<std::string>& study = std::nullopt);

  Result<StatusCounts> counts();

  /// Moves the oldest queued run that no batch job holds to running and returns it; nullopt
  /// when none is queued.
  Result<std::optional<RunRecord>> claim_next();
  /// Records a running run's progress; Transition::conflict when it is no longer running
  /// (cancelled or deleted meanwhile), which tells the worker to stop.
  Transition update_progress(const std::string& id, const RunProgress& progress);
  /// running -> succeeded.
  Transition mark_succeeded(const std::string& id, const std::string& result_json,
                            const std::string& texture_etag);
  /// queued | running -> failed (a run an executor could not start fails from queued).
  Transition mark_failed(const std::string& id, const std::string& error);
  /// queued | running -> cancelled.
  Transition cancel(const std::string& id);
  /// running -> queued (the server stops while the run is in progress).
  Transition requeue(const std::string& id);
  /// Every running run that no batch job holds back to queued (at start-up, after a crash);
  /// returns how many.
  Result<int> requeue_all_running();

  // Runs under an external executor (Slurm): queued -> submitted (queued, with its job) ->
  // running (the job started) -> succeeded | failed | cancelled.

  /// The queued runs no job holds yet, oldest first.
  Result<std::vector<RunRecord>> unsubmitted_runs();
  /// Records the job of a queued run; conflict when it is no longer queued or has one.
  Transition record_submission(const std::string& id, const std::string& job);
  /// queued (submitted) -> running, when its job has started.
  Transition mark_started(const std::string& id);
  /// The runs whose job is submitted and not finished: queued or running with a job.
  Result<std::vector<RunRecord>> submitted_runs();
  /// The finished runs (succeeded, failed, cancelled) that no study holds, oldest first: what
  /// retention may delete.
  Result<std::vector<RunRecord>> unheld_finished_runs();
  /// A running run resumed from its checkpoint after tilt step `step`.
  Transition record_resume(const std::string& id, std::int64_t step);
  /// A running run's checkpoint was refused, for `note`.
  Transition record_checkpoint_note(const std::string& id, const std::string& note);
  /// Deletes a finished run's row (succeeded, failed or cancelled only); a run of a study is
  /// deleted with its study only (conflict).
  Transition remove(const std::string& id);

  // Studies (study_store.cpp).

  /// Inserts the study and its runs, queued, in one transaction: all or nothing. queue_full
  /// when the queue already holds `queue_limit` runs (a study taken may pass it);
  /// duplicate_id when an id is taken (draw new ones).
  CreateOutcome create_study(const StudyRecord& study, const std::vector<NewStudyRun>& runs,
                             int queue_limit, const IdempotencyKey* key = nullptr,
                             std::string* replayed_id = nullptr);
  Result<std::optional<StudyRecord>> get_study(const std::string& id);
  /// Newest first, like list().
  Result<StudyPage> list_studies(int limit, std::optional<std::int64_t> before);
  /// The study's runs in its order.
  Result<std::vector<StudyMember>> study_members(const std::string& id);
  /// The id of the study that owns run `run_id`; nullopt when none does.
  Result<std::optional<std::string>> study_of_run(const std::string& run_id);
  Transition mark_study_cancelled(const std::string& id);
  Transition store_study_summary(const std::string& id, const std::string& key,
                                 const std::string& summary_json);
  /// Deletes the study and its runs' rows, only when every run is finished (else conflict);
  /// `removed_runs` gets the ids of the runs deleted, whose files the caller removes.
  Transition remove_study(const std::string& id, std::vector<std::string>& removed_runs);

 private:
  RunStore() = default;
  Transition transition(const std::string& sql, const std::string& id,
                        const std::vector<std::string>& texts, bool stamp_time);
  Transition classify_miss(const std::string& id);
  /// The runs matching an SQL condition on the runs table, oldest first.
  Result<std::vector<RunRecord>> select_runs(const char* condition);

  sqlite3* writer_ = nullptr;
  sqlite3* reader_ = nullptr;
  std::mutex write_mutex_;
  std::mutex read_mutex_;
  int schema_version_ = 0;
};

}  // namespace nscd::storage
