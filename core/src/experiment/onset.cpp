#include "nscd/experiment/onset.hpp"

namespace nscd {

OnsetDetector::OnsetDetector(const OnsetSettings& settings, double time_step)
    : settings_(settings), time_step_(time_step) {}

void OnsetDetector::observe(double theta, std::int64_t step, double energy) {
  if (confirmed_) return;
  if (!(energy > settings_.energy)) {
    if (in_episode_) {
      precursors_.push_back(episode_);  // a burst that died
      in_episode_ = false;
    }
    return;
  }
  if (!in_episode_) {
    in_episode_ = true;
    episode_ = Precursor{theta, theta, theta, energy};
    episode_step_ = step;
    flowing_since_ = -1;
  }
  episode_.theta_end = theta;
  if (energy > episode_.peak_energy) {
    episode_.peak_energy = energy;
    episode_.theta_peak = theta;
  }
  if (!(energy > settings_.flow_energy)) {
    flowing_since_ = -1;
    return;
  }
  if (flowing_since_ < 0) flowing_since_ = step;
  if (static_cast<double>(step - flowing_since_) * time_step_ >=
      settings_.persistence_time - 1e-12) {
    confirmed_ = true;
    confirmed_step_ = step;
  }
}

bool OnsetDetector::finished(std::int64_t step) const {
  return confirmed_ && static_cast<double>(step - confirmed_step_) * time_step_ >=
                           settings_.run_past_time - 1e-12;
}

double OnsetDetector::earliest_theta_c(double theta) const {
  return in_episode_ || confirmed_ ? episode_.theta_start : theta;
}

}  // namespace nscd
