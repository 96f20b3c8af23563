// The wire contract of a run's parameters: defaults, strict parsing, ranges named by their
// JSON field, the mapping to the core's settings, the bed cache key; and the problem envelope.
#include "nscd/api/run_params.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "nscd/api/errors.hpp"
#include "nscd/experiment/bed.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/settings.hpp"
#include "support/field_errors.hpp"

namespace nscd::api {
namespace {

using test_support::fields_in_order;
using test_support::message_for;

using nlohmann::json;

/// The errors of parsing `body` (empty when it parses).
Status errors_of(const json& body) {
  Result<RunParams> parsed = parse_run_params(body);
  if (parsed.ok()) return {};
  return parsed.status();
}

/// A run whose every field differs from the default, and is valid.
RunParams changed_params() {
  RunParams p;
  p.name = "mu = 0.3, ξ test";
  p.seed = 123456789012345ull;
  p.grains = 1234;
  p.size_ratio = 1.25;
  p.width = 64.5;
  p.friction = 0.3;
  p.preparation = Preparation::rain;
  p.rain_intensity = 0.5;
  p.rain_height = 7.5;
  p.preparation_friction = 0.7;
  p.preparation_tolerance = 2e-3;
  p.tilt_rate = 2.5e-3;
  p.time_step = 0.0125;
  p.tolerance = 3e-6;
  p.episode_tolerance = 5e-4;
  p.snapshot_tolerance = 1e-6;
  p.max_iterations = 777;
  p.check_every = 7;
  p.theta_start = 12.5;
  p.theta_max = 33.3;
  p.window = 2.5;
  p.snapshot_every = 0.05;
  p.survey_every = 1.25;
  p.critical_xi = 0.05;
  p.series_every = 9;
  p.settle_energy = 2e-8;
  p.settle_time = 2.5;
  p.onset_energy = 3.3e-5;
  p.onset_flow_energy = 4e-3;
  p.onset_persistence_time = 0.4;
  p.onset_run_past_time = 1.5;
  p.sweep_order = SweepOrder::shuffled;
  p.convergence_norm = ConvergenceNorm::quad;
  p.bed = "0123456789abcdef";
  return p;
}

TEST(RunParams, DefaultsAreThePapersValues) {
  const RunParams p;
  EXPECT_EQ(p.name, "");
  EXPECT_EQ(p.seed, 1u);
  EXPECT_EQ(p.grains, 8000);
  EXPECT_EQ(p.size_ratio, 1.5);
  EXPECT_EQ(p.width, 200.0);
  EXPECT_EQ(p.friction, 0.5);
  EXPECT_EQ(p.preparation_friction, 0.1);
  EXPECT_EQ(p.preparation_tolerance, 1e-3);
  EXPECT_EQ(p.tilt_rate, 1e-3);
  EXPECT_EQ(p.time_step, 0.0031);
  EXPECT_EQ(p.tolerance, 3e-4);
  EXPECT_EQ(p.episode_tolerance, 1e-3);
  EXPECT_EQ(p.snapshot_tolerance, 1e-4);
  EXPECT_EQ(p.max_iterations, 2000);
  EXPECT_EQ(p.check_every, 5);
  EXPECT_EQ(p.theta_start, 0.0);
  EXPECT_EQ(p.theta_max, 40.0);
  EXPECT_EQ(p.window, 3.0);
  EXPECT_EQ(p.snapshot_every, 0.1);
  EXPECT_EQ(p.series_every, 1);
  EXPECT_EQ(p.settle_energy, 1e-7);
  EXPECT_EQ(p.settle_time, 1.0);
  EXPECT_EQ(p.onset_energy, 1e-3);
  EXPECT_EQ(p.onset_flow_energy, 1e-2);
  EXPECT_EQ(p.onset_persistence_time, 1.0);
  EXPECT_EQ(p.onset_run_past_time, 0.5);
  EXPECT_EQ(p.preparation, Preparation::deposit);  // docs/preparation.md
  EXPECT_EQ(p.sweep_order, SweepOrder::ordered);
  EXPECT_EQ(p.convergence_norm, ConvergenceNorm::quad_and_maximum);
  EXPECT_EQ(p.bed, "");
  EXPECT_EQ(p.survey_every, 0.5);
  EXPECT_EQ(p.critical_xi, 0.0);
  EXPECT_TRUE(validate(p).ok()) << validate(p).to_string();
}

TEST(RunParams, EmptyBodyGivesTheDefaults) {
  Result<RunParams> parsed = parse_run_params(json::object());
  ASSERT_TRUE(parsed.ok()) << parsed.status().to_string();
  EXPECT_EQ(parsed.value(), RunParams{});
}

TEST(RunParams, NullTakesTheDefault) {
  Result<RunParams> parsed = parse_run_params({{"grains", nullptr}, {"name", nullptr}});
  ASSERT_TRUE(parsed.ok()) << parsed.status().to_string();
  EXPECT_EQ(parsed.value(), RunParams{});
}

// The defaults written out by hand: the paper's bed and protocol (8000 grains of size ratio
// 1.5 on 200 D, mu 0.5, 1e-3 degree per step of h = 0.0031, a 3-degree window) and the
// solver's and the analyses' settings of README's table. A default changed in the code fails
// here until it is changed here too, on purpose.
TEST(RunParams, DefaultParamsJsonHasEveryFieldWithItsDefault) {
  const json expected = {{"arrest_time_max", 300.0},
                         {"bed", ""},
                         {"check_every", 5},
                         {"convergence_norm", "qm16"},
                         {"critical_xi", 0.0},
                         {"cycles", 0},
                         {"episode_tolerance", 1e-3},
                         {"friction", 0.5},
                         {"grains", 8000},
                         {"height", 0.0},
                         {"hold_time", 0.0},
                         {"max_iterations", 2000},
                         {"name", ""},
                         {"onset_energy", 1e-3},
                         {"onset_flow_energy", 1e-2},
                         {"onset_persistence_time", 1.0},
                         {"onset_run_past_time", 0.5},
                         {"preparation", "deposit"},
                         {"preparation_friction", 0.1},
                         {"preparation_tolerance", 1e-3},
                         {"seed", 1},
                         {"series_every", 1},
                         {"settle_energy", 1e-7},
                         {"settle_time", 1.0},
                         {"size_ratio", 1.5},
                         {"snapshot_every", 0.1},
                         {"snapshot_tolerance", 1e-4},
                         {"solver", "nlgs"},
                         {"survey_every", 0.5},
                         {"sweep_order", "ordered"},
                         {"theta_max", 40.0},
                         {"theta_start", 0.0},
                         {"tilt_back_rate", 0.0},
                         {"tilt_rate", 1e-3},
                         {"time_step", 0.0031},
                         {"tolerance", 3e-4},
                         {"width", 200.0},
                         {"window", 3.0}};
  EXPECT_EQ(default_params_json(), expected);
  EXPECT_EQ(to_json(RunParams{}), expected);
}

TEST(RunParams, RoundTripOfDefaultsAndOfEveryFieldChanged) {
  for (const RunParams& p : {RunParams{}, changed_params()}) {
    ASSERT_TRUE(validate(p).ok()) << validate(p).to_string();
    Result<RunParams> direct = parse_run_params(to_json(p));
    ASSERT_TRUE(direct.ok()) << direct.status().to_string();
    EXPECT_EQ(direct.value(), p);
    // Through the text too, as a stored run is read back.
    Result<RunParams> text = parse_run_params(json::parse(to_json(p).dump()));
    ASSERT_TRUE(text.ok()) << text.status().to_string();
    EXPECT_EQ(text.value(), p);
  }
}

TEST(RunParams, ToJsonShowsEveryField) {
  const json out = to_json(changed_params());
  std::set<std::string> keys;
  for (const auto& [key, value] : out.items()) keys.insert(key);
  const std::set<std::string> expected{"name",
                                       "seed",
                                       "grains",
                                       "height",
                                       "size_ratio",
                                       "width",
                                       "friction",
                                       "preparation",
                                       "rain_intensity",
                                       "rain_height",
                                       "preparation_friction",
                                       "preparation_tolerance",
                                       "tilt_rate",
                                       "time_step",
                                       "tolerance",
                                       "episode_tolerance",
                                       "snapshot_tolerance",
                                       "max_iterations",
                                       "check_every",
                                       "theta_start",
                                       "theta_max",
                                       "window",
                                       "snapshot_every",
                                       "survey_every",
                                       "critical_xi",
                                       "series_every",
                                       "settle_energy",
                                       "settle_time",
                                       "onset_energy",
                                       "onset_flow_energy",
                                       "onset_persistence_time",
                                       "onset_run_past_time",
                                       "cycles",
                                       "hold_time",
                                       "tilt_back_rate",
                                       "arrest_time_max",
                                       "sweep_order",
                                       "convergence_norm",
                                       "solver",
                                       "bed"};
  EXPECT_EQ(keys, expected);
  EXPECT_EQ(out["seed"], 123456789012345ull);
  EXPECT_EQ(out["sweep_order"], "shuffled");
  EXPECT_EQ(out["convergence_norm"], "quad");
}

TEST(RunParams, BodyThatIsNotAnObjectIsRejected) {
  for (const json& body :
       {json::array({1, 2}), json("grains"), json(3), json(nullptr), json(true)}) {
    const Status status = errors_of(body);
    ASSERT_EQ(status.errors().size(), 1u) << body.dump();
    EXPECT_EQ(status.errors()[0].field, "");
  }
}

TEST(RunParams, EveryUnknownFieldIsNamed) {
  const Status status =
      errors_of({{"grain", 8000}, {"Friction", 0.3}, {"extra", json::object()}, {"grains", 100}});
  ASSERT_EQ(status.errors().size(), 3u) << status.to_string();
  std::vector<std::string> fields = fields_in_order(status);
  std::sort(fields.begin(), fields.end());
  EXPECT_EQ(fields, (std::vector<std::string>{"Friction", "extra", "grain"}));
  for (const FieldError& error : status.errors()) EXPECT_EQ(error.message, "unknown field");
}

struct TypeCase {
  const char* field;
  json value;
  const char* message;
};

TEST(RunParams, WrongTypesAreNamed) {
  const std::vector<TypeCase> cases{
      {"grains", 8000.5, "must be an integer"},
      {"grains", "8000", "must be an integer"},
      {"grains", true, "must be an integer"},
      {"grains", json::array({8000}), "must be an integer"},
      {"seed", "1", "must be an integer"},
      {"seed", 0.5, "must be an integer"},
      {"max_iterations", 10.25, "must be an integer"},
      {"check_every", json::object(), "must be an integer"},
      {"series_every", false, "must be an integer"},
      {"size_ratio", "1.5", "must be a number"},
      {"friction", true, "must be a number"},
      {"window", json::array({3}), "must be a number"},
      {"tilt_rate", json::object(), "must be a number"},
      {"name", 3, "must be a string"},
      {"name", json::array({"a"}), "must be a string"},
      {"sweep_order", 1, "must be \"ordered\" or \"shuffled\""},
      {"sweep_order", "random", "must be \"ordered\" or \"shuffled\""},
      {"convergence_norm", "QM/16", "must be \"quad\" or \"qm16\""},
      {"convergence_norm", 16, "must be \"quad\" or \"qm16\""},
      {"solver", "gauss_seidel", "must be \"nlgs\" or \"nncg\""},
      {"solver", 2, "must be \"nlgs\" or \"nncg\""},
      {"bed", 12, "must be a string"},
  };
  for (const TypeCase& c : cases) {
    const Status status = errors_of({{c.field, c.value}});
    ASSERT_EQ(status.errors().size(), 1u)
        << c.field << " = " << c.value.dump() << ": " << status.to_string();
    EXPECT_EQ(status.errors()[0].field, c.field);
    EXPECT_EQ(status.errors()[0].message, c.message) << c.field << " = " << c.value.dump();
  }
}

TEST(RunParams, IntegralFloatsAreIntegers) {
  Result<RunParams> parsed = parse_run_params(json::parse(R"({"grains": 8000.0, "seed": 1e3})"));
  ASSERT_TRUE(parsed.ok()) << parsed.status().to_string();
  EXPECT_EQ(parsed.value().grains, 8000);
  EXPECT_EQ(parsed.value().seed, 1000u);
}

TEST(RunParams, HugeNumbersAreCleanRangeErrors) {
  const std::vector<std::string> bodies{
      R"({"grains": 1e308})",
      R"({"grains": -1e308})",
      R"({"grains": 18446744073709551615})",
      R"({"grains": 99999999999999999999999})",
      R"({"grains": -9223372036854775808})",
      R"({"max_iterations": 4294967296})",
      R"({"seed": 1e308})",
      R"({"seed": -1})",
      R"({"seed": 9007199254740993})",
      R"({"seed": 18446744073709551615})",
      R"({"width": 1e308})",
      R"({"tilt_rate": -1e308})",
  };
  for (const std::string& text : bodies) {
    const json body = json::parse(text);
    const Status status = errors_of(body);
    ASSERT_EQ(status.errors().size(), 1u) << text << ": " << status.to_string();
    EXPECT_EQ(status.errors()[0].field, body.begin().key()) << text;
    EXPECT_NE(status.errors()[0].message.find("must be"), std::string::npos) << text;
  }
  Result<RunParams> largest = parse_run_params(json::parse(R"({"seed": 9007199254740992})"));
  ASSERT_TRUE(largest.ok());
  EXPECT_EQ(largest.value().seed, kMaxSeed);
}

/// One value that must be rejected, alone in the body, under its own field.
struct RangeCase {
  const char* field;
  json value;
};

TEST(RunParams, OutOfRangeValuesAreNamedForEveryField) {
  const std::vector<RangeCase> cases{
      {"name", std::string(201, 'a')},
      {"name", "two\nlines"},
      {"name", "tab\there"},
      {"name", "del\x7f"},
      {"seed", -1},
      {"seed", 9007199254740993ull},
      {"grains", 9},
      {"grains", 20001},
      {"grains", 0},
      {"grains", -8000},
      {"size_ratio", 0.999},
      {"size_ratio", 3.001},
      {"size_ratio", -1.5},
      {"width", 3.99},
      {"width", 400.5},
      {"width", 0},
      {"friction", -0.01},
      {"friction", 2.01},
      {"preparation_friction", -0.01},
      {"preparation_friction", 2.01},
      {"tilt_rate", 0},
      {"tilt_rate", -1e-3},
      {"tilt_rate", 0.0501},
      {"time_step", 0},
      {"time_step", -0.02},
      {"time_step", 0.1001},
      {"tolerance", 9e-9},
      {"tolerance", 0},
      {"tolerance", 0.11},
      {"episode_tolerance", 0},
      {"episode_tolerance", 0.2},
      {"snapshot_tolerance", 0},
      {"snapshot_tolerance", 0.2},
      {"preparation_tolerance", 9e-9},
      {"preparation_tolerance", 0.11},
      {"max_iterations", 0},
      {"max_iterations", 100001},
      {"check_every", 0},
      {"check_every", 100001},
      {"check_every", 2001},  // above the default max_iterations
      {"theta_start", -0.1},
      {"theta_start", 60},
      {"theta_start", 75},
      {"theta_max", 0},
      {"theta_max", -5},
      {"theta_max", 80.1},
      {"window", 0},
      {"window", -3},
      {"window", 20.1},
      {"snapshot_every", 0},
      {"snapshot_every", 0.0009},  // below the default tilt_rate
      {"snapshot_every", 3.1},     // above the default window
      {"snapshot_every", 20.1},
      {"survey_every", -0.1},
      {"survey_every", 80.5},
      {"critical_xi", -0.01},
      {"critical_xi", 1.5},
      {"series_every", 0},
      {"series_every", 10001},
      {"onset_energy", 0},
      {"onset_energy", -1e-4},
      {"onset_energy", 1.01},
      {"onset_flow_energy", 0},
      {"onset_flow_energy", 10.1},
      {"onset_flow_energy", 1e-3},  // not above the default onset_energy
      {"onset_persistence_time", -0.1},
      {"onset_persistence_time", 100.1},
      {"onset_run_past_time", -0.1},
      {"onset_run_past_time", 100.1},
      {"height", -1},
      {"height", 1},
      {"height", 200.1},
      {"height", 150},  // 30,800 grains at the default width
      {"cycles", -1},
      {"cycles", 21},
      {"cycles", 1.5},
      {"hold_time", -0.1},
      {"hold_time", 1000.1},
      {"tilt_back_rate", -0.001},
      {"tilt_back_rate", 0.06},
      {"arrest_time_max", 0},
      {"arrest_time_max", 3000.1},
      {"settle_energy", 0},
      {"settle_energy", 1.1e-3},
      {"settle_time", 0},
      {"settle_time", 100.1},
      {"preparation", ""},
      {"preparation", "lattice"},
      {"preparation", 1},
      {"sweep_order", ""},
      {"sweep_order", "Ordered"},
      {"convergence_norm", ""},
      {"solver", "NNCG"},
      {"bed", "0123456789ABCDEF"},
      {"bed", "abc"},
  };
  std::set<std::string> covered;
  for (const RangeCase& c : cases) {
    covered.insert(c.field);
    const Status status = errors_of({{c.field, c.value}});
    ASSERT_EQ(status.errors().size(), 1u)
        << c.field << " = " << c.value.dump() << ": " << status.to_string();
    EXPECT_EQ(status.errors()[0].field, c.field) << c.value.dump();
    EXPECT_NE(status.errors()[0].message.find("must"), std::string::npos);
  }
  // The table covers every field of the body.
  std::set<std::string> all;
  const json defaults = default_params_json();
  for (const auto& [key, value] : defaults.items()) all.insert(key);
  EXPECT_EQ(covered, all);
}

// A bed given by its depth: the grains it gives at the width and size ratio, refused beside
// grains, and left out of the parameters it reads back from.
TEST(RunParams, HeightSetsTheGrainsAndIsRefusedBesideThem) {
  // 0.818 * 40 * 50 / (pi / 4 * (1 + 0.4^2 / 12)) = 2055.6 grains of size ratio 1.5.
  EXPECT_EQ(grains_for_height(40.0, 50.0, 1.5), 2056);
  // Equal disks: 0.818 * 10 * 20 / (pi / 4) = 208.3.
  EXPECT_EQ(grains_for_height(10.0, 20.0, 1.0), 208);
  const Result<RunParams> parsed = parse_run_params({{"height", 40}, {"width", 50}});
  ASSERT_TRUE(parsed.ok()) << parsed.status().to_string();
  EXPECT_EQ(parsed.value().grains, 2056);
  const json out = to_json(parsed.value());
  EXPECT_FALSE(out.contains("grains"));
  EXPECT_EQ(out["height"], 40.0);
  EXPECT_EQ(parse_run_params(out).value(), parsed.value());

  const Status both = errors_of({{"height", 40}, {"grains", 2056}});
  ASSERT_EQ(both.errors().size(), 1u) << both.to_string();
  EXPECT_EQ(both.errors()[0].field, "height");
  const Status uploaded = errors_of({{"height", 40}, {"bed", "0123456789abcdef"}});
  ASSERT_EQ(uploaded.errors().size(), 1u) << uploaded.to_string();
  EXPECT_EQ(uploaded.errors()[0].field, "height");
  // Without a height, grains sets the bed as before, and null is no height.
  EXPECT_EQ(parse_run_params({{"height", nullptr}, {"grains", 300}}).value().grains, 300);
  EXPECT_EQ(parse_run_params({{"height", 0}, {"grains", 300}}).value().grains, 300);
}

TEST(RunParams, BoundaryValuesAreAccepted) {
  const std::vector<json> bodies{
      {{"grains", 10}},
      {{"grains", 20000}},
      {{"seed", 0}},
      {{"size_ratio", 1}},
      {{"size_ratio", 3}},
      {{"width", 4}},
      {{"width", 400}},
      {{"friction", 0}},
      {{"friction", 2}},
      {{"preparation_friction", 0}},
      {{"preparation_friction", 2}},
      {{"tilt_rate", 0.05}},
      {{"time_step", 0.1}},
      {{"tolerance", 1e-8}},
      {{"tolerance", 0.1}},
      {{"max_iterations", 1}, {"check_every", 1}},
      {{"max_iterations", 100000}, {"check_every", 100000}},
      {{"check_every", 2000}},
      {{"theta_start", 39.9}},
      {{"theta_start", 59.99}, {"theta_max", 80}},
      {{"theta_max", 80}},
      {{"theta_max", 0.5}},
      {{"window", 20}},
      {{"window", 0.1}},
      {{"snapshot_every", 0.001}},
      {{"snapshot_every", 3}},
      {{"survey_every", 0}},
      {{"survey_every", 80}},
      {{"survey_every", 0.01}},  // below snapshot_every: every snapshot is the survey's
      {{"critical_xi", 0}},
      {{"critical_xi", 1}},
      {{"series_every", 1}},
      {{"series_every", 10000}},
      {{"onset_energy", 1}, {"onset_flow_energy", 10}},
      {{"onset_persistence_time", 0}},
      {{"onset_persistence_time", 100}},
      {{"onset_run_past_time", 0}},
      {{"onset_run_past_time", 100}},
      {{"settle_energy", 1e-3}},
      {{"settle_time", 100}},
      {{"sweep_order", "shuffled"}},
      {{"convergence_norm", "quad"}},
      {{"bed", ""}},
      {{"bed", "0123456789abcdef"}},
      {{"name", std::string(200, 'x')}},
  };
  for (const json& body : bodies) {
    EXPECT_TRUE(errors_of(body).ok()) << body.dump() << ": " << errors_of(body).to_string();
  }
}

TEST(RunParams, NameCountsCharactersAndRejectsInvalidUtf8) {
  std::string greek;
  for (int i = 0; i < 200; ++i) greek += "ξ";  // 400 bytes, 200 characters
  EXPECT_TRUE(errors_of({{"name", greek}}).ok());
  EXPECT_EQ(fields_in_order(errors_of({{"name", greek + "ξ"}})), std::vector<std::string>{"name"});

  RunParams p;
  p.name = "bad \xC3";  // truncated sequence: only a C++ caller can make it
  EXPECT_EQ(fields_in_order(validate(p)), std::vector<std::string>{"name"});
  p.name = "\xC0\xAF";  // overlong "/"
  EXPECT_EQ(fields_in_order(validate(p)), std::vector<std::string>{"name"});
  p.name = "\xED\xA0\x80";  // a surrogate
  EXPECT_EQ(fields_in_order(validate(p)), std::vector<std::string>{"name"});
  p.name = "\xC2\x85";  // C1 control (NEL)
  EXPECT_EQ(fields_in_order(validate(p)), std::vector<std::string>{"name"});
  p.name = "run \xF0\x9F\x8C\x8B ok";  // an emoji
  EXPECT_TRUE(validate(p).ok());
}

TEST(RunParams, CrossFieldBounds) {
  EXPECT_EQ(fields_in_order(errors_of({{"max_iterations", 10}, {"check_every", 11}})),
            std::vector<std::string>{"check_every"});
  EXPECT_EQ(fields_in_order(errors_of({{"theta_start", 30}, {"theta_max", 30}})),
            std::vector<std::string>{"theta_max"});
  EXPECT_EQ(fields_in_order(errors_of({{"theta_start", 30}, {"theta_max", 20}})),
            std::vector<std::string>{"theta_max"});
  EXPECT_EQ(fields_in_order(errors_of({{"tilt_rate", 0.01}, {"snapshot_every", 0.005}})),
            std::vector<std::string>{"snapshot_every"});
  EXPECT_EQ(fields_in_order(errors_of({{"window", 1}, {"snapshot_every", 1.5}})),
            std::vector<std::string>{"snapshot_every"});
  EXPECT_TRUE(errors_of({{"window", 1}, {"snapshot_every", 1}}).ok());
}

TEST(RunParams, TiltStepCapIsReportedOnTiltRate) {
  // 2^-16 degrees per step over 30.517578125 degrees is exactly 2e6 steps.
  const double rate = 1.0 / 65536.0;
  EXPECT_TRUE(errors_of({{"tilt_rate", rate}, {"theta_max", 30.517578125}}).ok());
  const Status over = errors_of({{"tilt_rate", rate}, {"theta_max", 30.6}});
  EXPECT_EQ(fields_in_order(over), std::vector<std::string>{"tilt_rate"});
  EXPECT_EQ(fields_in_order(errors_of({{"tilt_rate", 1e-5}})),
            std::vector<std::string>{"tilt_rate"});
  // Starting higher shortens the tilt.
  EXPECT_TRUE(errors_of({{"tilt_rate", 1e-5}, {"theta_start", 25}, {"theta_max", 40}}).ok());
}

TEST(RunParams, AllErrorsAreCollectedAtOnce) {
  const Status status = errors_of({{"grains", 5},
                                   {"friction", "high"},
                                   {"colour", "red"},
                                   {"width", 1000},
                                   {"seed", 1.5},
                                   {"window", 0},
                                   {"sweep_order", "backwards"},
                                   {"time_step", 1}});
  std::vector<std::string> fields = fields_in_order(status);
  std::sort(fields.begin(), fields.end());
  EXPECT_EQ(fields, (std::vector<std::string>{"colour", "friction", "grains", "seed", "sweep_order",
                                              "time_step", "width", "window"}))
      << status.to_string();
}

TEST(RunParams, NoSecondErrorFromARejectedPartner) {
  // check_every would exceed the default max_iterations, but the user's max_iterations was
  // rejected: only that is reported.
  EXPECT_EQ(fields_in_order(errors_of({{"max_iterations", "many"}, {"check_every", 5000}})),
            std::vector<std::string>{"max_iterations"});
  EXPECT_EQ(fields_in_order(errors_of({{"theta_start", 70}, {"theta_max", 50}})),
            std::vector<std::string>{"theta_start"});
  EXPECT_EQ(fields_in_order(errors_of({{"tilt_rate", 0}, {"snapshot_every", 0.1}})),
            std::vector<std::string>{"tilt_rate"});
}

TEST(RunParams, MessagesGiveTheRange) {
  EXPECT_EQ(message_for(errors_of({{"grains", 5}}), "grains"), "must be an integer in [10, 20000]");
  EXPECT_EQ(message_for(errors_of({{"tilt_rate", 1}}), "tilt_rate"),
            "must be a number in (0, 0.05] degrees per step");
  EXPECT_EQ(message_for(errors_of({{"theta_start", 60}}), "theta_start"),
            "must be a number in [0, 60) degrees");
  EXPECT_EQ(message_for(errors_of({{"check_every", 2001}}), "check_every"),
            "must be an integer in [1, max_iterations] = [1, 2000] sweeps");
}

TEST(RunParams, ValidateNamesFieldsByTheirJsonNames) {
  RunParams p;
  p.grains = 5;
  p.max_iterations = 0;
  p.onset_energy = std::numeric_limits<double>::quiet_NaN();
  p.width = std::numeric_limits<double>::infinity();
  p.sweep_order = static_cast<SweepOrder>(7);
  std::vector<std::string> fields = fields_in_order(validate(p));
  std::sort(fields.begin(), fields.end());
  EXPECT_EQ(fields, (std::vector<std::string>{"grains", "max_iterations", "onset_energy",
                                              "sweep_order", "width"}));
}

TEST(RunParams, ToTiltSettingsMapsEveryField) {
  const RunParams p = changed_params();
  const TiltSettings s = to_tilt_settings(p);
  EXPECT_EQ(s.bed.grains, p.grains);
  EXPECT_EQ(s.bed.size_ratio, p.size_ratio);
  EXPECT_EQ(s.bed.width, p.width);
  EXPECT_EQ(s.bed.seed, p.seed);
  EXPECT_EQ(s.world.friction, p.friction);
  EXPECT_EQ(s.world.time_step, p.time_step);
  EXPECT_EQ(s.world.periodic_width, p.width);
  EXPECT_EQ(s.world.solver.tolerance, p.tolerance);
  EXPECT_EQ(s.episode_tolerance, p.episode_tolerance);
  EXPECT_EQ(s.snapshot_tolerance, p.snapshot_tolerance);
  EXPECT_EQ(s.world.solver.max_sweeps, p.max_iterations);
  EXPECT_EQ(s.world.solver.check_every, p.check_every);
  EXPECT_EQ(s.world.solver.order, SweepOrder::shuffled);
  EXPECT_EQ(s.world.solver.order_seed, p.seed);
  EXPECT_EQ(s.preparation_friction, p.preparation_friction);
  EXPECT_EQ(s.preparation_tolerance, p.preparation_tolerance);
  EXPECT_EQ(s.tilt_rate, p.tilt_rate);
  EXPECT_EQ(s.theta_start, p.theta_start);
  EXPECT_EQ(s.theta_max, p.theta_max);
  EXPECT_EQ(s.window, p.window);
  EXPECT_EQ(s.snapshot_every, p.snapshot_every);
  EXPECT_EQ(s.survey_every, p.survey_every);
  EXPECT_EQ(to_cluster_settings(p).xi, p.critical_xi);
  EXPECT_EQ(s.series_every, p.series_every);
  EXPECT_EQ(s.world.solver.norm, ConvergenceNorm::quad);
  EXPECT_EQ(s.bed.settle_energy, p.settle_energy);
  EXPECT_EQ(s.bed.settle_time, p.settle_time);
  EXPECT_EQ(s.onset.energy, p.onset_energy);
  EXPECT_EQ(s.onset.flow_energy, p.onset_flow_energy);
  EXPECT_EQ(s.onset.persistence_time, p.onset_persistence_time);
  EXPECT_EQ(s.onset.run_past_time, p.onset_run_past_time);
  // The defaults map to the core's defaults, apart from the periodic width.
  const TiltSettings d = to_tilt_settings(RunParams{});
  const TiltSettings core;
  EXPECT_EQ(d.bed.grains, core.bed.grains);
  EXPECT_EQ(d.tilt_rate, core.tilt_rate);
  EXPECT_EQ(d.window, core.window);
  EXPECT_EQ(d.preparation_tolerance, core.preparation_tolerance);
  EXPECT_EQ(d.episode_tolerance, core.episode_tolerance);
  EXPECT_EQ(d.snapshot_tolerance, core.snapshot_tolerance);
  EXPECT_EQ(d.world.solver.max_sweeps, core.world.solver.max_sweeps);
  EXPECT_EQ(d.world.periodic_width, 200.0);
}

TEST(RunParams, EveryAcceptedCornerPassesTheCoresValidation) {
  RunParams low;
  low.grains = 10;
  low.seed = 0;
  low.size_ratio = 1;
  low.width = 4;
  low.friction = 0;
  low.preparation_friction = 0;
  low.tilt_rate = 1e-5;
  low.time_step = 1e-6;
  low.tolerance = 1e-8;
  low.episode_tolerance = 1e-8;
  low.snapshot_tolerance = 1e-8;
  low.preparation_tolerance = 1e-8;
  low.max_iterations = 1;
  low.check_every = 1;
  low.theta_start = 0;
  low.theta_max = 1;
  low.window = 1e-3;
  low.snapshot_every = 1e-5;
  low.series_every = 1;
  low.settle_energy = 1e-12;
  low.settle_time = 1e-6;
  low.onset_energy = 1e-12;
  low.onset_flow_energy = 2e-12;
  low.onset_persistence_time = 0;
  low.onset_run_past_time = 0;
  RunParams high;
  high.grains = 20000;
  high.seed = kMaxSeed;
  high.size_ratio = 3;
  high.width = 400;
  high.friction = 2;
  high.preparation_friction = 2;
  high.tilt_rate = 0.05;
  high.time_step = 0.1;
  high.tolerance = 0.1;
  high.episode_tolerance = 0.1;
  high.snapshot_tolerance = 0.1;
  high.preparation_tolerance = 0.1;
  high.max_iterations = 100000;
  high.check_every = 100000;
  high.theta_start = 59.999;
  high.theta_max = 80;
  high.window = 20;
  high.snapshot_every = 20;
  high.series_every = 10000;
  high.settle_energy = 1e-3;
  high.settle_time = 100;
  high.onset_energy = 1;
  high.onset_flow_energy = 10;
  high.onset_persistence_time = 100;
  high.onset_run_past_time = 100;
  high.sweep_order = SweepOrder::shuffled;
  for (const RunParams& p : {low, high, RunParams{}, changed_params()}) {
    ASSERT_TRUE(validate(p).ok()) << validate(p).to_string();
    const TiltSettings s = to_tilt_settings(p);
    EXPECT_TRUE(nscd::validate(s.bed).ok()) << nscd::validate(s.bed).to_string();
    EXPECT_TRUE(nscd::validate(s.world).ok()) << nscd::validate(s.world).to_string();
    EXPECT_TRUE(nscd::validate(s).ok()) << nscd::validate(s).to_string();
  }
}

TEST(RunParams, BedCacheKeyIgnoresTheTilt) {
  const RunParams base;
  const std::string key = bed_cache_key(base);
  ASSERT_EQ(key.size(), 16u);
  EXPECT_EQ(key.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(bed_cache_key(base), key);  // deterministic

  std::vector<RunParams> same(12, base);
  same[0].friction = 0.2;
  same[1].tilt_rate = 2e-3;
  same[2].theta_max = 30;
  same[3].window = 2;
  same[4].name = "another run";
  same[5].theta_start = 5;
  same[6].onset_energy = 1e-4;
  same[7].snapshot_every = 0.5;
  same[8].series_every = 10;
  same[9].tolerance = 1e-5;  // the rain has its own, preparation_tolerance
  same[10].episode_tolerance = 1e-2;
  same[11].snapshot_tolerance = 1e-6;
  for (const RunParams& p : same) EXPECT_EQ(bed_cache_key(p), key) << to_json(p).dump();
}

TEST(RunParams, BedCacheKeyFollowsThePreparation) {
  const RunParams base;
  const std::string key = bed_cache_key(base);
  std::vector<RunParams> other(17, base);
  other[0].grains = 8001;
  other[1].seed = 2;
  other[2].width = 100;
  other[3].size_ratio = 1.2;
  other[4].preparation_friction = 0.3;
  other[5].time_step = 0.01;
  other[6].preparation_tolerance = 1e-4;
  other[7].max_iterations = 1000;
  other[8].check_every = 10;
  other[9].sweep_order = SweepOrder::shuffled;
  other[10].convergence_norm = ConvergenceNorm::quad;
  other[11].settle_energy = 1e-8;
  other[12].settle_time = 2;
  other[13].preparation = Preparation::lattice_drop;
  other[14].preparation = Preparation::rain;
  other[15].preparation = Preparation::rain;
  other[15].rain_intensity = 0.1;
  other[16].preparation = Preparation::rain;
  other[16].rain_height = 20;
  std::set<std::string> keys{key};
  for (const RunParams& p : other) keys.insert(bed_cache_key(p));
  EXPECT_EQ(keys.size(), other.size() + 1);  // all distinct
}

// Each protocol takes its own parameters: the rain's are refused, by name, with another one
// (null still means the default), and checked in range and in duration with the rain.
TEST(RunParams, RainParametersBelongToTheRain) {
  const std::string not_rain = "applies only to preparation \"rain\"";
  for (const json& body :
       {json{{"rain_intensity", 1}}, json{{"preparation", "deposit"}, {"rain_intensity", 0.5}},
        json{{"preparation", "lattice_drop"}, {"rain_intensity", 2}}}) {
    const Status status = errors_of(body);
    ASSERT_EQ(fields_in_order(status), std::vector<std::string>{"rain_intensity"}) << body.dump();
    EXPECT_EQ(status.errors()[0].message, not_rain);
  }
  EXPECT_EQ(fields_in_order(errors_of({{"preparation", "deposit"}, {"rain_height", 10}})),
            std::vector<std::string>{"rain_height"});
  EXPECT_TRUE(errors_of({{"preparation", "deposit"}, {"rain_intensity", nullptr}}).ok());
  EXPECT_TRUE(errors_of({{"preparation", "rain"},
                         {"rain_intensity", 0.01},
                         {"grains", 2000},
                         {"width", 50},
                         {"rain_height", 1}})
                  .ok());
  EXPECT_TRUE(
      errors_of({{"preparation", "rain"}, {"rain_intensity", 100}, {"rain_height", 100}}).ok());
  for (const json& body : {json{{"preparation", "rain"}, {"rain_intensity", 0.009}},
                           json{{"preparation", "rain"}, {"rain_intensity", 100.5}},
                           json{{"preparation", "rain"}, {"rain_height", 0.5}},
                           json{{"preparation", "rain"}, {"rain_height", 101}},
                           json{{"preparation", "rain"}, {"rain_height", "high"}}}) {
    const Status status = errors_of(body);
    ASSERT_EQ(status.errors().size(), 1u) << body.dump();
    EXPECT_NE(status.errors()[0].message.find("must"), std::string::npos) << body.dump();
  }
  // 20000 grains on the default 200 D at 0.01 per D per sqrt(D/g) would rain for 10000.
  const Status long_rain =
      errors_of({{"preparation", "rain"}, {"rain_intensity", 0.01}, {"grains", 20000}});
  ASSERT_EQ(fields_in_order(long_rain), std::vector<std::string>{"rain_intensity"});
  EXPECT_NE(long_rain.errors()[0].message.find("10000 sqrt(D/g)"), std::string::npos)
      << long_rain.to_string();
  // A struct built in C++ is held to the same rule.
  RunParams p;
  p.rain_height = 5;
  EXPECT_EQ(fields_in_order(validate(p)), std::vector<std::string>{"rain_height"});
  p.preparation = Preparation::rain;
  EXPECT_TRUE(validate(p).ok());
  // And its protocol goes to the core's bed.
  EXPECT_EQ(to_tilt_settings(p).bed.preparation, Preparation::rain);
  EXPECT_EQ(to_tilt_settings(p).bed.rain_height, 5.0);
}

TEST(RunParams, BedCacheKeyIsStableAcrossBuilds) {
  // Pinned: a change of this value invalidates every cached bed, so it must be deliberate
  // (bump the protocol version in run_params.cpp and update it here). The default's is the
  // FNV-1a 64 of
  // {"check_every":5,"convergence_norm":"qm16","grains":8000,"max_iterations":2000,
  //  "preparation":"deposit","preparation_friction":0.1,"preparation_tolerance":0.001,"seed":1,
  //  "settle_energy":1e-07,"settle_time":1.0,"size_ratio":1.5,"sweep_order":"ordered",
  //  "time_step":0.0031,"version":5,"width":200.0} (no spaces), which any language can
  // recompute; the lattice drop's is that of the same text without "preparation", the key of
  // the beds cached before there were protocols.
  EXPECT_EQ(bed_cache_key(RunParams{}), "c1ca7cd06ea9af96");
  RunParams lattice;
  lattice.preparation = Preparation::lattice_drop;
  EXPECT_EQ(bed_cache_key(lattice), "2825bde9d1d41d83");
}

TEST(RunParams, SchemaListsEveryFieldWithItsBounds) {
  const json schema = params_schema_json();
  EXPECT_EQ(schema["type"], "object");
  EXPECT_EQ(schema["additionalProperties"], false);
  const json& properties = schema["properties"];
  const json defaults = default_params_json();
  // Every field, the rain's too, which a protocol other than the default's rain leaves out of
  // the defaults.
  EXPECT_EQ(properties.size(), defaults.size() + kRainFields.size());
  for (const char* rain : kRainFields) EXPECT_TRUE(properties.contains(rain)) << rain;
  EXPECT_EQ(properties["preparation"]["enum"], json::array({"lattice_drop", "rain", "deposit"}));
  EXPECT_EQ(properties["rain_intensity"]["minimum"], 0.01);
  EXPECT_EQ(properties["rain_height"]["maximum"], 100.0);
  for (const auto& [key, value] : defaults.items()) {
    ASSERT_TRUE(properties.contains(key)) << key;
    EXPECT_EQ(properties[key]["default"], value) << key;
  }
  EXPECT_EQ(properties["grains"]["type"], "integer");
  EXPECT_EQ(properties["grains"]["minimum"], 10);
  EXPECT_EQ(properties["grains"]["maximum"], 20000);
  EXPECT_EQ(properties["tilt_rate"]["exclusiveMinimum"], 0.0);
  EXPECT_EQ(properties["theta_start"]["exclusiveMaximum"], 60.0);
  EXPECT_EQ(properties["sweep_order"]["enum"], json::array({"ordered", "shuffled"}));
  EXPECT_EQ(properties["convergence_norm"]["enum"], json::array({"quad", "qm16"}));
  EXPECT_EQ(properties["bed"]["type"], "string");
}

TEST(ProblemJson, ValidationProblemListsEveryField) {
  const Status status = errors_of({{"grains", 5}, {"colour", "red"}});
  const json problem = validation_problem_json(status);
  EXPECT_EQ(problem["type"], std::string(kValidationProblemType));
  EXPECT_EQ(problem["status"], 422);
  EXPECT_EQ(problem["title"], "Unprocessable Content");
  EXPECT_TRUE(problem["detail"].is_string());
  ASSERT_EQ(problem["errors"].size(), 2u);
  std::set<std::string> fields;
  for (const json& error : problem["errors"]) {
    EXPECT_EQ(error.size(), 2u);
    EXPECT_TRUE(error["message"].is_string());
    fields.insert(error["field"].get<std::string>());
  }
  EXPECT_EQ(fields, (std::set<std::string>{"grains", "colour"}));
}

TEST(ProblemJson, PlainProblemIsAboutBlankWithNoErrors) {
  const json problem = problem_json(404, status_title(404), "no run with id 42");
  EXPECT_EQ(problem, json({{"type", "about:blank"},
                           {"title", "Not Found"},
                           {"status", 404},
                           {"detail", "no run with id 42"},
                           {"errors", json::array()}}));
  EXPECT_EQ(status_title(413), "Content Too Large");
  EXPECT_EQ(status_title(599), "Error");
}

TEST(ProblemJson, ExplicitStatusAndBodyError) {
  const json problem = validation_problem_json(errors_of(json::array()), 400);
  EXPECT_EQ(problem["status"], 400);
  EXPECT_EQ(problem["title"], "Bad Request");
  ASSERT_EQ(problem["errors"].size(), 1u);
  EXPECT_EQ(problem["errors"][0]["field"], "");
  EXPECT_NO_THROW((void)problem.dump());
}

// The text of a body or a parameter file: blank is every default; whatever is not exactly one
// JSON value fails under "body", the NUL byte that nlohmann would take as the end included.
TEST(RunParams, JsonTextIsOneValueOrABodyError) {
  EXPECT_EQ(parse_json_text("").value(), nlohmann::json::object());
  EXPECT_EQ(parse_json_text(" \n\t").value(), nlohmann::json::object());
  EXPECT_EQ(parse_json_text(R"({"grains": 150})").value()["grains"], 150);
  using namespace std::string_view_literals;
  for (const std::string_view bad : {"{"sv, R"({"grains": 150} x)"sv, "{\"grains\": 150}\0junk"sv,
                                     R"({"grains": 1e999})"sv, "NaN"sv}) {
    const auto parsed = parse_json_text(bad);
    ASSERT_FALSE(parsed.ok()) << bad;
    EXPECT_EQ(parsed.status().errors().front().field, "body");
    EXPECT_EQ(parsed.status().errors().front().message.rfind("is not valid JSON", 0), 0u);
  }
}

// nncg accelerates the ordered sweep; with the shuffled one the body is refused, naming the
// solver, and each of the two alone is accepted.
TEST(RunParams, TheAcceleratedSolverNeedsTheOrderedSweep) {
  const Status status = errors_of({{"solver", "nncg"}, {"sweep_order", "shuffled"}});
  ASSERT_EQ(fields_in_order(status), std::vector<std::string>{"solver"});
  EXPECT_NE(status.errors()[0].message.find("ordered"), std::string::npos);
  EXPECT_TRUE(errors_of({{"solver", "nncg"}}).ok());
  EXPECT_TRUE(errors_of({{"solver", "nlgs"}, {"sweep_order", "shuffled"}}).ok());
  Result<RunParams> parsed = parse_run_params({{"solver", "nncg"}});
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(to_tilt_settings(parsed.value()).world.solver.method, SolverMethod::nonsmooth_cg);
}

}  // namespace
}  // namespace nscd::api
