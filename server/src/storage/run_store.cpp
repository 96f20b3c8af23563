#include "storage/run_store.hpp"

#include <sqlite3.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <utility>
#include <variant>

#include "storage/store_sql.hpp"

namespace nscd::storage {
namespace {

using sqlite::database_error;
using sqlite::exec;
using sqlite::kColumns;
using sqlite::read_record;
using sqlite::Statement;
using sqlite::Value;

// The schema, one step per entry: entry i takes the file from version i to version i + 1.
// Never edit a shipped entry; append a new one.
constexpr std::array<const char*, 5> kMigrations = {
    R"sql(
CREATE TABLE runs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL DEFAULT '',
  status TEXT NOT NULL
    CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  params_json TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  started_ms INTEGER,
  finished_ms INTEGER,
  progress_phase TEXT NOT NULL DEFAULT '',
  progress_fraction REAL NOT NULL DEFAULT 0,
  progress_step INTEGER NOT NULL DEFAULT 0,
  progress_theta REAL NOT NULL DEFAULT 0,
  progress_ms INTEGER,
  result_json TEXT NOT NULL DEFAULT '',
  error TEXT NOT NULL DEFAULT '',
  texture_etag TEXT NOT NULL DEFAULT '',
  attempts INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX runs_status_seq ON runs (status, seq);
)sql",
    // Studies: a study owns its runs (a run of a study is deleted with its study only).
    R"sql(
CREATE TABLE studies (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  id TEXT NOT NULL UNIQUE,
  name TEXT NOT NULL DEFAULT '',
  spec_json TEXT NOT NULL,
  axes_json TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  cancelled INTEGER NOT NULL DEFAULT 0,
  summary_json TEXT NOT NULL DEFAULT '',
  summary_key TEXT NOT NULL DEFAULT ''
);
CREATE TABLE study_runs (
  study_id TEXT NOT NULL REFERENCES studies (id),
  position INTEGER NOT NULL,
  run_id TEXT NOT NULL UNIQUE REFERENCES runs (id),
  point_json TEXT NOT NULL,
  PRIMARY KEY (study_id, position)
);
)sql",
    // The id of the batch job that runs a run under an external executor (Slurm); empty under
    // the worker pool.
    R"sql(
ALTER TABLE runs ADD COLUMN executor_job TEXT NOT NULL DEFAULT '';
)sql",
    // The Idempotency-Keys of the creating POSTs, with what each made.
    R"sql(
CREATE TABLE idempotency_keys (
  scope TEXT NOT NULL,
  key TEXT NOT NULL,
  fingerprint TEXT NOT NULL,
  resource_id TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  PRIMARY KEY (scope, key)
);
CREATE INDEX idempotency_keys_created ON idempotency_keys (created_ms);
)sql",
    // Checkpoints: how many times a run resumed, from which tilt step the last time, and why
    // a checkpoint was refused (the run then started from its bed).
    R"sql(
ALTER TABLE runs ADD COLUMN resumes INTEGER NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN resumed_from_step INTEGER;
ALTER TABLE runs ADD COLUMN checkpoint_note TEXT NOT NULL DEFAULT '';
)sql",
};

Result<sqlite3*> open_connection(const std::filesystem::path& file) {
  sqlite3* db = nullptr;
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(file.c_str(), &db, flags, nullptr) != SQLITE_OK) {
    Status status = database_error(db, "cannot open " + file.string());
    sqlite3_close(db);
    return status;
  }
  sqlite3_busy_timeout(db, 5000);
  if (!exec(db, "PRAGMA journal_mode = WAL;") || !exec(db, "PRAGMA synchronous = FULL;") ||
      !exec(db, "PRAGMA foreign_keys = ON;")) {
    Status status = database_error(db, "cannot configure " + file.string());
    sqlite3_close(db);
    return status;
  }
  return db;
}

}  // namespace

std::string_view to_string(RunStatus status) {
  switch (status) {
    case RunStatus::queued:
      return "queued";
    case RunStatus::running:
      return "running";
    case RunStatus::succeeded:
      return "succeeded";
    case RunStatus::failed:
      return "failed";
    case RunStatus::cancelled:
      return "cancelled";
  }
  return "failed";
}

