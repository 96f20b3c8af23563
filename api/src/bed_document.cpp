#include "nscd/api/bed_document.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <exception>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "json_number.hpp"
#include "nscd/api/hash.hpp"
#include "nscd/api/texture_json.hpp"
#include "number_text.hpp"

namespace nscd::api {
namespace {

using detail::format_number;
using detail::number;

using nlohmann::json;

constexpr std::array<std::string_view, 6> kKeys{"width",          "grain_position",
                                                "grain_radius",   "grain_fixed",
                                                "grain_velocity", "grain_angular_velocity"};

// Speeds a bed document may give, in sqrt(g D) and sqrt(g / D): a bed is at rest or settling;
// the bound keeps a typo from launching grains through the period.
constexpr double kMaxBedSpeed = 1e3;

/// The first bad entry of an array and how many there are: "entry 3 <what>" or
/// "entry 3 <what> (and 5 more)".
class BadEntries {
 public:
  explicit BadEntries(std::string what) : what_(std::move(what)) {}
  void add(std::size_t index) {
    if (count_++ == 0) first_ = index;
  }
  void report(Status& status, const char* field) const {
    if (count_ == 0) return;
    std::string message = "entry " + std::to_string(first_) + " " + what_;
    if (count_ > 1) message += " (and " + std::to_string(count_ - 1) + " more)";
    status.add(field, std::move(message));
  }
  bool any() const { return count_ > 0; }

