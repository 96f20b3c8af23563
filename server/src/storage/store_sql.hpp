// What the store's two files (run_store.cpp, study_store.cpp) share: one prepared statement
// with its bindings, the error of a connection, and a row of the runs table. Internal to
// storage/.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "nscd/status.hpp"
#include "storage/run_store.hpp"

namespace nscd::storage::sqlite {

using Value = std::variant<std::nullptr_t, std::int64_t, double, std::string>;

// One prepared statement, finalised on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) stmt_ = nullptr;
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  bool ok() const { return stmt_ != nullptr; }

  bool bind(const std::vector<Value>& values) {
    if (!stmt_) return false;
    for (std::size_t i = 0; i < values.size(); ++i) {
      const int index = static_cast<int>(i) + 1;
      int rc = SQLITE_OK;
      const Value& value = values[i];
      if (std::holds_alternative<std::nullptr_t>(value)) {
        rc = sqlite3_bind_null(stmt_, index);
      } else if (const auto* integer = std::get_if<std::int64_t>(&value)) {
        rc = sqlite3_bind_int64(stmt_, index, *integer);
      } else if (const auto* real = std::get_if<double>(&value)) {
        rc = sqlite3_bind_double(stmt_, index, *real);
      } else {
        const std::string& text = std::get<std::string>(value);
        rc = sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()),
                               SQLITE_TRANSIENT);
      }
      if (rc != SQLITE_OK) return false;
    }
    return true;
  }

  /// SQLITE_ROW, SQLITE_DONE or an error code.
  int step() { return stmt_ ? sqlite3_step(stmt_) : SQLITE_ERROR; }

  std::int64_t integer(int column) const { return sqlite3_column_int64(stmt_, column); }
  double real(int column) const { return sqlite3_column_double(stmt_, column); }
  bool is_null(int column) const { return sqlite3_column_type(stmt_, column) == SQLITE_NULL; }
  std::string text(int column) const {
    const auto* data = sqlite3_column_text(stmt_, column);
    if (!data) return {};
    return std::string(reinterpret_cast<const char*>(data),
                       static_cast<std::size_t>(sqlite3_column_bytes(stmt_, column)));
  }

 private:
  sqlite3_stmt* stmt_ = nullptr;
};

inline Status database_error(sqlite3* db, const std::string& what) {
  return Status::failure("database", what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

inline bool exec(sqlite3* db, const char* sql) {
  return sqlite3_exec(db, sql, nullptr, nullptr, nullptr) == SQLITE_OK;
}

// The columns read_record reads, in its order; a query may select more after them, from
// kColumnCount on.
inline constexpr int kColumnCount = 20;
inline constexpr const char* kColumns =
    "seq, id, name, status, params_json, created_ms, started_ms, finished_ms, progress_phase, "
    "progress_fraction, progress_step, progress_theta, result_json, error, texture_etag, "
    "attempts, executor_job, resumes, resumed_from_step, checkpoint_note";

// The study of the run of the row (NULL: none), as the column after kColumns.
inline constexpr const char* kStudyColumn =
    "(SELECT held.study_id FROM study_runs AS held WHERE held.run_id = runs.id)";
inline constexpr int kStudyColumnIndex = kColumnCount;

inline RunRecord read_record(const Statement& s) {
  RunRecord r;
  r.seq = s.integer(0);
  r.id = s.text(1);
  r.name = s.text(2);
  r.status = parse_run_status(s.text(3)).value_or(RunStatus::failed);
  r.params_json = s.text(4);
  r.created_ms = s.integer(5);
  if (!s.is_null(6)) r.started_ms = s.integer(6);
  if (!s.is_null(7)) r.finished_ms = s.integer(7);
  r.progress.phase = s.text(8);
  r.progress.fraction = s.real(9);
  r.progress.step = s.integer(10);
  r.progress.theta = s.real(11);
  r.result_json = s.text(12);
  r.error = s.text(13);
  r.texture_etag = s.text(14);
  r.attempts = static_cast<int>(s.integer(15));
  r.executor_job = s.text(16);
  r.resumes = static_cast<int>(s.integer(17));
  if (!s.is_null(18)) r.resumed_from_step = s.integer(18);
  r.checkpoint_note = s.text(19);
  return r;
}

// What an Idempotency-Key was used for, looked up inside the caller's transaction (which also
// forgets the keys older than kIdempotencyKeepMs).
struct KeyLookup {
  bool failed = false;
  bool found = false;
  std::string fingerprint;
  std::string resource_id;
};

inline KeyLookup look_up_key(sqlite3* db, const IdempotencyKey& key, std::int64_t now) {
  KeyLookup lookup;
  Statement forget(db, "DELETE FROM idempotency_keys WHERE created_ms < ?1;");
  if (!forget.bind({now - kIdempotencyKeepMs}) || forget.step() != SQLITE_DONE) {
    lookup.failed = true;
    return lookup;
  }
  Statement select(db,
                   "SELECT fingerprint, resource_id FROM idempotency_keys "
                   "WHERE scope = ?1 AND key = ?2;");
  if (!select.bind({key.scope, key.key})) {
    lookup.failed = true;
    return lookup;
  }
  const int rc = select.step();
  if (rc == SQLITE_ROW) {
    lookup.found = true;
    lookup.fingerprint = select.text(0);
    lookup.resource_id = select.text(1);
  } else if (rc != SQLITE_DONE) {
    lookup.failed = true;
  }
  return lookup;
}

inline bool record_key(sqlite3* db, const IdempotencyKey& key, const std::string& resource_id,
                       std::int64_t now) {
  Statement insert(db,
                   "INSERT INTO idempotency_keys (scope, key, fingerprint, resource_id, "
                   "created_ms) VALUES (?1, ?2, ?3, ?4, ?5);");
  return insert.bind({key.scope, key.key, key.fingerprint, resource_id, now}) &&
         insert.step() == SQLITE_DONE;
}

}  // namespace nscd::storage::sqlite
