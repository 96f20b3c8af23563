// The SQLite record of runs: schema migration, the state machine enforced in SQL, the queue
// limit, pagination, and what a restart after a crash finds.
#include "storage/run_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace {

using nscd::storage::RunStatus;
using nscd::storage::RunStore;
using nscd::storage::Transition;

// (Not "r" + std::to_string(i): GCC 12 warns a false -Wrestrict on it.)
std::string run_id(int i) {
  std::string id = "r";
  id += std::to_string(i);
  return id;
}

class RunStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device device;
    dir_ = std::filesystem::temp_directory_path() /
           ("granular-store-test-" + std::to_string(device()) + std::to_string(device()));
    std::filesystem::create_directories(dir_);
    store_ = open();
  }
  void TearDown() override {
    store_.reset();
    std::error_code error;
    std::filesystem::remove_all(dir_, error);
  }
  std::unique_ptr<RunStore> open() {
    auto store = RunStore::open(dir_ / "runs.sqlite3");
    EXPECT_TRUE(store.ok()) << store.status().to_string();
    return store.ok() ? std::move(store).value() : nullptr;
  }
  RunStatus status_of(const std::string& id) {
    auto run = store_->get(id);
    EXPECT_TRUE(run.ok() && run.value());
    return run.value()->status;
  }

  std::filesystem::path dir_;
  std::unique_ptr<RunStore> store_;
};

TEST_F(RunStoreTest, MigratesOnceAndReopens) {
  EXPECT_EQ(store_->schema_version(), 5);
  ASSERT_EQ(store_->create("a", "first", "{}", 10), RunStore::CreateOutcome::created);
  store_.reset();
  store_ = open();
  EXPECT_EQ(store_->schema_version(), 5);
  EXPECT_EQ(status_of("a"), RunStatus::queued);
}

TEST_F(RunStoreTest, TransitionsFollowTheStateMachine) {
  ASSERT_EQ(store_->create("a", "", "{}", 10), RunStore::CreateOutcome::created);
  EXPECT_EQ(store_->create("a", "", "{}", 10), RunStore::CreateOutcome::duplicate_id);
  EXPECT_EQ(store_->mark_succeeded("a", "{}", "\"e\""), Transition::conflict);  // not running
  EXPECT_EQ(store_->remove("a"), Transition::conflict);                         // not finished

  auto claimed = store_->claim_next();
  ASSERT_TRUE(claimed.ok() && claimed.value());
  EXPECT_EQ(claimed.value()->id, "a");
  EXPECT_EQ(claimed.value()->status, RunStatus::running);
  EXPECT_EQ(claimed.value()->attempts, 1);
  EXPECT_TRUE(claimed.value()->started_ms.has_value());
  auto none = store_->claim_next();
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none.value());

  EXPECT_EQ(store_->update_progress("a", {"tilt", 0.5, 100, 12.0}), Transition::done);
  EXPECT_EQ(store_->get("a").value()->progress.phase, "tilt");
  EXPECT_EQ(store_->mark_succeeded("a", R"({"theta_c": 20})", "\"e\""), Transition::done);
  EXPECT_EQ(status_of("a"), RunStatus::succeeded);
  EXPECT_EQ(store_->cancel("a"), Transition::conflict);
  EXPECT_EQ(store_->mark_failed("a", "late"), Transition::conflict);
  EXPECT_EQ(store_->update_progress("a", {"tilt", 0.6, 110, 12.1}), Transition::conflict);
  EXPECT_EQ(store_->remove("a"), Transition::done);
  EXPECT_EQ(store_->remove("a"), Transition::not_found);
  EXPECT_EQ(store_->cancel("nope"), Transition::not_found);
}

TEST_F(RunStoreTest, QueueLimitCountsQueuedRunsOnly) {
  ASSERT_EQ(store_->create("a", "", "{}", 2), RunStore::CreateOutcome::created);
  ASSERT_EQ(store_->create("b", "", "{}", 2), RunStore::CreateOutcome::created);
  EXPECT_EQ(store_->create("c", "", "{}", 2), RunStore::CreateOutcome::queue_full);
  ASSERT_TRUE(store_->claim_next().ok());  // a: running, no longer queued
  EXPECT_EQ(store_->create("c", "", "{}", 2), RunStore::CreateOutcome::created);
}

