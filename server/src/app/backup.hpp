// `granular-server backup DIR` and `granular-server restore BACKUP DIR`: a copy of a data folder
// taken while its server serves and runs, and a new data folder made from one.
//
// The database is copied with SQLite's online backup API, one consistent snapshot that the
// server's writes do not block; then the files that snapshot names: the run files of its
// succeeded runs, the checkpoints of its unfinished ones (they resume after a restore) and the
// beds. Everything is written into a hidden folder beside DIR, flushed to disk, described by a
// manifest (backup.json, the last file written) and only then renamed to DIR: a backup that is
// killed or fails leaves no DIR, never a partial one. restore checks the manifest, every file's
// size, and copies the same way.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "nscd/status.hpp"

namespace nscd::app {

/// The manifest's name inside a backup.
inline constexpr const char* kBackupManifest = "backup.json";

struct BackupSummary {
  int runs = 0;       ///< rows of the snapshot
  int run_files = 0;  ///< files copied under runs/
  int bed_files = 0;  ///< files copied under beds/
  std::uintmax_t bytes = 0;
};

/// Copies `data_dir` to `target`, which must not exist or be an empty folder in a writable
/// one. On failure nothing is left at `target` (an empty folder given stays as it was).
Result<BackupSummary> backup_data_folder(const std::filesystem::path& data_dir,
                                         const std::filesystem::path& target);

/// Makes `target` (absent, or an empty folder) a data folder from the complete backup `backup`.
Result<BackupSummary> restore_data_folder(const std::filesystem::path& backup,
                                          const std::filesystem::path& target);

}  // namespace nscd::app
