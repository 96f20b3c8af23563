#include "nscd/api/study.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "nscd/analysis/depth_law.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

constexpr std::string_view kSeed = "seed";

bool is_run_field(const std::string& key) {
  static const json defaults = default_params_json();
  return defaults.contains(key);
}

// The fields of a vary or points entry: run fields other than the name.
void check_run_field(const std::string& key, const std::string& where, Status& status) {
  if (key == "name") {
    status.add(where, "the runs are named after the study: set the study's name instead");
  } else if (!is_run_field(key)) {
    status.add(where, "unknown field");
  }
}

// The axes' order: name order, the seed last, so that a point's seeds are consecutive runs.
std::vector<std::string> order_axes(const std::set<std::string>& fields) {
  std::vector<std::string> axes;
  for (const std::string& field : fields) {
    if (field != kSeed) axes.push_back(field);
  }
  if (fields.count(std::string(kSeed)) != 0) axes.emplace_back(kSeed);
  return axes;
}

// At most `limit` code points of a UTF-8 text (the study's name is valid UTF-8).
std::string truncate_code_points(const std::string& text, std::size_t limit) {
  std::size_t points = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    if ((byte & 0xC0) != 0x80 && points++ == limit) return text.substr(0, i);
  }
  return text;
}

std::optional<double> number_at(const json& document, std::initializer_list<const char*> path,
                                std::optional<std::size_t> index = std::nullopt) {
  const json* node = &document;
  for (const char* key : path) {
    if (!node->is_object() || !node->contains(key)) return std::nullopt;
    node = &(*node)[key];
  }
  if (index) {
    if (!node->is_array() || *index >= node->size()) return std::nullopt;
    node = &(*node)[*index];
  }
  if (!node->is_number()) return std::nullopt;
  return node->get<double>();
}

// The index of xi = 0.05 on the document's grid (5 on the 101-value grid).
std::optional<std::size_t> index_of_xi(const json& texture, double xi) {
  if (!texture.contains("xi") || !texture["xi"].is_array()) return std::nullopt;
  const json& grid = texture["xi"];
  for (std::size_t i = 0; i < grid.size(); ++i) {
    if (grid[i].is_number() && std::abs(grid[i].get<double>() - xi) < 1e-9) return i;
  }
  return std::nullopt;
}

std::optional<double> quantity_of(const StudyRunResult& run, const std::string& quantity) {
  // The critical contacts' clusters are in the run's result, the rest in its texture.
  if (quantity == "cluster_exponent" || quantity == "susceptibility_peak") {
    return run.result.is_object() ? number_at(run.result, {quantity.c_str()}) : std::nullopt;
  }
  // The first avalanche of a run with cycles, to its arrest.
  if (quantity == "theta_stop" || quantity == "hysteresis") {
    if (!run.result.is_object() || !run.result.contains("avalanches")) return std::nullopt;
    const json& avalanches = run.result["avalanches"];
    if (!avalanches.is_array() || avalanches.empty() || !avalanches[0].is_object() ||
        !avalanches[0].value("arrested", false)) {
      return std::nullopt;
    }
    return number_at(avalanches[0], {quantity.c_str()});
  }
  const json& texture = run.texture;
  if (!texture.is_object()) return std::nullopt;
  if (quantity == "theta_c") return number_at(texture, {"theta_c"});
  if (quantity == "p_xi_0") return number_at(texture, {"p_xi"}, 0);
  if (quantity == "p_xi_005") {
    const auto index = index_of_xi(texture, 0.05);
    return index ? number_at(texture, {"p_xi"}, *index) : std::nullopt;
  }
  if (quantity == "a_0") return number_at(texture, {"fabric", "anisotropy"}, 0);
  if (quantity == "a_all") return number_at(texture, {"fabric_all", "anisotropy"});
  if (quantity == "fabric_direction") return number_at(texture, {"fabric_all", "direction"});
  if (quantity == "stress_direction") return number_at(texture, {"stress_direction"});
  if (quantity == "weak_fraction_c005") return number_at(texture, {"weak_fraction_c005"});
  if (quantity == "low_mobilisation") return number_at(texture, {"groups", "low_mobilisation"});
  return std::nullopt;
}

