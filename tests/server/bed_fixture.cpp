#include "bed_fixture.hpp"

#include <nlohmann/json.hpp>

#include "nscd/api/bed_document.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/experiment/tilt.hpp"

namespace nscd::testing {

std::string rained_bed_document(int grains, double width, std::uint64_t seed) {
  TiltSettings settings;
  settings.bed.grains = grains;
  settings.bed.width = width;
  settings.bed.seed = seed;
  const Result<BedState> rained = prepare_tilt_bed(settings);
  if (!rained.ok()) return {};
  return api::bed_to_json(rained.value(), width).dump();
}

std::string bed_document_of_run(const std::string& params_json) {
  const Result<api::RunParams> params =
      api::parse_run_params(nlohmann::json::parse(params_json, nullptr, false));
  if (!params.ok()) return {};
  const Result<BedState> rained = prepare_tilt_bed(api::to_tilt_settings(params.value()));
  if (!rained.ok()) return {};
  return api::bed_to_json(rained.value(), params.value().width).dump();
}

}  // namespace nscd::testing
