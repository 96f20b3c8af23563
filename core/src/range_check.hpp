// The range checks shared by the validate() functions of the core: each adds one FieldError
// naming the field when the value is out of its range (or not finite), and the merge that
// names a nested struct's fields by their dotted path ("world.solver.tolerance").
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <utility>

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

/// One end of an Interval: a number, or the value of another field, which the message names
/// ("(theta_start, 80] degrees").
struct Bound {
  Bound(double bound_value) : value(bound_value) {}  // NOLINT: a number is a bound
  Bound(const char* field, double field_value) : value(field_value), name(field) {}
  double value;
  const char* name = nullptr;
};

/// The range of a number and the unit its message ends with, closed unless said open.
struct Interval {
  Bound low;
  Bound high;
  bool low_open = false;
  bool high_open = false;
  const char* unit = "";
};

/// The shortest text that reads back as the bound ("0.1", "10000", "1e5"), or its field's name.
inline std::string bound_text(const Bound& bound) {
  if (bound.name != nullptr) return bound.name;
  std::array<char, 32> buffer{};
  const auto [end, error] =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), bound.value);
  if (error != std::errc{}) return std::to_string(bound.value);
  std::string text(buffer.data(), end);
  // to_chars writes the exponent as e+05 or e-05: 1e5 and 1e-5 read better.
  const std::size_t e = text.find('e');
  if (e != std::string::npos) {
    std::size_t digits = e + 1;
    if (text[digits] == '+') text.erase(digits, 1);
    if (text[digits] == '-') ++digits;
    while (digits + 1 < text.size() && text[digits] == '0') text.erase(digits, 1);
  }
  return text;
}

/// "must be a number in (0, 1e5] sqrt(D/g)" when value lies outside the interval or is NaN.
/// A finite interval also refuses the infinities; one bounded by a field's infinite value
/// lets them through, as the comparisons do.
inline void check_range(Status& status, const char* field, double value, const Interval& range) {
  const bool below = range.low_open ? !(value > range.low.value) : !(value >= range.low.value);
  const bool above = range.high_open ? !(value < range.high.value) : !(value <= range.high.value);
  if (below || above) {
    std::string message = std::string("must be a number in ") + (range.low_open ? "(" : "[") +
                          bound_text(range.low) + ", " + bound_text(range.high) +
                          (range.high_open ? ")" : "]");
    if (range.unit[0] != '\0') message += std::string(" ") + range.unit;
    status.add(field, std::move(message));
  }
}

/// Adds the errors of a nested struct's validate() under its member's name: "solver.tolerance"
/// of the member `world` becomes "world.solver.tolerance".
inline void merge_under(Status& status, std::string_view member, const Status& nested) {
  for (const FieldError& error : nested.errors()) {
    status.add(std::string(member) + (error.field.empty() ? "" : "." + error.field), error.message);
  }
}

}  // namespace nscd::detail