// The depth law h(theta) fitted to the points' mean slope `quantity` against their height
// (analysis/depth_law.hpp); null when the points do not give a fit.
json depth_law_of(const json& points, const char* quantity) {
  std::vector<DepthPoint> measured;
  for (const json& point : points) {
    const json& height = point["point"].value("height", json());
    const json& mean = point["stats"][quantity]["mean"];
    if (height.is_number() && mean.is_number()) {
      measured.push_back({mean.get<double>(), height.get<double>()});
    }
  }
  const std::optional<DepthLawFit> fit = fit_depth_law(measured);
  if (!fit) return nullptr;
  return {{"theta_1", fit->theta_1},
          {"theta_1_error", fit->theta_1_error},
          {"theta_2", fit->theta_2},
          {"theta_2_error", fit->theta_2_error},
          {"a", fit->a},
          {"a_error", fit->a_error},
          {"rms", fit->rms},
          {"points", fit->points}};
}

bool is_direction(const std::string& quantity) {
  return quantity == "fabric_direction" || quantity == "stress_direction";
}

// An axial angle in (-90, 90].
double wrap_direction(double degrees) {
  double wrapped = std::fmod(degrees, 180.0);
  if (wrapped <= -90.0) wrapped += 180.0;
  if (wrapped > 90.0) wrapped -= 180.0;
  return wrapped;
}

// Directions brought within 90 degrees of the first, so that -89 and 89 average to 90.
std::vector<double> unwrap_directions(std::vector<double> values) {
  if (values.empty()) return values;
  const double reference = values.front();
  for (double& value : values) {
    while (value - reference > 90.0) value -= 180.0;
    while (value - reference <= -90.0) value += 180.0;
  }
  return values;
}

// The element-wise mean of the runs' curves at `path`; an entry no run defines is null.
json mean_curve(const std::vector<const json*>& textures, std::initializer_list<const char*> path) {
  std::vector<double> sums;
  std::vector<int> counts;
  for (const json* texture : textures) {
    const json* node = texture;
    for (const char* key : path) {
      node = node->is_object() && node->contains(key) ? &(*node)[key] : nullptr;
      if (node == nullptr) break;
    }
    if (node == nullptr || !node->is_array()) continue;
    if (node->size() > sums.size()) {
      sums.resize(node->size(), 0.0);
      counts.resize(node->size(), 0);
    }
    for (std::size_t i = 0; i < node->size(); ++i) {
      if ((*node)[i].is_number()) {
        sums[i] += (*node)[i].get<double>();
        ++counts[i];
      }
    }
  }
  json curve = json::array();
  for (std::size_t i = 0; i < sums.size(); ++i) {
    curve.push_back(counts[i] > 0 ? json(sums[i] / counts[i]) : json(nullptr));
  }
  return curve;
}

std::string csv_cell(const json& value) {
  if (value.is_null()) return "";
  std::string text = value.is_string() ? value.get<std::string>() : value.dump();
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

}  // namespace

