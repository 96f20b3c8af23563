// The result documents: the texture of SPEC section 4 key for key, the series columns and their
// downsampling, the network view; nulls for undefined values and for non-finite numbers.
#include "nscd/api/texture_json.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace nscd::api {
namespace {

using nlohmann::json;

std::set<std::string> keys_of(const json& object) {
  std::set<std::string> keys;
  for (const auto& [key, value] : object.items()) keys.insert(key);
  return keys;
}

/// A report like analyse_texture's, with a few empty subsets near xi = 0.
TextureReport hand_made_report() {
  TextureReport report;
  report.theta_c = 20.5;
  report.window_low = 17.5;
  report.window_high = 20.5;
  report.snapshots = 31;
  report.contacts = 123456;
  report.includes_base_contacts = true;
  report.mean_eta = 0.41;
  for (int i = 0; i <= 100; ++i) {
    const double xi = i / 100.0;
    report.xi.push_back(xi);
    report.p_xi.push_back(0.18 + 0.82 * xi);
    if (i < 3) {
      report.mean_force.push_back(std::nullopt);
      report.fabric.push_back(std::nullopt);
    } else {
      report.mean_force.push_back(0.5 + xi);
      report.fabric.push_back(PrincipalValues{0.6, 0.4, 0.2, 40.0 - xi});
    }
  }
  report.fabric_all = PrincipalValues{0.55, 0.45, 0.1, -60.0};
  report.stress = PrincipalValues{1.2, 0.4, 0.8, -50.0};
  report.gravity_direction_degrees = -69.5;
  for (int k = 0; k < 18; ++k) {
    report.eta_polar.phi_degrees.push_back(-85.0 + 10.0 * k);
    report.eta_polar.eta.push_back(k == 4 ? std::nullopt : std::optional<double>(0.1 * k / 2));
    report.eta_polar.count.push_back(k == 4 ? 0 : 100 + k);
  }
  report.force_pdf.xi = 0.05;
  report.force_pdf.edges = {0.0, 0.05, 0.1, 0.15};
  report.force_pdf.density = {2.0, 6.0, 12.0};
  report.weak_fraction_c005 = 0.9;
  report.very_weak_fraction_c005 = 0.3;
  report.strong_fraction = 0.35;
  report.high_mobilisation_fraction = 0.2;
  report.intermediate_fraction = 0.4;
  report.low_mobilisation_fraction = 0.4;
  report.anisotropy_min_xi = 0.7;
  report.anisotropy_min = 0.01;
  return report;
}

const std::set<std::string> kSpecKeys{"theta_c",
                                      "window",
                                      "snapshots",
                                      "contacts",
                                      "mean_eta",
                                      "xi",
                                      "p_xi",
                                      "mean_force",
                                      "fabric",
                                      "fabric_all",
                                      "stress_direction",
                                      "gravity_direction",
                                      "eta_polar",
                                      "force_pdf",
                                      "weak_fraction_c005",
                                      "very_weak_fraction_c005",
                                      "strong_fraction"};
const std::set<std::string> kExtraKeys{"includes_base_contacts", "stress", "groups",
                                       "anisotropy_min"};
const std::set<std::string> kPrincipalKeys{"lambda1", "lambda2", "anisotropy", "direction"};

TEST(TextureJson, HasExactlyTheSpecKeysAndTheExtras) {
  const json doc = texture_to_json(hand_made_report());
  std::set<std::string> expected = kSpecKeys;
  expected.insert(kExtraKeys.begin(), kExtraKeys.end());
  EXPECT_EQ(keys_of(doc), expected);
  EXPECT_EQ(keys_of(doc["fabric"]), kPrincipalKeys);
  EXPECT_EQ(keys_of(doc["fabric_all"]), kPrincipalKeys);
  EXPECT_EQ(keys_of(doc["stress"]), kPrincipalKeys);
  EXPECT_EQ(keys_of(doc["eta_polar"]), (std::set<std::string>{"phi", "eta", "count"}));
  EXPECT_EQ(keys_of(doc["force_pdf"]), (std::set<std::string>{"xi", "edges", "density"}));
  EXPECT_EQ(keys_of(doc["groups"]),
            (std::set<std::string>{"high_mobilisation", "intermediate", "low_mobilisation"}));
  EXPECT_EQ(keys_of(doc["anisotropy_min"]), (std::set<std::string>{"xi", "value"}));
}

TEST(TextureJson, CarriesTheValues) {
  const json doc = texture_to_json(hand_made_report());
  EXPECT_EQ(doc["theta_c"], 20.5);
  EXPECT_EQ(doc["window"], json::array({17.5, 20.5}));
  EXPECT_EQ(doc["snapshots"], 31);
  EXPECT_EQ(doc["contacts"], 123456);
  EXPECT_EQ(doc["mean_eta"], 0.41);
  EXPECT_EQ(doc["xi"][50], 0.5);
  EXPECT_EQ(doc["p_xi"][0], 0.18);
  EXPECT_EQ(doc["mean_force"][10], 0.6);
  EXPECT_EQ(doc["fabric"]["direction"][10], 40.0 - 0.1);
  EXPECT_EQ(doc["fabric"]["anisotropy"][10], 0.2);
  EXPECT_EQ(doc["fabric_all"]["direction"], -60.0);
  EXPECT_EQ(doc["stress_direction"], -50.0);
  EXPECT_EQ(doc["stress"]["lambda1"], 1.2);
  EXPECT_EQ(doc["gravity_direction"], -69.5);
  EXPECT_EQ(doc["eta_polar"]["phi"][0], -85.0);
  EXPECT_EQ(doc["eta_polar"]["count"][5], 105);
  EXPECT_EQ(doc["force_pdf"]["xi"], 0.05);
  EXPECT_EQ(doc["force_pdf"]["edges"].size(), doc["force_pdf"]["density"].size() + 1);
  EXPECT_EQ(doc["weak_fraction_c005"], 0.9);
  EXPECT_EQ(doc["very_weak_fraction_c005"], 0.3);
  EXPECT_EQ(doc["strong_fraction"], 0.35);
  EXPECT_EQ(doc["includes_base_contacts"], true);
  EXPECT_EQ(doc["groups"]["high_mobilisation"], 0.2);
  EXPECT_EQ(doc["anisotropy_min"]["xi"], 0.7);
  EXPECT_EQ(doc["anisotropy_min"]["value"], 0.01);
}

TEST(TextureJson, ArraysAreIndexedLikeXi) {
  const json doc = texture_to_json(hand_made_report());
  ASSERT_EQ(doc["xi"].size(), 101u);
  EXPECT_EQ(doc["p_xi"].size(), 101u);
  EXPECT_EQ(doc["mean_force"].size(), 101u);
  for (const std::string& key : kPrincipalKeys) EXPECT_EQ(doc["fabric"][key].size(), 101u);
  const std::size_t sectors = doc["eta_polar"]["phi"].size();
  EXPECT_EQ(sectors, 18u);
  EXPECT_EQ(doc["eta_polar"]["eta"].size(), sectors);
  EXPECT_EQ(doc["eta_polar"]["count"].size(), sectors);
}

TEST(TextureJson, ShortArraysArePaddedWithNull) {
  TextureReport report = hand_made_report();
  report.p_xi.resize(50);
  report.mean_force.resize(10);
  report.fabric.resize(3);
  report.eta_polar.count.resize(2);
  const json doc = texture_to_json(report);
  EXPECT_EQ(doc["p_xi"].size(), 101u);
  EXPECT_TRUE(doc["p_xi"][50].is_null());
  EXPECT_EQ(doc["mean_force"].size(), 101u);
  EXPECT_EQ(doc["fabric"]["lambda1"].size(), 101u);
  EXPECT_TRUE(doc["fabric"]["lambda1"][100].is_null());
  EXPECT_EQ(doc["eta_polar"]["count"].size(), 18u);
  EXPECT_TRUE(doc["eta_polar"]["count"][17].is_null());
}

TEST(TextureJson, EmptySubsetsAreNull) {
  const json doc = texture_to_json(hand_made_report());
  EXPECT_TRUE(doc["mean_force"][0].is_null());
  for (const std::string& key : kPrincipalKeys) {
    EXPECT_TRUE(doc["fabric"][key][2].is_null()) << key;
    EXPECT_FALSE(doc["fabric"][key][3].is_null()) << key;
  }
  EXPECT_TRUE(doc["eta_polar"]["eta"][4].is_null());
  EXPECT_EQ(doc["eta_polar"]["count"][4], 0);
}

TEST(TextureJson, EveryOptionalLeftEmptyIsNull) {
  TextureReport report;  // no avalanche, no contacts
  report.xi = {0.0, 0.5, 1.0};
  report.p_xi = {0.0, 0.0, 0.0};
  report.mean_force.assign(3, std::nullopt);
  report.fabric.assign(3, std::nullopt);
  const json doc = texture_to_json(report);
  std::set<std::string> expected = kSpecKeys;
  expected.insert(kExtraKeys.begin(), kExtraKeys.end());
  EXPECT_EQ(keys_of(doc), expected);
  for (const char* key : {"theta_c", "mean_eta", "stress_direction", "weak_fraction_c005",
                          "very_weak_fraction_c005", "strong_fraction"}) {
    EXPECT_TRUE(doc[key].is_null()) << key;
  }
  for (const std::string& key : kPrincipalKeys) {
    EXPECT_TRUE(doc["fabric_all"][key].is_null()) << key;
    EXPECT_TRUE(doc["stress"][key].is_null()) << key;
    EXPECT_EQ(doc["fabric"][key], json::array({nullptr, nullptr, nullptr})) << key;
  }
  for (const char* key : {"high_mobilisation", "intermediate", "low_mobilisation"}) {
    EXPECT_TRUE(doc["groups"][key].is_null()) << key;
  }
  EXPECT_TRUE(doc["anisotropy_min"]["xi"].is_null());
  EXPECT_TRUE(doc["anisotropy_min"]["value"].is_null());
  EXPECT_EQ(doc["mean_force"], json::array({nullptr, nullptr, nullptr}));
  EXPECT_EQ(doc["eta_polar"]["phi"], json::array());
}

TEST(TextureJson, NonFiniteNumbersBecomeNull) {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  TextureReport report = hand_made_report();
  report.theta_c = kNan;
  report.mean_eta = kInf;
  report.p_xi[7] = -kInf;
  report.mean_force[8] = kNan;
  report.fabric[9] = PrincipalValues{kNan, 0.4, kNan, 10.0};
  report.stress = PrincipalValues{1.0, 0.5, 0.5, kNan};
  report.window_low = kNan;
  report.gravity_direction_degrees = kInf;
  report.force_pdf.density[1] = kNan;
  report.strong_fraction = kNan;
  const json doc = texture_to_json(report);
  EXPECT_TRUE(doc["theta_c"].is_null());
  EXPECT_TRUE(doc["mean_eta"].is_null());
  EXPECT_TRUE(doc["p_xi"][7].is_null());
  EXPECT_TRUE(doc["mean_force"][8].is_null());
  EXPECT_TRUE(doc["fabric"]["lambda1"][9].is_null());
  EXPECT_EQ(doc["fabric"]["lambda2"][9], 0.4);
  EXPECT_TRUE(doc["stress_direction"].is_null());
  EXPECT_TRUE(doc["stress"]["direction"].is_null());
  EXPECT_TRUE(doc["window"][0].is_null());
  EXPECT_TRUE(doc["gravity_direction"].is_null());
  EXPECT_TRUE(doc["force_pdf"]["density"][1].is_null());
  EXPECT_TRUE(doc["strong_fraction"].is_null());
  // The text is valid JSON and reads back the same.
  const std::string text = doc.dump();
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(text.find("inf"), std::string::npos);
  EXPECT_EQ(json::parse(text), doc);
}

std::vector<SeriesPoint> make_series(int n) {
  std::vector<SeriesPoint> series;
  series.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    series.push_back(
        SeriesPoint{i, 1e-3 * i, 0.3, 1e-6 * i, 1000 + i, 20 + i, 1e-5, i % 2 == 0, 1e-4 * i});
  }
  return series;
}

