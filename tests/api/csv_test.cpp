// The CSV downloads: a header row, one row per point, nulls as empty fields, numbers that read
// back to the same doubles; checked against texts written by hand.
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "nscd/api/avalanche_json.hpp"
#include "nscd/api/csv.hpp"
#include "nscd/api/texture_json.hpp"

namespace nscd {
namespace {

// One avalanche by hand: its document, its summary without profiles, its CSV row.
TEST(Csv, AvalanchesHaveOneRowEachAndKeepTheirProfilesInTheJson) {
  Avalanche a;
  a.theta_start = 20.5;
  a.theta_stop = 18.25;
  a.start_step = 100;
  a.stop_step = 400;
  a.duration = 3.0;
  a.peak_energy = 0.125;
  a.theta_peak = 20.0;
  a.peak_time = 1.5;
  a.energy_released = 2.0;
  a.mobilised = 42;
  a.flowing_depth = 6.5;
  a.height_before = 10.0;
  a.height_after = 9.75;
  a.rest_theta = 17.0;
  a.arrested = true;
  a.aftershocks = 3;
  a.peak_profile = {1.5, 20.0, 0.125, {0.0, 0.5, 2.0}};
  a.profiles = {{1.0, 20.2, 0.1, {0.0, 0.25}}};
  const nlohmann::json doc = api::avalanches_to_json({a}, TiltEnd::cycles);
  EXPECT_EQ(doc["end"], "cycles");
  const nlohmann::json& first = doc["avalanches"][0];
  EXPECT_EQ(first["hysteresis"], 2.25);
  EXPECT_EQ(first["peak_profile"]["y"], nlohmann::json({0.5, 1.5, 2.5}));
  EXPECT_EQ(first["profiles"][0]["vx"], nlohmann::json({0.0, 0.25}));
  const nlohmann::json summary =
      api::avalanches_to_json({a}, TiltEnd::cycles, api::AvalancheProfiles::without);
  EXPECT_FALSE(summary["avalanches"][0].contains("profiles"));
  EXPECT_FALSE(summary["avalanches"][0].contains("peak_profile"));
  EXPECT_EQ(summary["avalanches"][0]["mobilised"], 42);
  EXPECT_EQ(api::avalanches_to_csv(doc),
            "index,theta_start,theta_stop,hysteresis,start_step,stop_step,duration,peak_energy,"
            "theta_peak,peak_time,energy_released,mobilised,flowing_depth,height_before,"
            "height_after,rest_theta,arrested,aftershocks\r\n"
            "0,20.5,18.25,2.25,100,400,3.0,0.125,20.0,1.5,2.0,42,6.5,10.0,9.75,17.0,1,3\r\n");
  EXPECT_EQ(api::avalanches_to_csv(api::avalanches_to_json({}, TiltEnd::onset)),
            "index,theta_start,theta_stop,hysteresis,start_step,stop_step,duration,peak_energy,"
            "theta_peak,peak_time,energy_released,mobilised,flowing_depth,height_before,"
            "height_after,rest_theta,arrested,aftershocks\r\n");
}

TEST(Csv, SeriesHasOneRowPerKeptPoint) {
  std::vector<SeriesPoint> series(3);
  for (int k = 0; k < 3; ++k) {
    series[k].step = 10 * static_cast<std::int64_t>(k);
    series[k].theta = 0.1 * k;
    series[k].mean_eta = 0.25;
    series[k].kinetic_energy = 1e-9;
    series[k].contacts = 100 + k;
    series[k].sweeps = 5;
    series[k].residual = 2.5e-5;
    series[k].converged = k != 1;
    series[k].penetration = 0.0;
  }
  const std::string csv = api::series_to_csv(api::series_to_json(series, 2));
  EXPECT_EQ(
      csv,
      "step,theta,mean_eta,kinetic_energy,contacts,iterations,residual,converged,penetration\r\n"
      "0,0.0,0.25,1e-09,100,5,2.5e-05,1,0.0\r\n"
      "20,0.2,0.25,1e-09,102,5,2.5e-05,1,0.0\r\n");
}

TEST(Csv, TextureHasOneRowPerXiAndEmptyFieldsForUndefinedValues) {
  const nlohmann::json texture = {{"theta_c", 18.5},
                                  {"xi", {0.0, 0.5, 1.0}},
                                  {"p_xi", {0.125, 0.5, 1.0}},
                                  {"mean_force", {nullptr, 1.25, 1.0}},
                                  {"fabric",
                                   {{"lambda1", {nullptr, 0.6, 0.55}},
                                    {"lambda2", {nullptr, 0.4, 0.45}},
                                    {"anisotropy", {nullptr, 0.4, 0.2}},
                                    {"direction", {nullptr, -45.0, 89.5}}}}};
  EXPECT_EQ(
      api::texture_to_csv(texture),
      "xi,p_xi,mean_force,fabric_lambda1,fabric_lambda2,fabric_anisotropy,fabric_direction\r\n"
      "0.0,0.125,,,,,\r\n"
      "0.5,0.5,1.25,0.6,0.4,0.4,-45.0\r\n"
      "1.0,1.0,1.0,0.55,0.45,0.2,89.5\r\n");
}

// Every field is printed so that it reads back to the same double.
TEST(Csv, NumbersReadBackExactly) {
  std::vector<SeriesPoint> series(1);
  series[0].theta = 18.780000000000001;
  series[0].kinetic_energy = 1.0 / 3.0;
  series[0].residual = 6.02214076e-23;
  const std::string csv = api::series_to_csv(api::series_to_json(series));
  std::istringstream lines(csv);
  std::string header, row;
  std::getline(lines, header);
  std::getline(lines, row);
  std::vector<std::string> fields;
  std::istringstream cells(row);
  for (std::string cell; std::getline(cells, cell, ',');) fields.push_back(cell);
  ASSERT_EQ(fields.size(), 9u);
  EXPECT_EQ(std::strtod(fields[1].c_str(), nullptr), series[0].theta);
  EXPECT_EQ(std::strtod(fields[3].c_str(), nullptr), series[0].kinetic_energy);
  EXPECT_EQ(std::strtod(fields[6].c_str(), nullptr), series[0].residual);
}

}  // namespace
}  // namespace nscd