std::optional<RunStatus> parse_run_status(std::string_view text) {
  for (RunStatus status : {RunStatus::queued, RunStatus::running, RunStatus::succeeded,
                           RunStatus::failed, RunStatus::cancelled}) {
    if (text == to_string(status)) return status;
  }
  return std::nullopt;
}

bool is_finished(RunStatus status) {
  return status == RunStatus::succeeded || status == RunStatus::failed ||
         status == RunStatus::cancelled;
}

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string format_rfc3339(std::int64_t unix_ms) {
  std::int64_t seconds = unix_ms / 1000;
  std::int64_t millis = unix_ms % 1000;
  if (millis < 0) {
    millis += 1000;
    seconds -= 1;
  }
  const auto time = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&time, &tm);
  char text[96];
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<int>(millis));
  return text;
}

Result<std::unique_ptr<RunStore>> RunStore::open(const std::filesystem::path& file) {
  std::unique_ptr<RunStore> store(new RunStore());
  Result<sqlite3*> writer = open_connection(file);
  if (!writer.ok()) return writer.status();
  store->writer_ = writer.value();

  // Migrate under an immediate transaction, so two processes on one file cannot both do it.
  sqlite3* db = store->writer_;
  if (!exec(db, "BEGIN IMMEDIATE;") ||
      !exec(db, "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL);")) {
    return database_error(db, "cannot read the schema version");
  }
  int version = 0;
  {
    Statement select(db, "SELECT version FROM schema_version LIMIT 1;");
    if (select.step() == SQLITE_ROW) {
      version = static_cast<int>(select.integer(0));
    } else if (!exec(db, "INSERT INTO schema_version (version) VALUES (0);")) {
      exec(db, "ROLLBACK;");
      return database_error(db, "cannot write the schema version");
    }
  }
  const int latest = static_cast<int>(kMigrations.size());
  if (version > latest) {
    exec(db, "ROLLBACK;");
    return Status::failure("database", file.string() + " has schema version " +
                                           std::to_string(version) + ", newer than this " +
                                           "program's " + std::to_string(latest));
  }
  for (int v = version; v < latest; ++v) {
    const std::string bump = "UPDATE schema_version SET version = " + std::to_string(v + 1) + ";";
    if (!exec(db, kMigrations[static_cast<std::size_t>(v)]) || !exec(db, bump.c_str())) {
      Status status = database_error(db, "migration to version " + std::to_string(v + 1));
      exec(db, "ROLLBACK;");
      return status;
    }
  }
  if (!exec(db, "COMMIT;")) return database_error(db, "cannot commit the migrations");
  store->schema_version_ = latest;

  Result<sqlite3*> reader = open_connection(file);
  if (!reader.ok()) return reader.status();
  store->reader_ = reader.value();
  return store;
}

RunStore::~RunStore() {
  sqlite3_close(reader_);
  sqlite3_close(writer_);
}

int RunStore::schema_version() const {
  return schema_version_;
}

RunStore::CreateOutcome RunStore::create(const std::string& id, const std::string& name,
                                         const std::string& params_json, int queue_limit,
                                         const IdempotencyKey* key, std::string* replayed_id) {
  std::lock_guard lock(write_mutex_);
  if (key != nullptr && !exec(writer_, "BEGIN IMMEDIATE;")) return CreateOutcome::error;
  auto finish = [this, key](CreateOutcome outcome) {
    if (key == nullptr) return outcome;
    if (outcome == CreateOutcome::created && !exec(writer_, "COMMIT;")) {
      exec(writer_, "ROLLBACK;");
      return CreateOutcome::error;
    }
    if (outcome != CreateOutcome::created) exec(writer_, "ROLLBACK;");
    return outcome;
  };
  if (key != nullptr) {
    const sqlite::KeyLookup seen = sqlite::look_up_key(writer_, *key, now_ms());
    if (seen.failed) return finish(CreateOutcome::error);
    if (seen.found) {
      if (seen.fingerprint != key->fingerprint) return finish(CreateOutcome::key_reused);
      if (replayed_id != nullptr) *replayed_id = seen.resource_id;
      return finish(CreateOutcome::replayed);
    }
  }
  Statement insert(writer_,
                   "INSERT INTO runs (id, name, status, params_json, created_ms) "
                   "SELECT ?1, ?2, 'queued', ?3, ?4 "
                   "WHERE (SELECT count(*) FROM runs WHERE status = 'queued') < ?5;");
  if (!insert.bind({id, name, params_json, now_ms(), std::int64_t{queue_limit}})) {
    return finish(CreateOutcome::error);
  }
  const int rc = insert.step();
  if (rc == SQLITE_CONSTRAINT) return finish(CreateOutcome::duplicate_id);
  if (rc != SQLITE_DONE) return finish(CreateOutcome::error);
  if (sqlite3_changes(writer_) != 1) return finish(CreateOutcome::queue_full);
  if (key != nullptr && !sqlite::record_key(writer_, *key, id, now_ms())) {
    return finish(CreateOutcome::error);
  }
  return finish(CreateOutcome::created);
}

