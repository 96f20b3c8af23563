// The HDF5 file of a prepared bed: the cache of rained beds (runs differing only in the tilt or
// the friction skip the rain) and the beds uploaded with POST /beds, stored the same way under
// their id (jobs/experiment.hpp says where).
//   /          attributes key (what the bed was made for), free_grains, base_grains, height,
//              solid_fraction, settle_steps, final_energy
//   /disks     N x 6 doubles: x, y, r, vx, vy, angular velocity
//   /fixed     N uint8
// Not a format for other programs: the bed document's HDF5 variant (bed_document_hdf5.hpp) is.
#pragma once

#include <filesystem>
#include <string>

#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"

namespace nscd::storage {

/// Written atomically like run files (partial_files.hpp).
Status write_bed_file(const std::filesystem::path& path, const BedState& bed,
                      const std::string& key);
/// Fails when the file is missing, unreadable or was written for another key.
Result<BedState> read_bed_file(const std::filesystem::path& path, const std::string& key);

}  // namespace nscd::storage