Result<StudySpec> parse_study_spec(const json& body) {
  if (!body.is_object()) return Status::failure("", "the request body must be a JSON object");
  StudySpec spec;
  Status status;
  for (const auto& [key, value] : body.items()) {
    if (key != "name" && key != "base" && key != "vary" && key != "points") {
      status.add(key, "unknown field");
    }
  }
  if (const auto name = body.find("name"); name != body.end() && !name->is_null()) {
    // The run parameters' own check of a name: length, encoding, control characters.
    Result<RunParams> named = parse_run_params(json{{"name", *name}});
    if (named.ok()) {
      spec.name = named.value().name;
    } else {
      for (const FieldError& error : named.status().errors()) status.add("name", error.message);
    }
  }
  if (const auto base = body.find("base"); base != body.end() && !base->is_null()) {
    if (!base->is_object()) {
      status.add("base", "must be an object of run parameters");
    } else {
      if (base->contains("name")) {
        status.add("base.name", "the runs are named after the study: set the study's name");
      }
      json unnamed = *base;
      unnamed.erase("name");
      Result<RunParams> parsed = parse_run_params(unnamed);
      for (const FieldError& error : parsed.status().errors()) {
        status.add("base." + error.field, error.message);
      }
      spec.base = std::move(unnamed);
    }
  }
  std::set<std::string> axis_fields;
  if (const auto vary = body.find("vary"); vary != body.end() && !vary->is_null()) {
    if (!vary->is_object()) {
      status.add("vary", "must be an object of run parameters, each with an array of values");
    } else {
      for (const auto& [key, values] : vary->items()) {
        const std::string where = "vary." + key;
        const std::size_t errors_before = status.errors().size();
        check_run_field(key, where, status);
        if (!values.is_array() || values.empty()) {
          status.add(where, "must be a non-empty array of values");
        } else if (values.size() > kMaxStudyRuns) {
          status.add(where, "has " + std::to_string(values.size()) + " values; at most " +
                                std::to_string(kMaxStudyRuns));
        } else {
          for (std::size_t i = 0; i < values.size(); ++i) {
            for (std::size_t j = 0; j < i; ++j) {
              if (values[i] == values[j]) {
                status.add(where + "[" + std::to_string(i) + "]",
                           "repeats the value at [" + std::to_string(j) + "]");
                break;
              }
            }
          }
        }
        if (status.errors().size() == errors_before) axis_fields.insert(key);
      }
      spec.vary = *vary;
    }
  }
  std::set<std::string> point_fields;
  if (const auto points = body.find("points"); points != body.end() && !points->is_null()) {
    if (!points->is_array()) {
      status.add("points", "must be an array of objects of run parameters");
    } else if (points->size() > kMaxStudyRuns) {
      status.add("points", "has " + std::to_string(points->size()) + " points; at most " +
                               std::to_string(kMaxStudyRuns));
    } else {
      for (std::size_t i = 0; i < points->size(); ++i) {
        const json& point = (*points)[i];
        const std::string where = "points[" + std::to_string(i) + "]";
        if (!point.is_object()) {
          status.add(where, "must be an object of run parameters");
          continue;
        }
        for (const auto& [key, value] : point.items()) {
          const std::string field = std::string(where).append(1, '.').append(key);
          check_run_field(key, field, status);
          if (spec.vary.is_object() && spec.vary.contains(key)) {
            status.add(field, "is also an axis in vary: give it in one place");
          }
          if (is_run_field(key) && key != "name") point_fields.insert(key);
        }
      }
      spec.points = *points;
    }
  }
  if (spec.vary.empty() && spec.points.empty() && status.ok()) {
    status.add("vary", "give the axes to vary (vary) or the points to run (points)");
  }
  if (!status.ok()) return status;
  // The points' fields vary slowest, as the runs are expanded; the seed last of all.
  spec.axes = order_axes(point_fields);
  if (!spec.axes.empty() && spec.axes.back() == kSeed) spec.axes.pop_back();
  for (const std::string& axis : order_axes(axis_fields)) {
    if (axis != kSeed) spec.axes.push_back(axis);
  }
  if (point_fields.count(std::string(kSeed)) + axis_fields.count(std::string(kSeed)) > 0) {
    spec.axes.emplace_back(kSeed);
  }
  return spec;
}

