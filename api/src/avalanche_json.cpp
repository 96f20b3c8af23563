#include "nscd/api/avalanche_json.hpp"

#include <string>
#include <utility>

namespace nscd::api {
namespace {

using nlohmann::json;

json profile_to_json(const VelocityProfile& profile) {
  json y = json::array();
  for (std::size_t k = 0; k < profile.vx.size(); ++k) y.push_back(static_cast<double>(k) + 0.5);
  return {{"time", profile.time},
          {"theta", profile.theta},
          {"energy", profile.energy},
          {"y", std::move(y)},
          {"vx", profile.vx}};
}

}  // namespace

json avalanches_to_json(const std::vector<Avalanche>& avalanches, TiltEnd end) {
  json list = json::array();
  for (std::size_t k = 0; k < avalanches.size(); ++k) {
    const Avalanche& a = avalanches[k];
    json profiles = json::array();
    for (const VelocityProfile& profile : a.profiles) profiles.push_back(profile_to_json(profile));
    list.push_back({{"index", k},
                    {"theta_start", a.theta_start},
                    {"theta_stop", a.theta_stop},
                    {"hysteresis", a.theta_start - a.theta_stop},
                    {"start_step", a.start_step},
                    {"stop_step", a.stop_step},
                    {"duration", a.duration},
                    {"peak_energy", a.peak_energy},
                    {"theta_peak", a.theta_peak},
                    {"peak_time", a.peak_time},
                    {"energy_released", a.energy_released},
                    {"mobilised", a.mobilised},
                    {"flowing_depth", a.flowing_depth},
                    {"height_before", a.height_before},
                    {"height_after", a.height_after},
                    {"rest_theta", a.rest_theta},
                    {"arrested", a.arrested},
                    {"aftershocks", a.aftershocks},
                    {"peak_profile", profile_to_json(a.peak_profile)},
                    {"profiles", std::move(profiles)}});
  }
  return {{"end", std::string(to_string(end))}, {"avalanches", std::move(list)}};
}

json avalanche_summary(const json& document) {
  json summary = document;
  if (summary.contains("avalanches") && summary["avalanches"].is_array()) {
    for (json& avalanche : summary["avalanches"]) {
      avalanche.erase("peak_profile");
      avalanche.erase("profiles");
    }
  }
  return summary;
}

}  // namespace nscd::api
