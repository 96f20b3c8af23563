#include "storage/bed_document_hdf5.hpp"

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "storage/hdf5_io.hpp"

namespace nscd::storage {
namespace {

using hdf5::Id;

// A root dataset with its dimensions. One of rank above 2 counts as absent, as no field of
// the document has one: the parser then names it as missing.
template <class T>
bool read_root_dataset(hid_t file, const char* name, hid_t memory_type, std::vector<T>& values,
                       std::vector<hsize_t>& dims) {
  return hdf5::read_values(file, name, memory_type, values, dims) && dims.size() <= 2;
}

}  // namespace

Result<nlohmann::json> read_bed_hdf5(const std::filesystem::path& path) {
  const hdf5::LibraryLock library;
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return Status::failure("", "cannot open " + path.string() + " as an HDF5 file");
  nlohmann::json document = nlohmann::json::object();
  Status status;
  if (H5Aexists(file.get(), "width") > 0) {
    double width = 0.0;
    if (hdf5::read_attribute(file.get(), "width", width)) {
      document["width"] = width;
    } else {
      status.add("width", "must be a numeric attribute of the root");
    }
  }
  std::vector<double> numbers;
  std::vector<std::int64_t> integers;
  std::vector<hsize_t> dims;
  // A root dataset of N x 2 numbers, as the document's array of pairs.
  const auto pairs = [&](const char* name) {
    if (!read_root_dataset(file.get(), name, H5T_NATIVE_DOUBLE, numbers, dims)) return;
    if (dims.size() != 2 || dims[1] != 2) {
      status.add(name, "must be an N x 2 dataset of numbers");
      return;
    }
    nlohmann::json rows = nlohmann::json::array();
    for (std::size_t i = 0; i + 1 < numbers.size(); i += 2) {
      rows.push_back({numbers[i], numbers[i + 1]});
    }
    document[name] = std::move(rows);
  };
  // A root dataset of N values of `memory_type` into `values`, as the document's array.
  const auto column = [&](const char* name, hid_t memory_type, auto& values, const char* shape) {
    if (!read_root_dataset(file.get(), name, memory_type, values, dims)) return;
    if (dims.size() != 1) {
      status.add(name, shape);
    } else {
      document[name] = values;
    }
  };
  pairs("grain_position");
  column("grain_radius", H5T_NATIVE_DOUBLE, numbers, "must be a 1-D dataset of numbers");
  column("grain_fixed", H5T_NATIVE_INT64, integers, "must be a 1-D dataset of 0 and 1");
  pairs("grain_velocity");
  column("grain_angular_velocity", H5T_NATIVE_DOUBLE, numbers, "must be a 1-D dataset of numbers");
  if (!status.ok()) return status;
  return document;
}

bool write_bed_hdf5(const std::filesystem::path& path, const BedState& bed, double width) {
  std::vector<double> positions, radii, velocities, spins;
  std::vector<std::uint8_t> fixed;
  bool moving = false;
  for (const DiskDef& disk : bed.disks) {
    positions.insert(positions.end(), {disk.position.x(), disk.position.y()});
    radii.push_back(disk.radius);
    fixed.push_back(disk.fixed ? 1 : 0);
    velocities.insert(velocities.end(), {disk.velocity.x(), disk.velocity.y()});
    spins.push_back(disk.angular_velocity);
    moving = moving || disk.velocity.x() != 0.0 || disk.velocity.y() != 0.0 ||
             disk.angular_velocity != 0.0;
  }
  const Status written = hdf5::write_atomically(path, "bed", [&](hdf5::Writer& w, hid_t file) {
    w.attribute(file, "width", width);
    w.doubles(file, "grain_position", positions, 2);
    w.doubles(file, "grain_radius", radii);
    w.dataset(file, "grain_fixed", H5T_NATIVE_UINT8, fixed.data(), fixed.size());
    // As the JSON document: a bed at rest has no velocity datasets.
    if (moving) {
      w.doubles(file, "grain_velocity", velocities, 2);
      w.doubles(file, "grain_angular_velocity", spins);
    }
  });
  return written.ok();
}

}  // namespace nscd::storage
