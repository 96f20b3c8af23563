// The avalanche to its arrest: the per-avalanche bookkeeping on a motion worked out by hand,
// and the tilt's cycles on the small bed (each avalanche stops below the slope it started at,
// the bed ends at rest, a run resumed from a checkpoint anywhere in the cycles has the bits of
// the run that was not interrupted).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "nscd/experiment/avalanche.hpp"
#include "nscd/experiment/tilt.hpp"
#include "support/small_beds.hpp"

namespace nscd {
namespace {

// Two grains of mass 1 and 4 in a period of 10 D: the first slides along x and crosses the
// period, the second sinks by 0.5 D; then both stop.
TEST(AvalancheTrack, ByHand) {
  std::vector<GrainSample> grains = {{{9.5, 3.2}, {0.0, 0.0}, 1.0}, {{2.0, 1.5}, {0.0, 0.0}, 4.0}};
  AvalancheTrack track = begin_avalanche(10, 20.0, grains, 4.0);
  AvalancheStep step;
  step.time_step = 0.5;
  step.width = 10.0;
  step.episode_energy = 0.1;
  step.persistence_time = 0.5;  // one step
  step.settle_energy = 1e-3;
  step.gravity = Vec2(0.6, -0.8);
  // Step 11: grain 0 moves by +1.0 in x across the period (9.5 -> 0.5) at v_x 2; grain 1 falls
  // 0.5 at v_y -1. Work: (1 * 0.6 * 1.0 + 4 * 0.8 * 0.5) / 2 = 1.1.
  grains[0] = {{0.5, 3.2}, {2.0, 0.0}, 1.0};
  grains[1] = {{2.0, 1.0}, {0.0, -1.0}, 4.0};
  step.step = 11;
  step.theta = 20.0;
  step.energy = 0.5;
  observe(track, step, grains);
  EXPECT_NEAR(track.work, 1.1, 1e-12);
  EXPECT_EQ(track.peak_step, 11);
  ASSERT_EQ(track.peak_profile.vx.size(), 4u);      // slabs 0 to 3
  EXPECT_DOUBLE_EQ(track.peak_profile.vx[1], 0.0);  // grain 1, v_x 0
  EXPECT_DOUBLE_EQ(track.peak_profile.vx[3], 2.0);  // grain 0
  EXPECT_TRUE(track.profiles.empty());              // 0.5 sqrt(D/g): before the first at 1

  // Step 12 (1 sqrt(D/g) after the start): grain 0 moves on by 0.6 in x, less energy; the
  // first profile. Work += 1 * 0.6 * 0.6 / 2 = 0.18.
  grains[0] = {{1.1, 3.2}, {1.2, 0.0}, 1.0};
  grains[1].velocity = {0.0, 0.0};
  step.step = 12;
  step.theta = 19.5;
  step.energy = 0.2;
  observe(track, step, grains);
  EXPECT_NEAR(track.work, 1.28, 1e-12);
  EXPECT_EQ(track.peak_step, 11);
  ASSERT_EQ(track.profiles.size(), 1u);
  EXPECT_DOUBLE_EQ(track.profiles[0].time, 1.0);
  EXPECT_DOUBLE_EQ(track.profiles[0].vx[3], 1.2);

  // Steps 13 and 14 at rest: the motion ends at 13 (slope 19.0), and has stopped once it stayed
  // below the level for the persistence time, at 14 (which still takes the profile at 2).
  // Step 15 is an aftershock, 16 at rest again.
  grains[0].velocity = {0.0, 0.0};
  for (const auto& [index, theta, energy] :
       {std::tuple{13, 19.0, 1e-4}, std::tuple{14, 18.5, 1e-4}, std::tuple{15, 18.2, 0.2},
        std::tuple{16, 18.0, 1e-4}}) {
    step.step = index;
    step.theta = theta;
    step.energy = energy;
    observe(track, step, grains);
    if (index == 14) {
      EXPECT_TRUE(track.stopped);
    }
  }
  EXPECT_EQ(track.calm_steps, 1);
  EXPECT_EQ(track.aftershocks, 1);
  EXPECT_EQ(track.profiles.size(), 2u);  // at 1 and 2 sqrt(D/g)

  const Avalanche avalanche = finish_avalanche(track, step, 3.5, true);
  EXPECT_DOUBLE_EQ(avalanche.theta_start, 20.0);
  EXPECT_DOUBLE_EQ(avalanche.theta_stop, 19.0);
  EXPECT_DOUBLE_EQ(avalanche.rest_theta, 18.0);
  EXPECT_EQ(avalanche.aftershocks, 1);
  EXPECT_EQ(avalanche.stop_step, 13);
  EXPECT_DOUBLE_EQ(avalanche.duration, 1.5);
  EXPECT_DOUBLE_EQ(avalanche.peak_energy, 0.5);
  EXPECT_DOUBLE_EQ(avalanche.peak_time, 0.5);
  EXPECT_NEAR(avalanche.energy_released, 1.28, 1e-12);
  // Grain 0 moved 1.6 D (across the period), grain 1 0.5 D.
  EXPECT_EQ(avalanche.mobilised, 1);
  // At the peak only slab 3 moves: from the surface at 4 D down to its bottom at 3 D.
  EXPECT_DOUBLE_EQ(avalanche.flowing_depth, 1.0);
  EXPECT_DOUBLE_EQ(avalanche.height_before, 4.0);
  EXPECT_DOUBLE_EQ(avalanche.height_after, 3.5);
}

TEST(AvalancheTrack, FlowingDepthFromTheProfile) {
  // Fastest 2.0; 10 % of it is 0.2: slab 1 (0.3) is the lowest that moves.
  const std::vector<double> vx = {0.0, 0.3, 1.0, 2.0};
  EXPECT_DOUBLE_EQ(flowing_depth(vx, 4.2), 3.2);
  EXPECT_DOUBLE_EQ(flowing_depth(vx, 4.2, 0.5), 2.2);
  EXPECT_DOUBLE_EQ(flowing_depth(std::vector<double>{0.0, 0.0}, 2.0), 0.0);
}

// The small bed (tests/support) from 14 degrees at 0.25 degree per unit time, near the paper's
// 0.32 (at its 1 degree per unit time the tilt back outruns the decay of the flow, and the bed
// comes to rest only at 0 degree), two avalanches to their arrest.
TiltSettings cycling_tilt() {
  TiltSettings settings = test_support::small_tilt();
  settings.theta_start = 14.0;
  settings.tilt_rate = 0.005;
  settings.cycles = 2;
  settings.hold_time = 2.0;
  return settings;
}

const BedState& cycling_bed() {
  static const BedState bed = prepare_tilt_bed(cycling_tilt()).value();
  return bed;
}

// The run, and a checkpoint every 61 steps of it (the hold lasts 100).
struct CyclingRun {
  TiltResult result;
  std::vector<TiltCheckpoint> checkpoints;
};

const CyclingRun& cycling_run() {
  static const CyclingRun run = [] {
    CyclingRun made;
    int polls = 0;
    TiltObserver observer;
    observer.checkpoint_due = [&] { return ++polls % 61 == 0; };
    observer.on_checkpoint = [&](TiltCheckpoint&& c) { made.checkpoints.push_back(std::move(c)); };
    made.result = run_tilt(cycling_tilt(), cycling_bed(), observer).value();
    return made;
  }();
  return run;
}

TEST(AvalancheCycle, EachAvalancheStopsBelowItsStartAndTheBedEndsAtRest) {
  const TiltSettings settings = cycling_tilt();
  const TiltResult& result = cycling_run().result;
  ASSERT_TRUE(result.avalanched);
  EXPECT_EQ(result.end, TiltEnd::cycles);
  ASSERT_EQ(result.avalanches.size(), 2u);
  EXPECT_DOUBLE_EQ(result.avalanches[0].theta_start, *result.theta_c);
  for (const Avalanche& avalanche : result.avalanches) {
    EXPECT_TRUE(avalanche.arrested);
    EXPECT_LT(avalanche.theta_stop, avalanche.theta_start - 1.0);
    EXPECT_GT(avalanche.theta_stop, 0.0);
    EXPECT_LE(avalanche.rest_theta, avalanche.theta_stop);
    EXPECT_GT(avalanche.duration, settings.hold_time);
    EXPECT_GT(avalanche.peak_energy, settings.onset.flow_energy);
    EXPECT_GT(avalanche.energy_released, 0.0);
    EXPECT_GT(avalanche.mobilised, 0);
    EXPECT_GT(avalanche.flowing_depth, 0.0);
    EXPECT_FALSE(avalanche.profiles.empty());
  }
  // The second rise starts from where the first came to rest.
  EXPECT_GT(result.avalanches[1].start_step, result.avalanches[0].stop_step);
  EXPECT_GT(result.avalanches[1].theta_start, result.avalanches[0].rest_theta);
  // The series goes on to the end: up, back, up and back, and ends at rest.
  const SeriesPoint& last = result.series.back();
  EXPECT_EQ(last.step, result.tilt_steps);
  EXPECT_LT(last.kinetic_energy, settings.bed.settle_energy);
  EXPECT_NEAR(last.theta, result.avalanches[1].rest_theta, 1e-12);
  // The window's snapshots are those below theta_c, as without cycles.
  TiltSettings single = settings;
  single.cycles = 0;
  const TiltResult without = run_tilt(single, cycling_bed()).value();
  EXPECT_EQ(without.end, TiltEnd::onset);
  EXPECT_EQ(without.theta_c, result.theta_c);
  ASSERT_EQ(without.snapshots.size(), result.snapshots.size());
  for (std::size_t k = 0; k < result.snapshots.size(); ++k) {
    EXPECT_EQ(without.snapshots[k].step, result.snapshots[k].step);
  }
}

TEST(AvalancheCycle, AFlowThatDoesNotStopEndsTheRunAtItsLimit) {
  TiltSettings settings = cycling_tilt();
  settings.hold_time = 50.0;
  settings.arrest_time_max = 20.0;
  const TiltResult result = run_tilt(settings, cycling_bed()).value();
  EXPECT_EQ(result.end, TiltEnd::arrest_time_max);
  ASSERT_EQ(result.avalanches.size(), 1u);
  EXPECT_FALSE(result.avalanches[0].arrested);
  EXPECT_NEAR(result.avalanches[0].duration, 20.0, settings.world.time_step);
}

TEST(AvalancheCycle, ResumedFromAnyPhaseGivesTheUninterruptedBits) {
  const TiltSettings settings = cycling_tilt();
  const TiltResult& reference = cycling_run().result;
  const std::vector<TiltCheckpoint>& checkpoints = cycling_run().checkpoints;
  // The last checkpoint of each phase: of the first rise with the avalanche's episode under
  // way, of the hold and the tilt back with the flow's track, of the second rise.
  std::vector<std::size_t> picks;
  for (const CyclePhase phase :
       {CyclePhase::first_rise, CyclePhase::hold, CyclePhase::back, CyclePhase::rise}) {
    for (std::size_t k = checkpoints.size(); k-- > 0;) {
      if (checkpoints[k].cycle->phase == phase) {
        picks.push_back(k);
        break;
      }
    }
  }
  ASSERT_EQ(picks.size(), 4u);
  EXPECT_TRUE(checkpoints[picks[0]].cycle->track.has_value());
  for (const std::size_t k : picks) {
    SCOPED_TRACE("from the checkpoint at step " + std::to_string(checkpoints[k].step));
    const TiltResult resumed = resume_tilt(settings, checkpoints[k]).value();
    EXPECT_EQ(resumed.tilt_steps, reference.tilt_steps);
    ASSERT_EQ(resumed.series.size(), reference.series.size());
    EXPECT_EQ(resumed.series.back().kinetic_energy, reference.series.back().kinetic_energy);
    ASSERT_EQ(resumed.avalanches.size(), reference.avalanches.size());
    for (std::size_t a = 0; a < resumed.avalanches.size(); ++a) {
      EXPECT_EQ(resumed.avalanches[a].stop_step, reference.avalanches[a].stop_step);
      EXPECT_EQ(resumed.avalanches[a].energy_released, reference.avalanches[a].energy_released);
      EXPECT_EQ(resumed.avalanches[a].mobilised, reference.avalanches[a].mobilised);
      EXPECT_EQ(resumed.avalanches[a].peak_profile.vx, reference.avalanches[a].peak_profile.vx);
    }
  }
  // A checkpoint of a run with cycles does not resume a run without them.
  TiltSettings single = settings;
  single.cycles = 0;
  EXPECT_FALSE(resume_tilt(single, checkpoints[picks[0]]).ok());
}

TEST(AvalancheCycle, BadSettingsNameTheirField) {
  TiltSettings settings = cycling_tilt();
  settings.cycles = 21;
  settings.hold_time = -1.0;
  settings.tilt_back_rate = 0.5;
  settings.arrest_time_max = 0.0;
  const Status status = validate(settings);
  std::vector<std::string> fields;
  for (const FieldError& error : status.errors()) fields.push_back(error.field);
  EXPECT_EQ(fields,
            (std::vector<std::string>{"cycles", "hold_time", "tilt_back_rate", "arrest_time_max"}));
}

}  // namespace
}  // namespace nscd