TEST_F(RunStoreTest, ConcurrentClaimsNeverShareARun) {
  for (int i = 0; i < 40; ++i) {
    ASSERT_EQ(store_->create(run_id(i), "", "{}", 100), RunStore::CreateOutcome::created);
  }
  std::mutex mutex;
  std::vector<std::string> claimed;
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (;;) {
        auto run = store_->claim_next();
        if (!run.ok() || !run.value()) return;
        std::lock_guard lock(mutex);
        claimed.push_back(run.value()->id);
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(claimed.size(), 40u);
  EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()).size(), 40u);
  // Which thread records its claim first is a race: the order is ClaimsInTheOrderQueued's.
}

// Claims follow the order of the POSTs, not of the ids (which are random).
TEST_F(RunStoreTest, ClaimsInTheOrderQueued) {
  for (const char* id : {"z", "a", "m"}) {
    ASSERT_EQ(store_->create(id, "", "{}", 10), RunStore::CreateOutcome::created);
  }
  for (const char* expected : {"z", "a", "m"}) {
    auto run = store_->claim_next();
    ASSERT_TRUE(run.ok() && run.value());
    EXPECT_EQ(run.value()->id, expected);
  }
}

TEST_F(RunStoreTest, RestartRequeuesTheRunsLeftRunning) {
  ASSERT_EQ(store_->create("a", "", "{}", 10), RunStore::CreateOutcome::created);
  ASSERT_EQ(store_->create("b", "", "{}", 10), RunStore::CreateOutcome::created);
  ASSERT_TRUE(store_->claim_next().ok());
  store_.reset();  // the process dies here
  store_ = open();
  auto requeued = store_->requeue_all_running();
  ASSERT_TRUE(requeued.ok());
  EXPECT_EQ(requeued.value(), 1);
  EXPECT_EQ(status_of("a"), RunStatus::queued);
  auto again = store_->claim_next();
  ASSERT_TRUE(again.ok() && again.value());
  EXPECT_EQ(again.value()->id, "a");
  EXPECT_EQ(again.value()->attempts, 2);
}

TEST_F(RunStoreTest, ResumesAndRefusedCheckpointsAreRecordedOnRunningRuns) {
  ASSERT_EQ(store_->create("a", "", "{}", 10), RunStore::CreateOutcome::created);
  EXPECT_EQ(store_->record_resume("a", 120), Transition::conflict);  // queued
  ASSERT_TRUE(store_->claim_next().ok());
  EXPECT_EQ(store_->record_resume("a", 120), Transition::done);
  EXPECT_EQ(store_->record_resume("a", 3456), Transition::done);
  EXPECT_EQ(store_->record_checkpoint_note("a", "format version 9"), Transition::done);
  EXPECT_EQ(store_->record_resume("missing", 1), Transition::not_found);
  const auto run = store_->get("a");
  ASSERT_TRUE(run.ok() && run.value());
  EXPECT_EQ(run.value()->resumes, 2);
  EXPECT_EQ(run.value()->resumed_from_step, 3456);
  EXPECT_EQ(run.value()->checkpoint_note, "format version 9");
  ASSERT_EQ(store_->create("b", "", "{}", 10), RunStore::CreateOutcome::created);
  const auto fresh = store_->get("b");
  ASSERT_TRUE(fresh.ok() && fresh.value());
  EXPECT_EQ(fresh.value()->resumes, 0);
  EXPECT_FALSE(fresh.value()->resumed_from_step);
}

TEST_F(RunStoreTest, ListsNewestFirstInPages) {
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(store_->create(run_id(i), "", "{}", 10), RunStore::CreateOutcome::created);
  }
  EXPECT_EQ(store_->cancel("r2"), Transition::done);
  auto first = store_->list({}, 3, std::nullopt);
  ASSERT_TRUE(first.ok());
  ASSERT_EQ(first.value().runs.size(), 3u);
  EXPECT_EQ(first.value().runs[0].id, "r4");
  ASSERT_TRUE(first.value().next_before);
  auto second = store_->list({}, 3, first.value().next_before);
  ASSERT_TRUE(second.ok());
  ASSERT_EQ(second.value().runs.size(), 2u);
  EXPECT_EQ(second.value().runs[1].id, "r0");
  EXPECT_FALSE(second.value().next_before);
  auto cancelled = store_->list({RunStatus::cancelled}, 10, std::nullopt);
  ASSERT_TRUE(cancelled.ok());
  ASSERT_EQ(cancelled.value().runs.size(), 1u);
  EXPECT_EQ(cancelled.value().runs[0].id, "r2");
}

