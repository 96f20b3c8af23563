#include "nscd/experiment/avalanche.hpp"

#include <algorithm>
#include <cmath>

namespace nscd {
namespace {

// Profiles at 1, 2, 4, ... sqrt(D/g) after the start: the acceleration and the decay of a flow
// that may last from a few to hundreds of sqrt(D/g), in a handful of curves.
double profile_time(std::size_t index) {
  return std::ldexp(1.0, static_cast<int>(index));
}

VelocityProfile profile_of(std::span<const GrainSample> grains, double time, double theta,
                           double energy) {
  return VelocityProfile{time, theta, energy, velocity_profile(grains)};
}

}  // namespace

std::vector<double> velocity_profile(std::span<const GrainSample> grains) {
  std::vector<double> sum;
  std::vector<int> count;
  for (const GrainSample& grain : grains) {
    const auto slab = static_cast<std::size_t>(std::max(0.0, std::floor(grain.position.y())));
    if (slab >= sum.size()) {
      sum.resize(slab + 1, 0.0);
      count.resize(slab + 1, 0);
    }
    sum[slab] += grain.velocity.x();
    ++count[slab];
  }
  for (std::size_t k = 0; k < sum.size(); ++k) {
    if (count[k] > 0) sum[k] /= count[k];
  }
  return sum;
}

double flowing_depth(std::span<const double> vx, double surface_height, double fraction) {
  double fastest = 0.0;
  for (const double v : vx) fastest = std::max(fastest, std::abs(v));
  if (!(fastest > 0.0)) return 0.0;
  for (std::size_t k = 0; k < vx.size(); ++k) {
    if (std::abs(vx[k]) >= fraction * fastest) {
      return std::max(0.0, surface_height - static_cast<double>(k));
    }
  }
  return 0.0;
}

AvalancheTrack begin_avalanche(std::int64_t step, double theta, std::span<const GrainSample> grains,
                               double surface_height) {
  AvalancheTrack track;
  track.start_step = step;
  track.theta_start = theta;
  track.height_before = surface_height;
  track.displacement.assign(grains.size(), Vec2::Zero());
  track.last_position.reserve(grains.size());
  for (const GrainSample& grain : grains) track.last_position.push_back(grain.position);
  track.peak_step = step;
  track.theta_peak = theta;
  track.end_step = step;
  track.end_theta = theta;
  return track;
}

void observe(AvalancheTrack& track, const AvalancheStep& step,
             std::span<const GrainSample> grains) {
  double work = 0.0;
  for (std::size_t i = 0; i < grains.size(); ++i) {
    Vec2 moved = grains[i].position - track.last_position[i];
    // A grain moves far less than half the period in one step: the nearest image is its move.
    if (step.width > 0.0) moved.x() -= step.width * std::round(moved.x() / step.width);
    track.displacement[i] += moved;
    track.last_position[i] = grains[i].position;
    work += grains[i].mass * step.gravity.dot(moved);
  }
  if (!grains.empty()) track.work += work / static_cast<double>(grains.size());

  const double time = static_cast<double>(step.step - track.start_step) * step.time_step;
  if (step.energy > track.peak_energy) {
    track.peak_energy = step.energy;
    track.theta_peak = step.theta;
    track.peak_step = step.step;
    track.peak_profile = profile_of(grains, time, step.theta, step.energy);
  }
  const bool moving = step.energy > step.episode_energy;
  if (!track.stopped && time >= profile_time(track.profiles.size()) - 1e-9 * step.time_step) {
    track.profiles.push_back(profile_of(grains, time, step.theta, step.energy));
  }
  if (track.stopped) {
    if (moving && !track.moving) ++track.aftershocks;
  } else if (track.moving && !moving) {
    track.end_step = step.step;
    track.end_theta = step.theta;
  } else if (!moving && static_cast<double>(step.step - track.end_step) * step.time_step >=
                            step.persistence_time - 1e-9 * step.time_step) {
    track.stopped = true;
  }
  track.moving = moving;
  track.calm_steps = step.energy < step.settle_energy ? track.calm_steps + 1 : 0;
}

Avalanche finish_avalanche(const AvalancheTrack& track, const AvalancheStep& last,
                           double surface_height, bool arrested) {
  Avalanche avalanche;
  avalanche.theta_start = track.theta_start;
  avalanche.start_step = track.start_step;
  avalanche.arrested = arrested;
  if (arrested) {
    avalanche.stop_step = track.end_step;
    avalanche.theta_stop = track.end_theta;
  } else {
    avalanche.stop_step = last.step;
    avalanche.theta_stop = last.theta;
  }
  avalanche.rest_theta = last.theta;
  avalanche.duration =
      static_cast<double>(avalanche.stop_step - avalanche.start_step) * last.time_step;
  avalanche.peak_energy = track.peak_energy;
  avalanche.theta_peak = track.theta_peak;
  avalanche.peak_time = static_cast<double>(track.peak_step - track.start_step) * last.time_step;
  avalanche.energy_released = track.work;
  avalanche.mobilised =
      static_cast<int>(std::count_if(track.displacement.begin(), track.displacement.end(),
                                     [](const Vec2& moved) { return moved.norm() > 1.0; }));
  avalanche.flowing_depth = flowing_depth(track.peak_profile.vx, track.height_before);
  avalanche.height_before = track.height_before;
  avalanche.height_after = surface_height;
  avalanche.peak_profile = track.peak_profile;
  avalanche.profiles = track.profiles;
  avalanche.aftershocks = track.aftershocks;
  return avalanche;
}

}  // namespace nscd
