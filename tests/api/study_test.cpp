// Studies: the body's validation (every bad field named, the cap on runs), the expansion of
// axes and points into runs, and the aggregates against values computed by hand.
#include "nscd/api/study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "support/field_errors.hpp"

namespace nscd::api {
namespace {

using test_support::fields_of;
using test_support::message_for;

using nlohmann::json;

// The errors of parsing and expanding `body`, empty when both succeed.
Status errors_of(const json& body) {
  Result<StudySpec> spec = parse_study_spec(body);
  if (!spec.ok()) return spec.status();
  Result<std::vector<StudyRun>> runs = expand_study(spec.value());
  return runs.ok() ? Status() : runs.status();
}

std::vector<StudyRun> runs_of(const json& body) {
  Result<StudySpec> spec = parse_study_spec(body);
  EXPECT_TRUE(spec.ok()) << spec.status().to_string();
  if (!spec.ok()) return {};
  Result<std::vector<StudyRun>> runs = expand_study(spec.value());
  EXPECT_TRUE(runs.ok()) << runs.status().to_string();
  return runs.ok() ? std::move(runs).value() : std::vector<StudyRun>{};
}

TEST(StudySpec, NamesEveryBadFieldOfTheBody) {
  const Status status = errors_of(json::parse(R"({
    "name": 3, "colour": "red",
    "base": {"name": "x", "grains": 5},
    "vary": {"friction": [0.3, 0.5, 0.3], "seed": [], "zz": [1], "name": ["a"]},
    "points": [{"friction": 1.0}, 7, {"nonsense": 1}]
  })"));
  EXPECT_EQ(fields_of(status),
            (std::set<std::string>{"name", "colour", "base.name", "base.grains", "vary.friction[2]",
                                   "vary.seed", "vary.zz", "vary.name", "points[0].friction",
                                   "points[1]", "points[2].nonsense"}));
  EXPECT_EQ(message_for(status, "vary.friction[2]"), "repeats the value at [0]");
  EXPECT_EQ(message_for(status, "colour"), "unknown field");
  EXPECT_EQ(message_for(status, "base.grains"), "must be an integer in [10, 20000]");
}

TEST(StudySpec, WantsAxesOrPointsAndAnObject) {
  EXPECT_EQ(fields_of(errors_of(json::object())), (std::set<std::string>{"vary"}));
  EXPECT_EQ(fields_of(errors_of(json::array())), (std::set<std::string>{""}));
  EXPECT_EQ(fields_of(errors_of({{"vary", {1, 2}}, {"points", {{"a", 1}}}})),
            (std::set<std::string>{"vary", "points"}));
}

TEST(StudySpec, NamesTheRunOfAValueOutOfRange) {
  const Status status = errors_of({{"vary", {{"friction", {0.3, 5.0}}, {"seed", {1, 2}}}},
                                   {"points", {{{"grains", 100}}, {{"grains", 3}}}}});
  EXPECT_EQ(fields_of(status), (std::set<std::string>{"vary.friction[1]", "points[1].grains"}));
  EXPECT_EQ(message_for(status, "vary.friction[1]"), "must be a number in [0, 2]");
}

TEST(StudySpec, ABoundAcrossFieldsNamesTheValuesThatBrokeIt) {
  const Status status =
      errors_of({{"base", {{"theta_max", 30}}}, {"vary", {{"theta_start", {5, 50}}}}});
  ASSERT_EQ(fields_of(status), (std::set<std::string>{"base.theta_max"}));
  EXPECT_NE(message_for(status, "base.theta_max").find("(with theta_start=50)"), std::string::npos)
      << message_for(status, "base.theta_max");
}

TEST(StudySpec, CapsTheNumberOfRuns) {
  json friction = json::array();
  json seeds = json::array();
  for (int i = 0; i < 10; ++i) friction.push_back(0.1 * (i + 1));
  for (int i = 0; i < 20; ++i) seeds.push_back(i + 1);
  EXPECT_EQ(runs_of({{"vary", {{"friction", friction}, {"seed", seeds}}}}).size(), kMaxStudyRuns);

  seeds.push_back(21);
  const Status status = errors_of({{"vary", {{"friction", friction}, {"seed", seeds}}}});
  ASSERT_EQ(fields_of(status), (std::set<std::string>{"vary"}));
  EXPECT_EQ(message_for(status, "vary"),
            "the study would have 210 runs (10 friction x 21 seed); at most 200");

  // A product far beyond any integer is refused the same way, not overflowed.
  json many = json::object();
  for (const char* field : {"friction", "seed", "grains", "width", "window", "theta_max"}) {
    json values = json::array();
    for (int i = 0; i < 200; ++i) values.push_back(i + 10);
    many[field] = values;
  }
  EXPECT_EQ(fields_of(errors_of({{"vary", many}})), (std::set<std::string>{"vary"}));
  json points = json::array();
  for (int i = 0; i < 101; ++i) points.push_back({{"grains", 100 + i}});
  EXPECT_EQ(fields_of(errors_of({{"points", points}, {"vary", {{"seed", {1, 2}}}}})),
            (std::set<std::string>{"vary"}));
}

TEST(StudySpec, ExpandsPointsThenAxesWithTheSeedLast) {
  const std::vector<StudyRun> runs =
      runs_of(json::parse(R"({"name": "mu", "base": {"grains": 2000, "width": 50},
        "vary": {"seed": [1, 2], "friction": [0.2, 0.8]},
        "points": [{"size_ratio": 1.5}, {"size_ratio": 2.0}]})"));
  ASSERT_EQ(runs.size(), 8u);
  const std::vector<std::string> names = {
      "mu size_ratio=1.5 friction=0.2 seed=1", "mu size_ratio=1.5 friction=0.2 seed=2",
      "mu size_ratio=1.5 friction=0.8 seed=1", "mu size_ratio=1.5 friction=0.8 seed=2",
      "mu size_ratio=2.0 friction=0.2 seed=1", "mu size_ratio=2.0 friction=0.2 seed=2",
      "mu size_ratio=2.0 friction=0.8 seed=1", "mu size_ratio=2.0 friction=0.8 seed=2"};
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i].params.name, names[i]);
    EXPECT_EQ(runs[i].params.grains, 2000);
    EXPECT_EQ(runs[i].params.width, 50.0);
  }
  EXPECT_EQ(runs[5].params.size_ratio, 2.0);
  EXPECT_EQ(runs[5].params.friction, 0.2);
  EXPECT_EQ(runs[5].params.seed, 2u);
  EXPECT_EQ(runs[5].point, json::parse(R"({"size_ratio": 2.0, "friction": 0.2, "seed": 2})"));

  Result<StudySpec> spec = parse_study_spec(json::parse(R"({"vary": {"seed": [1], "grains": [20]},
                                                           "points": [{"width": 10}]})"));
  ASSERT_TRUE(spec.ok());
  EXPECT_EQ(spec.value().axes, (std::vector<std::string>{"width", "grains", "seed"}));
}

