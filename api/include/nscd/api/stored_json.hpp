// The server stores documents (a run's parameters and result, a study's spec and summary) as
// JSON text. A resource shows one as its value, or as null when it does not parse: the
// resource's other fields are still worth reading.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace nscd::api {

inline nlohmann::json parse_or_null(const std::string& text) {
  nlohmann::json value = nlohmann::json::parse(text, nullptr, false);
  return value.is_discarded() ? nlohmann::json(nullptr) : value;
}

}  // namespace nscd::api
