// A folder of its own under /tmp for one test, removed with everything in it at the end.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <system_error>

namespace nscd::testing {

class TemporaryFolder {
 public:
  TemporaryFolder() {
    char pattern[] = "/tmp/granular-test-XXXXXX";
    path_ = ::mkdtemp(pattern);
  }
  TemporaryFolder(const TemporaryFolder&) = delete;
  TemporaryFolder& operator=(const TemporaryFolder&) = delete;
  ~TemporaryFolder() {
    std::error_code error;
    std::filesystem::remove_all(path_, error);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace nscd::testing
