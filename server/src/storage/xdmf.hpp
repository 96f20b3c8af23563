// The XDMF description of a run file, for ParaView (docs/paraview.md): XML that names the HDF5
// datasets of every snapshot so that ParaView's XDMF readers open the run as a time series,
// the slope theta in degrees as its time. It holds no data of its own.
#pragma once

#include <filesystem>
#include <string>

#include "nscd/status.hpp"
#include "storage/layout.hpp"

namespace nscd::storage {

/// The XDMF 3 document of `run_file`: two temporal collections over its snapshots, the
/// survey's and the window's merged in increasing step. "grains": one point per grain with
/// its radius, velocity, angular velocity and fixed flag. "contacts": one line per contact
/// between the two grains' centres, with force (f_N, f_T), eta, F / F_h and whether it crosses the
/// periodic seam (such a line spans the bed; threshold it away). The datasets are named as
/// `data_file` (relative to the XDMF file: the HDF5 file's name beside it). Datasets a file
/// lacks (files written before they were stored) are left out.
Result<std::string> describe_run_file(const std::filesystem::path& run_file,
                                      const std::string& data_file);

/// Writes describe_run_file(run_file, its file name) to xdmf_path(run_file), atomically.
Status write_xdmf_file(const std::filesystem::path& run_file);

}  // namespace nscd::storage