TEST(StudySpec, PointsHoldTheRunsValuesAsTheParametersDo) {
  // 2000.0 is the integer 2000 once read: the point says so.
  const std::vector<StudyRun> runs = runs_of({{"vary", {{"grains", {2000.0}}}}});
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(runs[0].point["grains"].is_number_integer());
  EXPECT_EQ(runs[0].params.name, "grains=2000");
}

TEST(StudyStatistics, StudentQuantiles) {
  EXPECT_NEAR(student_t_975(1), 12.7062, 1e-4);
  EXPECT_NEAR(student_t_975(2), 4.3027, 1e-4);
  EXPECT_NEAR(student_t_975(30), 2.0423, 1e-4);
  // Beyond the table (published values).
  EXPECT_NEAR(student_t_975(40), 2.0211, 1e-4);
  EXPECT_NEAR(student_t_975(60), 2.0003, 1e-4);
  EXPECT_NEAR(student_t_975(120), 1.9799, 1e-4);
  EXPECT_TRUE(std::isnan(student_t_975(0)));
}

TEST(StudyStatistics, MeanDeviationAndIntervalByHand) {
  // 1, 2, 3, 4: mean 2.5, sd sqrt(5/3) = 1.290994, half-width 3.1824 x 1.290994 / 2.
  const json four = sample_statistics({1.0, 2.0, 3.0, 4.0});
  EXPECT_EQ(four["n"], 4);
  EXPECT_DOUBLE_EQ(four["mean"].get<double>(), 2.5);
  EXPECT_NEAR(four["sd"].get<double>(), 1.2909944, 1e-7);
  EXPECT_NEAR(four["ci95"][0].get<double>(), 2.5 - 2.0542304, 1e-6);
  EXPECT_NEAR(four["ci95"][1].get<double>(), 2.5 + 2.0542304, 1e-6);

  const json one = sample_statistics({7.0});
  EXPECT_DOUBLE_EQ(one["mean"].get<double>(), 7.0);
  EXPECT_TRUE(one["sd"].is_null());
  EXPECT_TRUE(one["ci95"].is_null());
  const json none = sample_statistics({});
  EXPECT_EQ(none["n"], 0);
  EXPECT_TRUE(none["mean"].is_null());
}

