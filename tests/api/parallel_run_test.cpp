// A small tilt run on one and on two threads: the same series and the same texture document,
// byte for byte (the strips of solver/gauss_seidel.hpp make the sweep order independent of
// the thread count).
#include <gtest/gtest.h>

#include "nscd/analysis/texture.hpp"
#include "nscd/api/texture_json.hpp"
#include "nscd/experiment/tilt.hpp"

namespace nscd::api {
namespace {

TiltSettings small_run(int threads) {
  TiltSettings settings;
  settings.bed.grains = 120;
  settings.bed.width = 12.0;
  settings.bed.seed = 3;
  settings.tilt_rate = 0.05;
  settings.theta_max = 40.0;
  settings.window = 3.0;
  settings.snapshot_every = 0.2;
  settings.world.solver.strip_width = 4.0;            // 3 strips on this 12 D bed
  settings.world.solver.min_contacts_per_thread = 0;  // so small a bed is shared all the same
  settings.world.threads = threads;
  return settings;
}

struct RunDocuments {
  std::string series;
  std::string texture;
};

RunDocuments run_on(const BedState& bed, int threads) {
  const TiltSettings settings = small_run(threads);
  const TiltResult result = run_tilt(settings, bed).value();
  EXPECT_TRUE(result.avalanched);
  const TextureReport texture =
      analyse_texture(result.snapshots, result.theta_c, result.window_low, result.window_high)
          .value();
  return {series_to_json(result.series).dump(), texture_to_json(texture).dump()};
}

TEST(ParallelRun, OneAndTwoThreadsGiveTheSameDocuments) {
  const BedState bed = prepare_tilt_bed(small_run(2)).value();
  const RunDocuments one = run_on(bed, 1);
  const RunDocuments two = run_on(bed, 2);
  EXPECT_GT(one.texture.size(), 1000u);
  EXPECT_EQ(one.series, two.series);
  EXPECT_EQ(one.texture, two.texture);
}

}  // namespace
}  // namespace nscd::api
