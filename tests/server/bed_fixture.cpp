#include "bed_fixture.hpp"

#include "nscd/api/bed_document.hpp"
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

}  // namespace nscd::testing
