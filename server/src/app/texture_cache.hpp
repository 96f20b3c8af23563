// Texture documents of finished runs kept in memory, so that GET /runs/{id}/texture and a
// study's summary do not open the HDF5 file (one at a time: the HDF5 library is serialised)
// on every request.
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

namespace nscd::app {

/// Entries carry the ETag they were read under (a lookup under another ETag misses); a
/// bounded number is kept.
class TextureCache {
 public:
  /// The document of run `id` if it was cached under `etag`; else null.
  std::shared_ptr<const std::string> find(const std::string& id, const std::string& etag) const;
  void put(const std::string& id, const std::string& etag,
           std::shared_ptr<const std::string> document);
  /// Forgets a deleted run.
  void erase(const std::string& id);

 private:
  static constexpr std::size_t kCapacity = 256;
  struct Entry {
    std::string etag;
    std::shared_ptr<const std::string> document;
  };
  mutable std::mutex mutex_;
  std::unordered_map<std::string, Entry> entries_;
};

}  // namespace nscd::app
