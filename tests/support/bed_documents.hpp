// Bed documents (api/include/nscd/api/bed_document.hpp) written by hand for the tests of the
// format and of POST /beds.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>

namespace nscd::test_support {

/// A 4 D wide bed: four base grains touching along y = 0, four free grains resting on them
/// (each touches the two below it, no overlap).
inline nlohmann::json little_bed() {
  const double y = std::sqrt(0.75);  // 0.5 D offsets: centres 1 D apart
  return {
      {"width", 4.0},
      {"grain_position",
       {{0.5, 0.0}, {1.5, 0.0}, {2.5, 0.0}, {3.5, 0.0}, {1.0, y}, {2.0, y}, {3.0, y}, {0.0, y}}},
      {"grain_radius", {0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5}},
      {"grain_fixed", {1, 1, 1, 1, 0, 0, 0, 0}}};
}

}  // namespace nscd::test_support
