#include "nscd/experiment/onset.hpp"

#include <utility>

namespace nscd {

OnsetDetector::OnsetDetector(const OnsetSettings& settings, double time_step, OnsetState state)
    : settings_(settings), time_step_(time_step), state_(std::move(state)) {}

void OnsetDetector::observe(double theta, std::int64_t step, double energy) {
  if (state_.confirmed) return;
  if (!(energy > settings_.energy)) {
    if (state_.in_episode) {
      state_.precursors.push_back(state_.episode);  // a burst that died
      state_.in_episode = false;
    }
    return;
  }
  if (!state_.in_episode) {
    state_.in_episode = true;
    state_.episode = Precursor{theta, theta, theta, energy};
    state_.episode_step = step;
    state_.flowing_since = -1;
  }
  state_.episode.theta_end = theta;
  if (energy > state_.episode.peak_energy) {
    state_.episode.peak_energy = energy;
    state_.episode.theta_peak = theta;
  }
  if (!(energy > settings_.flow_energy)) {
    state_.flowing_since = -1;
    return;
  }
  if (state_.flowing_since < 0) state_.flowing_since = step;
  if (static_cast<double>(step - state_.flowing_since) * time_step_ >=
      settings_.persistence_time - 1e-12) {
    state_.confirmed = true;
    state_.confirmed_step = step;
  }
}

bool OnsetDetector::finished(std::int64_t step) const {
  return state_.confirmed && static_cast<double>(step - state_.confirmed_step) * time_step_ >=
                                 settings_.run_past_time - 1e-12;
}

double OnsetDetector::earliest_theta_c(double theta) const {
  return state_.in_episode || state_.confirmed ? state_.episode.theta_start : theta;
}

}  // namespace nscd
