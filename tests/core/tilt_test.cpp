// The tilt protocol on a small bed with a fast tilt: an avalanche at a plausible slope for
// mu = 0.5, a clearly lower one for mu = 0.1 on the same packing, and the bookkeeping around it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nscd/experiment/tilt.hpp"
#include "support/small_beds.hpp"

namespace nscd {
namespace {

using test_support::small_tilt;

const BedState& small_bed() {
  static const BedState bed = prepare_tilt_bed(small_tilt()).value();
  return bed;
}

TEST(TiltExperiment, BedIsRestingAndDense) {
  const BedReport& report = small_bed().report;
  EXPECT_TRUE(report.settled);
  EXPECT_EQ(report.free_grains, 300);
  EXPECT_GT(report.base_grains, 15);
  // 300 grains of mean area pi/4 over 20 D at about 0.82: some 14 to 16 D high.
  EXPECT_NEAR(report.height, 300 * kPi / 4 / 20 / 0.82, 1.5);
  EXPECT_GT(report.solid_fraction, 0.80);
  EXPECT_LT(report.solid_fraction, 0.86);
}

TEST(TiltExperiment, AvalancheSlopeFallsWithFriction) {
  TiltSettings rough = small_tilt();
  rough.world.friction = 0.5;
  const TiltResult at_half = run_tilt(rough, small_bed()).value();
  ASSERT_TRUE(at_half.avalanched);
  // Disks without rolling resistance at mu = 0.5: some 15 to 20 degrees (the paper: 20).
  EXPECT_GT(*at_half.theta_c, 10.0);
  EXPECT_LT(*at_half.theta_c, 30.0);

  TiltSettings slippery = small_tilt();
  slippery.world.friction = 0.1;
  const TiltResult at_tenth = run_tilt(slippery, small_bed()).value();
  ASSERT_TRUE(at_tenth.avalanched);
  EXPECT_LT(*at_tenth.theta_c, 12.0);
  EXPECT_LT(*at_tenth.theta_c, *at_half.theta_c - 3.0);
}

TEST(TiltExperiment, RecordsSeriesTheWindowsSnapshotsAndTheSurvey) {
  TiltSettings settings = small_tilt();
  settings.series_every = 5;
  const TiltResult result = run_tilt(settings, small_bed()).value();
  ASSERT_TRUE(result.avalanched);
  EXPECT_DOUBLE_EQ(result.window_high, *result.theta_c);
  EXPECT_DOUBLE_EQ(result.window_low, *result.theta_c - 3.0);
  // Series: every 5th step, theta advancing by 5 tilt steps, ending past theta_c.
  ASSERT_GT(result.series.size(), 10u);
  EXPECT_NEAR(result.series[1].theta - result.series[0].theta, 5 * 0.02, 1e-9);
  EXPECT_GT(result.series.back().theta, *result.theta_c + 0.25);
  for (const SeriesPoint& point : result.series) {
    EXPECT_GE(point.mean_eta, 0.0);
    EXPECT_LE(point.mean_eta, 1.0);
    EXPECT_GT(point.contacts, 0);
  }
  // Snapshots every 0.2 degree inside [theta_c - 3, theta_c]: 15 of them, in order.
  ASSERT_GE(result.snapshots.size(), 14u);
  ASSERT_LE(result.snapshots.size(), 16u);
  for (std::size_t k = 0; k < result.snapshots.size(); ++k) {
    const Snapshot& snapshot = result.snapshots[k];
    EXPECT_GE(snapshot.theta_degrees, result.window_low - 1e-9);
    EXPECT_LE(snapshot.theta_degrees, result.window_high + 1e-9);
    if (k > 0) {
      EXPECT_GT(snapshot.theta_degrees, result.snapshots[k - 1].theta_degrees);
    }
    EXPECT_EQ(snapshot.grains.size(), small_bed().disks.size());
    EXPECT_FALSE(snapshot.contacts.empty());
    EXPECT_DOUBLE_EQ(snapshot.friction, 0.5);
  }
  // The survey: survey_every 0.5 rounds to 3 snapshot intervals, 0.6 degree (30 tilt steps),
  // from the first one after theta_start, outside the window only, in order.
  ASSERT_GE(result.survey.size(), static_cast<std::size_t>(result.window_low / 0.6) - 1);
  EXPECT_NEAR(result.survey.front().theta_degrees, 0.6, 1e-9);
  for (std::size_t k = 0; k < result.survey.size(); ++k) {
    const double theta = result.survey[k].theta_degrees;
    EXPECT_NEAR(theta / 0.6, std::round(theta / 0.6), 1e-6) << theta;
    EXPECT_TRUE(theta < result.window_low - 1e-9 || theta > result.window_high + 1e-9) << theta;
    if (k > 0) {
      EXPECT_GT(theta, result.survey[k - 1].theta_degrees);
    }
    EXPECT_EQ(result.survey[k].grains.size(), small_bed().disks.size());
  }
  // Below the window, every grid slope is there: none was dropped with the old window ones.
  const auto below =
      std::count_if(result.survey.begin(), result.survey.end(),
                    [&](const Snapshot& s) { return s.theta_degrees < *result.theta_c; });
  EXPECT_EQ(below, static_cast<long>(std::floor((result.window_low - 1e-9) / 0.6)));
}

// The survey only keeps snapshots: the run without it is the same run.
TEST(TiltExperiment, SameSettingsGiveTheSameRunWithOrWithoutTheSurvey) {
  const TiltResult first = run_tilt(small_tilt(), small_bed()).value();
  TiltSettings without_survey = small_tilt();
  without_survey.survey_every = 0.0;
  const TiltResult second = run_tilt(without_survey, small_bed()).value();
  EXPECT_EQ(first.theta_c, second.theta_c);
  ASSERT_EQ(first.series.size(), second.series.size());
  EXPECT_EQ(first.series.back().kinetic_energy, second.series.back().kinetic_energy);
  EXPECT_FALSE(first.survey.empty());
  EXPECT_TRUE(second.survey.empty());
  ASSERT_EQ(first.snapshots.size(), second.snapshots.size());
  for (std::size_t k = 0; k < first.snapshots.size(); ++k) {
    EXPECT_EQ(first.snapshots[k].step, second.snapshots[k].step);
    ASSERT_EQ(first.snapshots[k].contacts.size(), second.snapshots[k].contacts.size());
    EXPECT_EQ(first.snapshots[k].contacts.back().normal_force,
              second.snapshots[k].contacts.back().normal_force);
  }
}

// Episodes of motion at a loose tolerance: with a low onset energy the bed has episodes that
// die before the avalanche's. Each is rerun at the tolerance, so theta_c, the precursors and
// the window's snapshots are exactly those of the run at the tolerance throughout, as long as
// the loose solve lets every dying episode die; only the avalanche past theta_c, solved
// loosely, differs, and costs fewer sweeps.
TEST(TiltExperiment, LooseEpisodesLeaveEverythingBeforeThetaCExact) {
  TiltSettings exact = small_tilt();
  // So low that episodes die before the avalanche's (two on this bed). At 1e-6 the loose solve
  // turned one of them into the avalanche (theta_c 8.96 instead of 12.60): the hazard that
  // docs/performance.md measures, and the reason the onset energy is far above a solve's noise.
  exact.onset.energy = 1e-5;
  exact.episode_tolerance = exact.world.solver.tolerance;  // off
  TiltSettings loose = exact;
  loose.episode_tolerance = 1e-3;
  const TiltResult reference = run_tilt(exact, small_bed()).value();
  const TiltResult fast = run_tilt(loose, small_bed()).value();
  ASSERT_TRUE(reference.avalanched);
  ASSERT_FALSE(reference.precursors.empty());
  EXPECT_EQ(reference.episodes_rerun, 0);
  EXPECT_EQ(fast.episodes_rerun, static_cast<int>(reference.precursors.size()));

  ASSERT_TRUE(fast.avalanched);
  EXPECT_EQ(fast.theta_c, reference.theta_c);
  EXPECT_EQ(fast.onset_step, reference.onset_step);
  ASSERT_EQ(fast.precursors.size(), reference.precursors.size());
  for (std::size_t k = 0; k < fast.precursors.size(); ++k) {
    EXPECT_EQ(fast.precursors[k].theta_start, reference.precursors[k].theta_start);
    EXPECT_EQ(fast.precursors[k].peak_energy, reference.precursors[k].peak_energy);
  }
  ASSERT_EQ(fast.snapshots.size(), reference.snapshots.size());
  for (std::size_t k = 0; k < fast.snapshots.size(); ++k) {
    const Snapshot& a = fast.snapshots[k];
    const Snapshot& b = reference.snapshots[k];
    EXPECT_EQ(a.theta_degrees, b.theta_degrees);
    ASSERT_EQ(a.contacts.size(), b.contacts.size());
    for (std::size_t c = 0; c < a.contacts.size(); ++c) {
      EXPECT_EQ(a.contacts[c].normal_force, b.contacts[c].normal_force);
      EXPECT_EQ(a.contacts[c].tangential_force, b.contacts[c].tangential_force);
    }
  }
  // The series is the same step for step up to theta_c, and the loose part is cheaper.
  const auto sweeps_after = [](const TiltResult& result) {
    std::int64_t sweeps = 0;
    for (const SeriesPoint& point : result.series) {
      if (point.step > result.onset_step) sweeps += point.sweeps;
    }
    return sweeps;
  };
  for (std::size_t k = 0; k < reference.series.size(); ++k) {
    if (reference.series[k].step > reference.onset_step) break;
    ASSERT_LT(k, fast.series.size());
    EXPECT_EQ(fast.series[k].kinetic_energy, reference.series[k].kinetic_energy) << k;
  }
  EXPECT_LT(sweeps_after(fast), sweeps_after(reference));
}

// The snapshots' steps at their own tolerance: each step that keeps a snapshot (one every
// snapshot_every) is solved at snapshot_tolerance, and the steps between go back to the
// tolerance.
TEST(TiltExperiment, SnapshotStepsAreSolvedAtTheSnapshotTolerance) {
  TiltSettings plain = small_tilt();
  plain.world.solver.tolerance = 1e-3;
  plain.episode_tolerance = 1e-3;   // off: one tolerance before and after theta_c
  plain.snapshot_tolerance = 1e-3;  // off
  TiltSettings tight = plain;
  tight.snapshot_tolerance = 1e-6;
  const TiltResult reference = run_tilt(plain, small_bed()).value();
  const TiltResult result = run_tilt(tight, small_bed()).value();
  ASSERT_TRUE(result.avalanched);
  const std::int64_t snapshot_interval = std::llround(tight.snapshot_every / tight.tilt_rate);

  int snapshot_steps = 0;
  int other_steps = 0;
  int others_at_the_snapshot_tolerance = 0;
  for (const SeriesPoint& point : result.series) {
    if (point.step % snapshot_interval == 0) {
      ++snapshot_steps;
      if (point.converged) {
        EXPECT_LE(point.residual, 1e-6) << point.step;
      }
    } else {
      ++other_steps;
      if (point.residual <= 1e-6) ++others_at_the_snapshot_tolerance;
    }
  }
  ASSERT_GT(snapshot_steps, 20);
  EXPECT_LT(others_at_the_snapshot_tolerance, other_steps / 10);
  int loose_snapshot_steps = 0;
  for (const SeriesPoint& point : reference.series) {
    if (point.step % snapshot_interval == 0 && point.residual > 1e-6) ++loose_snapshot_steps;
  }
  EXPECT_GT(loose_snapshot_steps, snapshot_steps / 2);

  // The same run up to the first snapshot's step; from there the snapshots' forces differ.
  for (std::size_t k = 0; k + 1 < static_cast<std::size_t>(snapshot_interval); ++k) {
    EXPECT_EQ(result.series[k].kinetic_energy, reference.series[k].kinetic_energy) << k;
  }
  ASSERT_FALSE(result.snapshots.empty());
  ASSERT_FALSE(reference.snapshots.empty());
  EXPECT_NE(result.snapshots.front().contacts.front().normal_force,
            reference.snapshots.front().contacts.front().normal_force);
}

TEST(TiltExperiment, NoAvalancheBeforeThetaMaxIsReported) {
  TiltSettings settings = small_tilt();
  settings.theta_max = 4.0;
  const TiltResult result = run_tilt(settings, small_bed()).value();
  EXPECT_FALSE(result.avalanched);
  EXPECT_FALSE(result.theta_c.has_value());
  EXPECT_NEAR(result.window_high, 4.0, 1e-9);
  EXPECT_NEAR(result.series.back().theta, 4.0, 1e-9);
  EXPECT_FALSE(result.snapshots.empty());
}

TEST(TiltExperiment, StopRequestEndsTheRun) {
  int polls = 0;
  TiltObserver observer;
  observer.should_stop = [&polls] { return ++polls > 100; };
  const Result<TiltResult> result = run_tilt(small_tilt(), small_bed(), observer);
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.status().errors().front().message, "cancelled");
}

TEST(TiltExperiment, StopRequestEndsTheRain) {
  int polls = 0;
  TiltObserver observer;
  observer.should_stop = [&polls] { return ++polls > 10; };
  const Result<BedState> bed = prepare_tilt_bed(small_tilt(), observer);
  ASSERT_FALSE(bed.ok());
  EXPECT_EQ(bed.status().errors().front().message, "cancelled");
  EXPECT_EQ(polls, 11);
}

TEST(TiltExperiment, ProgressIsReportedByPhase) {
  TiltObserver observer;
  observer.progress_every = 50;
  std::vector<TiltProgress> seen;
  observer.on_progress = [&seen](const TiltProgress& p) { seen.push_back(p); };
  ASSERT_TRUE(run_tilt(small_tilt(), small_bed(), observer).ok());
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back().phase, TiltPhase::done);
  EXPECT_DOUBLE_EQ(seen.back().fraction, 1.0);
  double last_fraction = 0.0;
  for (const TiltProgress& p : seen) {
    EXPECT_GE(p.fraction, last_fraction - 1e-12);
    last_fraction = p.fraction;
  }
}

