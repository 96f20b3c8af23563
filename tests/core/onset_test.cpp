// The onset criterion and the rest criterion are stated in physical time: fed the same
// physical history at two time steps, they give the same slopes; and a small bed settles and
// avalanches alike at two time steps when the tilt rate in physical time is the same.
#include <gtest/gtest.h>

#include <cmath>

#include "nscd/experiment/onset.hpp"
#include "nscd/experiment/tilt.hpp"

namespace nscd {
namespace {

// A history in physical time t (sqrt(D/g)), tilted 1 degree per sqrt(D/g): a resting floor, a
// precursor burst at t = 5 that passes the flow level for 0.4 (shorter than the persistence),
// a slow creep episode at t = 9 that stays under the flow level, then from t = 14 a flow
// that grows without end.
double energy_at(double t) {
  const double floor = 1e-9;
  if (t >= 5.0 && t < 6.0) return 2e-2 * std::exp(-std::pow((t - 5.5) / 0.25, 2.0)) + floor;
  if (t >= 9.0 && t < 11.0) return 4e-3;
  if (t >= 14.0) return std::min(1.0, 2e-3 * std::exp(2.0 * (t - 14.0)));
  return floor;
}

struct Detected {
  double theta_c;
  std::vector<Precursor> precursors;
};

Detected detect(double time_step) {
  OnsetSettings settings;  // 1e-3, 1e-2, persistence 1
  OnsetDetector detector(settings, time_step);
  std::int64_t step = 0;
  for (double t = time_step; t < 30.0 && !detector.finished(step); t += time_step) {
    ++step;
    detector.observe(/*theta=*/t, step, energy_at(t));
  }
  EXPECT_TRUE(detector.confirmed()) << "h = " << time_step;
  return {detector.theta_c(), detector.precursors()};
}

TEST(Onset, SamePhysicalHistoryGivesTheSameSlopesAtEveryTimeStep) {
  const Detected coarse = detect(0.02);
  const Detected fine = detect(0.0031);
  // The flow starts above 1e-3 at t = 14 (2e-3 at 14); one step of slack.
  EXPECT_NEAR(coarse.theta_c, 14.0, 0.02 + 1e-9);
  EXPECT_NEAR(fine.theta_c, 14.0, 0.0031 + 1e-9);
  // Two precursors at both steps: the short burst past the flow level, and the creep.
  ASSERT_EQ(coarse.precursors.size(), 2u);
  ASSERT_EQ(fine.precursors.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_NEAR(coarse.precursors[k].theta_start, fine.precursors[k].theta_start, 0.03);
    EXPECT_NEAR(coarse.precursors[k].theta_end, fine.precursors[k].theta_end, 0.03);
  }
  EXPECT_NEAR(fine.precursors[0].theta_peak, 5.5, 0.01);
  EXPECT_NEAR(fine.precursors[0].peak_energy, 2e-2, 1e-4);
  EXPECT_NEAR(fine.precursors[1].theta_start, 9.0, 0.01);
  EXPECT_NEAR(fine.precursors[1].theta_end, 11.0, 0.01);
}

TEST(Onset, ABurstLongerThanThePersistenceIsTheAvalanche) {
  OnsetSettings settings;
  settings.persistence_time = 0.2;  // now the burst at t = 5 holds the flow level long enough
  OnsetDetector detector(settings, 0.01);
  std::int64_t step = 0;
  for (double t = 0.01; t < 30.0 && !detector.confirmed(); t += 0.01) {
    detector.observe(t, ++step, energy_at(t));
  }
  ASSERT_TRUE(detector.confirmed());
  EXPECT_LT(detector.theta_c(), 5.5);
  EXPECT_GT(detector.theta_c(), 5.0);
  EXPECT_TRUE(detector.precursors().empty());
}

// A small bed, rained at h and at h / 2, then one packing tilted at both steps with the same
// tilt per unit of physical time (1 degree per sqrt(D/g)): the rest criterion and the onset
// criterion count in physical time, so the rains settle alike and the tilts avalanche alike.
TiltSettings small_tilt(double time_step) {
  TiltSettings settings;
  settings.bed.grains = 300;
  settings.bed.width = 20.0;
  settings.bed.seed = 4;
  settings.world.time_step = time_step;
  settings.world.solver.check_every = 50;  // converged at the coarser step too
  // The rain at the tilt's tolerance: at the loose default (1e-3) the spurious energy of the
  // last settling steps hovers about settle_energy, and the end of the rain no longer scales
  // with h (a ratio of 1.44 between these two steps).
  settings.preparation_tolerance = settings.world.solver.tolerance;
  settings.tilt_rate = 1.0 * time_step;
  settings.theta_max = 40.0;
  settings.snapshot_every = 0.5;
  return settings;
}

TEST(Onset, SettlingAndOnsetAgreeAtTwoTimeSteps) {
  const TiltSettings coarse = small_tilt(0.01);
  const TiltSettings fine = small_tilt(0.005);
  const BedState coarse_bed = prepare_tilt_bed(coarse).value();
  const BedState fine_bed = prepare_tilt_bed(fine).value();
  ASSERT_TRUE(coarse_bed.report.settled);
  ASSERT_TRUE(fine_bed.report.settled);
  EXPECT_NEAR(coarse_bed.report.solid_fraction, fine_bed.report.solid_fraction, 0.01);
  EXPECT_NEAR(coarse_bed.report.height, fine_bed.report.height, 0.3);
  // The rain comes to rest after a similar physical time (steps differ by the factor 2).
  const double coarse_time = static_cast<double>(coarse_bed.report.settle_steps) * 0.01;
  const double fine_time = static_cast<double>(fine_bed.report.settle_steps) * 0.005;
  EXPECT_NEAR(fine_time / coarse_time, 1.0, 0.35) << coarse_time << " against " << fine_time;

  // The same packing tilted at both steps: what differs is the time step alone.
  const TiltResult coarse_run = run_tilt(coarse, fine_bed).value();
  const TiltResult fine_run = run_tilt(fine, fine_bed).value();
  ASSERT_TRUE(coarse_run.avalanched);
  ASSERT_TRUE(fine_run.avalanched);
  // Compared where the bed first moves: in a bed of 300 grains the first flow may stall and
  // start again, and whether it does is as chaotic as the seed (at h = 0.01 one flowed from
  // 14.88 to 18.79 degrees below the flow level, then avalanched at 19.2; at h = 0.005 the
  // avalanche began at 15.09).
  auto first_motion = [](const TiltResult& run) {
    return run.precursors.empty() ? *run.theta_c : run.precursors.front().theta_start;
  };
  EXPECT_NEAR(first_motion(coarse_run), first_motion(fine_run), 3.0);
  for (const TiltResult* run : {&coarse_run, &fine_run}) {
    EXPECT_GT(*run->theta_c, 10.0);
    EXPECT_LT(*run->theta_c, 30.0);
  }
}

}  // namespace
}  // namespace nscd