RunStore::CreateOutcome RunStore::remember_key(const IdempotencyKey& key,
                                               const std::string& resource_id) {
  std::lock_guard lock(write_mutex_);
  if (!exec(writer_, "BEGIN IMMEDIATE;")) return CreateOutcome::error;
  const std::int64_t now = now_ms();
  const sqlite::KeyLookup seen = sqlite::look_up_key(writer_, key, now);
  CreateOutcome outcome = CreateOutcome::error;
  if (!seen.failed && seen.found) {
    outcome =
        seen.fingerprint == key.fingerprint ? CreateOutcome::replayed : CreateOutcome::key_reused;
  } else if (!seen.failed && sqlite::record_key(writer_, key, resource_id, now)) {
    outcome = CreateOutcome::created;
  }
  if (outcome == CreateOutcome::created && exec(writer_, "COMMIT;")) return outcome;
  exec(writer_, "ROLLBACK;");
  return outcome == CreateOutcome::created ? CreateOutcome::error : outcome;
}

Result<std::optional<RunRecord>> RunStore::get(const std::string& id) {
  std::lock_guard lock(read_mutex_);
  const std::string sql =
      std::string("SELECT ") + kColumns + ", " + sqlite::kStudyColumn + " FROM runs WHERE id = ?1;";
  Statement select(reader_, sql.c_str());
  if (!select.bind({id})) return database_error(reader_, "read run");
  const int rc = select.step();
  if (rc == SQLITE_DONE) return std::optional<RunRecord>();
  if (rc != SQLITE_ROW) return database_error(reader_, "read run");
  RunRecord record = read_record(select);
  record.study_id = select.text(sqlite::kStudyColumnIndex);
  return std::optional<RunRecord>(std::move(record));
}

Result<RunPage> RunStore::list(const std::vector<RunStatus>& statuses, int limit,
                               std::optional<std::int64_t> before,
                               const std::optional<std::string>& study) {
  std::string sql =
      std::string("SELECT ") + kColumns + ", " + sqlite::kStudyColumn + " FROM runs WHERE seq < ?1";
  std::vector<Value> values = {before.value_or(INT64_MAX)};
  if (study) {
    values.emplace_back(*study);
    sql += " AND id IN (SELECT run_id FROM study_runs WHERE study_id = ?" +
           std::to_string(values.size()) + ")";
  }
  if (!statuses.empty()) {
    sql += " AND status IN (";
    for (std::size_t i = 0; i < statuses.size(); ++i) {
      values.emplace_back(std::string(to_string(statuses[i])));
      sql += (i ? ", ?" : "?") + std::to_string(values.size());
    }
    sql += ")";
  }
  // One row more than asked tells whether there is a next page.
  sql += " ORDER BY seq DESC LIMIT ?" + std::to_string(values.size() + 1) + ";";
  values.emplace_back(std::int64_t{limit} + 1);

  std::lock_guard lock(read_mutex_);
  Statement select(reader_, sql.c_str());
  if (!select.bind(values)) return database_error(reader_, "list runs");
  RunPage page;
  int rc = 0;
  while ((rc = select.step()) == SQLITE_ROW) {
    page.runs.push_back(read_record(select));
    page.runs.back().study_id = select.text(sqlite::kStudyColumnIndex);
  }
  if (rc != SQLITE_DONE) return database_error(reader_, "list runs");
  if (static_cast<int>(page.runs.size()) > limit) {
    page.runs.pop_back();
    page.next_before = page.runs.back().seq;
  }
  return page;
}

