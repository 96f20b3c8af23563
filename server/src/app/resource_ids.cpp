#include "app/resource_ids.hpp"

#include <cstdint>
#include <cstdio>
#include <mutex>
#include <random>

namespace nscd::app {

std::string new_resource_id() {
  // Seeded once from the system's entropy; the mutex because the server's threads share it.
  static std::mutex mutex;
  static std::mt19937_64 engine = [] {
    std::random_device device;
    std::seed_seq seed{device(), device(), device(), device()};
    return std::mt19937_64(seed);
  }();
  std::uint64_t value = 0;
  {
    std::lock_guard lock(mutex);
    value = engine();
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(value));
  return text;
}

}  // namespace nscd::app
