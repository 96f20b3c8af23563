#include "storage/bed_file.hpp"

#include <cstdint>
#include <mutex>
#include <system_error>
#include <vector>

#include "storage/hdf5_io.hpp"

namespace nscd::storage {

using hdf5::Id;
using hdf5::LibraryLock;
using hdf5::read_attribute;
using hdf5::Writer;

Status write_bed_file(const std::filesystem::path& path, const BedState& bed,
                      const std::string& key) {
  return hdf5::write_atomically(path, "bed", [&](Writer& w, hid_t f) {
    w.attribute(f, "key", key);
    w.attribute(f, "free_grains", static_cast<std::int64_t>(bed.report.free_grains));
    w.attribute(f, "base_grains", static_cast<std::int64_t>(bed.report.base_grains));
    w.attribute(f, "height", bed.report.height);
    w.attribute(f, "solid_fraction", bed.report.solid_fraction);
    w.attribute(f, "settle_steps", bed.report.settle_steps);
    w.attribute(f, "final_energy", bed.report.final_energy);
    std::vector<double> state;  // x, y, r, vx, vy, w per disk
    std::vector<std::uint8_t> fixed;
    for (const DiskDef& d : bed.disks) {
      state.insert(state.end(), {d.position.x(), d.position.y(), d.radius, d.velocity.x(),
                                 d.velocity.y(), d.angular_velocity});
      fixed.push_back(d.fixed ? 1 : 0);
    }
    w.doubles(f, "disks", state, 6);
    w.dataset(f, "fixed", H5T_NATIVE_UINT8, fixed.data(), fixed.size());
  });
}

Result<BedState> read_bed_file(const std::filesystem::path& path, const std::string& key) {
  const LibraryLock library;
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return Status::failure("storage", "no cached bed");
  Result<Id> file = hdf5::open_file(path);
  if (!file.ok()) return file.status();
  const hid_t f = file.value().get();
  std::string stored_key;
  if (!hdf5::read_text(f, "key", false, stored_key) || stored_key != key) {
    return Status::failure("storage", "the cached bed was made for other parameters");
  }
  BedState bed;
  double free_grains = 0, base_grains = 0, settle_steps = 0;
  std::vector<double> state;
  std::vector<std::int64_t> fixed;
  const bool ok = read_attribute(f, "free_grains", free_grains) &&
                  read_attribute(f, "base_grains", base_grains) &&
                  read_attribute(f, "height", bed.report.height) &&
                  read_attribute(f, "solid_fraction", bed.report.solid_fraction) &&
                  read_attribute(f, "settle_steps", settle_steps) &&
                  read_attribute(f, "final_energy", bed.report.final_energy) &&
                  hdf5::read_doubles(f, "disks", state) && hdf5::read_ints(f, "fixed", fixed);
  if (!ok || state.size() != 6 * fixed.size()) {
    return Status::failure("storage", "the cached bed file is damaged");
  }
  bed.report.free_grains = static_cast<int>(free_grains);
  bed.report.base_grains = static_cast<int>(base_grains);
  bed.report.settle_steps = static_cast<std::int64_t>(settle_steps);
  bed.report.settled = true;
  for (std::size_t i = 0; i < fixed.size(); ++i) {
    DiskDef d;
    d.position = Vec2(state[6 * i], state[6 * i + 1]);
    d.radius = state[6 * i + 2];
    d.velocity = Vec2(state[6 * i + 3], state[6 * i + 4]);
    d.angular_velocity = state[6 * i + 5];
    d.fixed = fixed[i] != 0;
    bed.disks.push_back(d);
  }
  return bed;
}

}  // namespace nscd::storage