// A texture document with the fields a summary reads; p_xi and a_xi on a 3-value grid.
json texture(double theta_c, double p0, double p005, double a0, double direction) {
  return {{"theta_c", theta_c},
          {"xi", {0.0, 0.05, 1.0}},
          {"p_xi", {p0, p005, 1.0}},
          {"fabric", {{"anisotropy", {a0, 0.1, 0.2}}}},
          {"fabric_all", {{"anisotropy", 0.25}, {"direction", direction}}},
          {"stress_direction", -45.0},
          {"weak_fraction_c005", 0.9},
          {"groups", {{"low_mobilisation", 0.4}}}};
}

TEST(StudySummary, AggregatesEachPointOverItsSucceededSeeds) {
  std::vector<StudyRunResult> runs = {
      {"r1", "succeeded", {{"friction", 0.2}, {"seed", 1}}, texture(18.0, 0.10, 0.12, 0.6, -89)},
      {"r2", "succeeded", {{"friction", 0.2}, {"seed", 2}}, texture(20.0, 0.14, 0.16, 0.8, 89)},
      {"r3", "failed", {{"friction", 0.2}, {"seed", 3}}, nullptr},
      {"r4", "succeeded", {{"friction", 0.8}, {"seed", 1}}, texture(25.0, 0.05, 0.07, 0.5, -50)},
  };
  runs[3].texture["theta_c"] = nullptr;  // no avalanche: no theta_c, the rest counts
  // The clusters' numbers come from the runs' results: exponents 0.5 and 0.9, peaks 4 and 6.
  runs[0].result = {{"cluster_exponent", 0.5}, {"susceptibility_peak", 4.0}};
  runs[1].result = {{"cluster_exponent", 0.9}, {"susceptibility_peak", 6.0}};
  runs[3].result = {{"cluster_exponent", nullptr}, {"susceptibility_peak", 2.0}};
  const json summary = summarise_study({"friction", "seed"}, runs);

  EXPECT_EQ(summary["axes"], json::array({"friction"}));
  EXPECT_EQ(summary["xi"], json::parse("[0.0, 0.05, 1.0]"));
  ASSERT_EQ(summary["points"].size(), 2u);
  const json& low = summary["points"][0];
  EXPECT_EQ(low["point"], json({{"friction", 0.2}}));
  EXPECT_EQ(low["runs"], 3);
  EXPECT_EQ(low["succeeded"], 2);
  EXPECT_EQ(low["run_ids"], json::array({"r1", "r2"}));
  // theta_c 18 and 20: mean 19, sd sqrt(2), half-width 12.7062 x sqrt(2) / sqrt(2) = 12.7062.
  const json& theta = low["stats"]["theta_c"];
  EXPECT_EQ(theta["n"], 2);
  EXPECT_DOUBLE_EQ(theta["mean"].get<double>(), 19.0);
  EXPECT_NEAR(theta["sd"].get<double>(), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(theta["ci95"][0].get<double>(), 19.0 - 12.7062, 1e-9);
  EXPECT_NEAR(low["stats"]["p_xi_0"]["mean"].get<double>(), 0.12, 1e-12);
  EXPECT_NEAR(low["stats"]["p_xi_005"]["mean"].get<double>(), 0.14, 1e-12);
  EXPECT_NEAR(low["stats"]["a_0"]["mean"].get<double>(), 0.7, 1e-12);
  // -89 and 89 degrees are two degrees apart across the vertical: the mean is 90, sd sqrt(2).
  EXPECT_NEAR(low["stats"]["fabric_direction"]["mean"].get<double>(), 90.0, 1e-12);
  EXPECT_NEAR(low["stats"]["fabric_direction"]["sd"].get<double>(), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(low["p_xi_mean"][0].get<double>(), 0.12, 1e-12);
  EXPECT_NEAR(low["a_xi_mean"][0].get<double>(), 0.7, 1e-12);
  EXPECT_NEAR(low["a_xi_mean"][2].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(low["stats"]["cluster_exponent"]["mean"].get<double>(), 0.7, 1e-12);
  EXPECT_NEAR(low["stats"]["cluster_exponent"]["sd"].get<double>(), std::sqrt(0.08), 1e-12);
  EXPECT_DOUBLE_EQ(low["stats"]["susceptibility_peak"]["mean"].get<double>(), 5.0);

  const json& high = summary["points"][1];
  EXPECT_EQ(high["stats"]["theta_c"]["n"], 0);
  EXPECT_TRUE(high["stats"]["theta_c"]["mean"].is_null());
  EXPECT_EQ(high["stats"]["p_xi_0"]["n"], 1);
  EXPECT_DOUBLE_EQ(high["stats"]["fabric_direction"]["mean"].get<double>(), -50.0);
  EXPECT_EQ(high["stats"]["cluster_exponent"]["n"], 0);  // no fit: not counted
  EXPECT_EQ(high["stats"]["susceptibility_peak"]["n"], 1);

  ASSERT_EQ(summary["runs"].size(), 4u);
  EXPECT_EQ(summary["runs"][2]["status"], "failed");
  EXPECT_TRUE(summary["runs"][2]["theta_c"].is_null());
  EXPECT_DOUBLE_EQ(summary["runs"][1]["p_xi_005"].get<double>(), 0.16);
}

// A depth study: theta_c and the first avalanche's theta_stop of each height, two seeds each,
// made from the law with theta_1 = 20, theta_2 = 30, A = 2 (h_stop) and theta_1 = 22,
// theta_2 = 32, A = 3 (h_start): the summary's fits give them back.
TEST(StudySummary, ADepthStudyFitsTheDepthLaw) {
  const auto slope = [](double depth, double theta_1, double theta_2, double a) {
    // theta where a (tan theta_2 - tan theta) / (tan theta - tan theta_1) = depth.
    const double t1 = std::tan(theta_1 * M_PI / 180.0), t2 = std::tan(theta_2 * M_PI / 180.0);
    return std::atan((a * t2 + depth * t1) / (a + depth)) * 180.0 / M_PI;
  };
  std::vector<StudyRunResult> runs;
  for (const double height : {5.0, 10.0, 20.0, 40.0, 80.0}) {
    for (const int seed : {1, 2}) {
      const double spread = seed == 1 ? 0.05 : -0.05;  // the seeds about the law
      const double start = slope(height, 22, 32, 3) + spread;
      const double stop = slope(height, 20, 30, 2) + spread;
      json result = {{"avalanches",
                      {{{"theta_stop", stop}, {"hysteresis", start - stop}, {"arrested", true}}}}};
      std::string id = "h";  // appended piece by piece: GCC 12 warns falsely on chains of +
      id += std::to_string(static_cast<int>(height));
      id += seed == 1 ? "a" : "b";
      runs.push_back({id,
                      "succeeded",
                      {{"height", height}, {"seed", seed}},
                      texture(start, 0.1, 0.12, 0.6, 30),
                      result});
    }
  }
  const json summary = summarise_study({"height", "seed"}, runs);
  EXPECT_NEAR(summary["points"][2]["stats"]["theta_stop"]["mean"].get<double>(),
              slope(20.0, 20, 30, 2), 1e-12);
  const json& stop = summary["depth_law"]["stop"];
  ASSERT_TRUE(stop.is_object()) << summary["depth_law"].dump();
  EXPECT_NEAR(stop["theta_1"].get<double>(), 20.0, 1e-6);
  EXPECT_NEAR(stop["theta_2"].get<double>(), 30.0, 1e-6);
  EXPECT_NEAR(stop["a"].get<double>(), 2.0, 1e-6);
  EXPECT_EQ(stop["points"], 5);
  const json& start = summary["depth_law"]["start"];
  EXPECT_NEAR(start["theta_1"].get<double>(), 22.0, 1e-6);
  EXPECT_NEAR(start["a"].get<double>(), 3.0, 1e-6);
  // A study that does not vary the height has no depth law.
  EXPECT_FALSE(summarise_study({"seed"}, runs).contains("depth_law"));
}

TEST(StudySummary, TheTableIsCsv) {
  const std::vector<StudyRunResult> runs = {
      {"r1", "succeeded", {{"sweep_order", "a,b"}, {"seed", 1}}, texture(18, 0.1, 0.12, 0.6, 30)},
      {"r2", "failed", {{"sweep_order", "a,b"}, {"seed", 2}}, nullptr}};
  const std::string csv =
      study_table_csv(summarise_study({"sweep_order", "seed"}, runs), {"sweep_order", "seed"});
  EXPECT_EQ(csv,
            "id,status,sweep_order,seed,theta_c,p_xi_0,p_xi_005,a_0,a_all,fabric_direction,"
            "stress_direction,weak_fraction_c005,low_mobilisation,cluster_exponent,"
            "susceptibility_peak,theta_stop,hysteresis\r\n"
            "r1,succeeded,\"a,b\",1,18.0,0.1,0.12,0.6,0.25,30.0,-45.0,0.9,0.4,,,,\r\n"
            "r2,failed,\"a,b\",2,,,,,,,,,,,,,\r\n");
}

}  // namespace
}  // namespace nscd::api
