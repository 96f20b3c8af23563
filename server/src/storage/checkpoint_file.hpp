// The checkpoint of a run: one HDF5 file beside its run file, <id>.checkpoint.h5, holding the
// whole TiltCheckpoint (core/include/nscd/experiment/tilt.hpp) a run resumes from with the
// bits it would have had without interruption. Layout, format version 1:
//   /            attributes format = "granular-texture checkpoint", format_version, params_json
//                (the run's parameters: a checkpoint of other parameters is refused),
//                program_version, outcome_json (what the job layer keeps: the bed's origin),
//                step, the tilt's counters and timings, the bed's report
//   /world       the WorldState: body, wall and candidate arrays, its scalars as attributes
//   /onset       the OnsetState: attributes, and precursors (P x 4)
//   /series      as in a run file
//   /snapshot_keys  (K x 2, uint64) the snapshots kept so far: step and digest of each, whose
//                file is <stem>.checkpoint.snapshots/<step>-<digest>.h5 (one snapshot group
//                as in a run file). Each is written once, when first checkpointed, so a
//                checkpoint writes the snapshots taken since the last one (at paper size a
//                late checkpoint was 77 MB, 74 MB of it the window's and the survey's snapshots)
//   /episode_start  (while an episode runs loosely) its world and onset groups, attributes
//   /cycle       (a run with cycles) the CycleState: phase attributes, the later rise's onset
//                group, the ended avalanches (A x 16) and their profiles (heads P x 4: time,
//                theta, energy, slabs; vx), and /cycle/track, the avalanche under way
// Written under a temporary name and renamed over the previous checkpoint, which stays whole
// until the new one is complete: a kill in the middle of a write leaves the last good one. The
// snapshot files the new checkpoint no longer lists are removed only after that rename.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"
#include "storage/layout.hpp"

namespace nscd::storage {

/// The format version this program writes and reads; another is refused.
inline constexpr int kCheckpointFormatVersion = 2;

struct CheckpointContent {
  std::string params_json;  ///< the run's parameters, as api::to_json(params).dump() gives them
  std::string program_version;
  std::string outcome_json;  ///< the job layer's own state (a JSON object)
  TiltCheckpoint tilt;
};

Status write_checkpoint_file(const std::filesystem::path& path, const CheckpointContent& content);

/// Removes a checkpoint and its snapshots' folder; returns the bytes removed.
std::uintmax_t remove_checkpoint(const std::filesystem::path& checkpoint);

/// The bytes of a checkpoint with its snapshots (0 when there is none).
std::uintmax_t checkpoint_bytes(const std::filesystem::path& checkpoint);

/// Fails, with a message that says why, on a missing, truncated, damaged or foreign file and
/// on one of another format version. It does not check the parameters: the caller compares
/// params_json with the run's.
Result<CheckpointContent> read_checkpoint_file(const std::filesystem::path& path);

}  // namespace nscd::storage
