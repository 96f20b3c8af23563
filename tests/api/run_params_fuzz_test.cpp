// A seeded fuzz test of the run parameters' parser and validation: byte-level mutations of
// valid JSON documents (read by nlohmann with allow_exceptions = false, as a hostile body
// would be), every field with values of every JSON type and extreme numbers, random JSON
// trees, and problem documents of hostile texts. Properties, for every input:
// - nothing throws (parse_run_params, validate, to_json, the problem document and its dump);
// - a rejection names at least one field; each named field is a key of the body or a known
//   field (a cross-field bound), and a body that is not an object is named "" alone;
// - an accepted body gives settings the engine's own validation accepts (the tilt's, the
//   cluster analysis's), keeps each value it was given, and round-trips:
//   to_json -> parse_run_params gives the same parameters, to_json -> text -> JSON the same
//   JSON.
// The generator is a fixed-seed mt19937_64, so a failure names its case and replays.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "nscd/api/errors.hpp"
#include "nscd/api/run_params.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

// Sanitizers run these loops about ten times slower: fewer cases there.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr int kScale = 10;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr int kScale = 10;
#else
constexpr int kScale = 1;
#endif
#else
constexpr int kScale = 1;
#endif

constexpr int kByteMutations = 200000 / kScale;
constexpr int kFieldValues = 40000 / kScale;
constexpr int kRandomDocuments = 20000 / kScale;
constexpr std::uint64_t kSeed = 20240601;

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, n).
  std::size_t below(std::size_t n) { return n == 0 ? 0 : engine_() % n; }
  bool chance(double p) { return static_cast<double>(engine_() >> 11) * 0x1.0p-53 < p; }
  template <class T>
  const T& pick(const std::vector<T>& items) {
    return items[below(items.size())];
  }
  unsigned char byte() { return static_cast<unsigned char>(engine_()); }

 private:
  std::mt19937_64 engine_;
};

std::string describe(const json& body) {
  std::string text = body.dump(-1, ' ', true, json::error_handler_t::replace);
  if (text.size() > 400) text = text.substr(0, 400) + "...";
  return text;
}

std::string hex_prefix(const std::string& bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < bytes.size() && i < 200; ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  return out;
}

const std::set<std::string>& known_fields() {
  static const std::set<std::string> names = [] {
    std::set<std::string> out;
    const json defaults = default_params_json();
    for (const auto& [key, value] : defaults.items()) out.insert(key);
    return out;
  }();
  return names;
}

/// The properties of one body (see the top of the file).
::testing::AssertionResult check_body(const json& body) {
  try {
    Result<RunParams> parsed = parse_run_params(body);
    if (!parsed.ok()) {
      const std::vector<FieldError>& errors = parsed.status().errors();
      if (errors.empty()) return ::testing::AssertionFailure() << "rejected with no error";
      for (const FieldError& error : errors) {
        if (error.message.empty()) {
          return ::testing::AssertionFailure() << "an error without a message: " << error.field;
        }
        if (!body.is_object()) {
          if (!error.field.empty() || errors.size() != 1) {
            return ::testing::AssertionFailure()
                   << "a non-object body named '" << error.field << "'";
          }
        } else if (!body.contains(error.field) && known_fields().count(error.field) == 0) {
          return ::testing::AssertionFailure() << "an error names '" << hex_prefix(error.field)
                                               << "', neither a key of the body nor a field";
        }
      }
      // The problem document of the rejection must be writable (its texts quote the body).
      const std::string problem = validation_problem_json(parsed.status()).dump();
      if (problem.empty()) return ::testing::AssertionFailure() << "an empty problem";
      return ::testing::AssertionSuccess();
    }
    const RunParams& params = parsed.value();
    // parse_run_params ends with validate(params), so asking it again would prove nothing: the
    // engine's own validation of what the parameters become is the independent judge here.
    if (const Status valid = validate(to_tilt_settings(params)); !valid.ok()) {
      return ::testing::AssertionFailure()
             << "accepted, but the engine refuses its tilt: " << valid.to_string();
    }
    if (const Status valid = validate(to_cluster_settings(params)); !valid.ok()) {
      return ::testing::AssertionFailure()
             << "accepted, but the cluster analysis refuses it: " << valid.to_string();
    }
    const json out = to_json(params);
    for (const auto& [key, value] : body.items()) {
      if (!value.is_null() && out.at(key) != value) {
        return ::testing::AssertionFailure() << "accepted " << key << " = " << describe(value)
                                             << " but kept " << describe(out.at(key));
      }
    }
    Result<RunParams> again = parse_run_params(out);
    if (!again.ok()) {
      return ::testing::AssertionFailure()
             << "to_json does not parse back: " << again.status().to_string();
    }
    if (!(again.value() == params) || to_json(again.value()) != out) {
      return ::testing::AssertionFailure() << "to_json -> parse differs: " << describe(out);
    }
    const json text = json::parse(out.dump(), nullptr, false);
    if (text != out) {
      return ::testing::AssertionFailure() << "the text of to_json differs: " << out.dump();
    }
    return ::testing::AssertionSuccess();
  } catch (const std::exception& error) {
    return ::testing::AssertionFailure() << "threw " << error.what();
  } catch (...) {
    return ::testing::AssertionFailure() << "threw a non-exception";
  }
}