TEST(TextureJson, SeriesColumnsKeepEveryPointByDefault) {
  const std::vector<SeriesPoint> series = make_series(5);
  const json doc = series_to_json(series);
  EXPECT_EQ(keys_of(doc), (std::set<std::string>{"every", "step", "theta", "mean_eta",
                                                 "kinetic_energy", "contacts", "iterations",
                                                 "residual", "converged", "penetration"}));
  EXPECT_EQ(doc["every"], 1);
  EXPECT_EQ(doc["step"], json::array({0, 1, 2, 3, 4}));
  EXPECT_EQ(doc["iterations"], json::array({20, 21, 22, 23, 24}));
  EXPECT_EQ(doc["contacts"][4], 1004);
  EXPECT_EQ(doc["theta"][2], 2e-3);
  EXPECT_EQ(doc["kinetic_energy"][3], 3e-6);
  EXPECT_EQ(doc["residual"][0], 1e-5);
  EXPECT_EQ(doc["mean_eta"][1], 0.3);
  EXPECT_EQ(doc["converged"], json::array({true, false, true, false, true}));
  EXPECT_EQ(doc["penetration"][2], 2e-4);
}

TEST(TextureJson, SeriesDownsamplingKeepsTheLastPoint) {
  const std::vector<SeriesPoint> series = make_series(10);
  EXPECT_EQ(series_to_json(series, 3)["step"], json::array({0, 3, 6, 9}));  // 9 is on the grid
  EXPECT_EQ(series_to_json(series, 4)["step"], json::array({0, 4, 8, 9}));
  EXPECT_EQ(series_to_json(series, 100)["step"], json::array({0, 9}));
  EXPECT_EQ(series_to_json(series, INT_MAX)["step"], json::array({0, 9}));
  EXPECT_EQ(series_to_json(series, 0)["every"], 1);
  EXPECT_EQ(series_to_json(series, -5)["step"].size(), 10u);
  const json doc = series_to_json(series, 4);
  for (const char* key : {"theta", "mean_eta", "kinetic_energy", "contacts", "iterations",
                          "residual", "converged", "penetration"}) {
    EXPECT_EQ(doc[key].size(), 4u) << key;
  }
  EXPECT_EQ(doc["iterations"][3], 29);
  EXPECT_EQ(series_to_json(make_series(1), 5)["step"], json::array({0}));
}

