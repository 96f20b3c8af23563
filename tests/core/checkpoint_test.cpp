// Checkpoints: a world restored from its saved state steps on with the bits of the world it
// was saved from, on any number of threads; a tilt resumed from any of its checkpoints (one
// taken inside an episode solved loosely among them) ends with the result of the run that was
// not interrupted; a state that does not hold together is refused, not trusted.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "nscd/experiment/tilt.hpp"
#include "nscd/world.hpp"
#include "support/small_beds.hpp"

namespace nscd {
namespace {

// The dropped pile (tests/support): after 60 steps its disks still move and collide, and the
// candidate list is rebuilt every few steps.
World pile_in_strips(int threads) {
  WorldSettings settings;
  settings.solver.strip_width = 4.0;  // five strips: the solve order depends on them
  settings.solver.min_contacts_per_thread = 0;
  settings.threads = threads;
  return test_support::dropping_pile(settings);
}

// The next `steps` steps of `world`, one hash and sweep count per step.
std::vector<std::uint64_t> trace(World& world, int steps) {
  std::vector<std::uint64_t> hashes;
  for (int k = 0; k < steps; ++k) {
    const StepReport report = world.step();
    hashes.push_back(world.state_hash() ^ static_cast<std::uint64_t>(report.sweeps));
  }
  return hashes;
}

TEST(Checkpoint, RestoredWorldStepsOnWithTheSameBits) {
  World original = pile_in_strips(1);
  for (int k = 0; k < 60; ++k) original.step();
  const WorldState saved = original.save_state();
  ASSERT_FALSE(saved.candidates.empty());
  const std::vector<std::uint64_t> expected = trace(original, 100);
  // Restored on one and on two threads: the thread count is speed only.
  for (const int threads : {1, 2}) {
    World restored = World::restore(pile_in_strips(threads).settings(), saved).value();
    EXPECT_EQ(restored.step_count(), 60);
    EXPECT_EQ(trace(restored, 100), expected) << threads << " thread(s)";
  }
}

TEST(Checkpoint, RestoredWorldShowsTheSavedContacts) {
  World original = pile_in_strips(1);
  for (int k = 0; k < 60; ++k) original.step();
  World restored = World::restore(original.settings(), original.save_state()).value();
  const std::vector<ContactView> before = original.active_contacts();
  const std::vector<ContactView> after = restored.active_contacts();
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t c = 0; c < before.size(); ++c) {
    EXPECT_EQ(after[c].a, before[c].a);
    EXPECT_EQ(after[c].normal_force, before[c].normal_force);
    EXPECT_EQ(after[c].point, before[c].point);
  }
  EXPECT_EQ(restored.kinetic_energy(), original.kinetic_energy());
}

TEST(Checkpoint, InconsistentStatesAreRefused) {
  World original = pile_in_strips(1);
  for (int k = 0; k < 20; ++k) original.step();
  const WorldState saved = original.save_state();
  const WorldSettings settings = original.settings();

  WorldState short_arrays = saved;
  short_arrays.angle.pop_back();
  EXPECT_FALSE(World::restore(settings, short_arrays).ok());

  WorldState stray_body = saved;
  stray_body.candidates.front().other = static_cast<std::int32_t>(saved.disks.size());
  EXPECT_FALSE(World::restore(settings, stray_body).ok());

  WorldState stray_wall = saved;
  stray_wall.candidates.back() = {0, 7, true, 0.0, 0.0};
  EXPECT_FALSE(World::restore(settings, stray_wall).ok());

  WorldState unordered = saved;
  std::swap(unordered.candidates.front(), unordered.candidates[1]);
  EXPECT_FALSE(World::restore(settings, unordered).ok());

  WorldState bad_strip = saved;
  bad_strip.strip_of_body.front() = bad_strip.strip_count;
  EXPECT_FALSE(World::restore(settings, bad_strip).ok());
}

// The small tilt of tilt_test.cpp, with episodes that die before the avalanche's and are
// solved loosely then rerun (so that some checkpoints fall inside a loose episode).
TiltSettings tilt_with_loose_episodes() {
  TiltSettings settings = test_support::small_tilt();
  settings.onset.energy = 1e-5;
  settings.episode_tolerance = 1e-3;
  return settings;
}

void expect_same_result(const TiltResult& resumed, const TiltResult& reference) {
  EXPECT_EQ(resumed.theta_c, reference.theta_c);
  EXPECT_EQ(resumed.onset_step, reference.onset_step);
  EXPECT_EQ(resumed.tilt_steps, reference.tilt_steps);
  EXPECT_EQ(resumed.relax_steps, reference.relax_steps);
  EXPECT_EQ(resumed.unconverged_steps, reference.unconverged_steps);
  EXPECT_EQ(resumed.episodes_rerun, reference.episodes_rerun);
  EXPECT_EQ(resumed.max_penetration, reference.max_penetration);
  ASSERT_EQ(resumed.precursors.size(), reference.precursors.size());
  for (std::size_t k = 0; k < resumed.precursors.size(); ++k) {
    EXPECT_EQ(resumed.precursors[k].peak_energy, reference.precursors[k].peak_energy);
  }
  ASSERT_EQ(resumed.series.size(), reference.series.size());
  for (std::size_t k = 0; k < resumed.series.size(); ++k) {
    EXPECT_EQ(resumed.series[k].step, reference.series[k].step);
    EXPECT_EQ(resumed.series[k].kinetic_energy, reference.series[k].kinetic_energy) << k;
    EXPECT_EQ(resumed.series[k].mean_eta, reference.series[k].mean_eta) << k;
    EXPECT_EQ(resumed.series[k].sweeps, reference.series[k].sweeps) << k;
  }
  ASSERT_EQ(resumed.snapshots.size(), reference.snapshots.size());
  for (std::size_t k = 0; k < resumed.snapshots.size(); ++k) {
    const Snapshot& a = resumed.snapshots[k];
    const Snapshot& b = reference.snapshots[k];
    EXPECT_EQ(a.step, b.step);
    ASSERT_EQ(a.contacts.size(), b.contacts.size());
    for (std::size_t c = 0; c < a.contacts.size(); ++c) {
      EXPECT_EQ(a.contacts[c].normal_force, b.contacts[c].normal_force);
      EXPECT_EQ(a.contacts[c].tangential_force, b.contacts[c].tangential_force);
      EXPECT_EQ(a.contacts[c].point, b.contacts[c].point);
    }
  }
}

TEST(Checkpoint, ResumedTiltEndsWithTheUninterruptedResult) {
  const TiltSettings settings = tilt_with_loose_episodes();
  const BedState bed = prepare_tilt_bed(settings).value();
  const TiltResult reference = run_tilt(settings, bed).value();
  ASSERT_TRUE(reference.avalanched);
  ASSERT_GT(reference.episodes_rerun, 0);

  // A checkpoint every 97 steps of the run (the reruns of dying episodes count too).
  std::vector<TiltCheckpoint> checkpoints;
  int polls = 0;
  TiltObserver observer;
  observer.checkpoint_due = [&] { return ++polls % 97 == 0; };
  observer.on_checkpoint = [&](TiltCheckpoint&& checkpoint) {
    checkpoints.push_back(std::move(checkpoint));
  };
  const TiltResult observed = run_tilt(settings, bed, observer).value();
  expect_same_result(observed, reference);
  ASSERT_GT(checkpoints.size(), 5u);
  const bool inside_a_loose_episode =
      std::any_of(checkpoints.begin(), checkpoints.end(),
                  [](const TiltCheckpoint& c) { return c.episode_start.has_value(); });
  EXPECT_TRUE(inside_a_loose_episode);

  // From the first, from one inside an episode, and from the last, on two threads for one.
  std::vector<std::size_t> picks = {0, checkpoints.size() - 1};
  for (std::size_t k = 0; k < checkpoints.size(); ++k) {
    if (checkpoints[k].episode_start) {
      picks.push_back(k);
      break;
    }
  }
  for (const std::size_t k : picks) {
    TiltSettings resumed_settings = settings;
    resumed_settings.world.threads = k == 0 ? 2 : 1;
    const TiltResult resumed = resume_tilt(resumed_settings, checkpoints[k]).value();
    SCOPED_TRACE("from the checkpoint at step " + std::to_string(checkpoints[k].step));
    expect_same_result(resumed, reference);
  }
}

TEST(Checkpoint, TiltCheckpointOutsideTheSettingsIsRefused) {
  TiltSettings settings = tilt_with_loose_episodes();
  settings.theta_max = 2.0;
  const BedState bed = prepare_tilt_bed(settings).value();
  std::vector<TiltCheckpoint> checkpoints;
  TiltObserver observer;
  observer.checkpoint_due = [] { return true; };
  observer.on_checkpoint = [&](TiltCheckpoint&& c) { checkpoints.push_back(std::move(c)); };
  ASSERT_TRUE(run_tilt(settings, bed, observer).ok());
  ASSERT_FALSE(checkpoints.empty());

  TiltCheckpoint beyond = checkpoints.back();
  beyond.step = 1000000;
  EXPECT_FALSE(resume_tilt(settings, beyond).ok());
  TiltCheckpoint bad_episode = checkpoints.back();
  bad_episode.episode_start = TiltCheckpoint::EpisodeStart{};
  bad_episode.episode_start->step = bad_episode.step + 1;
  EXPECT_FALSE(resume_tilt(settings, bad_episode).ok());
}

}  // namespace
}  // namespace nscd