// --- byte-level mutations ------------------------------------------------------------------

std::vector<std::string> seed_documents() {
  RunParams changed;
  changed.name = "mu = 0.3, \xce\xbe test";
  changed.seed = 9007199254740992ull;
  changed.grains = 20000;
  changed.size_ratio = 3;
  changed.width = 4;
  changed.friction = 0;
  changed.tilt_rate = 0.05;
  changed.theta_start = 59.5;
  changed.theta_max = 80;
  changed.window = 20;
  changed.snapshot_every = 0.05;
  changed.max_iterations = 7;
  changed.check_every = 7;
  changed.sweep_order = SweepOrder::shuffled;
  return {to_json(RunParams{}).dump(), to_json(changed).dump(), to_json(changed).dump(2),
          R"({"grains": 150, "width": 10, "tilt_rate": 0.02})", R"({})",
          R"({"name": null, "seed": 0, "grains": 10.0})",
          R"({"check_every": 5, "max_iterations": 5, "series_every": 10000})",
          // NOLINTNEXTLINE(bugprone-suspicious-missing-comma): one body over two lines.
          R"({"theta_start": 0, "theta_max": 1e-3, "tilt_rate": 1e-3, "snapshot_every": 1e-3,)"
          R"( "window": 1e-3})",
          R"({"tolerance": 1e-8, "time_step": 0.1, "onset_energy": 1, "onset_persistence": 10})",
          R"({"name": "\u00e9\u03be\ud83d\ude00", "sweep_order": "ordered"})",
          R"([{"grains": 150}])"};
}

const std::vector<std::string>& dictionary() {
  static const std::vector<std::string> words = {"{",
                                                 "}",
                                                 "[",
                                                 "]",
                                                 ":",
                                                 ",",
                                                 "\"",
                                                 "\\",
                                                 "null",
                                                 "true",
                                                 "false",
                                                 "0",
                                                 "-0",
                                                 "-0.0",
                                                 "1",
                                                 "-1",
                                                 "1e999",
                                                 "-1e999",
                                                 "1e-999",
                                                 "9007199254740993",
                                                 "18446744073709551616",
                                                 "1.5",
                                                 "\"name\"",
                                                 "\"grains\"",
                                                 "\"seed\"",
                                                 "\"sweep_order\"",
                                                 "\"shuffled\"",
                                                 "\"\"",
                                                 "\\u0000",
                                                 "\\ud800",
                                                 "\\udc00",
                                                 "\\u00e9",
                                                 "NaN",
                                                 "Infinity",
                                                 "\xff",
                                                 "\xc0\xaf",
                                                 "\xed\xa0\x80",
                                                 " ",
                                                 "\t",
                                                 "\n",
                                                 std::string(1, '\0'),
                                                 "\xef\xbb\xbf",
                                                 "[[[[[[[[",
                                                 "]]]]]]]]",
                                                 "{\"a\":",
                                                 "\"x\":1,"};
  return words;
}

std::string mutate(Random& random, std::string text) {
  const std::size_t rounds = 1 + random.below(4);
  for (std::size_t round = 0; round < rounds; ++round) {
    const std::size_t pos = random.below(text.size() + 1);
    switch (random.below(8)) {
      case 0:  // truncate
        text.resize(pos);
        break;
      case 1:  // flip a bit
        if (!text.empty()) {
          text[random.below(text.size())] ^= static_cast<char>(1 << random.below(8));
        }
        break;
      case 2:  // insert a random byte
        text.insert(pos, 1, static_cast<char>(random.byte()));
        break;
      case 3:  // delete a run
        text.erase(pos, 1 + random.below(8));
        break;
      case 4:  // insert a word of the grammar (or not)
        text.insert(pos, random.pick(dictionary()));
        break;
      case 5:  // duplicate a slice
        if (!text.empty()) {
          const std::size_t from = random.below(text.size());
          text.insert(pos, text.substr(from, 1 + random.below(24)));
        }
        break;
      default:  // change a digit: mostly valid JSON with another value
        for (int tries = 0; tries < 16 && !text.empty(); ++tries) {
          const std::size_t at = random.below(text.size());
          if (text[at] >= '0' && text[at] <= '9') {
            text[at] = static_cast<char>('0' + random.below(10));
            break;
          }
        }
        break;
    }
  }
  return text;
}

