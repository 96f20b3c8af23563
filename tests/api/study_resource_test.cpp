// The study resource of api/openapi.yaml (components.schemas.Study) from a stored study and its
// runs: the counts and the progress against values computed by hand, the runs' entries, and
// the nulls of documents that do not parse.
#include "nscd/api/study_resource.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <vector>

namespace nscd {
namespace {

using nlohmann::json;

api::StoredStudy a_study() {
  api::StoredStudy study;
  study.id = "00000000000000cd";
  study.name = "friction";
  study.status = "running";
  study.spec_json = R"({"vary":{"friction":[0.3,0.5]}})";
  study.axes_json = R"(["friction"])";
  study.created_at = "2026-05-01T12:34:56.789Z";
  return study;
}

// One run of each status. The queued run's fraction is left over from an interrupted attempt
// and the cancelled run stopped at 0.3: neither is what the study's progress counts.
std::vector<api::StoredStudyRun> one_run_of_each_status() {
  return {{"r1", "queued", 0.7, R"({"friction":0.3})", ""},
          {"r2", "running", 0.25, R"({"friction":0.5})", ""},
          {"r3", "succeeded", 1.0, R"({"friction":0.3})", R"({"theta_c":18.5})"},
          {"r4", "failed", 0.6, R"({"friction":0.5})", ""},
          {"r5", "cancelled", 0.3, R"({"friction":0.3})", ""}};
}

TEST(StudyResource, CountsAndProgressAreThoseOfItsRuns) {
  const std::vector<api::StoredStudyRun> runs = one_run_of_each_status();
  const json resource = api::study_resource_json(a_study(), runs, true);
  EXPECT_EQ(resource["runs_total"], 5);
  EXPECT_EQ(
      resource["counts"],
      json({{"queued", 1}, {"running", 1}, {"succeeded", 1}, {"failed", 1}, {"cancelled", 1}}));
  // (0 + 0.25 + 1 + 1 + 1) / 5: finished runs count whole, the queued one not at all.
  EXPECT_DOUBLE_EQ(resource["progress"].get<double>(), 0.65);
  ASSERT_EQ(resource["runs"].size(), 5u);
  EXPECT_EQ(resource["runs"][0]["progress"], 0.0);
  EXPECT_EQ(resource["runs"][1]["progress"], 0.25);
  EXPECT_EQ(resource["runs"][4]["progress"], 1.0);
}

TEST(StudyResource, EachRunShowsItsPointItsThetaCAndItsLinks) {
  const std::vector<api::StoredStudyRun> runs = one_run_of_each_status();
  const json resource = api::study_resource_json(a_study(), runs, true);
  const json& succeeded = resource["runs"][2];
  EXPECT_EQ(succeeded["id"], "r3");
  EXPECT_EQ(succeeded["status"], "succeeded");
  EXPECT_EQ(succeeded["point"], json({{"friction", 0.3}}));
  EXPECT_EQ(succeeded["theta_c"], 18.5);
  EXPECT_EQ(succeeded["links"], json({{"self", "/runs/r3"}, {"page", "/?run=r3"}}));
  EXPECT_TRUE(resource["runs"][3]["theta_c"].is_null());
}

TEST(StudyResource, TheListFormHasNoRuns) {
  const std::vector<api::StoredStudyRun> runs = one_run_of_each_status();
  const json resource = api::study_resource_json(a_study(), runs, false);
  EXPECT_FALSE(resource.contains("runs"));
  EXPECT_EQ(resource["runs_total"], 5);
  EXPECT_EQ(resource["links"], json({{"self", "/studies/00000000000000cd"},
                                     {"summary", "/studies/00000000000000cd/summary"},
                                     {"table", "/studies/00000000000000cd/runs.csv"},
                                     {"page", "/?study=00000000000000cd"}}));
}

TEST(StudyResource, AStudyWithoutRunsHasNoProgressAndBadDocumentsAreNull) {
  api::StoredStudy study = a_study();
  study.spec_json = "{not json";
  const json resource = api::study_resource_json(study, {}, true);
  EXPECT_EQ(resource["progress"], 0.0);
  EXPECT_EQ(resource["runs_total"], 0);
  EXPECT_EQ(resource["runs"], json::array());
  EXPECT_TRUE(resource["spec"].is_null());
  EXPECT_EQ(resource["axes"], json({"friction"}));
  EXPECT_EQ(resource["name"], "friction");
  EXPECT_EQ(resource["status"], "running");
  EXPECT_EQ(resource["created_at"], "2026-05-01T12:34:56.789Z");
}

}  // namespace
}  // namespace nscd