Result<StatusCounts> RunStore::counts() {
  std::lock_guard lock(read_mutex_);
  Statement select(reader_, "SELECT status, count(*) FROM runs GROUP BY status;");
  if (!select.ok()) return database_error(reader_, "count runs");
  StatusCounts counts;
  int rc = 0;
  while ((rc = select.step()) == SQLITE_ROW) {
    const std::int64_t n = select.integer(1);
    switch (parse_run_status(select.text(0)).value_or(RunStatus::failed)) {
      case RunStatus::queued:
        counts.queued = n;
        break;
      case RunStatus::running:
        counts.running = n;
        break;
      case RunStatus::succeeded:
        counts.succeeded = n;
        break;
      case RunStatus::failed:
        counts.failed = n;
        break;
      case RunStatus::cancelled:
        counts.cancelled = n;
        break;
    }
  }
  if (rc != SQLITE_DONE) return database_error(reader_, "count runs");
  return counts;
}

Result<std::optional<RunRecord>> RunStore::claim_next() {
  std::lock_guard lock(write_mutex_);
  const std::string sql =
      std::string(
          "UPDATE runs SET status = 'running', started_ms = ?1, finished_ms = NULL, "
          "attempts = attempts + 1, progress_phase = '', progress_fraction = 0, "
          "progress_step = 0, progress_theta = 0, progress_ms = ?1 "
          "WHERE seq = (SELECT seq FROM runs WHERE status = 'queued' AND executor_job = '' "
          "ORDER BY seq LIMIT 1) "
          "AND status = 'queued' RETURNING ") +
      kColumns + ";";
  Statement update(writer_, sql.c_str());
  if (!update.bind({now_ms()})) return database_error(writer_, "claim a run");
  const int rc = update.step();
  if (rc == SQLITE_DONE) return std::optional<RunRecord>();
  if (rc != SQLITE_ROW) return database_error(writer_, "claim a run");
  RunRecord record = read_record(update);
  // RETURNING rows are produced before the update completes: step to the end.
  while (update.step() == SQLITE_ROW) {
  }
  return std::optional<RunRecord>(std::move(record));
}

Transition RunStore::classify_miss(const std::string& id) {
  Result<std::optional<RunRecord>> found = get(id);
  if (!found.ok()) return Transition::error;
  return found.value() ? Transition::conflict : Transition::not_found;
}

Transition RunStore::transition(const std::string& sql, const std::string& id,
                                const std::vector<std::string>& texts, bool stamp_time) {
  int changes = 0;
  {
    std::lock_guard lock(write_mutex_);
    Statement update(writer_, sql.c_str());
    std::vector<Value> values = {id};
    for (const std::string& text : texts) values.emplace_back(text);
    if (stamp_time) values.emplace_back(now_ms());
    if (!update.bind(values) || update.step() != SQLITE_DONE) return Transition::error;
    changes = sqlite3_changes(writer_);
  }
  return changes > 0 ? Transition::done : classify_miss(id);
}

Transition RunStore::update_progress(const std::string& id, const RunProgress& progress) {
  int changes = 0;
  {
    std::lock_guard lock(write_mutex_);
    Statement update(writer_,
                     "UPDATE runs SET progress_phase = ?2, progress_fraction = ?3, "
                     "progress_step = ?4, progress_theta = ?5, progress_ms = ?6 "
                     "WHERE id = ?1 AND status = 'running';");
    if (!update.bind(
            {id, progress.phase, progress.fraction, progress.step, progress.theta, now_ms()}) ||
        update.step() != SQLITE_DONE) {
      return Transition::error;
    }
    changes = sqlite3_changes(writer_);
  }
  return changes > 0 ? Transition::done : classify_miss(id);
}

