// The run resource of api/openapi.yaml (components.schemas.Run) from a stored run: the nulls
// of what a run does not have yet, and the links to results only once it has succeeded.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "nscd/api/run_resource.hpp"

namespace nscd {
namespace {

using nlohmann::json;

TEST(RunResource, AQueuedRunHasNullsWhereItHasNothingYet) {
  api::StoredRun run;
  run.id = "00000000000000ab";
  run.name = "first";
  run.status = "queued";
  run.params_json = R"({"grains":400})";
  run.created_at = "2026-05-01T12:34:56.789Z";
  const json resource = api::run_resource_json(run);
  EXPECT_EQ(resource["id"], "00000000000000ab");
  EXPECT_EQ(resource["name"], "first");
  EXPECT_EQ(resource["status"], "queued");
  EXPECT_EQ(resource["params"], json({{"grains", 400}}));
  EXPECT_EQ(resource["created_at"], "2026-05-01T12:34:56.789Z");
  EXPECT_TRUE(resource["started_at"].is_null());
  EXPECT_TRUE(resource["finished_at"].is_null());
  EXPECT_EQ(resource["progress"],
            json({{"phase", nullptr}, {"fraction", 0.0}, {"step", 0}, {"theta", 0.0}}));
  EXPECT_TRUE(resource["result"].is_null());
  EXPECT_TRUE(resource["error"].is_null());
  EXPECT_EQ(resource["attempts"], 0);
  EXPECT_EQ(resource["checkpoint"],
            json({{"resumes", 0}, {"resumed_from_step", nullptr}, {"refused", nullptr}}));
  EXPECT_EQ(resource["links"],
            json({{"self", "/runs/00000000000000ab"}, {"page", "/?run=00000000000000ab"}}));
}

TEST(RunResource, ASucceededRunLinksItsResults) {
  api::StoredRun run;
  run.id = "r1";
  run.status = "succeeded";
  run.params_json = "{}";
  run.started_at = "2026-05-01T12:35:00.000Z";
  run.finished_at = "2026-05-01T12:40:00.000Z";
  run.progress = {"done", 1.0, 1200, 21.5};
  run.result_json = R"({"theta_c":18.78})";
  run.attempts = 2;
  run.resumes = 1;
  run.resumed_from_step = 600;
  const json resource = api::run_resource_json(run);
  EXPECT_EQ(resource["started_at"], "2026-05-01T12:35:00.000Z");
  EXPECT_EQ(resource["finished_at"], "2026-05-01T12:40:00.000Z");
  EXPECT_EQ(resource["progress"]["phase"], "done");
  EXPECT_EQ(resource["progress"]["step"], 1200);
  EXPECT_EQ(resource["result"], json({{"theta_c", 18.78}}));
  EXPECT_EQ(resource["checkpoint"]["resumes"], 1);
  EXPECT_EQ(resource["checkpoint"]["resumed_from_step"], 600);
  const json& links = resource["links"];
  EXPECT_EQ(links["texture"], "/runs/r1/texture");
  EXPECT_EQ(links["series"], "/runs/r1/series");
  EXPECT_EQ(links["network"], "/runs/r1/network");
  EXPECT_EQ(links["clusters"], "/runs/r1/clusters");
  EXPECT_EQ(links["data"], "/runs/r1/data.h5");
  EXPECT_EQ(links["xdmf"], "/runs/r1/data.xmf");
}

TEST(RunResource, StoredDocumentsThatDoNotParseAreNull) {
  api::StoredRun run;
  run.id = "r2";
  run.status = "failed";
  run.params_json = "{not json";
  run.result_json = "[1,";
  run.error = "the bed did not settle";
  run.checkpoint_note = "another format version";
  const json resource = api::run_resource_json(run);
  EXPECT_TRUE(resource["params"].is_null());
  EXPECT_TRUE(resource["result"].is_null());
  EXPECT_EQ(resource["error"], "the bed did not settle");
  EXPECT_EQ(resource["checkpoint"]["refused"], "another format version");
  EXPECT_EQ(resource["links"].size(), 2u);
}

}  // namespace
}  // namespace nscd