 private:
  std::string what_;
  std::size_t count_ = 0;
  std::size_t first_ = 0;
};

/// The array under `key`, or nullptr after reporting why there is none.
const json* array_field(const json& document, const char* key, const char* shape, Status& status) {
  const auto it = document.find(key);
  if (it == document.end() || it->is_null()) {
    status.add(key, std::string("is required: ") + shape);
    return nullptr;
  }
  if (!it->is_array()) {
    status.add(key, std::string("must be ") + shape);
    return nullptr;
  }
  if (it->size() > kMaxBedGrains) {
    status.add(key, "has " + std::to_string(it->size()) + " entries, at most " +
                        std::to_string(kMaxBedGrains) + " are accepted");
    return nullptr;
  }
  return &*it;
}

std::optional<double> finite_number(const json& value) {
  if (!value.is_number()) return std::nullopt;
  const double number = value.get<double>();
  if (!std::isfinite(number)) return std::nullopt;
  return number;
}

Result<ImportedBed> parse(const json& document) {
  if (!document.is_object()) {
    return Status::failure(
        "", "must be a JSON object {width, grain_position, grain_radius, grain_fixed}");
  }
  Status status;
  for (const auto& [key, value] : document.items()) {
    bool known = false;
    for (const std::string_view name : kKeys) known = known || key == name;
    if (!known) status.add(key, "unknown field");
  }

  double width = 0.0;
  const auto width_it = document.find("width");
  if (width_it == document.end() || width_it->is_null()) {
    status.add("width", "is required: the periodic width of the bed, in D");
  } else if (const std::optional<double> value = finite_number(*width_it); !value) {
    status.add("width", "must be a finite number");
  } else if (!(*value >= kMinBedWidth && *value <= kMaxBedWidth)) {
    status.add("width", "must be a number in [" + format_number(kMinBedWidth) + ", " +
                            format_number(kMaxBedWidth) + "] D");
  } else {
    width = *value;
  }

  std::vector<DiskDef> disks;
  const json* positions =
      array_field(document, "grain_position", "an array of [x, y] pairs, in D", status);
  if (positions != nullptr) {
    disks.resize(positions->size());
    BadEntries shape("must be a pair [x, y] of finite numbers");
    BadEntries height("has |y| above " + format_number(kMaxBedHeight) + " D");
    for (std::size_t i = 0; i < positions->size(); ++i) {
      const json& entry = (*positions)[i];
      std::optional<double> x, y;
      if (entry.is_array() && entry.size() == 2) {
        x = finite_number(entry[0]);
        y = finite_number(entry[1]);
      }
      if (!x || !y) {
        shape.add(i);
      } else if (std::abs(*y) > kMaxBedHeight) {
        height.add(i);
      } else {
        disks[i].position = Vec2(*x, *y);
      }
    }
    shape.report(status, "grain_position");
    height.report(status, "grain_position");
  }
  // The lengths of the other arrays are compared with grain_position's only when it was read.
  const auto check_length = [&](const json& array, const char* key) {
    if (positions == nullptr || array.size() == positions->size()) return true;
    status.add(key, "has " + std::to_string(array.size()) +
                        (array.size() == 1 ? " entry" : " entries") + ", grain_position has " +
                        std::to_string(positions->size()));
    return false;
  };

  if (const json* radii = array_field(document, "grain_radius", "an array of radii, in D", status);
      radii != nullptr && check_length(*radii, "grain_radius")) {
    BadEntries bad("must be a finite number");
    for (std::size_t i = 0; i < radii->size(); ++i) {
      if (const std::optional<double> r = finite_number((*radii)[i]); r) {
        if (i < disks.size()) disks[i].radius = *r;
      } else {
        bad.add(i);
      }
    }
    bad.report(status, "grain_radius");
  }

  int free_grains = 0;
  if (const json* fixed =
          array_field(document, "grain_fixed", "an array of 0 or 1 (or booleans)", status);
      fixed != nullptr && check_length(*fixed, "grain_fixed")) {
    BadEntries bad("must be 0, 1, false or true");
    for (std::size_t i = 0; i < fixed->size(); ++i) {
      const json& entry = (*fixed)[i];
      std::optional<bool> value;
      if (entry.is_boolean()) {
        value = entry.get<bool>();
      } else if (entry.is_number()) {
        const double number = entry.get<double>();
        if (number == 0.0 || number == 1.0) value = number == 1.0;
      }
      if (!value) {
        bad.add(i);
        continue;
      }
      if (i < disks.size()) disks[i].fixed = *value;
      if (!*value) ++free_grains;
    }
    bad.report(status, "grain_fixed");
    if (!bad.any() && free_grains > kMaxBedFreeGrains) {
      status.add("grain_fixed", "the bed has " + std::to_string(free_grains) +
                                    " free grains, at most " + std::to_string(kMaxBedFreeGrains) +
                                    " are accepted (the range of grains)");
    }
  }
  // The optional velocities: absent, every grain is at rest.
  if (document.contains("grain_velocity") && !document["grain_velocity"].is_null()) {
    if (const json* velocities = array_field(document, "grain_velocity",
                                             "an array of [vx, vy] pairs, in sqrt(g D)", status);
        velocities != nullptr && check_length(*velocities, "grain_velocity")) {
      BadEntries bad("must be a pair [vx, vy] of numbers of at most " +
                     format_number(kMaxBedSpeed) + " in size");
      for (std::size_t i = 0; i < velocities->size(); ++i) {
        const json& entry = (*velocities)[i];
        std::optional<double> vx, vy;
        if (entry.is_array() && entry.size() == 2) {
          vx = finite_number(entry[0]);
          vy = finite_number(entry[1]);
        }
        if (!vx || !vy || std::abs(*vx) > kMaxBedSpeed || std::abs(*vy) > kMaxBedSpeed) {
          bad.add(i);
        } else if (i < disks.size()) {
          disks[i].velocity = Vec2(*vx, *vy);
        }
      }
      bad.report(status, "grain_velocity");
    }
  }
  if (document.contains("grain_angular_velocity") &&
      !document["grain_angular_velocity"].is_null()) {
    if (const json* spins = array_field(document, "grain_angular_velocity",
                                        "an array of angular velocities, in sqrt(g / D)", status);
        spins != nullptr && check_length(*spins, "grain_angular_velocity")) {
      BadEntries bad("must be a number of at most " + format_number(kMaxBedSpeed) + " in size");
      for (std::size_t i = 0; i < spins->size(); ++i) {
        const std::optional<double> w = finite_number((*spins)[i]);
        if (!w || std::abs(*w) > kMaxBedSpeed) {
          bad.add(i);
        } else if (i < disks.size()) {
          disks[i].angular_velocity = *w;
        }
      }
      bad.report(status, "grain_angular_velocity");
    }
  }
  if (!status.ok()) return status;

  Result<BedState> imported = import_bed(std::move(disks), width);
  if (!imported.ok()) return imported.status();
  ImportedBed bed;
  bed.width = width;
  bed.bed = std::move(imported).value();
  bed.id = bed_id(bed.bed, width);
  return bed;
}

}  // namespace

Result<ImportedBed> parse_bed_document(const json& document) {
  try {
    return parse(document);
  } catch (const std::exception& error) {  // out of memory: the API's functions never throw
    return Status::failure("", std::string("could not be read: ") + error.what());
  }
}

json bed_to_json(const BedState& bed, double width) {
  json positions = json::array();
  json radii = json::array();
  json fixed = json::array();
  json velocities = json::array();
  json spins = json::array();
  bool moving = false;
  for (const DiskDef& disk : bed.disks) {
    positions.push_back(json::array({disk.position.x(), disk.position.y()}));
    radii.push_back(disk.radius);
    fixed.push_back(disk.fixed ? 1 : 0);
    velocities.push_back(json::array({disk.velocity.x(), disk.velocity.y()}));
    spins.push_back(disk.angular_velocity);
    moving = moving || disk.velocity.x() != 0.0 || disk.velocity.y() != 0.0 ||
             disk.angular_velocity != 0.0;
  }
  // nlohmann::json keeps object keys sorted and prints doubles in their shortest round-trip
  // form: the dump is canonical.
  json document = {{"width", width},
                   {"grain_position", std::move(positions)},
                   {"grain_radius", std::move(radii)},
                   {"grain_fixed", std::move(fixed)}};
  // A bed at rest has the document (and the id) it had before velocities were part of it.
  if (moving) {
    document["grain_velocity"] = std::move(velocities);
    document["grain_angular_velocity"] = std::move(spins);
  }
  return document;
}

std::string bed_id(const BedState& bed, double width) {
  return fnv1a_hex(bed_to_json(bed, width).dump());
}

json bed_summary_json(const ImportedBed& bed, const BedFabric* fabric) {
  json summary = {{"id", bed.id},
                  {"width", bed.width},
                  {"free_grains", bed.bed.report.free_grains},
                  {"base_grains", bed.bed.report.base_grains},
                  {"height", bed.bed.report.height},
                  {"solid_fraction", bed.bed.report.solid_fraction}};
  if (fabric != nullptr) summary["fabric"] = bed_fabric_to_json(*fabric);
  return summary;
}

json bed_fabric_to_json(const BedFabric& fabric) {
  const auto contact_fabric = [](const ContactFabric& part) {
    json out = principal_to_json(part.fabric);
    out["contacts"] = part.contacts;
    return out;
  };
  const BedContacts& contacts = fabric.contacts;
  json profile = json::array();
  for (const double value : fabric.solid_fraction_profile) profile.push_back(number(value));
  return {{"friction", number(fabric.friction)},
          {"contacts", contacts.contacts},
          {"coordination", number(contacts.coordination)},
          {"rattler_fraction", number(contacts.rattler_fraction)},
          {"fabric_all", contact_fabric(contacts.all)},
          {"fabric_strong", contact_fabric(contacts.strong)},
          {"layer_thickness", number(fabric.layer_thickness)},
          {"solid_fraction_profile", std::move(profile)},
          {"sweeps", fabric.sweeps},
          {"converged", fabric.converged}};
}

}  // namespace nscd::api
