// The HDF5 variant of the bed document (api/include/nscd/api/bed_document.hpp), for codes that
// exchange HDF5 rather than JSON (`granular bed --out bed.h5` writes it, `granular run --bed
// bed.h5` reads it): root attribute `width`, root datasets grain_position (N x 2),
// grain_radius (N), grain_fixed (N, uint8).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"

namespace nscd::storage {

/// Read as the JSON document, so that the one parser of api/ checks both; a dataset of the
/// wrong shape is named. Other objects in the file are ignored.
Result<nlohmann::json> read_bed_hdf5(const std::filesystem::path& path);
/// Written atomically like run files (partial_files.hpp); false if it could not be.
bool write_bed_hdf5(const std::filesystem::path& path, const BedState& bed, double width);

}  // namespace nscd::storage
