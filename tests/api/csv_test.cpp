// The CSV downloads: a header row, one row per point, nulls as empty fields, numbers that read
// back to the same doubles; checked against texts written by hand.
#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "nscd/api/csv.hpp"
#include "nscd/api/texture_json.hpp"

namespace nscd {
namespace {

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
