// The bed document (api/include/nscd/api/bed_document.hpp): every error names its key, the
// packing's errors name the grains, and a rained bed survives the trip through the document
// bit for bit, to the same id and the same next step.
#include "nscd/api/bed_document.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <string>

#include "nscd/api/hash.hpp"
#include "nscd/api/run_params.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/world.hpp"
#include "support/bed_documents.hpp"
#include "support/field_errors.hpp"

namespace nscd::api {
namespace {

using test_support::fields_of;
using test_support::message_for;

using nlohmann::json;

using test_support::little_bed;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(BedDocument, FnvHexIsTheReferenceHash) {
  // The FNV-1a test vectors of the reference implementation.
  EXPECT_EQ(fnv1a_hex(""), "cbf29ce484222325");
  EXPECT_EQ(fnv1a_hex("a"), "af63dc4c8601ec8c");
  EXPECT_EQ(fnv1a_hex("foobar"), "85944171f73967e8");
}

TEST(BedDocument, AGoodBedIsImportedAndMeasured) {
  const Result<ImportedBed> bed = parse_bed_document(little_bed());
  ASSERT_TRUE(bed.ok()) << bed.status().to_string();
  EXPECT_EQ(bed.value().width, 4.0);
  EXPECT_EQ(bed.value().bed.report.free_grains, 4);
  EXPECT_EQ(bed.value().bed.report.base_grains, 4);
  EXPECT_GT(bed.value().bed.report.height, 1.0);
  EXPECT_TRUE(bed_id_is_valid(bed.value().id));
  EXPECT_EQ(bed.value().id.size(), 16u);
  const json summary = bed_summary_json(bed.value());
  EXPECT_EQ(summary["id"], bed.value().id);
  EXPECT_EQ(summary["free_grains"], 4);
  EXPECT_EQ(summary["base_grains"], 4);
  for (const char* key : {"width", "height", "solid_fraction"}) EXPECT_TRUE(summary.contains(key));
}

TEST(BedDocument, TheIdDependsOnTheGrainsNotOnTheSpelling) {
  const std::string id = parse_bed_document(little_bed()).value().id;
  json spelled = json::parse(little_bed().dump(2));  // indented, reparsed
  spelled["width"] = 4;                              // an integer
  spelled["grain_fixed"] = {true, true, true, true, false, false, false, false};
  EXPECT_EQ(parse_bed_document(spelled).value().id, id);
  EXPECT_EQ(bed_id(parse_bed_document(spelled).value().bed, 4.0), id);
  EXPECT_EQ(fnv1a_hex(bed_to_json(parse_bed_document(spelled).value().bed, 4.0).dump()), id);

  json moved = little_bed();
  moved["grain_position"][5][0] = 2.0000000000000004;  // one ulp
  EXPECT_NE(parse_bed_document(moved).value().id, id);
}

TEST(BedDocument, TypeErrorsNameTheirKey) {
  EXPECT_EQ(fields_of(parse_bed_document(json::array()).status()), std::set<std::string>{""});
  EXPECT_EQ(fields_of(parse_bed_document(json::object()).status()),
            (std::set<std::string>{"width", "grain_position", "grain_radius", "grain_fixed"}));
  EXPECT_PRED2(contains, message_for(parse_bed_document(json::object()).status(), "width"),
               "is required");

  json bad = little_bed();
  bad["width"] = "wide";
  bad["grain_position"][2] = {1.0, "a"};
  bad["grain_position"][6] = {1.0};
  bad["grain_radius"][1] = nullptr;
  bad["grain_fixed"][3] = 2;
  const Status status = parse_bed_document(bad).status();
  EXPECT_EQ(fields_of(status),
            (std::set<std::string>{"width", "grain_position", "grain_radius", "grain_fixed"}));
  EXPECT_EQ(message_for(status, "grain_position"),
            "entry 2 must be a pair [x, y] of finite numbers (and 1 more)");
  EXPECT_EQ(message_for(status, "grain_radius"), "entry 1 must be a finite number");
  EXPECT_EQ(message_for(status, "grain_fixed"), "entry 3 must be 0, 1, false or true");

  json arrays = little_bed();
  arrays["grain_radius"] = 0.5;
  EXPECT_EQ(fields_of(parse_bed_document(arrays).status()), std::set<std::string>{"grain_radius"});

  json out_of_range = little_bed();
  out_of_range["width"] = 1000.0;
  EXPECT_EQ(message_for(parse_bed_document(out_of_range).status(), "width"),
            "must be a number in [4, 400] D");
}

TEST(BedDocument, UnknownKeysAreErrors) {
  json bed = little_bed();
  bed["grain_velocity"] = json::array();
  bed["colour"] = "red";
  EXPECT_EQ(fields_of(parse_bed_document(bed).status()),
            (std::set<std::string>{"grain_velocity", "colour"}));
}

TEST(BedDocument, LengthsThatDoNotMatchAreNamed) {
  json bed = {{"width", 400.0}};
  bed["grain_position"] = json::array();
  bed["grain_radius"] = json::array();
  bed["grain_fixed"] = json::array();
  for (int i = 0; i < 2000; ++i) {
    bed["grain_position"].push_back({0.2 * (i % 2000), 0.0});
    if (i < 1999) bed["grain_radius"].push_back(0.1);
    bed["grain_fixed"].push_back(1);
  }
  const Status status = parse_bed_document(bed).status();
  EXPECT_EQ(fields_of(status), std::set<std::string>{"grain_radius"});
  EXPECT_EQ(message_for(status, "grain_radius"), "has 1999 entries, grain_position has 2000");
}

TEST(BedDocument, NonFiniteAndFarNumbersAreRefused) {
  json bed = little_bed();
  bed["grain_position"][4][1] = std::numeric_limits<double>::quiet_NaN();
  bed["grain_position"][5][1] = 2e6;
  bed["grain_radius"][0] = std::numeric_limits<double>::infinity();
  const Status status = parse_bed_document(bed).status();
  EXPECT_EQ(fields_of(status), (std::set<std::string>{"grain_position", "grain_radius"}));
  EXPECT_PRED2(contains, status.to_string(), "entry 4 must be a pair [x, y] of finite numbers");
  EXPECT_PRED2(contains, status.to_string(), "entry 5 has |y| above 1e+06 D");

  json width = little_bed();
  width["width"] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(message_for(parse_bed_document(width).status(), "width"), "must be a finite number");
}

TEST(BedDocument, VelocitiesAreOptionalAndChecked) {
  json moving = little_bed();
  const std::size_t n = moving["grain_radius"].size();
  moving["grain_velocity"] = json::array();
  moving["grain_angular_velocity"] = json::array();
  for (std::size_t i = 0; i < n; ++i) {
    moving["grain_velocity"].push_back({0.001 * static_cast<double>(i), -0.5});
    moving["grain_angular_velocity"].push_back(0.25);
  }
  const Result<ImportedBed> read = parse_bed_document(moving);
  ASSERT_TRUE(read.ok()) << read.status().to_string();
  EXPECT_EQ(read.value().bed.disks[3].velocity, Vec2(0.003, -0.5));
  EXPECT_EQ(read.value().bed.disks[3].angular_velocity, 0.25);
  EXPECT_NE(read.value().id, parse_bed_document(little_bed()).value().id);
  EXPECT_EQ(bed_to_json(read.value().bed, 4.0)["grain_velocity"], moving["grain_velocity"]);

  // All at rest: the document and the id of a bed without them.
  json resting = little_bed();
  resting["grain_velocity"] = json::array();
  resting["grain_angular_velocity"] = json::array();
  for (std::size_t i = 0; i < n; ++i) {
    resting["grain_velocity"].push_back({0, 0});
    resting["grain_angular_velocity"].push_back(0);
  }
  EXPECT_EQ(parse_bed_document(resting).value().id, parse_bed_document(little_bed()).value().id);

  json bad = moving;
  bad["grain_velocity"][2] = {1e4, 0};
  bad["grain_velocity"][5] = "fast";
  bad["grain_angular_velocity"].erase(0);
  const Result<ImportedBed> refused = parse_bed_document(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(fields_of(refused.status()),
            (std::set<std::string>{"grain_velocity", "grain_angular_velocity"}));
  EXPECT_TRUE(contains(message_for(refused.status(), "grain_velocity"), "entry 2"));
  EXPECT_TRUE(contains(message_for(refused.status(), "grain_velocity"), "and 1 more"));
  EXPECT_TRUE(contains(message_for(refused.status(), "grain_angular_velocity"), "entries"));
}

TEST(BedDocument, TwoGrainsThatOverlapAreNamedTogether) {
  json bed = little_bed();
  bed["grain_position"][6] = {1.2, std::sqrt(0.75)};  // 0.2 D from grain 4: overlap 0.8 D
  const Status status = parse_bed_document(bed).status();
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(fields_of(status), std::set<std::string>{"grains"});
  EXPECT_PRED2(contains, message_for(status, "grains"), "grains 4 and 6 overlap");
}

TEST(BedDocument, AGrainOutsideThePeriodIsNamed) {
  for (const double x : {4.0, -0.1, 7.5}) {
    json bed = little_bed();
    bed["grain_position"][5] = {x, std::sqrt(0.75)};
    const Status status = parse_bed_document(bed).status();
    ASSERT_FALSE(status.ok()) << x;
    EXPECT_EQ(fields_of(status), std::set<std::string>{"grains"}) << x;
    EXPECT_PRED2(contains, message_for(status, "grains"), "grain 5") << x;
  }
}

TEST(BedDocument, TooManyFreeGrainsAreRefusedBeforeTheImport) {
  json bed = {{"width", 400.0}};
  bed["grain_position"] = json::array();
  bed["grain_radius"] = json::array();
  bed["grain_fixed"] = json::array();
  for (int i = 0; i <= kMaxBedFreeGrains; ++i) {
    bed["grain_position"].push_back({0.01 * (i % 40000), 0.0});  // overlapping: never imported
    bed["grain_radius"].push_back(0.5);
    bed["grain_fixed"].push_back(0);
  }
  const Status status = parse_bed_document(bed).status();
  EXPECT_EQ(fields_of(status), std::set<std::string>{"grain_fixed"});
  EXPECT_PRED2(contains, message_for(status, "grain_fixed"), "20001 free grains");
}

// A rained bed as the CLI writes it and the server reads it: the same disks, bit for bit, the
// same id, and the same first step. The document has no velocities: the original's are set to
// zero for the comparison of the steps (a rained bed still creeps at 1e-7 m g D).
TEST(BedDocument, ARainedBedSurvivesTheRoundTrip) {
  TiltSettings settings;
  settings.bed.grains = 60;
  settings.bed.width = 10.0;
  settings.bed.seed = 3;
  settings.world.periodic_width = 10.0;
  const Result<BedState> rained = prepare_tilt_bed(settings);
  ASSERT_TRUE(rained.ok()) << rained.status().to_string();
  const BedState& original = rained.value();

  const std::string text = bed_to_json(original, 10.0).dump();
  const Result<ImportedBed> read = parse_bed_document(json::parse(text));
  ASSERT_TRUE(read.ok()) << read.status().to_string();
  const BedState& copy = read.value().bed;
  ASSERT_EQ(copy.disks.size(), original.disks.size());
  for (std::size_t i = 0; i < copy.disks.size(); ++i) {
    const DiskDef& a = original.disks[i];
    const DiskDef& b = copy.disks[i];
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.position.x()),
              std::bit_cast<std::uint64_t>(b.position.x()))
        << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.position.y()),
              std::bit_cast<std::uint64_t>(b.position.y()))
        << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.radius), std::bit_cast<std::uint64_t>(b.radius)) << i;
    EXPECT_EQ(a.fixed, b.fixed) << i;
    // The rain's last velocities travel with the document, bit for bit.
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.velocity.x()),
              std::bit_cast<std::uint64_t>(b.velocity.x()))
        << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.velocity.y()),
              std::bit_cast<std::uint64_t>(b.velocity.y()))
        << i;
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.angular_velocity),
              std::bit_cast<std::uint64_t>(b.angular_velocity))
        << i;
  }
  EXPECT_TRUE(json::parse(text).contains("grain_velocity"));
  EXPECT_EQ(read.value().id, bed_id(original, 10.0));
  EXPECT_EQ(bed_to_json(copy, 10.0).dump(), text);
  EXPECT_EQ(copy.report.free_grains, original.report.free_grains);
  EXPECT_EQ(copy.report.base_grains, original.report.base_grains);

  // One step of each, in the world run_tilt builds (tilt.cpp: experiment_world, world_from_bed).
  WorldSettings world_settings = settings.world;
  world_settings.periodic_width = settings.bed.width;
  world_settings.gravity = Vec2(0.0, -1.0);  // theta_start = 0
  const auto first_step = [&](const BedState& bed) {
    World world = World::create(world_settings).value();
    for (const DiskDef& disk : bed.disks) EXPECT_TRUE(world.add_disk(disk).ok());
    const std::uint64_t before = world.state_hash();
    (void)world.step();
    return std::pair{before, world.state_hash()};
  };
  const auto [original_before, original_after] = first_step(original);
  const auto [copy_before, copy_after] = first_step(copy);
  EXPECT_EQ(copy_before, original_before);
  EXPECT_EQ(copy_after, original_after);
  EXPECT_NE(original_after, original_before);  // the step did move something
}

}  // namespace
}  // namespace nscd::api