Result<std::vector<StudyRun>> expand_study(const StudySpec& spec) {
  // The axes of vary in expansion order, the last one fastest.
  std::set<std::string> vary_fields;
  for (const auto& [key, values] : spec.vary.items()) vary_fields.insert(key);
  const std::vector<std::string> vary_axes = order_axes(vary_fields);

  const std::size_t point_count = std::max<std::size_t>(1, spec.points.size());
  // In floating point: 200 values on each of 30 axes overflow any integer, not a double.
  double total = static_cast<double>(point_count);
  std::string product = spec.points.empty() ? "" : std::to_string(point_count) + " points";
  for (const std::string& axis : vary_axes) {
    total *= static_cast<double>(spec.vary[axis].size());
    product += (product.empty() ? "" : " x ") + std::to_string(spec.vary[axis].size()) + " " + axis;
  }
  if (total > static_cast<double>(kMaxStudyRuns)) {
    const std::string count =
        total < 1e15 ? std::to_string(static_cast<long long>(total)) : "more than 10^15";
    return Status::failure(vary_axes.empty() ? "points" : "vary",
                           "the study would have " + count + " runs (" + product + "); at most " +
                               std::to_string(kMaxStudyRuns));
  }

  std::size_t combinations = 1;
  for (const std::string& axis : vary_axes) combinations *= spec.vary[axis].size();
  std::vector<StudyRun> runs;
  Status status;
  std::set<std::pair<std::string, std::string>> reported;
  auto report = [&](std::string field, std::string message) {
    if (reported.emplace(field, message).second) status.add(std::move(field), std::move(message));
  };
  for (std::size_t p = 0; p < point_count; ++p) {
    const json point = spec.points.empty() ? json::object() : spec.points[p];
    std::vector<std::size_t> digits(vary_axes.size(), 0);
    for (std::size_t c = 0; c < combinations; ++c) {
      json body = spec.base;
      for (const auto& [key, value] : point.items()) body[key] = value;
      for (std::size_t a = 0; a < vary_axes.size(); ++a) {
        body[vary_axes[a]] = spec.vary[vary_axes[a]][digits[a]];
      }
      Result<RunParams> parsed = parse_run_params(body);
      if (!parsed.ok()) {
        for (const FieldError& error : parsed.status().errors()) {
          const auto axis = std::find(vary_axes.begin(), vary_axes.end(), error.field);
          if (axis != vary_axes.end()) {
            const auto a = static_cast<std::size_t>(axis - vary_axes.begin());
            report("vary." + error.field + "[" + std::to_string(digits[a]) + "]", error.message);
          } else if (point.contains(error.field)) {
            report("points[" + std::to_string(p) + "]." + error.field, error.message);
          } else {
            // A bound across fields (theta_max above theta_start) that a varied value broke.
            std::string where;
            for (std::size_t a = 0; a < vary_axes.size(); ++a) {
              where += (where.empty() ? " (with " : ", ") + vary_axes[a] + "=" +
                       spec.vary[vary_axes[a]][digits[a]].dump();
            }
            report("base." + error.field, error.message + (where.empty() ? "" : where + ")"));
          }
        }
      } else {
        StudyRun run;
        run.params = std::move(parsed).value();
        const json normalised = to_json(run.params);
        std::string label = spec.name;
        for (const std::string& axis : spec.axes) {
          run.point[axis] = normalised[axis];
          const json& value = normalised[axis];
          label += (label.empty() ? "" : " ") + axis + "=" +
                   (value.is_string() ? value.get<std::string>() : value.dump());
        }
        run.params.name = truncate_code_points(label, kMaxNameLength);
        runs.push_back(std::move(run));
      }
      // The odometer: the last axis turns fastest.
      for (std::size_t a = vary_axes.size(); a-- > 0;) {
        if (++digits[a] < spec.vary[vary_axes[a]].size()) break;
        digits[a] = 0;
      }
    }
  }
  if (!status.ok()) return status;
  return runs;
}

json to_json(const StudySpec& spec) {
  return {{"name", spec.name}, {"base", spec.base}, {"vary", spec.vary}, {"points", spec.points}};
}

const std::vector<std::string>& summary_quantities() {
  static const std::vector<std::string> quantities = {"theta_c",
                                                      "p_xi_0",
                                                      "p_xi_005",
                                                      "a_0",
                                                      "a_all",
                                                      "fabric_direction",
                                                      "stress_direction",
                                                      "weak_fraction_c005",
                                                      "low_mobilisation",
                                                      "cluster_exponent",
                                                      "susceptibility_peak",
                                                      "theta_stop",
                                                      "hysteresis"};
  return quantities;
}

double student_t_975(int degrees) {
  // Tables of Student's t, two-sided 95 %, for 1 to 30 degrees of freedom.
  static constexpr std::array<double, 30> kTable = {
      12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
      2.2010,  2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860,
      2.0796,  2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423};
  if (degrees < 1) return std::nan("");
  if (degrees <= 30) return kTable[static_cast<std::size_t>(degrees - 1)];
  // Beyond the table, the Cornish-Fisher expansion about the normal quantile (within 1e-4).
  const double z = 1.959963984540054;
  const double v = degrees;
  const double z3 = z * z * z;
  const double z5 = z3 * z * z;
  const double z7 = z5 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * v * v * v);
}

json sample_statistics(const std::vector<double>& values) {
  const auto n = static_cast<int>(values.size());
  json stats = {{"n", n}, {"mean", nullptr}, {"sd", nullptr}, {"ci95", nullptr}};
  if (n == 0) return stats;
  double sum = 0.0;
  for (const double value : values) sum += value;
  const double mean = sum / n;
  stats["mean"] = mean;
  if (n < 2) return stats;
  double squares = 0.0;
  for (const double value : values) squares += (value - mean) * (value - mean);
  const double sd = std::sqrt(squares / (n - 1));
  const double half = student_t_975(n - 1) * sd / std::sqrt(static_cast<double>(n));
  stats["sd"] = sd;
  stats["ci95"] = {mean - half, mean + half};
  return stats;
}