TEST(RunParamsFuzz, ByteMutationsOfValidDocuments) {
  Random random(kSeed);
  const std::vector<std::string> seeds = seed_documents();
  int parsed = 0;
  int accepted = 0;
  for (int i = 0; i < kByteMutations; ++i) {
    const std::string text = mutate(random, random.pick(seeds));
    json body;
    try {
      body = json::parse(text, nullptr, /*allow_exceptions=*/false);
    } catch (const std::exception& error) {
      FAIL() << "case " << i << ": nlohmann threw " << error.what() << " on " << hex_prefix(text);
    }
    if (body.is_discarded()) continue;
    ++parsed;
    const ::testing::AssertionResult result = check_body(body);
    ASSERT_TRUE(result) << "case " << i << " (seed " << kSeed << "): " << hex_prefix(text);
    if (parse_run_params(body).ok()) ++accepted;
  }
  // The mix must reach both outcomes, or the properties test nothing.
  EXPECT_GT(parsed, kByteMutations / 10);
  EXPECT_GT(accepted, kByteMutations / 100);
  EXPECT_GT(parsed - accepted, kByteMutations / 100);
}

// --- every field with values of every type --------------------------------------------------

std::vector<json> value_pool() {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<json> pool = {
      nullptr,
      true,
      false,
      0,
      1,
      -1,
      2,
      5,
      7,
      9,
      10,
      150,
      8000,
      20000,
      20001,
      100000,
      100001,
      std::numeric_limits<std::int64_t>::min(),
      std::numeric_limits<std::int64_t>::max(),
      std::numeric_limits<std::uint64_t>::max(),
      std::uint64_t{1} << 53,
      (std::uint64_t{1} << 53) + 1,
      0.0,
      -0.0,
      1e-320,
      1e-9,
      1e-8,
      1e-4,
      1e-3,
      0.02,
      0.05,
      0.0500001,
      0.1,
      0.25,
      0.5,
      1.5,
      2.0,
      2.5,
      3.0,
      10.0,
      20.0,
      20.5,
      40.0,
      59.999,
      60.0,
      80.0,
      80.0001,
      400.0,
      400.5,
      8000.0,
      8000.5,
      9007199254740992.0,
      9007199254740994.0,
      1e19,
      1e308,
      -1e308,
      std::numeric_limits<double>::max(),
      std::numeric_limits<double>::min(),
      std::numeric_limits<double>::quiet_NaN(),
      kInf,
      -kInf,
      "",
      "ordered",
      "shuffled",
      "ORDERED",
      "8000",
      "0.5",
      std::string(200, 'x'),
      std::string(201, 'x'),
      std::string(10000, 'y'),
      [] {
        std::string s;
        for (int i = 0; i < 200; ++i) s += "\xce\xbe";
        return s;
      }(),
      [] {
        std::string s;
        for (int i = 0; i < 201; ++i) s += "\xce\xbe";
        return s;
      }(),
      "tab\there",
      "\x01",
      "\x7f",
      "\xc2\x85",
      "\xef\xbf\xbf",
      "\xf0\x9f\x98\x80",
      std::string("a\0b", 3),
      // Invalid UTF-8 (a C++ string can hold it, JSON text cannot).
      "\xff",
      "\xc0\xaf",
      "\xe0\x80\xaf",
      "\xed\xa0\x80",
      "\xf4\x90\x80\x80",
      "\xc3",
      json::array(),
      json::array({1}),
      json::array({nullptr}),
      json::array({json::array({json::array()})}),
      json::object(),
      json::object({{"a", 1}}),
      json::object({{"grains", 150}}),
  };
  json deep = 1;
  for (int i = 0; i < 1000; ++i) deep = json::array({std::move(deep)});
  pool.push_back(std::move(deep));
  return pool;
}

const std::vector<std::string>& key_pool() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> out(known_fields().begin(), known_fields().end());
    const std::vector<std::string> extra = {"",
                                            "Grains",
                                            "grains ",
                                            " name",
                                            "unknown",
                                            "__proto__",
                                            "\xce\xbe",
                                            "\xff",
                                            std::string("seed\0", 5),
                                            std::string(5000, 'k')};
    out.insert(out.end(), extra.begin(), extra.end());
    return out;
  }();
  return keys;
}

