// The JSON spelling of a number in the result documents (texture_json.hpp, cluster_json.hpp):
// NaN and infinities have none, and an undefined value is null.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

namespace nscd::api::detail {

inline nlohmann::json number(double value) {
  if (!std::isfinite(value)) return nullptr;
  return value;
}

inline nlohmann::json number(const std::optional<double>& value) {
  if (!value) return nullptr;
  return number(*value);
}

}  // namespace nscd::api::detail
