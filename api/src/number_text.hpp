// The text of a number in the API's error messages: the shortest that reads back the same
// double ("0.05", "1e-08", "20000").
#pragma once

#include <array>
#include <charconv>
#include <string>
#include <system_error>

namespace nscd::api::detail {

inline std::string format_number(double value) {
  std::array<char, 64> buffer{};
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  if (error != std::errc{}) return "?";
  return std::string(buffer.data(), end);
}

}  // namespace nscd::api::detail