TEST(RunParamsFuzz, EveryFieldWithValuesOfEveryType) {
  const std::vector<json> pool = value_pool();
  // Each field alone with each value.
  for (const std::string& key : known_fields()) {
    for (std::size_t v = 0; v < pool.size(); ++v) {
      const json body = {{key, pool[v]}};
      ASSERT_TRUE(check_body(body)) << key << " = value " << v << ": " << describe(body);
      json with_base = {{"grains", 150}, {"width", 10}, {"tilt_rate", 0.02}};
      with_base[key] = pool[v];
      ASSERT_TRUE(check_body(with_base)) << describe(with_base);
    }
  }
  // Random combinations, unknown and odd keys among them.
  Random random(kSeed + 1);
  const std::vector<std::string>& keys = key_pool();
  const json defaults = default_params_json();
  for (int i = 0; i < kFieldValues; ++i) {
    json body = random.chance(0.5) ? defaults : json::object();
    const std::size_t count = 1 + random.below(6);
    for (std::size_t k = 0; k < count; ++k) {
      const std::string& key = random.pick(keys);
      body[key] = random.chance(0.3) && defaults.contains(key) ? defaults[key] : random.pick(pool);
    }
    ASSERT_TRUE(check_body(body)) << "case " << i << ": " << describe(body);
  }
}

// --- random JSON trees ----------------------------------------------------------------------

json random_value(Random& random, const std::vector<json>& pool, int depth) {
  const std::size_t kind = random.below(depth > 0 ? 4 : 2);
  if (kind < 2) return random.pick(pool);
  if (kind == 2) {
    json array = json::array();
    for (std::size_t i = random.below(4); i > 0; --i) {
      array.push_back(random_value(random, pool, depth - 1));
    }
    return array;
  }
  json object = json::object();
  for (std::size_t i = random.below(4); i > 0; --i) {
    object[random.pick(key_pool())] = random_value(random, pool, depth - 1);
  }
  return object;
}

TEST(RunParamsFuzz, RandomDocumentsAndNonObjects) {
  Random random(kSeed + 2);
  const std::vector<json> pool = value_pool();
  for (const json& body : pool) {
    if (body.is_object()) continue;
    Result<RunParams> parsed = parse_run_params(body);
    ASSERT_FALSE(parsed.ok()) << describe(body);
    ASSERT_EQ(parsed.status().errors().size(), 1u) << describe(body);
    EXPECT_EQ(parsed.status().errors()[0].field, "") << describe(body);
  }
  for (int i = 0; i < kRandomDocuments; ++i) {
    const json body = random_value(random, pool, 4);
    ASSERT_TRUE(check_body(body)) << "case " << i << ": " << describe(body);
  }
}

// --- problem documents of hostile texts -----------------------------------------------------

TEST(RunParamsFuzz, ProblemDocumentsOfHostileTextsDump) {
  // What the server quotes in a problem: a path, a query parameter, a header, a key.
  Random random(kSeed + 3);
  std::vector<std::string> texts = {"\xff",         "/runs/\xff\xfe", "\xc0\xaf",
                                    "\xed\xa0\x80", "a\xe2\x82",      std::string("nul\0here", 8),
                                    "\x7f\x01"};
  for (int i = 0; i < 2000 / kScale; ++i) {
    std::string text;
    for (std::size_t n = random.below(64); n > 0; --n) text += static_cast<char>(random.byte());
    texts.push_back(text);
  }
  for (const std::string& text : texts) {
    Status errors;
    errors.add(text, "unknown field");
    errors.add("grains", "must be " + text);
    json problem;
    std::string dumped;
    ASSERT_NO_THROW(problem = problem_json(404, status_title(404), "no run '" + text + "'"))
        << hex_prefix(text);
    ASSERT_NO_THROW(dumped = problem.dump()) << hex_prefix(text);
    ASSERT_NO_THROW(dumped = validation_problem_json(errors).dump()) << hex_prefix(text);
    const json back = json::parse(dumped, nullptr, false);
    ASSERT_FALSE(back.is_discarded()) << hex_prefix(text);
    EXPECT_EQ(back["status"], 422);
    EXPECT_EQ(back["errors"].size(), 2u);
  }
  // Valid UTF-8 is kept as it is.
  const json kept = problem_json(400, status_title(400), "caf\xc3\xa9 \xf0\x9f\x98\x80");
  EXPECT_EQ(kept["detail"], "caf\xc3\xa9 \xf0\x9f\x98\x80");
  EXPECT_EQ(problem_json(400, "t", std::string("a\0b", 3))["detail"], std::string("a\0b", 3));
}

}  // namespace
}  // namespace nscd::api
