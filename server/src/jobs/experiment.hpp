// One experiment from parameters to files, shared by the command-line tool and the server's
// workers: the prepared bed (from the cache when one matches), the tilt, the texture analysis
// and the run's HDF5 file.
#pragma once

#include <filesystem>
#include <string>

#include "nscd/analysis/texture.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"

namespace nscd::jobs {

struct ExperimentPaths {
  std::filesystem::path bed_cache;  ///< folder of cached beds; empty: no cache
  std::filesystem::path run_file;   ///< where the run's HDF5 file goes
};

struct ExperimentOutcome {
  TiltResult result;
  TextureReport texture;
  std::string texture_json;
  bool bed_from_cache = false;
  double analysis_seconds = 0.0;
  double write_seconds = 0.0;
};

/// The program's version, stored in every run file.
std::string program_version();

Result<ExperimentOutcome> run_experiment(const api::RunParams& params, const ExperimentPaths& paths,
                                         const TiltObserver& observer = {});

}  // namespace nscd::jobs
