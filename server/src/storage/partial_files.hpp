// Partial files: every file of storage/ (run files, beds, checkpoints, XDMF descriptions) and
// the jobs' text files are written under a temporary name beside their final one and renamed
// into place once complete, so a reader sees the old file or the new one, never half of one.
// The temporary name carries its writer's process id, so that the partial files a killed
// writer left behind (a kill -9 in the middle of a write) can be told from a live writer's.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>

#include "nscd/status.hpp"

namespace nscd::storage {

/// A name unique to this writer beside `path`, <path>.<pid>-<thread>-<n>.partial, so that two
/// writers of one file (the CLI and a server sharing a bed cache, or two workers) never
/// truncate each other's partial file.
std::filesystem::path temporary_name(const std::filesystem::path& path);

/// The writer's process id in a name made by temporary_name(); 0 if it is not one.
pid_t writer_of(const std::string& file_name);

/// Renames `temporary` to `path` if `ok`, else removes it and explains (a full disk is named)
/// as a failure to write the `what` file.
Status finish_atomically(bool ok, const std::filesystem::path& temporary,
                         const std::filesystem::path& path, const char* what);

/// Writes `text` to `path` under temporary_name(path), then finish_atomically: a reader sees
/// the old file or the new one.
Status write_text_atomically(const std::filesystem::path& path, const std::string& text);

/// Removes the temporary files in `directory` that a writer which is no longer alive left
/// behind; a live writer's file is left alone, so a CLI and a server can share a bed cache.
/// Call it before this process writes any. Returns how many were removed.
int remove_abandoned_partials(const std::filesystem::path& directory);

}  // namespace nscd::storage
