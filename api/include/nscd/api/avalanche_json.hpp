// The avalanches of a run with cycles as the API serves them (GET /runs/{id}/avalanches, the
// run file's /avalanches/document, and without the profiles the run result's `avalanches`):
//   {"end": "theta_max" | "onset" | "cycles" | "arrest_time_max",
//    "avalanches": [{"index", "theta_start", "theta_stop", "hysteresis", "start_step",
//      "stop_step", "duration", "peak_energy", "theta_peak", "peak_time", "energy_released",
//      "mobilised", "flowing_depth", "height_before", "height_after", "rest_theta", "arrested",
//      "aftershocks", "peak_profile": profile, "profiles": [profile]}]}
// with profile = {"time", "theta", "energy", "y": [slab centres, D], "vx": [mean v_x]}.
// Units of SPEC section 1; hysteresis = theta_start - theta_stop.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "nscd/experiment/avalanche.hpp"
#include "nscd/experiment/tilt.hpp"

namespace nscd::api {

/// Whether the avalanches carry their velocity profiles: the document of /avalanches does, the
/// run's result does not (it is listed with every run).
enum class AvalancheProfiles : std::uint8_t { with, without };

/// The document.
nlohmann::json avalanches_to_json(const std::vector<Avalanche>& avalanches, TiltEnd end,
                                  AvalancheProfiles profiles = AvalancheProfiles::with);

}  // namespace nscd::api
