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

json avalanches_to_json(const std::vector<Avalanche>& avalanches, TiltEnd end,
                        AvalancheProfiles profiles) {
  json list = json::array();
  for (std::size_t k = 0; k < avalanches.size(); ++k) {
    const Avalanche& a = avalanches[k];
    json entry = {{"index", k},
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
                  {"aftershocks", a.aftershocks}};
    if (profiles == AvalancheProfiles::with) {
      json later = json::array();
      for (const VelocityProfile& profile : a.profiles) later.push_back(profile_to_json(profile));
      entry["peak_profile"] = profile_to_json(a.peak_profile);
      entry["profiles"] = std::move(later);
    }
    list.push_back(std::move(entry));
  }
  return {{"end", std::string(to_string(end))}, {"avalanches", std::move(list)}};
}

}  // namespace nscd::api