TEST(TiltExperiment, BadSettingsNameTheirField) {
  TiltSettings settings = small_tilt();
  settings.tilt_rate = 0.0;
  settings.theta_max = -1.0;
  settings.snapshot_every = 100.0;
  settings.survey_every = -0.5;
  const Status status = validate(settings);
  std::vector<std::string> fields;
  for (const FieldError& error : status.errors()) fields.push_back(error.field);
  EXPECT_NE(std::find(fields.begin(), fields.end(), "tilt_rate"), fields.end());
  EXPECT_NE(std::find(fields.begin(), fields.end(), "theta_max"), fields.end());
  EXPECT_NE(std::find(fields.begin(), fields.end(), "snapshot_every"), fields.end());
  EXPECT_NE(std::find(fields.begin(), fields.end(), "survey_every"), fields.end());
  EXPECT_FALSE(run_tilt(settings, small_bed()).ok());
}

// The errors of the nested settings carry the path of their member in TiltSettings, as the
// onset's always did.
TEST(TiltExperiment, NestedSettingsNameTheirDottedPath) {
  TiltSettings settings = small_tilt();
  settings.bed.grains = 0;
  settings.world.solver.tolerance = 0.0;
  settings.world.theta = 0.2;
  settings.onset.energy = 0.0;
  const Status status = validate(settings);
  std::vector<std::string> fields;
  for (const FieldError& error : status.errors()) fields.push_back(error.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"bed.grains", "world.theta", "world.solver.tolerance",
                                              "onset.energy"}));
  // The messages are those of the nested validate().
  EXPECT_EQ(status.errors()[0].message, validate(settings.bed).errors()[0].message);
}

