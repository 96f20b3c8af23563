// The beds of POST /beds (and of `granular run` with a params `bed`): each as its grains,
// <dir>/<id>.h5 (storage/bed_file.hpp), and its summary, <dir>/<id>.json, written last, so that a
// bed with a summary is complete (storage/layout.hpp gives the folder).
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "nscd/api/bed_document.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/experiment/bed_fabric.hpp"
#include "nscd/status.hpp"

namespace nscd::storage {

/// The fabric of a bed that no run has tilted yet (POST /beds, `granular bed`), at the friction
/// and with the solver of `params` (measure_bed_fabric).
Result<BedFabric> bed_fabric_at_rest(const api::ImportedBed& bed, const api::RunParams& params);

/// Stores an uploaded bed (creating the folder); its summary last, with its fabric at the
/// default run parameters (the paper's mu = 0.5). Returns the summary.
Result<nlohmann::json> store_uploaded_bed(const std::filesystem::path& dir,
                                          const api::ImportedBed& bed);

/// The summary of the uploaded bed `id`; std::nullopt when there is none (or `id` is not a
/// bed id); a failure when its files cannot be read.
Result<std::optional<nlohmann::json>> read_uploaded_bed_summary(const std::filesystem::path& dir,
                                                                const std::string& id);

/// The uploaded bed `id`, its grains checked against the id. Fails under the field "bed"
/// with "no uploaded bed with id ..." when there is none.
Result<api::ImportedBed> load_uploaded_bed(const std::filesystem::path& dir, const std::string& id);

}  // namespace nscd::storage
