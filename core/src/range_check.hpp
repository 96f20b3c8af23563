// The range checks shared by the validate() functions of the core: each adds one FieldError
// naming the field when the value is out of its range (or not finite).
#pragma once

#include <cmath>
#include <string>

#include "nscd/status.hpp"

namespace nscd::detail {

/// [low, high], or (low, high] when low_open.
inline void check_range(Status& status, const char* field, double value, double low, double high,
                        bool low_open) {
  const bool below = low_open ? !(value > low) : !(value >= low);
  if (!std::isfinite(value) || below || !(value <= high)) {
    status.add(field, "must be a finite number in " + std::string(low_open ? "(" : "[") +
                          std::to_string(low) + ", " + std::to_string(high) + "]");
  }
}

inline void check_range(Status& status, const char* field, int value, int low, int high) {
  if (value < low || value > high) {
    status.add(field,
               "must be an integer in [" + std::to_string(low) + ", " + std::to_string(high) + "]");
  }
}

}  // namespace nscd::detail
