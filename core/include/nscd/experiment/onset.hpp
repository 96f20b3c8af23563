// The onset criterion of the avalanche (it does not use any expected value of theta_c).
//
// The mean kinetic energy per free grain E, in m g D, is compared with two levels far above a
// converged solve's floor (1e-10 to 1e-9 on a resting bed):
// - an episode of motion starts when E rises above `energy` and ends when it falls back below;
// - the episode is the avalanche once E has stayed above `flow_energy` for `persistence_time`
//   (sqrt(D/g)): creep and precursor bursts (rearrangements that die within a few sqrt(D/g))
//   stay below that level or fall back, a flow keeps growing.
// theta_c is the slope where that episode began; the episodes that ended before it are the
// precursors. Durations are physical times, so the criterion means the same at every time step.
// The detector is fed one step at a time, by the tilt or by any recorded series (another
// code's, for a comparison by one criterion).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace nscd {

struct OnsetSettings {
  /// Level whose crossings start and end an episode of motion, in m g D. Range (0, 1].
  /// Default 1e-3.
  double energy = 1e-3;
  /// Level that only a flowing bed holds, in m g D. Range (energy, 10]. Default 1e-2.
  double flow_energy = 1e-2;
  /// How long E must stay above flow_energy for the episode to be the avalanche, in
  /// sqrt(D/g). Range [0, 100]. Default 1.
  double persistence_time = 1.0;
  /// Time recorded after the onset is confirmed, in sqrt(D/g). Range [0, 100]. Default 0.5.
  double run_past_time = 0.5;
};

/// An episode of motion that died before it became the avalanche.
struct Precursor {
  double theta_start = 0.0;  ///< where E rose above OnsetSettings::energy, degrees
  double theta_end = 0.0;    ///< the last slope where it was still above, degrees
  double theta_peak = 0.0;
  double peak_energy = 0.0;  ///< the largest E of the episode, m g D
};

/// What the detector has seen so far: with the settings, all it needs to go on (a checkpoint).
struct OnsetState {
  bool in_episode = false;
  Precursor episode;  ///< the current (or the avalanche's) episode
  std::int64_t episode_step = -1;
  std::int64_t flowing_since = -1;  ///< step where E last rose above flow_energy; -1: below
  bool confirmed = false;
  std::int64_t confirmed_step = -1;
  std::vector<Precursor> precursors;
};

class OnsetDetector {
 public:
  /// `time_step` is the time between two observations, in sqrt(D/g); `state` what an earlier
  /// detector had seen (OnsetDetector::state), to go on from there.
  OnsetDetector(const OnsetSettings& settings, double time_step, OnsetState state = {});

  /// One step: the slope, the step's index (consecutive) and the mean energy per free grain.
  void observe(double theta, std::int64_t step, double energy);

  bool confirmed() const { return state_.confirmed; }
  /// The energy is above OnsetSettings::energy: an episode of motion is under way.
  bool in_episode() const { return state_.in_episode; }
  /// The run may stop: confirmed run_past_time ago.
  bool finished(std::int64_t step) const;
  /// The start of the avalanche's episode (meaningful once confirmed).
  double theta_c() const { return state_.episode.theta_start; }
  std::int64_t onset_step() const { return state_.episode_step; }
  /// The smallest theta_c still possible at slope `theta`: the current episode's start.
  double earliest_theta_c(double theta) const;
  const std::vector<Precursor>& precursors() const { return state_.precursors; }
  const OnsetState& state() const { return state_; }

 private:
  OnsetSettings settings_;
  double time_step_;
  OnsetState state_;
};

}  // namespace nscd