std::vector<nscd::storage::NewStudyRun> study_runs(int count, int first = 0) {
  std::vector<nscd::storage::NewStudyRun> runs;
  for (int i = first; i < first + count; ++i) {
    runs.push_back({run_id(i), "", "{}", "{\"seed\": " + std::to_string(i) + "}"});
  }
  return runs;
}

nscd::storage::StudyRecord study_record(const std::string& id) {
  nscd::storage::StudyRecord study;
  study.id = id;
  study.name = "mu";
  study.spec_json = "{}";
  study.axes_json = "[\"seed\"]";
  return study;
}

TEST_F(RunStoreTest, AStudyAndItsRunsAreCreatedTogetherOrNotAtAll) {
  ASSERT_EQ(store_->create("alone", "", "{}", 10), RunStore::CreateOutcome::created);
  // A queue already at its limit (one queued run, a limit of one) takes no study: nothing of it
  // is written.
  EXPECT_EQ(store_->create_study(study_record("s1"), study_runs(4), 1),
            RunStore::CreateOutcome::queue_full);
  EXPECT_FALSE(store_->get_study("s1").value());
  EXPECT_FALSE(store_->get("r0").value());

  // Below its limit, the queue takes the whole study, past the limit.
  ASSERT_EQ(store_->create_study(study_record("s1"), study_runs(4), 2),
            RunStore::CreateOutcome::created);
  // An id taken by a run already: the whole study is rolled back.
  EXPECT_EQ(store_->create_study(study_record("s2"), {{"alone", "", "{}", "{}"}}, 100),
            RunStore::CreateOutcome::duplicate_id);
  EXPECT_FALSE(store_->get_study("s2").value());

  auto members = store_->study_members("s1");
  ASSERT_TRUE(members.ok());
  ASSERT_EQ(members.value().size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(members.value()[i].position, i);
    EXPECT_EQ(members.value()[i].run.id, run_id(i));
    EXPECT_EQ(members.value()[i].run.status, RunStatus::queued);
  }
  EXPECT_EQ(members.value()[2].point_json, "{\"seed\": 2}");
  EXPECT_EQ(store_->study_of_run("r3").value().value_or(""), "s1");
  EXPECT_FALSE(store_->study_of_run("alone").value());
  auto record = store_->get_study("s1");
  ASSERT_TRUE(record.ok() && record.value());
  EXPECT_EQ(nscd::storage::study_status(*record.value(), members.value()), RunStatus::queued);
}

TEST_F(RunStoreTest, AStudysRunsLeaveOnlyWithTheirStudy) {
  ASSERT_EQ(store_->create_study(study_record("s1"), study_runs(2), 10),
            RunStore::CreateOutcome::created);
  std::vector<std::string> removed;
  EXPECT_EQ(store_->remove_study("s1", removed), Transition::conflict);  // runs are queued
  EXPECT_EQ(store_->remove_study("nope", removed), Transition::not_found);

  auto claimed = store_->claim_next();
  ASSERT_TRUE(claimed.ok() && claimed.value());
  EXPECT_EQ(store_->mark_succeeded(claimed.value()->id, "{}", "\"e\""), Transition::done);
  EXPECT_EQ(store_->cancel("r1"), Transition::done);
  // A finished run of a study is not deleted on its own.
  EXPECT_EQ(store_->remove("r0"), Transition::conflict);

  auto record = store_->get_study("s1");
  auto members = store_->study_members("s1");
  ASSERT_TRUE(record.ok() && record.value() && members.ok());
  EXPECT_EQ(nscd::storage::study_status(*record.value(), members.value()), RunStatus::cancelled);
  const std::string key = nscd::storage::study_summary_key(members.value());
  EXPECT_NE(key.find("r0:succeeded:\"e\";"), std::string::npos) << key;
  EXPECT_EQ(store_->store_study_summary("s1", key, "{\"points\": []}"), Transition::done);
  EXPECT_EQ(store_->get_study("s1").value()->summary_key, key);

  EXPECT_EQ(store_->remove_study("s1", removed), Transition::done);
  EXPECT_EQ(removed, (std::vector<std::string>{"r0", "r1"}));
  EXPECT_FALSE(store_->get_study("s1").value());
  EXPECT_FALSE(store_->get("r0").value());
  EXPECT_FALSE(store_->get("r1").value());
}