json summarise_study(const std::vector<std::string>& axes,
                     const std::vector<StudyRunResult>& runs) {
  const std::vector<std::string>& quantities = summary_quantities();
  json point_axes = json::array();
  for (const std::string& axis : axes) {
    if (axis != kSeed) point_axes.push_back(axis);
  }

  // The points in the order of their first run.
  std::vector<std::string> order;
  std::map<std::string, std::vector<const StudyRunResult*>> members;
  json table = json::array();
  json xi = nullptr;
  for (const StudyRunResult& run : runs) {
    json point = run.point;
    point.erase(std::string(kSeed));
    const std::string key = point.dump();
    if (members.find(key) == members.end()) order.push_back(key);
    members[key].push_back(&run);

    json row = {{"id", run.id}, {"status", run.status}, {"point", run.point}};
    for (const std::string& quantity : quantities) {
      const auto value = quantity_of(run, quantity);
      row[quantity] = value ? json(*value) : json(nullptr);
    }
    table.push_back(std::move(row));
    if (xi.is_null() && run.texture.is_object() && run.texture.contains("xi")) {
      xi = run.texture["xi"];
    }
  }

  json points = json::array();
  for (const std::string& key : order) {
    const std::vector<const StudyRunResult*>& group = members[key];
    json entry = {{"point", json::parse(key)}, {"runs", group.size()}};
    std::vector<const StudyRunResult*> succeeded;
    std::vector<const json*> textures;
    json run_ids = json::array();
    for (const StudyRunResult* run : group) {
      if (run->texture.is_object()) {
        succeeded.push_back(run);
        textures.push_back(&run->texture);
        run_ids.push_back(run->id);
      }
    }
    entry["succeeded"] = textures.size();
    entry["run_ids"] = std::move(run_ids);
    json stats = json::object();
    for (const std::string& quantity : quantities) {
      std::vector<double> values;
      for (const StudyRunResult* run : succeeded) {
        if (const auto value = quantity_of(*run, quantity)) values.push_back(*value);
      }
      if (!is_direction(quantity)) {
        stats[quantity] = sample_statistics(values);
        continue;
      }
      json direction = sample_statistics(unwrap_directions(values));
      if (direction["mean"].is_number()) {
        const double mean = direction["mean"].get<double>();
        const double shift = wrap_direction(mean) - mean;
        direction["mean"] = mean + shift;
        if (direction["ci95"].is_array()) {
          direction["ci95"] = {direction["ci95"][0].get<double>() + shift,
                               direction["ci95"][1].get<double>() + shift};
        }
      }
      stats[quantity] = std::move(direction);
    }
    entry["stats"] = std::move(stats);
    entry["p_xi_mean"] = mean_curve(textures, {"p_xi"});
    entry["a_xi_mean"] = mean_curve(textures, {"fabric", "anisotropy"});
    points.push_back(std::move(entry));
  }

  json quantity_names = json::array();
  for (const std::string& quantity : quantities) quantity_names.push_back(quantity);
  json summary = {{"axes", std::move(point_axes)},
                  {"xi", std::move(xi)},
                  {"quantities", std::move(quantity_names)},
                  {"points", points},
                  {"runs", std::move(table)}};
  if (std::find(axes.begin(), axes.end(), "height") != axes.end()) {
    summary["depth_law"] = {{"stop", depth_law_of(points, "theta_stop")},
                            {"start", depth_law_of(points, "theta_c")}};
  }
  return summary;
}

std::string study_table_csv(const json& summary, const std::vector<std::string>& axes) {
  std::vector<std::string> header = {"id", "status"};
  header.insert(header.end(), axes.begin(), axes.end());
  const std::vector<std::string>& quantities = summary_quantities();
  header.insert(header.end(), quantities.begin(), quantities.end());
  std::string csv;
  // One line of cells, appended piece by piece (GCC 12 warns falsely on chains of +).
  auto append_line = [&csv](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i > 0) csv += ',';
      csv += cells[i];
    }
    csv += "\r\n";
  };
  std::vector<std::string> cells;
  cells.reserve(header.size());
  for (const std::string& name : header) cells.push_back(csv_cell(name));
  append_line(cells);
  for (const json& row : summary.value("runs", json::array())) {
    cells.clear();
    cells.push_back(csv_cell(row.value("id", json(nullptr))));
    cells.push_back(csv_cell(row.value("status", json(nullptr))));
    const json point = row.value("point", json::object());
    for (const std::string& axis : axes) {
      cells.push_back(csv_cell(point.contains(axis) ? point[axis] : json(nullptr)));
    }
    for (const std::string& quantity : quantities) {
      cells.push_back(csv_cell(row.value(quantity, json(nullptr))));
    }
    append_line(cells);
  }
  return csv;
}

}  // namespace nscd::api
