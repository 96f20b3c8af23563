// Answers of the read routes of finished runs (resource, series, network) kept in memory. A
// finished run's record and file never change, so its answers are made once (the series and
// network from HDF5): later requests do not queue for the HDF5 library (serialised, one call
// at a time in the process) nor parse stored JSON, and leave the HTTP threads to the others.
// Concurrent first requests for one answer wait for the one that reads it instead of reading
// it again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "http/http_server.hpp"

namespace nscd::app {

class ResponseCache {
 public:
  /// Keeps answers up to `budget_bytes` of bodies in all; the least recently used go first.
  explicit ResponseCache(std::size_t budget_bytes = std::size_t{64} << 20)
      : budget_bytes_(budget_bytes) {}

  /// The answer of run `id` to `request_key` (the route and its normalised query): from
  /// memory, or from `read`, kept when it is a 200 that fits the budget.
  http::Response get(const std::string& id, const std::string& request_key,
                     const std::function<http::Response()>& read);
  /// Forgets a deleted run's answers.
  void erase(const std::string& id);

  std::size_t bytes() const;

 private:
  using Answer = std::shared_ptr<const http::Response>;
  struct Entry {
    std::shared_future<Answer> answer;
    std::size_t bytes = 0;  // 0 while it is read
    std::uint64_t last_use = 0;
  };
  void forget(const std::string& id, const std::string& request_key);
  void evict_locked();

  const std::size_t budget_bytes_;
  mutable std::mutex mutex_;
  std::map<std::string, std::map<std::string, Entry>> runs_;  // id -> request key -> answer
  std::size_t bytes_ = 0;
  std::uint64_t clock_ = 0;
};

}  // namespace nscd::app