DiskDef disk_at(double x, double y, double radius, bool fixed = false) {
  DiskDef disk;
  disk.position = Vec2(x, y);
  disk.radius = radius;
  disk.fixed = fixed;
  return disk;
}

std::string import_error(std::vector<DiskDef> disks, double width) {
  const Result<BedState> imported = import_bed(std::move(disks), width);
  return imported.ok() ? "" : imported.status().to_string();
}

// The bed's height: columns of 2 D, the free grains' tops, each at least the base's y = 0, over
// the columns a free grain reached (the texture's surface fills the others instead).
TEST(BedSurface, FreeGrainsAboveTheBaseInTheColumnsTheyReach) {
  WorldSettings settings;
  settings.periodic_width = 8.0;
  World world = World::create(settings).value();
  for (const double x : {1.0, 3.0, 5.0, 7.0})
    ASSERT_TRUE(world.add_disk(disk_at(x, 0.0, 0.5, true)).ok());
  EXPECT_EQ(surface_height(world), 0.0);                      // no free grain: no surface
  ASSERT_TRUE(world.add_disk(disk_at(1.0, 1.0, 0.5)).ok());   // column 0: 1.5
  ASSERT_TRUE(world.add_disk(disk_at(1.5, 0.5, 0.25)).ok());  // column 0, lower
  ASSERT_TRUE(world.add_disk(disk_at(3.0, 2.0, 0.5)).ok());   // column 1: 2.5
  ASSERT_TRUE(world.add_disk(disk_at(7.0, -3.0, 0.5)).ok());  // column 3: below the base, 0
  EXPECT_EQ(surface_height(world), (1.5 + 2.5 + 0.0) / 3);    // column 2 has none
}