TEST_F(RunStoreTest, AStudysStateFollowsItsRuns) {
  using nscd::storage::StudyMember;
  nscd::storage::StudyRecord study = study_record("s");
  auto members_with = [](std::vector<RunStatus> statuses) {
    std::vector<StudyMember> members(statuses.size());
    for (std::size_t i = 0; i < statuses.size(); ++i) members[i].run.status = statuses[i];
    return members;
  };
  using S = RunStatus;
  EXPECT_EQ(study_status(study, members_with({S::queued, S::queued})), S::queued);
  EXPECT_EQ(study_status(study, members_with({S::succeeded, S::queued})), S::running);
  EXPECT_EQ(study_status(study, members_with({S::succeeded, S::succeeded})), S::succeeded);
  EXPECT_EQ(study_status(study, members_with({S::succeeded, S::failed})), S::failed);
  EXPECT_EQ(study_status(study, members_with({S::cancelled, S::succeeded})), S::cancelled);
  study.cancelled = true;
  EXPECT_EQ(study_status(study, members_with({S::succeeded, S::failed})), S::cancelled);
}

TEST_F(RunStoreTest, AFileOfSchemaOneKeepsItsRunsWhenMigrated) {
  store_.reset();
  std::filesystem::remove(dir_ / "runs.sqlite3");
  // Schema version 1 as the first release wrote it (a shipped migration never changes).
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir_ / "runs.sqlite3").c_str(), &db), SQLITE_OK);
  const char* v1 =
      "CREATE TABLE schema_version (version INTEGER NOT NULL);"
      "INSERT INTO schema_version VALUES (1);"
      "CREATE TABLE runs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE,"
      " name TEXT NOT NULL DEFAULT '', status TEXT NOT NULL CHECK (status IN ('queued',"
      " 'running', 'succeeded', 'failed', 'cancelled')), params_json TEXT NOT NULL,"
      " created_ms INTEGER NOT NULL, started_ms INTEGER, finished_ms INTEGER,"
      " progress_phase TEXT NOT NULL DEFAULT '', progress_fraction REAL NOT NULL DEFAULT 0,"
      " progress_step INTEGER NOT NULL DEFAULT 0, progress_theta REAL NOT NULL DEFAULT 0,"
      " progress_ms INTEGER, result_json TEXT NOT NULL DEFAULT '',"
      " error TEXT NOT NULL DEFAULT '', texture_etag TEXT NOT NULL DEFAULT '',"
      " attempts INTEGER NOT NULL DEFAULT 0);"
      "CREATE INDEX runs_status_seq ON runs (status, seq);"
      "INSERT INTO runs (id, name, status, params_json, created_ms)"
      " VALUES ('old', 'kept', 'queued', '{}', 1);";
  ASSERT_EQ(sqlite3_exec(db, v1, nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
  sqlite3_close(db);

  store_ = open();
  ASSERT_TRUE(store_);
  EXPECT_EQ(store_->schema_version(), 5);
  auto old = store_->get("old");
  ASSERT_TRUE(old.ok() && old.value());
  EXPECT_EQ(old.value()->name, "kept");
  EXPECT_EQ(store_->create_study(study_record("s"), study_runs(1), 10),
            RunStore::CreateOutcome::created);
}

TEST(RunStoreTime, FormatsRfc3339InUtc) {
  EXPECT_EQ(nscd::storage::format_rfc3339(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(nscd::storage::format_rfc3339(1700000000123), "2023-11-14T22:13:20.123Z");
}

}  // namespace
