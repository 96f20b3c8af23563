#include "nscd/api/csv.hpp"

#include <algorithm>
#include <iterator>
#include <string_view>
#include <utility>
#include <vector>

namespace nscd::api {

namespace {

using nlohmann::json;

// One CSV column: its header and the JSON array it is read from.
struct Column {
  std::string_view name;
  const json* values;
};

std::string field(const json& value) {
  if (value.is_null()) return "";
  if (value.is_boolean()) return value.get<bool>() ? "1" : "0";
  return value.dump();
}

// The documents are ours and their arrays have one length; a missing or shorter array still
// gives empty fields rather than a short row.
std::string columns_to_csv(const std::vector<Column>& columns) {
  std::size_t rows = 0;
  std::string out;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (c > 0) out += ',';
    out += columns[c].name;
    if (columns[c].values->is_array()) rows = std::max(rows, columns[c].values->size());
  }
  out += "\r\n";
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) out += ',';
      const json& values = *columns[c].values;
      if (values.is_array() && r < values.size()) out += field(values[r]);
    }
    out += "\r\n";
  }
  return out;
}

const json& member(const json& document, const char* key) {
  static const json missing;
  if (!document.is_object()) return missing;
  const auto found = document.find(key);
  return found == document.end() ? missing : *found;
}

}  // namespace

std::string series_to_csv(const json& series) {
  std::vector<Column> columns;
  for (const char* name : {"step", "theta", "mean_eta", "kinetic_energy", "contacts", "iterations",
                           "residual", "converged", "penetration"}) {
    columns.push_back({name, &member(series, name)});
  }
  return columns_to_csv(columns);
}

std::string texture_to_csv(const json& texture) {
  const json& fabric = member(texture, "fabric");
  return columns_to_csv({{"xi", &member(texture, "xi")},
                         {"p_xi", &member(texture, "p_xi")},
                         {"mean_force", &member(texture, "mean_force")},
                         {"fabric_lambda1", &member(fabric, "lambda1")},
                         {"fabric_lambda2", &member(fabric, "lambda2")},
                         {"fabric_anisotropy", &member(fabric, "anisotropy")},
                         {"fabric_direction", &member(fabric, "direction")}});
}

std::string avalanches_to_csv(const json& avalanches) {
  static constexpr const char* kNames[] = {
      "index",           "theta_start", "theta_stop",    "hysteresis",    "start_step",
      "stop_step",       "duration",    "peak_energy",   "theta_peak",    "peak_time",
      "energy_released", "mobilised",   "flowing_depth", "height_before", "height_after",
      "rest_theta",      "arrested",    "aftershocks"};
  // The rows of the document turned into the columns columns_to_csv writes.
  std::vector<json> values(std::size(kNames), json::array());
  const json& list = member(avalanches, "avalanches");
  if (list.is_array()) {
    for (const json& avalanche : list) {
      for (std::size_t c = 0; c < std::size(kNames); ++c) {
        values[c].push_back(member(avalanche, kNames[c]));
      }
    }
  }
  std::vector<Column> columns;
  for (std::size_t c = 0; c < std::size(kNames); ++c) columns.push_back({kNames[c], &values[c]});
  return columns_to_csv(columns);
}

}  // namespace nscd::api
