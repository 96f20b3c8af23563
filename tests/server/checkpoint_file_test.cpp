// The checkpoint file: what is written is read back bit for bit, and a tilt resumed from the
// file ends as the uninterrupted run; a truncated, foreign, damaged or other-version file is
// refused with a message that says why, and an experiment then starts from its bed.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "jobs/experiment.hpp"
#include "nscd/api/run_params.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/run_file.hpp"
#include "temporary_folder.hpp"

namespace nscd {
namespace {

namespace fs = std::filesystem;

using testing::TemporaryFolder;

// A small quick tilt whose dying episodes are solved loosely and rerun, so that one of its
// checkpoints holds the start of an episode.
TiltSettings small_tilt() {
  TiltSettings settings;
  settings.bed.grains = 200;
  settings.bed.width = 16.0;
  settings.bed.seed = 4;
  settings.tilt_rate = 0.03;
  settings.snapshot_every = 0.3;
  settings.onset.energy = 1e-5;
  settings.episode_tolerance = 1e-3;
  return settings;
}

struct Recorded {
  TiltResult reference;
  std::vector<TiltCheckpoint> checkpoints;
};

const Recorded& recorded() {
  static const Recorded run = [] {
    const TiltSettings settings = small_tilt();
    const BedState bed = prepare_tilt_bed(settings).value();
    Recorded r;
    int polls = 0;
    TiltObserver observer;
    observer.checkpoint_due = [&] { return ++polls % 53 == 0; };
    observer.on_checkpoint = [&](TiltCheckpoint&& c) { r.checkpoints.push_back(std::move(c)); };
    r.reference = run_tilt(settings, bed, observer).value();
    return r;
  }();
  return run;
}

const TiltCheckpoint& with_episode() {
  for (const TiltCheckpoint& c : recorded().checkpoints) {
    if (c.episode_start && !c.snapshots.empty()) return c;
  }
  return recorded().checkpoints.back();
}

fs::path write_one(const fs::path& folder, const TiltCheckpoint& tilt) {
  fs::path file = folder / "run.checkpoint.h5";
  storage::CheckpointContent content{"{\"grains\":200}", "test", "{\"bed_from_cache\":true}", tilt};
  EXPECT_TRUE(storage::write_checkpoint_file(file, content).ok());
  return file;
}

void expect_same_world(const WorldState& a, const WorldState& b) {
  EXPECT_EQ(a.step_count, b.step_count);
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.solver_tolerance, b.solver_tolerance);
  EXPECT_EQ(a.solver_random_state, b.solver_random_state);
  EXPECT_EQ(a.strip_of_body, b.strip_of_body);
  ASSERT_EQ(a.disks.size(), b.disks.size());
  for (std::size_t i = 0; i < a.disks.size(); ++i) {
    EXPECT_EQ(a.disks[i].position, b.disks[i].position);
    EXPECT_EQ(a.disks[i].velocity, b.disks[i].velocity);
    EXPECT_EQ(a.disks[i].angular_velocity, b.disks[i].angular_velocity);
    EXPECT_EQ(a.predicted[i], b.predicted[i]);
    EXPECT_EQ(a.angle[i], b.angle[i]);
  }
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (std::size_t k = 0; k < a.candidates.size(); ++k) {
    EXPECT_EQ(a.candidates[k].other, b.candidates[k].other);
    EXPECT_EQ(a.candidates[k].rn, b.candidates[k].rn);
    EXPECT_EQ(a.candidates[k].rt, b.candidates[k].rt);
  }
}

TEST(CheckpointFile, RoundTripsTheStateAndResumesToTheSameResult) {
  TemporaryFolder folder;
  const TiltCheckpoint& saved = with_episode();
  ASSERT_TRUE(saved.episode_start);
  const fs::path file = write_one(folder.path(), saved);
  const Result<storage::CheckpointContent> read = storage::read_checkpoint_file(file);
  ASSERT_TRUE(read.ok()) << read.status().to_string();
  EXPECT_EQ(read.value().params_json, "{\"grains\":200}");
  EXPECT_EQ(read.value().outcome_json, "{\"bed_from_cache\":true}");
  const TiltCheckpoint& back = read.value().tilt;
  EXPECT_EQ(back.step, saved.step);
  expect_same_world(back.world, saved.world);
  ASSERT_TRUE(back.episode_start);
  expect_same_world(back.episode_start->world, saved.episode_start->world);
  EXPECT_EQ(back.episode_start->series_size, saved.episode_start->series_size);
  EXPECT_EQ(back.onset.precursors.size(), saved.onset.precursors.size());
  ASSERT_EQ(back.series.size(), saved.series.size());
  ASSERT_EQ(back.snapshots.size(), saved.snapshots.size());
  for (std::size_t k = 0; k < back.snapshots.size(); ++k) {
    ASSERT_EQ(back.snapshots[k]->contacts.size(), saved.snapshots[k]->contacts.size());
    for (std::size_t c = 0; c < back.snapshots[k]->contacts.size(); ++c) {
      EXPECT_EQ(back.snapshots[k]->contacts[c].tangential_force,
                saved.snapshots[k]->contacts[c].tangential_force);
    }
  }

  const TiltResult resumed = resume_tilt(small_tilt(), back).value();
  const TiltResult& reference = recorded().reference;
  EXPECT_EQ(resumed.theta_c, reference.theta_c);
  ASSERT_EQ(resumed.series.size(), reference.series.size());
  EXPECT_EQ(resumed.series.back().kinetic_energy, reference.series.back().kinetic_energy);
  ASSERT_EQ(resumed.snapshots.size(), reference.snapshots.size());
  for (std::size_t k = 0; k < resumed.snapshots.size(); ++k) {
    ASSERT_EQ(resumed.snapshots[k].contacts.size(), reference.snapshots[k].contacts.size());
    for (std::size_t c = 0; c < resumed.snapshots[k].contacts.size(); ++c) {
      EXPECT_EQ(resumed.snapshots[k].contacts[c].normal_force,
                reference.snapshots[k].contacts[c].normal_force);
    }
  }
}

// The cycles' state (the ended avalanches with their profiles, the one under way with its
// displacements) through the file: a run resumed from it ends with the bits of the run that was
// not interrupted.
TEST(CheckpointFile, RoundTripsTheCyclesAndResumesToTheSameAvalanches) {
  TiltSettings settings = small_tilt();
  settings.cycles = 2;
  const BedState bed = prepare_tilt_bed(settings).value();
  std::vector<TiltCheckpoint> checkpoints;
  int polls = 0;
  TiltObserver observer;
  observer.checkpoint_due = [&] { return ++polls % 53 == 0; };
  observer.on_checkpoint = [&](TiltCheckpoint&& c) { checkpoints.push_back(std::move(c)); };
  const TiltResult reference = run_tilt(settings, bed, observer).value();
  ASSERT_EQ(reference.avalanches.size(), 2u);
  // The last checkpoint of the tilt back of the first avalanche and of the second one's flow.
  std::vector<const TiltCheckpoint*> picks;
  for (const std::size_t ended : {0u, 1u}) {
    for (auto c = checkpoints.rbegin(); c != checkpoints.rend(); ++c) {
      if (c->cycle->avalanches.size() == ended && c->cycle->track &&
          c->cycle->phase != CyclePhase::first_rise) {
        picks.push_back(&*c);
        break;
      }
    }
  }
  ASSERT_EQ(picks.size(), 2u);
  for (const TiltCheckpoint* saved : picks) {
    SCOPED_TRACE("the checkpoint at step " + std::to_string(saved->step));
    TemporaryFolder folder;
    const Result<storage::CheckpointContent> read =
        storage::read_checkpoint_file(write_one(folder.path(), *saved));
    ASSERT_TRUE(read.ok()) << read.status().to_string();
    const CycleState& back = *read.value().tilt.cycle;
    EXPECT_EQ(back.phase, saved->cycle->phase);
    EXPECT_EQ(back.phase_step, saved->cycle->phase_step);
    EXPECT_EQ(back.track->displacement, saved->cycle->track->displacement);
    EXPECT_EQ(back.track->peak_profile.vx, saved->cycle->track->peak_profile.vx);
    ASSERT_EQ(back.avalanches.size(), saved->cycle->avalanches.size());
    for (std::size_t a = 0; a < back.avalanches.size(); ++a) {
      EXPECT_EQ(back.avalanches[a].theta_stop, saved->cycle->avalanches[a].theta_stop);
      EXPECT_EQ(back.avalanches[a].profiles.size(), saved->cycle->avalanches[a].profiles.size());
    }
    const TiltResult resumed = resume_tilt(settings, read.value().tilt).value();
    ASSERT_EQ(resumed.avalanches.size(), reference.avalanches.size());
    for (std::size_t a = 0; a < resumed.avalanches.size(); ++a) {
      EXPECT_EQ(resumed.avalanches[a].stop_step, reference.avalanches[a].stop_step);
      EXPECT_EQ(resumed.avalanches[a].energy_released, reference.avalanches[a].energy_released);
      EXPECT_EQ(resumed.avalanches[a].peak_profile.vx, reference.avalanches[a].peak_profile.vx);
      EXPECT_EQ(resumed.avalanches[a].aftershocks, reference.avalanches[a].aftershocks);
    }
    EXPECT_EQ(resumed.series.back().kinetic_energy, reference.series.back().kinetic_energy);
  }
}

std::string refusal(const fs::path& file) {
  const Result<storage::CheckpointContent> read = storage::read_checkpoint_file(file);
  EXPECT_FALSE(read.ok());
  return read.ok() ? std::string() : read.status().errors().front().message;
}

// The snapshots are files of their own, written once: a later checkpoint writes only the new
// ones, and those it no longer holds go once it is in place; a lost one makes it refused.
TEST(CheckpointFile, SnapshotsAreWrittenOnceAndDroppedWithTheirLastCheckpoint) {
  TemporaryFolder folder;
  const std::vector<TiltCheckpoint>& all = recorded().checkpoints;
  std::size_t first = 0;
  while (first < all.size() && all[first].snapshots.size() < 2) ++first;
  ASSERT_LT(first + 1, all.size());
  const fs::path file = write_one(folder.path(), all[first]);
  const fs::path dir = storage::checkpoint_snapshots_dir(file);
  EXPECT_EQ(dir, folder.path() / "run.checkpoint.snapshots");
  const auto listing = [&dir] {
    std::map<std::string, fs::file_time_type> files;
    for (const auto& entry : fs::directory_iterator(dir)) {
      files[entry.path().filename().string()] = entry.last_write_time();
    }
    return files;
  };
  const auto before = listing();
  EXPECT_EQ(before.size(), all[first].snapshots.size());

  // The last checkpoint: the files of the snapshots both hold are the same files, untouched.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const TiltCheckpoint& last = all.back();
  (void)write_one(folder.path(), last);
  const auto after = listing();
  EXPECT_EQ(after.size(), last.snapshots.size());
  int shared = 0;
  for (const auto& [name, time] : after) {
    if (const auto it = before.find(name); it != before.end()) {
      ++shared;
      EXPECT_EQ(time, it->second) << name << " was written again";
    }
  }
  EXPECT_GT(shared, 0);
  const Result<storage::CheckpointContent> read = storage::read_checkpoint_file(file);
  ASSERT_TRUE(read.ok()) << read.status().to_string();
  ASSERT_EQ(read.value().tilt.snapshots.size(), last.snapshots.size());
  for (std::size_t k = 0; k < last.snapshots.size(); ++k) {
    EXPECT_EQ(read.value().tilt.snapshots[k]->step, last.snapshots[k]->step);
    EXPECT_EQ(read.value().tilt.snapshots[k]->contacts.size(), last.snapshots[k]->contacts.size());
  }
  // The checkpoint file itself holds no snapshot.
  EXPECT_LT(fs::file_size(file), storage::checkpoint_bytes(file) / 2);

  fs::remove(dir / after.begin()->first);
  const Result<storage::CheckpointContent> lost = storage::read_checkpoint_file(file);
  ASSERT_FALSE(lost.ok());
  EXPECT_NE(lost.status().to_string().find(after.begin()->first), std::string::npos)
      << lost.status().to_string();

  EXPECT_GT(storage::remove_checkpoint(file), 0u);
  EXPECT_FALSE(fs::exists(file));
  EXPECT_FALSE(fs::exists(dir));
}

TEST(CheckpointFile, TruncatedForeignDamagedAndOtherVersionsAreRefused) {
  TemporaryFolder folder;
  const fs::path file = write_one(folder.path(), recorded().checkpoints.back());

  // Truncated, as a copy cut in the middle would be.
  const fs::path truncated = folder.path() / "truncated.h5";
  {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  EXPECT_NE(refusal(truncated).find("cannot be opened"), std::string::npos);

  const fs::path text = folder.path() / "text.h5";
  std::ofstream(text) << "not HDF5";
  EXPECT_NE(refusal(text).find("cannot be opened"), std::string::npos);

  // An HDF5 file of another kind: a run file.
  const fs::path run_file = folder.path() / "run.h5";
  storage::RunFileContent content;
  content.params_json = "{}";
  ASSERT_TRUE(storage::write_run_file(run_file, content).ok());
  EXPECT_NE(refusal(run_file).find("not a checkpoint"), std::string::npos);

  // Another format version, and a dataset gone.
  const fs::path other_version = folder.path() / "other.h5";
  fs::copy_file(file, other_version);
  const fs::path damaged = folder.path() / "damaged.h5";
  fs::copy_file(file, damaged);
  {
    const hid_t f = H5Fopen(other_version.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t attribute = H5Aopen(f, "format_version", H5P_DEFAULT);
    const std::int64_t version = 99;
    ASSERT_GE(H5Awrite(attribute, H5T_NATIVE_INT64, &version), 0);
    H5Aclose(attribute);
    H5Fclose(f);
    const hid_t g = H5Fopen(damaged.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(H5Ldelete(g, "world/radius", H5P_DEFAULT), 0);
    H5Fclose(g);
  }
  EXPECT_NE(refusal(other_version).find("format version 99"), std::string::npos);
  EXPECT_NE(refusal(damaged).find("world group is damaged"), std::string::npos);
}

// The job layer: a checkpoint it cannot use is said, removed, and the run starts from its bed
// with the result it would have had without it.
TEST(CheckpointFile, ARefusedCheckpointMakesTheRunStartFromItsBed) {
  TemporaryFolder folder;
  api::RunParams params;
  params.grains = 120;
  params.width = 10.0;
  params.tilt_rate = 0.05;
  params.time_step = 0.02;
  params.snapshot_every = 0.25;
  jobs::ExperimentSetup setup;
  setup.bed_cache = folder.path() / "beds";
  setup.run_file = folder.path() / "reference.h5";
  const jobs::ExperimentOutcome reference = jobs::run_experiment(params, setup).value();
  EXPECT_FALSE(reference.resumed_from_step);

  setup.run_file = folder.path() / "run.h5";
  setup.checkpoint_file = storage::checkpoint_path(setup.run_file);
  EXPECT_EQ(setup.checkpoint_file, folder.path() / "run.checkpoint.h5");
  // A checkpoint of other parameters (the small tilt's).
  write_one(folder.path(), recorded().checkpoints.back());
  std::vector<std::string> refusals;
  setup.on_checkpoint_refused = [&](const std::string& why) { refusals.push_back(why); };
  const jobs::ExperimentOutcome outcome = jobs::run_experiment(params, setup).value();
  ASSERT_EQ(refusals.size(), 1u);
  EXPECT_NE(refusals[0].find("other parameters"), std::string::npos);
  EXPECT_FALSE(outcome.resumed_from_step);
  EXPECT_FALSE(fs::exists(setup.checkpoint_file));
  EXPECT_FALSE(fs::exists(storage::checkpoint_snapshots_dir(setup.checkpoint_file)));
  EXPECT_EQ(outcome.texture_json, reference.texture_json);
}

}  // namespace
}  // namespace nscd
