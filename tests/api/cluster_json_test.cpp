// The clusters document (api/cluster_json.hpp): its columns, the window flags, nulls for what
// is undefined, and the choice of distributions by slope.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nscd/api/cluster_json.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

ClusterReport two_snapshots() {
  ClusterReport report;
  report.theta_c = 18.0;
  for (const double theta : {12.0, 16.5}) {
    ClusterSnapshot s;
    s.theta_degrees = theta;
    s.step = static_cast<std::int64_t>(theta * 1000);
    s.contacts = 100;
    s.critical = theta > 15 ? 20 : 5;
    s.critical_fraction = static_cast<double>(s.critical) / 100.0;
    s.susceptibility = theta > 15 ? 2.0 : 1.0;
    s.distribution.edges = {1, 2, 4};
    s.distribution.count = {3, 1};
    s.distribution.density = {0.75, 0.125};
    report.snapshots.push_back(s);
  }
  report.precursors.push_back(PrecursorBurst{});
  report.precursors.back().peak_energy = std::nan("");
  return report;
}

TEST(ClustersJson, ColumnsWindowFlagsAndNulls) {
  const json doc = clusters_to_json(two_snapshots(), 15.0, 18.0);
  EXPECT_EQ(doc["theta_c"], 18.0);
  EXPECT_EQ(doc["snapshots"]["theta"], json({12.0, 16.5}));
  EXPECT_EQ(doc["snapshots"]["in_window"], json({false, true}));
  EXPECT_EQ(doc["snapshots"]["critical"], json({5, 20}));
  EXPECT_EQ(doc["snapshots"]["susceptibility"], json({1.0, 2.0}));
  EXPECT_EQ(doc["distributions"].size(), 2u);
  EXPECT_EQ(doc["distributions"][1]["count"], json({3, 1}));
  EXPECT_TRUE(doc["fit"].is_null());
  EXPECT_TRUE(doc["susceptibility_peak"].is_null());
  ASSERT_EQ(doc["precursors"].size(), 1u);
  EXPECT_TRUE(doc["precursors"][0]["peak_energy"].is_null());  // NaN has no JSON spelling
  EXPECT_TRUE(doc["precursors"][0]["grains_moved"].is_null());
  EXPECT_EQ(doc["window"], json({15.0, 18.0}));
}

TEST(ClustersJson, DistributionsNearestTheAskedSlopes) {
  json doc = clusters_to_json(two_snapshots(), 15.0, 18.0);
  const std::vector<double> near_both = {16.0, 17.0};  // both nearest 16.5: kept once
  keep_nearest_distributions(doc, near_both);
  ASSERT_EQ(doc["distributions"].size(), 1u);
  EXPECT_EQ(doc["distributions"][0]["theta"], 16.5);

  json all = clusters_to_json(two_snapshots(), 15.0, 18.0);
  keep_nearest_distributions(all, {});
  EXPECT_EQ(all["distributions"].size(), 2u);
  json odd = {{"distributions", {{{"no_theta", 1}}, 3}}};  // nothing to compare: none kept
  const std::vector<double> one = {1.0};
  keep_nearest_distributions(odd, one);
  EXPECT_TRUE(odd["distributions"].empty());
}

}  // namespace
}  // namespace nscd::api
