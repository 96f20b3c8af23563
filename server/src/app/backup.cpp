#include "app/backup.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "nscd/api/version.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/layout.hpp"
#include "storage/run_store.hpp"
#include "storage/uploaded_beds.hpp"
#include "storage/xdmf.hpp"

namespace nscd::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kDatabase = "runs.sqlite3";

// Data reaches the disk before the rename that publishes it (and a folder's entries with it).
bool sync_path(const fs::path& path, bool directory) {
  const int fd = ::open(path.c_str(), (directory ? O_DIRECTORY : 0) | O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  return synced;
}

// `target` may be taken: it does not exist, or is an empty folder.
Status check_target(const fs::path& target, const char* field) {
  std::error_code error;
  if (!fs::exists(target, error)) return Status();
  if (!fs::is_directory(target, error)) {
    return Status::failure(field, target.string() + " exists and is not a folder");
  }
  if (!fs::is_empty(target, error) || error) {
    return Status::failure(field, target.string() + " is not empty; give a new or empty folder");
  }
  return Status();
}

// The hidden folder beside `target` that becomes it; one a killed attempt left is removed.
Result<fs::path> fresh_staging(const fs::path& target, const char* field) {
  const fs::path absolute = fs::absolute(target);
  const fs::path parent = absolute.parent_path();
  const fs::path staging = parent / ("." + absolute.filename().string() + ".incomplete");
  std::error_code error;
  fs::remove_all(staging, error);
  if (!fs::create_directories(staging, error) || error) {
    return Status::failure(field, "cannot write in " + parent.string() + ": " +
                                      (error ? error.message() : "not created"));
  }
  return staging;
}

struct Copier {
  fs::path from;
  fs::path to;
  BackupSummary summary;
  json files = json::array();

  // Copies `relative` (a file) and records it; false with `why` on failure.
  bool copy(const fs::path& relative, std::string& why) {
    std::error_code error;
    fs::create_directories((to / relative).parent_path(), error);
    if (!fs::copy_file(from / relative, to / relative, fs::copy_options::overwrite_existing,
                       error)) {
      why = "cannot copy " + (from / relative).string() + ": " + error.message();
      return false;
    }
    if (!sync_path(to / relative, false)) {
      why = "cannot flush " + (to / relative).string();
      return false;
    }
    const std::uintmax_t bytes = fs::file_size(to / relative, error);
    summary.bytes += bytes;
    files.push_back({{"path", relative.generic_string()}, {"bytes", bytes}});
    return true;
  }
};

Status copy_database(const fs::path& source, const fs::path& target) {
  sqlite3* from = nullptr;
  sqlite3* to = nullptr;
  std::string failure;
  if (sqlite3_open_v2(source.c_str(), &from, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    failure = "cannot open " + source.string() + ": " + sqlite3_errmsg(from);
  } else if (sqlite3_open_v2(target.c_str(), &to, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                             nullptr) != SQLITE_OK) {
    failure = "cannot create " + target.string() + ": " + sqlite3_errmsg(to);
  } else {
    sqlite3_busy_timeout(from, 5000);
    sqlite3_backup* backup = sqlite3_backup_init(to, "main", from, "main");
    if (!backup) {
      failure = std::string("cannot start the database's backup: ") + sqlite3_errmsg(to);
    } else {
      // All pages in one step: one read transaction, so one consistent snapshot.
      int rc = SQLITE_OK;
      while ((rc = sqlite3_backup_step(backup, -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      sqlite3_backup_finish(backup);
      if (rc != SQLITE_DONE) failure = std::string("the database's backup: ") + sqlite3_errstr(rc);
    }
  }
  sqlite3_close(from);
  sqlite3_close(to);
  if (!failure.empty()) return Status::failure("database", failure);
  if (!sync_path(target, false)) return Status::failure("database", "cannot flush the copy");
  return Status();
}

// Publishes the staging folder as `target`, or removes it.
Status publish(const fs::path& staging, const fs::path& target, Copier& copier,
               const json& manifest_extra) {
  json manifest = manifest_extra;
  manifest["format"] = 1;
  manifest["files"] = copier.files;
  const fs::path manifest_file = staging / kBackupManifest;
  {
    std::ofstream out(manifest_file, std::ios::binary | std::ios::trunc);
    out << manifest.dump(1) << '\n';
    if (!out.flush()) return Status::failure("DIR", "cannot write the manifest");
  }
  std::error_code error;
  if (!sync_path(manifest_file, false) || !sync_path(staging, true)) {
    return Status::failure("DIR", "cannot flush the manifest");
  }
  fs::rename(staging, target, error);
  if (error) {
    return Status::failure(
        "DIR", "cannot rename the finished copy to " + target.string() + ": " + error.message());
  }
  sync_path(fs::absolute(target).parent_path(), true);
  return Status();
}

Result<BackupSummary> fail(const fs::path& staging, Status status) {
  std::error_code error;
  fs::remove_all(staging, error);
  return status;
}

}  // namespace

Result<BackupSummary> backup_data_folder(const fs::path& data_dir, const fs::path& target) {
  std::error_code error;
  if (!fs::is_regular_file(data_dir / kDatabase, error)) {
    return Status::failure("--data", data_dir.string() + " holds no " + kDatabase);
  }
  if (Status free = check_target(target, "DIR"); !free.ok()) return free;
  Result<fs::path> staging = fresh_staging(target, "DIR");
  if (!staging.ok()) return staging.status();
  const fs::path& folder = staging.value();

  if (Status copied = copy_database(data_dir / kDatabase, folder / kDatabase); !copied.ok()) {
    return fail(folder, copied);
  }
  Copier copier{data_dir, folder, {}, json::array()};
  {
    // The files of the runs the snapshot holds, read from the snapshot itself.
    Result<std::unique_ptr<storage::RunStore>> snapshot =
        storage::RunStore::open(folder / kDatabase);
    if (!snapshot.ok()) return fail(folder, snapshot.status());
    Result<storage::RunPage> page = snapshot.value()->list({}, 1000000, std::nullopt);
    if (!page.ok()) return fail(folder, page.status());
    fs::create_directories(folder / "runs", error);
    for (const storage::RunRecord& run : page.value().runs) {
      ++copier.summary.runs;
      const fs::path file = fs::path("runs") / storage::run_file_path("", run.id).filename();
      std::string why;
      if (run.status == storage::RunStatus::succeeded) {
        if (!copier.copy(file, why)) {
          return fail(folder, Status::failure("DIR", why + " (the run was deleted during the "
                                                           "backup? run it again)"));
        }
        ++copier.summary.run_files;
        const fs::path xdmf = fs::path("runs") / storage::xdmf_path(file).filename();
        if (fs::exists(data_dir / xdmf, error) && copier.copy(xdmf, why))
          ++copier.summary.run_files;
      } else if (!storage::is_finished(run.status)) {
        const fs::path checkpoint = fs::path("runs") / storage::checkpoint_path(file).filename();
        // A checkpoint renamed in place meanwhile is copied whole or not at all (the run then
        // starts again from its bed).
        // Its snapshots first: a checkpoint found whole lists only snapshot files already there
        // (they go only after the checkpoint that drops them is in place).
        const fs::path snapshots = storage::checkpoint_snapshots_dir(checkpoint);
        for (auto it = fs::directory_iterator(data_dir / snapshots, error);
             !error && it != fs::directory_iterator(); it.increment(error)) {
          if (it->path().extension() == ".partial") continue;
          if (copier.copy(snapshots / it->path().filename(), why)) ++copier.summary.run_files;
        }
        if (fs::exists(data_dir / checkpoint, error) && copier.copy(checkpoint, why)) {
          ++copier.summary.run_files;
        }
      }
    }
  }
  for (auto it = fs::recursive_directory_iterator(data_dir / "beds", error);
       !error && it != fs::recursive_directory_iterator(); it.increment(error)) {
    if (!it->is_regular_file(error) || it->path().extension() == ".partial") continue;
    std::string why;
    if (!copier.copy(fs::relative(it->path(), data_dir), why)) {
      return fail(folder, Status::failure("DIR", why));
    }
    ++copier.summary.bed_files;
  }
  const json extra = {{"created_at", storage::format_rfc3339(storage::now_ms())},
                      {"program_version", api::program_version()},
                      {"runs", copier.summary.runs},
                      {"database_bytes", fs::file_size(folder / kDatabase, error)}};
  if (Status published = publish(folder, target, copier, extra); !published.ok()) {
    return fail(folder, published);
  }
  return copier.summary;
}

Result<BackupSummary> restore_data_folder(const fs::path& backup, const fs::path& target) {
  std::error_code error;
  std::ifstream in(backup / kBackupManifest, std::ios::binary);
  const json manifest = json::parse(in, nullptr, false);
  if (!in.is_open() || !manifest.is_object() || !manifest.contains("files") ||
      !manifest["files"].is_array()) {
    return Status::failure("BACKUP", backup.string() + " is not a complete backup (no readable " +
                                         kBackupManifest + ")");
  }
  if (fs::file_size(backup / kDatabase, error) !=
          manifest.value("database_bytes", std::uintmax_t{0}) ||
      error) {
    return Status::failure(
        "BACKUP", (backup / kDatabase).string() + " is missing or not the size the manifest gives");
  }
  for (const json& file : manifest["files"]) {
    const fs::path path = backup / file.value("path", "");
    if (fs::file_size(path, error) != file.value("bytes", std::uintmax_t{0}) || error) {
      return Status::failure("BACKUP", path.string() +
                                           " is missing or not the size the manifest "
                                           "gives: the backup is damaged");
    }
  }
  if (Status free = check_target(target, "DIR"); !free.ok()) return free;
  Result<fs::path> staging = fresh_staging(target, "DIR");
  if (!staging.ok()) return staging.status();
  Copier copier{backup, staging.value(), {}, json::array()};
  std::string why;
  if (!copier.copy(kDatabase, why)) return fail(staging.value(), Status::failure("DIR", why));
  for (const json& file : manifest["files"]) {
    if (!copier.copy(file.value("path", ""), why)) {
      return fail(staging.value(), Status::failure("DIR", why));
    }
  }
  fs::create_directories(staging.value() / "runs", error);
  copier.summary.runs = manifest.value("runs", 0);
  // The data folder keeps the manifest it came from, for the record.
  if (Status published = publish(staging.value(), target, copier, {{"restored_from", manifest}});
      !published.ok()) {
    return fail(staging.value(), published);
  }
  return copier.summary;
}

}  // namespace nscd::app
