// The critical contacts' clusters and the precursor bursts (analysis/clusters.hpp) against
// hand-built contact sets and a synthetic series, every expected value computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "nscd/analysis/clusters.hpp"

namespace nscd {
namespace {

constexpr double kFriction = 0.5;

ContactRecord contact(std::int32_t a, std::int32_t b, const Vec2& point, double normal_force,
                      double tangential_force) {
  return {a, b, point, Vec2(1.0, 0.0), normal_force, tangential_force};
}

// A periodic bed of width 10. Grains 0 (x = 9.6), 1 (x = 0.4) and 2 (x = 1.2) are chained
// across the seam x = 0 by two critical contacts; grains 3 and 4 by a third one, away from
// them; grains 2 and 3 by a contact at eta = 0.2 that is not critical.
Snapshot seam_snapshot() {
  Snapshot snapshot;
  snapshot.step = 7;
  snapshot.theta_degrees = 12.0;
  snapshot.width = 10.0;
  snapshot.friction = kFriction;
  snapshot.grains = {{Vec2(9.6, 1.0), 0.4, false},
                     {Vec2(0.4, 1.0), 0.4, false},
                     {Vec2(1.2, 1.0), 0.4, false},
                     {Vec2(5.0, 1.0), 0.4, false},
                     {Vec2(5.8, 1.0), 0.4, false}};
  snapshot.contacts = {
      contact(0, 1, Vec2(0.0, 1.0), 2.0, 1.0),   // eta = 1: critical, on the seam
      contact(1, 2, Vec2(0.8, 1.0), 1.0, -0.5),  // eta = 1, f_T negative
      contact(2, 3, Vec2(3.1, 1.0), 1.0, 0.1),   // eta = 0.2
      contact(3, 4, Vec2(5.4, 1.0), 4.0, 2.0),   // eta = 1
  };
  return snapshot;
}

TEST(Clusters, CriticalContactsJoinAcrossThePeriodicSeam) {
  const std::vector<std::int32_t> labels = label_clusters(seam_snapshot(), {});
  // The two contacts of grains 0-1-2 make the largest cluster (0), the lone one the next.
  EXPECT_EQ(labels, (std::vector<std::int32_t>{0, 0, -1, 1}));
}

TEST(Clusters, StatisticsOfAHandBuiltSet) {
  const ClusterSnapshot s = analyse_clusters(seam_snapshot(), {});
  EXPECT_EQ(s.step, 7);
  EXPECT_EQ(s.theta_degrees, 12.0);
  EXPECT_EQ(s.contacts, 4);
  EXPECT_EQ(s.critical, 3);
  EXPECT_DOUBLE_EQ(s.critical_fraction, 0.75);
  EXPECT_EQ(s.clusters, 2);
  EXPECT_EQ(s.largest_contacts, 2);
  EXPECT_EQ(s.largest_grains, 3);
  // Unwrapped along its contacts the chain spans 9.6 to 11.2 (1.6 D), not 0.4 to 9.6.
  EXPECT_NEAR(s.largest_extent_x, 1.6, 1e-12);
  EXPECT_NEAR(s.largest_extent_y, 0.0, 1e-12);
  // Sizes 2 and 1: (4 + 1) / 3.
  EXPECT_NEAR(s.susceptibility, 5.0 / 3.0, 1e-12);
  // The chain's contact points, unwrapped, at x = 10.0 and 10.8: R_g = 0.4; the lone contact
  // has R_g = 0; weights 2/3 and 1/3.
  EXPECT_NEAR(s.correlation_length, 2.0 * 0.4 / 3.0, 1e-12);
  EXPECT_EQ(s.distribution.edges, (std::vector<std::int64_t>{1, 2, 4}));
  EXPECT_EQ(s.distribution.count, (std::vector<std::int64_t>{1, 1}));
  ASSERT_EQ(s.distribution.density.size(), 2u);
  EXPECT_DOUBLE_EQ(s.distribution.density[0], 1.0 / (2 * 1));
  EXPECT_DOUBLE_EQ(s.distribution.density[1], 1.0 / (2 * 2));
}

TEST(Clusters, XiWidensTheCriticalSetAndBaseContactsCanBeLeftOut) {
  ClusterSettings wide;
  wide.xi = 0.85;  // eta >= 0.15: the contact at 0.2 joins the two clusters
  const ClusterSnapshot joined = analyse_clusters(seam_snapshot(), wide);
  EXPECT_EQ(joined.critical, 4);
  EXPECT_EQ(joined.clusters, 1);
  EXPECT_EQ(joined.largest_contacts, 4);
  EXPECT_EQ(joined.largest_grains, 5);
  EXPECT_NEAR(joined.largest_extent_x, 5.8 - (9.6 - 10.0), 1e-12);
  EXPECT_DOUBLE_EQ(joined.susceptibility, 4.0);

  Snapshot on_base = seam_snapshot();
  on_base.grains[4].fixed = true;
  ClusterSettings without_base;
  without_base.include_base_contacts = false;
  const ClusterSnapshot free_only = analyse_clusters(on_base, without_base);
  EXPECT_EQ(free_only.contacts, 3);
  EXPECT_EQ(free_only.critical, 2);
  EXPECT_EQ(free_only.clusters, 1);
  EXPECT_EQ(label_clusters(on_base, without_base), (std::vector<std::int32_t>{0, 0, -1, -1}));
}

// Placed at random: one critical contact is always alone (chi = 1); when every contact is
// critical a placement changes nothing (the real chi); and a placement is seeded by the step.
TEST(Clusters, RandomPlacementIsTheReferenceWithoutCorrelations) {
  Snapshot one = seam_snapshot();
  for (std::size_t c = 1; c < one.contacts.size(); ++c) one.contacts[c].tangential_force = 0.0;
  EXPECT_DOUBLE_EQ(analyse_clusters(one, {}).random_susceptibility, 1.0);

  Snapshot all = seam_snapshot();
  all.contacts[2].tangential_force = 0.5;  // eta = 1: the four contacts chain grains 0 to 4
  const ClusterSnapshot every = analyse_clusters(all, {});
  EXPECT_DOUBLE_EQ(every.susceptibility, 4.0);
  EXPECT_DOUBLE_EQ(every.random_susceptibility, 4.0);

  // Three of four critical on the chain 0-1-2-3-4: real (2 + 1 apart) 5/3; at random the
  // missing contact is any of the four: 3 (an end: 9/3) or 5/3 (inside), mean over placements
  // between the two.
  const ClusterSnapshot three = analyse_clusters(seam_snapshot(), {});
  EXPECT_GE(three.random_susceptibility, 5.0 / 3.0);
  EXPECT_LE(three.random_susceptibility, 3.0);
  EXPECT_EQ(analyse_clusters(seam_snapshot(), {}).random_susceptibility,
            three.random_susceptibility);
  ClusterSettings none;
  none.shuffles = 0;
  EXPECT_EQ(analyse_clusters(seam_snapshot(), none).random_susceptibility, 0.0);
}

TEST(Clusters, NoCriticalContactGivesZeros) {
  Snapshot quiet = seam_snapshot();
  for (ContactRecord& c : quiet.contacts) c.tangential_force = 0.0;
  const ClusterSnapshot s = analyse_clusters(quiet, {});
  EXPECT_EQ(s.critical, 0);
  EXPECT_EQ(s.clusters, 0);
  EXPECT_EQ(s.largest_contacts, 0);
  EXPECT_EQ(s.susceptibility, 0.0);
  EXPECT_EQ(s.random_susceptibility, 0.0);
  EXPECT_TRUE(s.distribution.edges.empty());
}

TEST(Clusters, PowerLawFitRecoversAKnownExponent) {
  // chi = 3 (theta_c - theta)^-0.7 inside the fit range [0.1, 5]; two points outside it that
  // would pull the fit if they were used.
  const double theta_c = 20.0;
  std::vector<ClusterSnapshot> snapshots;
  for (const double distance : {8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.05}) {
    ClusterSnapshot s;
    s.theta_degrees = theta_c - distance;
    s.susceptibility = (distance < 0.1 || distance > 5.0) ? 1000.0 : 3.0 * std::pow(distance, -0.7);
    snapshots.push_back(s);
  }
  const std::optional<PowerLawFit> fit = fit_susceptibility(snapshots, theta_c, {});
  ASSERT_TRUE(fit);
  EXPECT_NEAR(fit->exponent, 0.7, 1e-9);
  EXPECT_NEAR(fit->exponent_error, 0.0, 1e-9);
  EXPECT_NEAR(fit->prefactor, 3.0, 1e-9);
  EXPECT_EQ(fit->points, 5);
  EXPECT_DOUBLE_EQ(fit->low, 0.25);
  EXPECT_DOUBLE_EQ(fit->high, 4.0);
  // Fewer than three points: no fit.
  snapshots.resize(3);
  EXPECT_FALSE(fit_susceptibility(snapshots, theta_c, {}));
}

Snapshot grains_at(double theta, std::vector<Vec2> positions, std::vector<bool> fixed) {
  Snapshot snapshot;
  snapshot.theta_degrees = theta;
  snapshot.width = 10.0;
  snapshot.friction = kFriction;
  for (std::size_t g = 0; g < positions.size(); ++g) {
    snapshot.grains.push_back({positions[g], 0.5, fixed[g]});
  }
  return snapshot;
}

TEST(Precursors, BurstsOfASyntheticSeries) {
  // Every 0.001 degree: a quiet bed at 1e-7, a triangular burst of height 1e-4 from 5.0 to
  // 5.2 (peak at 5.1); from 5.5 to 6.5 a bed at a converged solve's 1e-9 with a burst of
  // 5e-7 from 6.0 to 6.1, 500 times its baseline but under the 1e-6 floor; and from 7.0 the
  // avalanche's rise, which never falls back.
  std::vector<SeriesPoint> series;
  for (int k = 0; k <= 9000; ++k) {
    const double theta = 0.001 * k;
    double energy = 1e-7;
    if (theta > 5.0 && theta < 5.2) energy += 1e-4 * (1.0 - std::abs(theta - 5.1) / 0.1);
    if (theta >= 5.5 && theta <= 6.5) energy = 1e-9;
    if (theta > 6.0 && theta < 6.1) energy += 5e-7 * (1.0 - std::abs(theta - 6.05) / 0.05);
    if (theta > 7.0) energy = 1e-7 * std::pow(10.0, 5.0 * (theta - 7.0));
    series.push_back({k, theta, 0.3, energy, 100, 10, 0.0, true, 0.0});
  }
  // Around the burst: grain 1 moved 0.3 D, grain 2 0.05 D, grain 3 0.2 D across the seam,
  // the fixed grain 0 (never counted) 1 D.
  const Snapshot before = grains_at(4.5, {Vec2(1, 0), Vec2(2, 2), Vec2(4, 2), Vec2(9.9, 3)},
                                    {true, false, false, false});
  const Snapshot after = grains_at(5.5, {Vec2(2, 0), Vec2(2.3, 2), Vec2(4, 2.05), Vec2(0.1, 3)},
                                   {true, false, false, false});
  const std::vector<const Snapshot*> snapshots = {&before, &after};
  const std::vector<PrecursorBurst> bursts = detect_precursors(series, 7.5, snapshots);
  ASSERT_EQ(bursts.size(), 1u);
  const PrecursorBurst& burst = bursts.front();
  // Above max(10 x 1e-7, 1e-6) = 1e-6 where 1e-4 (1 - |theta - 5.1| / 0.1) > 9e-7.
  EXPECT_NEAR(burst.theta_start, 5.001, 1e-9);
  EXPECT_NEAR(burst.theta_end, 5.199, 1e-9);
  EXPECT_NEAR(burst.theta_peak, 5.1, 1e-9);
  EXPECT_DOUBLE_EQ(burst.baseline, 1e-7);
  EXPECT_NEAR(burst.peak_energy, 1e-4 + 1e-7, 1e-15);
  // The rises add up to the peak less the energy before the start.
  EXPECT_NEAR(burst.energy_released, 1e-4, 1e-12);
  ASSERT_TRUE(burst.grains_moved);
  EXPECT_EQ(*burst.grains_moved, 2);
  EXPECT_EQ(burst.snapshot_before, 4.5);
  EXPECT_EQ(burst.snapshot_after, 5.5);

  // Without theta_c the avalanche's rise still never ends: the same single burst. A theta_c
  // inside the burst drops it.
  EXPECT_EQ(detect_precursors(series, std::nullopt, snapshots).size(), 1u);
  EXPECT_TRUE(detect_precursors(series, 5.15, snapshots).empty());
  // A lower floor lets the small burst in; without snapshots around it, no grain count.
  PrecursorSettings low_floor;
  low_floor.floor_energy = 1e-7;
  const std::vector<PrecursorBurst> both = detect_precursors(series, 7.5, {}, low_floor);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_NEAR(both[1].theta_peak, 6.05, 1e-9);
  EXPECT_FALSE(both[1].grains_moved);
}

TEST(Clusters, RunAnalysisOrdersTheSnapshotsAndNamesBadSettings) {
  Snapshot late = seam_snapshot();
  late.theta_degrees = 14.0;
  Snapshot early = seam_snapshot();
  early.theta_degrees = 11.0;
  for (ContactRecord& c : early.contacts) c.tangential_force = 0.0;
  const std::vector<const Snapshot*> snapshots = {&late, &early};
  const Result<ClusterReport> report = analyse_run_clusters(snapshots, {}, 15.0);
  ASSERT_TRUE(report.ok());
  ASSERT_EQ(report.value().snapshots.size(), 2u);
  EXPECT_EQ(report.value().snapshots[0].theta_degrees, 11.0);
  EXPECT_EQ(report.value().snapshots[1].susceptibility, 5.0 / 3.0);
  EXPECT_EQ(report.value().susceptibility_peak, 5.0 / 3.0);
  EXPECT_EQ(report.value().susceptibility_peak_theta, 14.0);
  EXPECT_FALSE(report.value().fit);  // two snapshots

  ClusterSettings bad;
  bad.xi = 1.5;
  bad.fit_low = 6.0;
  const Result<ClusterReport> refused = analyse_run_clusters(snapshots, {}, 15.0, bad);
  ASSERT_FALSE(refused.ok());
  std::vector<std::string> fields;
  for (const FieldError& error : refused.status().errors()) fields.push_back(error.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"xi", "fit_high"}));
}

}  // namespace
}  // namespace nscd