Transition RunStore::mark_succeeded(const std::string& id, const std::string& result_json,
                                    const std::string& texture_etag) {
  return transition(
      "UPDATE runs SET status = 'succeeded', result_json = ?2, texture_etag = ?3, "
      "finished_ms = ?4, progress_phase = 'done', progress_fraction = 1 "
      "WHERE id = ?1 AND status = 'running';",
      id, {result_json, texture_etag}, true);
}

Transition RunStore::mark_failed(const std::string& id, const std::string& error) {
  return transition(
      "UPDATE runs SET status = 'failed', error = ?2, finished_ms = ?3 "
      "WHERE id = ?1 AND status IN ('queued', 'running');",
      id, {error}, true);
}

Transition RunStore::cancel(const std::string& id) {
  return transition(
      "UPDATE runs SET status = 'cancelled', finished_ms = ?2 "
      "WHERE id = ?1 AND status IN ('queued', 'running');",
      id, {}, true);
}

Transition RunStore::requeue(const std::string& id) {
  return transition(
      "UPDATE runs SET status = 'queued', started_ms = NULL, progress_phase = '', "
      "progress_fraction = 0, progress_step = 0, progress_theta = 0 "
      "WHERE id = ?1 AND status = 'running';",
      id, {}, false);
}

Result<int> RunStore::requeue_all_running() {
  std::lock_guard lock(write_mutex_);
  if (!exec(writer_,
            "UPDATE runs SET status = 'queued', started_ms = NULL, progress_phase = '', "
            "progress_fraction = 0, progress_step = 0, progress_theta = 0 "
            "WHERE status = 'running' AND executor_job = '';")) {
    return database_error(writer_, "requeue the interrupted runs");
  }
  return sqlite3_changes(writer_);
}

Result<std::vector<RunRecord>> RunStore::unsubmitted_runs() {
  return select_runs("status = 'queued' AND executor_job = ''");
}

Result<std::vector<RunRecord>> RunStore::unheld_finished_runs() {
  return select_runs(
      "status IN ('succeeded', 'failed', 'cancelled') AND id NOT IN (SELECT run_id FROM "
      "study_runs)");
}

Result<std::vector<RunRecord>> RunStore::submitted_runs() {
  return select_runs("status IN ('queued', 'running') AND executor_job != ''");
}

Result<std::vector<RunRecord>> RunStore::select_runs(const char* condition) {
  const std::string sql =
      std::string("SELECT ") + kColumns + " FROM runs WHERE " + condition + " ORDER BY seq;";
  std::lock_guard lock(read_mutex_);
  Statement select(reader_, sql.c_str());
  if (!select.ok()) return database_error(reader_, "list runs");
  std::vector<RunRecord> runs;
  int rc = 0;
  while ((rc = select.step()) == SQLITE_ROW) runs.push_back(read_record(select));
  if (rc != SQLITE_DONE) return database_error(reader_, "list runs");
  return runs;
}

Transition RunStore::record_submission(const std::string& id, const std::string& job) {
  return transition(
      "UPDATE runs SET executor_job = ?2 WHERE id = ?1 AND status = 'queued' AND "
      "executor_job = '';",
      id, {job}, false);
}

Transition RunStore::mark_started(const std::string& id) {
  return transition(
      "UPDATE runs SET status = 'running', started_ms = ?2, attempts = attempts + 1, "
      "progress_ms = ?2 WHERE id = ?1 AND status = 'queued' AND executor_job != '';",
      id, {}, true);
}

Transition RunStore::record_resume(const std::string& id, std::int64_t step) {
  return transition(
      "UPDATE runs SET resumes = resumes + 1, resumed_from_step = CAST(?2 AS INTEGER) "
      "WHERE id = ?1 AND status = 'running';",
      id, {std::to_string(step)}, false);
}

Transition RunStore::record_checkpoint_note(const std::string& id, const std::string& note) {
  return transition("UPDATE runs SET checkpoint_note = ?2 WHERE id = ?1 AND status = 'running';",
                    id, {note}, false);
}

Transition RunStore::remove(const std::string& id) {
  return transition(
      "DELETE FROM runs WHERE id = ?1 AND status IN ('succeeded', 'failed', 'cancelled') "
      "AND id NOT IN (SELECT run_id FROM study_runs);",
      id, {}, false);
}

}  // namespace nscd::storage
