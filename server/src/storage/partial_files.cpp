#include "storage/partial_files.hpp"

#include <fstream>

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <functional>
#include <string_view>
#include <system_error>
#include <thread>

namespace nscd::storage {
namespace {

// Free space below which a failed write is blamed on a full disk: a run file takes megabytes.
constexpr std::uintmax_t kFullDiskBytes = 16u << 20;

}  // namespace

std::filesystem::path temporary_name(const std::filesystem::path& path) {
  static std::atomic<std::uint64_t> counter{0};
  const auto thread = std::hash<std::thread::id>{}(std::this_thread::get_id());
  return path.string() + "." + std::to_string(::getpid()) + "-" + std::to_string(thread % 100000) +
         "-" + std::to_string(counter++) + ".partial";
}

pid_t writer_of(const std::string& file_name) {
  constexpr std::string_view kSuffix = ".partial";
  if (file_name.size() <= kSuffix.size() ||
      file_name.compare(file_name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0) {
    return 0;
  }
  const std::string stem = file_name.substr(0, file_name.size() - kSuffix.size());
  const std::size_t dot = stem.rfind('.');
  if (dot == std::string::npos) return 0;
  long pid = 0;
  const char* first = stem.data() + dot + 1;
  const auto [end, error] = std::from_chars(first, stem.data() + stem.size(), pid);
  if (error != std::errc() || end == first || *end != '-' || pid <= 0) return 0;
  return static_cast<pid_t>(pid);
}

Status finish_atomically(bool ok, const std::filesystem::path& temporary,
                         const std::filesystem::path& path, const char* what) {
  std::error_code error;
  if (!ok) {
    std::filesystem::remove(temporary, error);
    // HDF5 does not pass errno on: tell a full disk by the space left next to the file.
    const auto space = std::filesystem::space(path.parent_path(), error);
    std::string why = "(not writable?)";
    if (!error) {
      why = "(";
      why += std::to_string(space.available / 1024);
      why += space.available < kFullDiskBytes ? " KiB free: the disk is full)"
                                              : " KiB free on its disk; not writable?)";
    }
    return Status::failure("storage", std::string("could not write the ") + what + " file " +
                                          path.filename().string() + " " + why);
  }
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::filesystem::remove(temporary, error);
    return Status::failure("storage", std::string("could not move the ") + what +
                                          " file into place: " + error.message());
  }
  return {};
}

Status write_text_atomically(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path temporary = temporary_name(path);
  bool ok = false;
  {
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    file << text;
    file.flush();
    ok = static_cast<bool>(file);
  }
  return finish_atomically(ok, temporary, path, "text");
}

int remove_abandoned_partials(const std::filesystem::path& directory) {
  std::error_code error;
  int removed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(directory, error)) {
    const pid_t writer = writer_of(entry.path().filename().string());
    if (writer == 0) continue;
    // Called before this process writes, a file named with our own pid is a dead
    // predecessor's (a restarted container's server is pid 1 again); another live process
    // may be writing still.
    if (writer == ::getpid() || (::kill(writer, 0) != 0 && errno == ESRCH)) {
      std::error_code ignored;
      if (std::filesystem::remove(entry.path(), ignored)) ++removed;
    }
  }
  return removed;
}

}  // namespace nscd::storage
