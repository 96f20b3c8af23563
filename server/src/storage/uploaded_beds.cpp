#include "storage/uploaded_beds.hpp"

#include <fstream>
#include <sstream>
#include <system_error>

#include "storage/bed_file.hpp"
#include "storage/layout.hpp"
#include "storage/partial_files.hpp"

namespace nscd::storage {

Result<nlohmann::json> store_uploaded_bed(const std::filesystem::path& dir,
                                          const api::ImportedBed& bed) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) {
    return Status::failure("storage",
                           "cannot create the folder of uploaded beds: " + error.message());
  }
  Status status = write_bed_file(uploaded_bed_file(dir, bed.id), bed.bed, bed.id);
  if (!status.ok()) return status;
  Result<BedFabric> fabric = bed_fabric_at_rest(bed, api::RunParams{});
  nlohmann::json summary = api::bed_summary_json(bed, fabric.ok() ? &fabric.value() : nullptr);
  status = write_text_atomically(uploaded_bed_summary(dir, bed.id), summary.dump() + "\n");
  if (!status.ok()) return status;
  return summary;
}

Result<BedFabric> bed_fabric_at_rest(const api::ImportedBed& bed, const api::RunParams& params) {
  return measure_bed_fabric(bed.bed, bed.width, api::to_tilt_settings(params).world);
}

Result<std::optional<nlohmann::json>> read_uploaded_bed_summary(const std::filesystem::path& dir,
                                                                const std::string& id) {
  using Found = std::optional<nlohmann::json>;
  if (dir.empty() || id.empty() || !api::bed_id_is_valid(id)) return Found();
  const std::filesystem::path path = uploaded_bed_summary(dir, id);
  std::error_code error;
  if (!std::filesystem::exists(path, error)) {
    if (error) return Status::failure("storage", "cannot look for " + path.string());
    return Found();
  }
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  nlohmann::json summary = nlohmann::json::parse(text.str(), nullptr, false);
  if (!file || summary.is_discarded() || !summary.is_object() || !summary.contains("width") ||
      !summary["width"].is_number() || summary.value("id", std::string()) != id) {
    return Status::failure("storage", "the summary of uploaded bed " + id + " is damaged");
  }
  return Found(std::move(summary));
}

Result<api::ImportedBed> load_uploaded_bed(const std::filesystem::path& dir,
                                           const std::string& id) {
  Result<std::optional<nlohmann::json>> summary = read_uploaded_bed_summary(dir, id);
  if (!summary.ok()) return summary.status();
  if (!summary.value()) return Status::failure("bed", "no uploaded bed with id " + id);
  api::ImportedBed bed;
  bed.id = id;
  bed.width = (*summary.value())["width"].get<double>();
  Result<BedState> stored = read_bed_file(uploaded_bed_file(dir, id), id);
  if (!stored.ok()) {
    return Status::failure(
        "bed", "the uploaded bed " + id + " cannot be read: " + stored.status().to_string());
  }
  bed.bed = std::move(stored).value();
  // The files hold what was uploaded: the grains still hash to the id.
  if (api::bed_id(bed.bed, bed.width) != id) {
    return Status::failure("bed", "the files of uploaded bed " + id + " do not match its id");
  }
  return bed;
}

}  // namespace nscd::storage
