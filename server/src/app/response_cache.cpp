#include "app/response_cache.hpp"

#include <exception>
#include <utility>

namespace nscd::app {

http::Response ResponseCache::get(const std::string& id, const std::string& request_key,
                                  const std::function<http::Response()>& read) {
  std::promise<Answer> promise;
  {
    std::unique_lock lock(mutex_);
    auto [entry, inserted] = runs_[id].try_emplace(request_key);
    entry->second.last_use = ++clock_;
    if (!inserted) {
      const std::shared_future<Answer> answer = entry->second.answer;
      lock.unlock();
      return *answer.get();  // kept, or being read by another request
    }
    entry->second.answer = promise.get_future().share();
  }
  Answer answer;
  try {
    answer = std::make_shared<const http::Response>(read());
  } catch (...) {
    promise.set_exception(std::current_exception());
    forget(id, request_key);
    throw;
  }
  promise.set_value(answer);
  if (answer->status == 200 && !answer->file && answer->body.size() <= budget_bytes_ / 4) {
    std::lock_guard lock(mutex_);
    const auto run = runs_.find(id);
    if (run == runs_.end()) return *answer;  // deleted meanwhile: not kept
    const auto entry = run->second.find(request_key);
    if (entry == run->second.end()) return *answer;
    entry->second.bytes = answer->body.size() + request_key.size() + 1;
    bytes_ += entry->second.bytes;
    evict_locked();
  } else {
    forget(id, request_key);  // an error is read again next time
  }
  return *answer;
}

void ResponseCache::forget(const std::string& id, const std::string& request_key) {
  std::lock_guard lock(mutex_);
  const auto run = runs_.find(id);
  if (run == runs_.end()) return;
  const auto entry = run->second.find(request_key);
  if (entry == run->second.end()) return;
  bytes_ -= entry->second.bytes;
  run->second.erase(entry);
  if (run->second.empty()) runs_.erase(run);
}

void ResponseCache::erase(const std::string& id) {
  std::lock_guard lock(mutex_);
  const auto run = runs_.find(id);
  if (run == runs_.end()) return;
  for (const auto& [key, entry] : run->second) bytes_ -= entry.bytes;
  runs_.erase(run);
}

std::size_t ResponseCache::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

void ResponseCache::evict_locked() {
  while (bytes_ > budget_bytes_) {
    // The least recently used answer that is not being read. A linear scan: it runs only when
    // an answer takes the cache over its budget, and a few thousand entries (the resources of
    // a few thousand runs, some series and networks) take tens of microseconds to scan.
    std::map<std::string, std::map<std::string, Entry>>::iterator oldest_run = runs_.end();
    std::map<std::string, Entry>::iterator oldest;
    for (auto run = runs_.begin(); run != runs_.end(); ++run) {
      for (auto entry = run->second.begin(); entry != run->second.end(); ++entry) {
        if (entry->second.bytes == 0) continue;
        if (oldest_run == runs_.end() || entry->second.last_use < oldest->second.last_use) {
          oldest_run = run;
          oldest = entry;
        }
      }
    }
    if (oldest_run == runs_.end()) return;
    bytes_ -= oldest->second.bytes;
    oldest_run->second.erase(oldest);
    if (oldest_run->second.empty()) runs_.erase(oldest_run);
  }
}

}  // namespace nscd::app
