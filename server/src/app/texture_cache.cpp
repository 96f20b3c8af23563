#include "app/texture_cache.hpp"

#include <utility>

namespace nscd::app {

std::shared_ptr<const std::string> TextureCache::find(const std::string& id,
                                                      const std::string& etag) const {
  std::lock_guard lock(mutex_);
  const auto it = entries_.find(id);
  if (it == entries_.end() || it->second.etag != etag) return nullptr;
  return it->second.document;
}

void TextureCache::put(const std::string& id, const std::string& etag,
                       std::shared_ptr<const std::string> document) {
  std::lock_guard lock(mutex_);
  if (entries_.size() >= kCapacity && entries_.find(id) == entries_.end()) {
    entries_.erase(entries_.begin());  // any one: the next request reads its file again
  }
  entries_[id] = {etag, std::move(document)};
}

void TextureCache::erase(const std::string& id) {
  std::lock_guard lock(mutex_);
  entries_.erase(id);
}

}  // namespace nscd::app
