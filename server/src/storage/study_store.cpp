// The studies of the RunStore: their rows live in the same file and go through the same writer
// as the runs, so that a study and its runs are created and deleted in one transaction.
#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <vector>

#include "storage/run_store.hpp"
#include "storage/store_sql.hpp"

namespace nscd::storage {
namespace {

using sqlite::database_error;
using sqlite::exec;
using sqlite::kColumns;
using sqlite::read_record;
using sqlite::Statement;
using sqlite::Value;

constexpr const char* kStudyColumns =
    "seq, id, name, spec_json, axes_json, created_ms, cancelled, summary_json, summary_key";

StudyRecord read_study(const Statement& s) {
  StudyRecord study;
  study.seq = s.integer(0);
  study.id = s.text(1);
  study.name = s.text(2);
  study.spec_json = s.text(3);
  study.axes_json = s.text(4);
  study.created_ms = s.integer(5);
  study.cancelled = s.integer(6) != 0;
  study.summary_json = s.text(7);
  study.summary_key = s.text(8);
  return study;
}

// Runs a statement that changes rows; false on a database error.
bool run_update(sqlite3* db, const char* sql, const std::vector<Value>& values) {
  Statement statement(db, sql);
  return statement.bind(values) && statement.step() == SQLITE_DONE;
}

}  // namespace

RunStatus study_status(const StudyRecord& study, const std::vector<StudyMember>& members) {
  bool any_started = false;
  bool any_open = false;
  bool any_failed = false;
  bool any_cancelled = false;
  for (const StudyMember& member : members) {
    const RunStatus status = member.run.status;
    if (status != RunStatus::queued) any_started = true;
    if (!is_finished(status)) any_open = true;
    if (status == RunStatus::failed) any_failed = true;
    if (status == RunStatus::cancelled) any_cancelled = true;
  }
  if (any_open) return any_started ? RunStatus::running : RunStatus::queued;
  if (study.cancelled || (any_cancelled && !any_failed)) return RunStatus::cancelled;
  return any_failed ? RunStatus::failed : RunStatus::succeeded;
}

std::string study_summary_key(const std::vector<StudyMember>& members) {
  std::string key;
  for (const StudyMember& member : members) {
    key += member.run.id + ":" + std::string(to_string(member.run.status)) + ":" +
           member.run.texture_etag + ";";
  }
  return key;
}

RunStore::CreateOutcome RunStore::create_study(const StudyRecord& study,
                                               const std::vector<NewStudyRun>& runs,
                                               int queue_limit, const IdempotencyKey* key,
                                               std::string* replayed_id) {
  std::lock_guard lock(write_mutex_);
  if (!exec(writer_, "BEGIN IMMEDIATE;")) return CreateOutcome::error;
  // Every failure below rolls the whole study back.
  auto abandon = [this](CreateOutcome outcome) {
    exec(writer_, "ROLLBACK;");
    return outcome;
  };
  const std::int64_t now = now_ms();
  if (key != nullptr) {
    const sqlite::KeyLookup seen = sqlite::look_up_key(writer_, *key, now);
    if (seen.failed) return abandon(CreateOutcome::error);
    if (seen.found) {
      if (seen.fingerprint != key->fingerprint) return abandon(CreateOutcome::key_reused);
      if (replayed_id != nullptr) *replayed_id = seen.resource_id;
      return abandon(CreateOutcome::replayed);
    }
  }
  {
    Statement count(writer_, "SELECT count(*) FROM runs WHERE status = 'queued';");
    if (count.step() != SQLITE_ROW) return abandon(CreateOutcome::error);
    // A study is taken whole while the queue has room, even past the limit (its runs then go
    // in order, before any run posted later); a full queue refuses it.
    if (count.integer(0) >= queue_limit) {
      return abandon(CreateOutcome::queue_full);
    }
  }
  {
    Statement insert(writer_,
                     "INSERT INTO studies (id, name, spec_json, axes_json, created_ms) "
                     "VALUES (?1, ?2, ?3, ?4, ?5);");
    if (!insert.bind({study.id, study.name, study.spec_json, study.axes_json, now})) {
      return abandon(CreateOutcome::error);
    }
    const int rc = insert.step();
    if (rc == SQLITE_CONSTRAINT) return abandon(CreateOutcome::duplicate_id);
    if (rc != SQLITE_DONE) return abandon(CreateOutcome::error);
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const NewStudyRun& run = runs[i];
    Statement insert(writer_,
                     "INSERT INTO runs (id, name, status, params_json, created_ms) "
                     "VALUES (?1, ?2, 'queued', ?3, ?4);");
    if (!insert.bind({run.run_id, run.name, run.params_json, now})) {
      return abandon(CreateOutcome::error);
    }
    const int rc = insert.step();
    if (rc == SQLITE_CONSTRAINT) return abandon(CreateOutcome::duplicate_id);
    if (rc != SQLITE_DONE) return abandon(CreateOutcome::error);
    if (!run_update(writer_,
                    "INSERT INTO study_runs (study_id, position, run_id, point_json) "
                    "VALUES (?1, ?2, ?3, ?4);",
                    {study.id, static_cast<std::int64_t>(i), run.run_id, run.point_json})) {
      return abandon(CreateOutcome::error);
    }
  }
  if (key != nullptr && !sqlite::record_key(writer_, *key, study.id, now)) {
    return abandon(CreateOutcome::error);
  }
  if (!exec(writer_, "COMMIT;")) return abandon(CreateOutcome::error);
  return CreateOutcome::created;
}

Result<std::optional<StudyRecord>> RunStore::get_study(const std::string& id) {
  std::lock_guard lock(read_mutex_);
  const std::string sql = std::string("SELECT ") + kStudyColumns + " FROM studies WHERE id = ?1;";
  Statement select(reader_, sql.c_str());
  if (!select.bind({id})) return database_error(reader_, "read study");
  const int rc = select.step();
  if (rc == SQLITE_DONE) return std::optional<StudyRecord>();
  if (rc != SQLITE_ROW) return database_error(reader_, "read study");
  return std::optional<StudyRecord>(read_study(select));
}

Result<StudyPage> RunStore::list_studies(int limit, std::optional<std::int64_t> before) {
  const std::string sql = std::string("SELECT ") + kStudyColumns +
                          " FROM studies WHERE seq < ?1 ORDER BY seq DESC LIMIT ?2;";
  std::lock_guard lock(read_mutex_);
  Statement select(reader_, sql.c_str());
  // One row more than asked tells whether there is a next page.
  if (!select.bind({before.value_or(INT64_MAX), std::int64_t{limit} + 1})) {
    return database_error(reader_, "list studies");
  }
  StudyPage page;
  int rc = 0;
  while ((rc = select.step()) == SQLITE_ROW) page.studies.push_back(read_study(select));
  if (rc != SQLITE_DONE) return database_error(reader_, "list studies");
  if (static_cast<int>(page.studies.size()) > limit) {
    page.studies.pop_back();
    page.next_before = page.studies.back().seq;
  }
  return page;
}

Result<std::vector<StudyMember>> RunStore::study_members(const std::string& id) {
  // The run's columns first, so that read_record reads them where it expects them.
  const std::string sql = std::string("SELECT ") + kColumns +
                          ", position, point_json FROM study_runs JOIN runs ON runs.id = "
                          "study_runs.run_id WHERE study_id = ?1 ORDER BY position;";
  std::lock_guard lock(read_mutex_);
  Statement select(reader_, sql.c_str());
  if (!select.bind({id})) return database_error(reader_, "read the study's runs");
  std::vector<StudyMember> members;
  int rc = 0;
  while ((rc = select.step()) == SQLITE_ROW) {
    StudyMember member;
    member.run = read_record(select);
    member.run.study_id = id;
    member.position = static_cast<int>(select.integer(sqlite::kColumnCount));
    member.point_json = select.text(sqlite::kColumnCount + 1);
    members.push_back(std::move(member));
  }
  if (rc != SQLITE_DONE) return database_error(reader_, "read the study's runs");
  return members;
}

Result<std::optional<std::string>> RunStore::study_of_run(const std::string& run_id) {
  std::lock_guard lock(read_mutex_);
  Statement select(reader_, "SELECT study_id FROM study_runs WHERE run_id = ?1;");
  if (!select.bind({run_id})) return database_error(reader_, "read the run's study");
  const int rc = select.step();
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return database_error(reader_, "read the run's study");
  return std::optional<std::string>(select.text(0));
}

Transition RunStore::mark_study_cancelled(const std::string& id) {
  std::lock_guard lock(write_mutex_);
  if (!run_update(writer_, "UPDATE studies SET cancelled = 1 WHERE id = ?1;", {id})) {
    return Transition::error;
  }
  return sqlite3_changes(writer_) > 0 ? Transition::done : Transition::not_found;
}

Transition RunStore::store_study_summary(const std::string& id, const std::string& key,
                                         const std::string& summary_json) {
  std::lock_guard lock(write_mutex_);
  if (!run_update(writer_, "UPDATE studies SET summary_key = ?2, summary_json = ?3 WHERE id = ?1;",
                  {id, key, summary_json})) {
    return Transition::error;
  }
  return sqlite3_changes(writer_) > 0 ? Transition::done : Transition::not_found;
}

Transition RunStore::remove_study(const std::string& id, std::vector<std::string>& removed_runs) {
  std::lock_guard lock(write_mutex_);
  if (!exec(writer_, "BEGIN IMMEDIATE;")) return Transition::error;
  auto finish = [this](Transition outcome) {
    if (outcome == Transition::done && exec(writer_, "COMMIT;")) return outcome;
    exec(writer_, "ROLLBACK;");
    return outcome == Transition::done ? Transition::error : outcome;
  };
  {
    Statement select(writer_,
                     "SELECT (SELECT count(*) FROM studies WHERE id = ?1), "
                     "(SELECT count(*) FROM study_runs JOIN runs ON runs.id = study_runs.run_id "
                     "WHERE study_id = ?1 AND status IN ('queued', 'running'));");
    if (!select.bind({id}) || select.step() != SQLITE_ROW) return finish(Transition::error);
    if (select.integer(0) == 0) return finish(Transition::not_found);
    if (select.integer(1) > 0) return finish(Transition::conflict);
  }
  std::vector<std::string> run_ids;
  {
    Statement select(writer_, "SELECT run_id FROM study_runs WHERE study_id = ?1;");
    if (!select.bind({id})) return finish(Transition::error);
    int rc = 0;
    while ((rc = select.step()) == SQLITE_ROW) run_ids.push_back(select.text(0));
    if (rc != SQLITE_DONE) return finish(Transition::error);
  }
  // The links first: they hold the foreign keys to both.
  if (!run_update(writer_, "DELETE FROM study_runs WHERE study_id = ?1;", {id})) {
    return finish(Transition::error);
  }
  for (const std::string& run_id : run_ids) {
    if (!run_update(writer_, "DELETE FROM runs WHERE id = ?1;", {run_id})) {
      return finish(Transition::error);
    }
  }
  if (!run_update(writer_, "DELETE FROM studies WHERE id = ?1;", {id})) {
    return finish(Transition::error);
  }
  const Transition outcome = finish(Transition::done);
  removed_runs = std::move(run_ids);
  return outcome;
}

}  // namespace nscd::storage