TEST(TextureJson, EmptySeriesHasEmptyColumns) {
  const json doc = series_to_json({}, 10);
  EXPECT_EQ(doc["every"], 10);
  EXPECT_EQ(doc["step"], json::array());
  EXPECT_EQ(doc["residual"], json::array());
}

TEST(TextureJson, SeriesNaNMapsToNull) {
  std::vector<SeriesPoint> series = make_series(3);
  series[1].residual = std::numeric_limits<double>::quiet_NaN();
  series[2].kinetic_energy = std::numeric_limits<double>::infinity();
  const json doc = series_to_json(series);
  EXPECT_TRUE(doc["residual"][1].is_null());
  EXPECT_TRUE(doc["kinetic_energy"][2].is_null());
  EXPECT_EQ(json::parse(doc.dump()), doc);
}

TEST(TextureJson, NetworkColumns) {
  NetworkView view;
  view.theta_degrees = 19.0;
  view.width = 200.0;
  view.grains = {GrainRecord{Vec2(1.0, 0.0), 0.5, true}, GrainRecord{Vec2(1.5, 0.9), 0.45, false},
                 GrainRecord{Vec2(2.5, 1.0), 0.55, false}};
  view.contacts = {NetworkContact{0, 1, 1.3, 0.2},
                   NetworkContact{1, 2, 0.4, std::numeric_limits<double>::quiet_NaN()}};
  const json doc = network_to_json(view);
  EXPECT_EQ(keys_of(doc), (std::set<std::string>{"theta", "width", "grains", "contacts"}));
  EXPECT_EQ(keys_of(doc["grains"]), (std::set<std::string>{"x", "y", "r", "fixed"}));
  EXPECT_EQ(keys_of(doc["contacts"]), (std::set<std::string>{"a", "b", "force", "eta"}));
  EXPECT_EQ(doc["theta"], 19.0);
  EXPECT_EQ(doc["width"], 200.0);
  EXPECT_EQ(doc["grains"]["x"], json::array({1.0, 1.5, 2.5}));
  EXPECT_EQ(doc["grains"]["y"], json::array({0.0, 0.9, 1.0}));
  EXPECT_EQ(doc["grains"]["r"], json::array({0.5, 0.45, 0.55}));
  EXPECT_EQ(doc["grains"]["fixed"], json::array({true, false, false}));
  EXPECT_EQ(doc["contacts"]["a"], json::array({0, 1}));
  EXPECT_EQ(doc["contacts"]["b"], json::array({1, 2}));
  EXPECT_EQ(doc["contacts"]["force"], json::array({1.3, 0.4}));
  EXPECT_EQ(doc["contacts"]["eta"][0], 0.2);
  EXPECT_TRUE(doc["contacts"]["eta"][1].is_null());
}

}  // namespace
}  // namespace nscd::api