TEST(ImportBed, OverlapsAreFoundAcrossThePeriodAndInNarrowBeds) {
  // 0.1 and 3.9 in a period of 4: 0.2 apart through the boundary, overlapping by 0.8.
  EXPECT_EQ(import_error({disk_at(0.1, 1.0, 0.5), disk_at(3.9, 1.0, 0.5)}, 4.0)
                .rfind("grains: grains 0 and 1 overlap by 0.8 D", 0),
            0u);
  // Two cells across a period of 4 (radius 0.9): neighbours in the other column are seen.
  EXPECT_NE(
      import_error({disk_at(0.5, 1.0, 0.9), disk_at(2.2, 1.0, 0.9)}, 4.0).find("overlap by 0.1"),
      std::string::npos);
  // Touching (or overlapping by less than 0.01 D) is a resting packing.
  EXPECT_EQ(import_error({disk_at(0.5, 0.0, 0.5, true), disk_at(0.5, 0.995, 0.5)}, 4.0), "");
}

TEST(ImportBed, AGoodBedIsMeasuredAndABadOneNamed) {
  const Result<BedState> bed =
      import_bed({disk_at(0.5, 0.0, 0.5, true), disk_at(1.5, 0.0, 0.5, true),
                  disk_at(0.5, 1.0, 0.5), disk_at(1.5, 1.0, 0.5)},
                 4.0);
  ASSERT_TRUE(bed.ok()) << bed.status().to_string();
  EXPECT_EQ(bed.value().report.free_grains, 2);
  EXPECT_EQ(bed.value().report.base_grains, 2);
  EXPECT_TRUE(bed.value().report.settled);
  EXPECT_GT(bed.value().report.height, 1.0);

  EXPECT_NE(import_error({disk_at(4.0, 1.0, 0.5)}, 4.0).find("outside the period"),
            std::string::npos);
  EXPECT_NE(import_error({disk_at(1.0, 1.0, 0.5, true)}, 4.0).find("no free grain"),
            std::string::npos);
  EXPECT_NE(import_error({disk_at(1.0, 1.0, 5e-3)}, 4.0).find("radius outside"), std::string::npos);
  EXPECT_NE(import_error({}, 4.0).find("no grain"), std::string::npos);
}

}  // namespace
}  // namespace nscd
