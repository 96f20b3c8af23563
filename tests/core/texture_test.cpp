// The texture analysis of SPEC section 3 on contact sets computed by hand.
#include "nscd/analysis/texture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "support/field_errors.hpp"

namespace nscd {
namespace {

using test_support::names_field;

constexpr double kTight = 1e-12;

Vec2 unit(double degrees) {
  const double radians = degrees * kPi / 180.0;
  return Vec2(std::cos(radians), std::sin(radians));
}

ContactRecord make_contact(std::int32_t a, std::int32_t b, const Vec2& normal, double f_n,
                           double f_t, const Vec2& point = Vec2(1.0, 9.5)) {
  return ContactRecord{a, b, point, normal, f_n, f_t};
}

/// Eta of a contact with f_N = 1 at mu = 0.5: f_T = eta / 2.
ContactRecord with_eta(double eta, const Vec2& normal = Vec2(0.0, 1.0),
                       const Vec2& point = Vec2(1.0, 9.5), double f_n = 1.0) {
  return make_contact(0, 1, normal, f_n, 0.5 * eta * f_n, point);
}

/// A periodic bed 4 D wide whose free grains (r = 0.5, centres at y = 9.5) make a flat
/// surface at y = 10, over two fixed base grains (indices 4 and 5).
Snapshot flat_bed(double friction = 0.5) {
  Snapshot snapshot;
  snapshot.theta_degrees = 20.0;
  snapshot.width = 4.0;
  snapshot.friction = friction;
  for (int i = 0; i < 4; ++i) {
    snapshot.grains.push_back({Vec2(0.5 + i, 9.5), 0.5, false});
  }
  snapshot.grains.push_back({Vec2(1.0, 0.5), 0.5, true});
  snapshot.grains.push_back({Vec2(3.0, 0.5), 0.5, true});
  return snapshot;
}

TextureReport analyse(const Snapshot& snapshot, const TextureSettings& settings = {}) {
  const std::vector<Snapshot> snapshots{snapshot};
  Result<TextureReport> report = analyse_texture(snapshots, 20.0, 17.0, 20.0, settings);
  EXPECT_TRUE(report.ok()) << report.status().to_string();
  return std::move(report).value();
}

TEST(TextureMobilisation, KnownForcesClampAndFriction) {
  EXPECT_NEAR(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, 0.5), 0.5), 0.5, kTight);
  EXPECT_NEAR(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, -0.5), 0.5), 0.5, kTight);
  EXPECT_NEAR(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, 0.25), 0.25), 0.5, kTight);
  EXPECT_NEAR(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, 0.3), 0.2), 0.75, kTight);
  // Beyond the cone (a solver residual) is clamped to 1.
  EXPECT_EQ(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, 1.5), 0.5), 1.0);
  EXPECT_EQ(mobilisation(make_contact(0, 1, Vec2(0, 1), 2.0, 0.0), 0.5), 0.0);
  // No normal force: no friction can be carried.
  EXPECT_EQ(mobilisation(make_contact(0, 1, Vec2(0, 1), 0.0, 0.0), 0.5), 0.0);
  EXPECT_EQ(mobilisation(make_contact(0, 1, Vec2(0, 1), 0.0, 0.1), 0.5), 1.0);
}

TEST(TextureDirection, AxialDegrees) {
  EXPECT_NEAR(axial_direction_degrees(Vec2(1, 0)), 0.0, kTight);
  EXPECT_NEAR(axial_direction_degrees(Vec2(0, 1)), 90.0, kTight);
  EXPECT_NEAR(axial_direction_degrees(Vec2(0, -1)), 90.0, kTight);
  EXPECT_NEAR(axial_direction_degrees(Vec2(-1, 0)), 0.0, kTight);
  EXPECT_NEAR(axial_direction_degrees(Vec2(-1, -0.0)), 0.0, kTight);
  EXPECT_NEAR(axial_direction_degrees(Vec2(1, 1) / std::sqrt(2.0)), 45.0, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(Vec2(1, -1) / std::sqrt(2.0)), -45.0, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(Vec2(-1, -1) / std::sqrt(2.0)), 45.0, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(unit(-89.9)), -89.9, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(unit(89.9)), 89.9, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(unit(90.1)), -89.9, 1e-9);
  EXPECT_NEAR(axial_direction_degrees(unit(-90.1)), 89.9, 1e-9);
}

TEST(TexturePrincipalValues, RotatedDiagonalTensor) {
  const double angle = 30.0 * kPi / 180.0;
  Mat2 rotation;
  rotation << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  const Mat2 tensor = rotation * Vec2(0.8, 0.2).asDiagonal() * rotation.transpose();
  const PrincipalValues values = principal_values(tensor);
  EXPECT_NEAR(values.lambda1, 0.8, kTight);
  EXPECT_NEAR(values.lambda2, 0.2, kTight);
  EXPECT_NEAR(values.anisotropy, 2.0 * (0.8 - 0.2), kTight);
  EXPECT_NEAR(values.direction_degrees, 30.0, 1e-9);

  // Major axis along y, and the -y side of the axial range folded onto +90.
  const PrincipalValues vertical = principal_values(Vec2(0.2, 0.8).asDiagonal().toDenseMatrix());
  EXPECT_NEAR(vertical.direction_degrees, 90.0, kTight);
  EXPECT_NEAR(vertical.lambda1, 0.8, kTight);
  Mat2 vertical_negative_shear;
  vertical_negative_shear << 0.2, -0.0, -0.0, 0.8;
  EXPECT_NEAR(principal_values(vertical_negative_shear).direction_degrees, 90.0, kTight);

  // Isotropic: direction 0 by convention.
  const PrincipalValues isotropic = principal_values(0.5 * Mat2::Identity());
  EXPECT_NEAR(isotropic.anisotropy, 0.0, kTight);
  EXPECT_EQ(isotropic.direction_degrees, 0.0);

  // Only the symmetric part counts: [[1, 2], [0, 1]] -> [[1, 1], [1, 1]], eigenvalues 2 and 0.
  Mat2 skewed;
  skewed << 1.0, 2.0, 0.0, 1.0;
  const PrincipalValues symmetric = principal_values(skewed);
  EXPECT_NEAR(symmetric.lambda1, 2.0, kTight);
  EXPECT_NEAR(symmetric.lambda2, 0.0, kTight);
  EXPECT_NEAR(symmetric.direction_degrees, 45.0, 1e-9);
}

TEST(TextureSubsets, PXiFromHandMadeEta) {
  Snapshot snapshot = flat_bed();
  for (const double eta : {1.0, 0.95, 0.5, 0.2}) snapshot.contacts.push_back(with_eta(eta));
  const TextureReport report = analyse(snapshot);
  ASSERT_EQ(report.xi.size(), 101u);
  EXPECT_EQ(report.xi[0], 0.0);
  EXPECT_NEAR(report.xi[5], 0.05, kTight);
  EXPECT_EQ(report.xi[100], 1.0);
  EXPECT_EQ(report.contacts, 4);
  EXPECT_EQ(report.snapshots, 1);
  EXPECT_NEAR(report.p_xi[0], 0.25, kTight);   // eta = 1
  EXPECT_NEAR(report.p_xi[4], 0.25, kTight);   // xi = 0.04: eta >= 0.96
  EXPECT_NEAR(report.p_xi[5], 0.5, kTight);    // xi = 0.05: eta >= 0.95 takes 0.95
  EXPECT_NEAR(report.p_xi[49], 0.5, kTight);   // eta >= 0.51
  EXPECT_NEAR(report.p_xi[50], 0.75, kTight);  // eta >= 0.5
  EXPECT_NEAR(report.p_xi[79], 0.75, kTight);  // eta >= 0.21
  EXPECT_NEAR(report.p_xi[80], 1.0, kTight);   // eta >= 0.2
  EXPECT_NEAR(report.p_xi[100], 1.0, kTight);
  ASSERT_TRUE(report.mean_eta.has_value());
  EXPECT_NEAR(*report.mean_eta, (1.0 + 0.95 + 0.5 + 0.2) / 4.0, kTight);
  // The paper's three groups: eta >= 0.9, [0.3, 0.9), < 0.3.
  EXPECT_NEAR(*report.high_mobilisation_fraction, 0.5, kTight);
  EXPECT_NEAR(*report.intermediate_fraction, 0.25, kTight);
  EXPECT_NEAR(*report.low_mobilisation_fraction, 0.25, kTight);
  EXPECT_NEAR(report.gravity_direction_degrees, -70.0, 1e-9);
  EXPECT_EQ(report.window_low, 17.0);
  EXPECT_EQ(report.window_high, 20.0);
  ASSERT_TRUE(report.theta_c.has_value());
  EXPECT_EQ(*report.theta_c, 20.0);
  EXPECT_TRUE(report.includes_base_contacts);
}

TEST(TextureSubsets, ThresholdToleranceAtTheCoulombCone) {
  Snapshot snapshot = flat_bed();
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.5));  // f_T = mu f_N
  snapshot.contacts.push_back(
      make_contact(0, 1, Vec2(0, 1), 1.0, 0.5 * (1.0 - 1e-12)));  // within 1e-9
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.5 * (1.0 - 1e-6)));
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.5 * 0.3));
  EXPECT_NEAR(analyse(snapshot).p_xi[0], 0.5, kTight);

  TextureSettings strict;
  strict.threshold_tolerance = 0.0;
  EXPECT_NEAR(analyse(snapshot, strict).p_xi[0], 0.25, kTight);

  // The groups' thresholds carry the same tolerance: 0.9 and 0.3 fall on the upper side.
  Snapshot groups = flat_bed();
  for (const double eta : {0.45 / 0.5, 0.15 / 0.5, 0.2999, 0.95}) {
    groups.contacts.push_back(with_eta(eta));
  }
  const TextureReport report = analyse(groups);
  EXPECT_NEAR(*report.high_mobilisation_fraction, 0.5, kTight);
  EXPECT_NEAR(*report.intermediate_fraction, 0.25, kTight);
  EXPECT_NEAR(*report.low_mobilisation_fraction, 0.25, kTight);
}

TEST(TexturePolarMap, SectorsAndCountsWithTheWrapAtNinety) {
  Snapshot snapshot = flat_bed();
  snapshot.contacts.push_back(with_eta(0.2, Vec2(1, 0)));   // 0: sector (-10, 0]
  snapshot.contacts.push_back(with_eta(0.4, unit(5.0)));    // sector (0, 10]
  snapshot.contacts.push_back(with_eta(1.0, unit(-45.0)));  // sector (-50, -40]
  snapshot.contacts.push_back(with_eta(0.6, unit(89.9)));   // last sector (80, 90]
  snapshot.contacts.push_back(with_eta(0.8, unit(-89.9)));  // first sector (-90, -80]
  snapshot.contacts.push_back(with_eta(0.4, Vec2(0, -1)));  // -90 is +90: last sector
  const PolarMap map = analyse(snapshot).eta_polar;
  ASSERT_EQ(map.phi_degrees.size(), 18u);
  ASSERT_EQ(map.eta.size(), 18u);
  ASSERT_EQ(map.count.size(), 18u);
  EXPECT_NEAR(map.phi_degrees[0], -85.0, kTight);
  EXPECT_NEAR(map.phi_degrees[17], 85.0, kTight);
  const std::vector<std::int64_t> expected_count{1, 0, 0, 0, 1, 0, 0, 0, 1,
                                                 1, 0, 0, 0, 0, 0, 0, 0, 2};
  EXPECT_EQ(map.count, expected_count);
  EXPECT_NEAR(*map.eta[0], 0.8, kTight);
  EXPECT_NEAR(*map.eta[4], 1.0, kTight);
  EXPECT_NEAR(*map.eta[8], 0.2, kTight);
  EXPECT_NEAR(*map.eta[9], 0.4, kTight);
  EXPECT_NEAR(*map.eta[17], 0.5, kTight);
  EXPECT_FALSE(map.eta[1].has_value());
  EXPECT_FALSE(map.eta[16].has_value());

  TextureSettings coarse;
  coarse.sector_degrees = 90.0;  // (-90, 0] and (0, 90]
  const PolarMap halves = analyse(snapshot, coarse).eta_polar;
  EXPECT_EQ(halves.count, (std::vector<std::int64_t>{3, 3}));
  EXPECT_NEAR(halves.phi_degrees[0], -45.0, kTight);
  EXPECT_NEAR(*halves.eta[0], (0.2 + 1.0 + 0.8) / 3.0, kTight);
  EXPECT_NEAR(*halves.eta[1], (0.4 + 0.6 + 0.4) / 3.0, kTight);
}

TEST(TextureFabric, PartialFabricOfAHandMadeSubset) {
  Snapshot snapshot = flat_bed();
  // C_0: normals at 45, 45, -45 -> [[1/2, 1/6], [1/6, 1/2]]: lambda 2/3, 1/3, direction 45.
  snapshot.contacts.push_back(with_eta(1.0, unit(45.0)));
  snapshot.contacts.push_back(with_eta(1.0, unit(225.0)));  // the same axis, reversed
  snapshot.contacts.push_back(with_eta(1.0, unit(-45.0)));
  // Two more at -45 with eta = 0.2: all five -> [[1/2, -1/10], [-1/10, 1/2]].
  snapshot.contacts.push_back(with_eta(0.2, unit(-45.0)));
  snapshot.contacts.push_back(with_eta(0.2, unit(135.0)));
  const TextureReport report = analyse(snapshot);
  ASSERT_TRUE(report.fabric[0].has_value());
  EXPECT_NEAR(report.fabric[0]->lambda1, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(report.fabric[0]->lambda2, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(report.fabric[0]->anisotropy, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(report.fabric[0]->direction_degrees, 45.0, 1e-9);
  EXPECT_NEAR(report.fabric[79]->anisotropy, 2.0 / 3.0, 1e-12);
  ASSERT_TRUE(report.fabric[80].has_value());  // eta >= 0.2: all five
  EXPECT_NEAR(report.fabric[80]->lambda1, 0.6, 1e-12);
  EXPECT_NEAR(report.fabric[80]->lambda2, 0.4, 1e-12);
  EXPECT_NEAR(report.fabric[80]->direction_degrees, -45.0, 1e-9);
  ASSERT_TRUE(report.fabric_all.has_value());
  EXPECT_NEAR(report.fabric_all->anisotropy, 0.4, 1e-12);
  EXPECT_NEAR(report.fabric_all->direction_degrees, -45.0, 1e-9);
  ASSERT_TRUE(report.anisotropy_min.has_value());
  EXPECT_NEAR(*report.anisotropy_min, 0.4, 1e-12);
  EXPECT_NEAR(*report.anisotropy_min_xi, 0.8, kTight);

  // One contact at eta = 0.5: C_xi is empty (null) below xi = 0.5.
  Snapshot low = flat_bed();
  low.contacts.push_back(with_eta(0.5, unit(10.0)));
  const TextureReport sparse = analyse(low);
  EXPECT_FALSE(sparse.fabric[0].has_value());
  EXPECT_FALSE(sparse.mean_force[0].has_value());
  EXPECT_EQ(sparse.p_xi[0], 0.0);
  EXPECT_TRUE(sparse.fabric[50].has_value());
  EXPECT_NEAR(*sparse.anisotropy_min_xi, 0.5, kTight);
  EXPECT_NEAR(*sparse.anisotropy_min, 2.0, 1e-12);
}

TEST(TextureFabric, NormalsNearTheVerticalAverageToNinety) {
  Snapshot snapshot = flat_bed();
  snapshot.contacts.push_back(with_eta(1.0, unit(89.0)));
  snapshot.contacts.push_back(with_eta(1.0, unit(-89.0)));
  const TextureReport report = analyse(snapshot);
  EXPECT_NEAR(report.fabric[0]->direction_degrees, 90.0, 1e-9);
  const double c = std::cos(89.0 * kPi / 180.0);
  EXPECT_NEAR(report.fabric[0]->anisotropy, 2.0 * (1.0 - 2.0 * c * c), 1e-12);

  // 89 and -88 (= 92): the mean axis is 90.5, reported as -89.5.
  Snapshot tilted = flat_bed();
  tilted.contacts.push_back(with_eta(1.0, unit(89.0)));
  tilted.contacts.push_back(with_eta(1.0, unit(-88.0)));
  EXPECT_NEAR(analyse(tilted).fabric[0]->direction_degrees, -89.5, 1e-9);
}

TEST(TextureDepth, TwoLayersBelowAFlatSurface) {
  Snapshot snapshot = flat_bed();
  // Layer 0 (depth in [0, 1)): f_N 1, 3 and one point above the surface (depth 0): mean 2.
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(1, 0), 1.0, 0.0, Vec2(1.0, 9.5)));
  snapshot.contacts.push_back(make_contact(1, 2, Vec2(1, 0), 3.0, 0.0, Vec2(2.0, 9.2)));
  snapshot.contacts.push_back(make_contact(2, 3, Vec2(1, 0), 2.0, 0.0, Vec2(3.0, 10.3)));
  // Layer 1 (depth in [1, 2)): f_N 2, 4, 6: mean 4. x = 4.5 wraps to 0.5.
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 2.0, 0.0, Vec2(0.5, 8.5)));
  snapshot.contacts.push_back(make_contact(1, 2, Vec2(0, 1), 4.0, 0.0, Vec2(4.5, 8.1)));
  snapshot.contacts.push_back(make_contact(2, 3, Vec2(0, 1), 6.0, 0.0, Vec2(3.5, 8.9)));
  const std::vector<double> normalised = depth_normalised_forces(snapshot, TextureSettings{});
  const std::vector<double> expected{0.5, 1.5, 1.0, 0.5, 1.0, 1.5};
  ASSERT_EQ(normalised.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(normalised[i], expected[i], kTight) << "contact " << i;
  }

  // Layers 2 D thick merge both: mean 3.
  TextureSettings thick;
  thick.layer_thickness = 2.0;
  const std::vector<double> merged = depth_normalised_forces(snapshot, thick);
  EXPECT_NEAR(merged[0], 1.0 / 3.0, kTight);
  EXPECT_NEAR(merged[5], 2.0, kTight);

  // F^xi over the whole set (all at eta = 0) is the mean of F / F_h.
  const TextureReport report = analyse(snapshot);
  EXPECT_NEAR(*report.mean_force[100], 6.0 / 6.0, kTight);
  EXPECT_FALSE(report.mean_force[99].has_value());
  EXPECT_NEAR(*report.strong_fraction, 2.0 / 6.0, kTight);
}

TEST(TextureDepth, SurfaceFollowsColumnsAndFillsEmptyOnes) {
  // 6 D wide, three columns of 2 D: tops at 10, 6 and (empty) their mean 8.
  Snapshot snapshot;
  snapshot.width = 6.0;
  snapshot.friction = 0.5;
  snapshot.grains.push_back({Vec2(1.0, 9.5), 0.5, false});
  snapshot.grains.push_back({Vec2(0.5, 8.5), 0.5, false});
  snapshot.grains.push_back({Vec2(3.0, 5.5), 0.5, false});
  snapshot.grains.push_back({Vec2(5.0, 11.5), 0.5, true});  // fixed grains do not count
  // Depth 0.5 each (layer 0): f_N 1, 3, 5 -> mean 3.
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.0, Vec2(1.0, 9.5)));
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 3.0, 0.0, Vec2(3.0, 5.5)));
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 5.0, 0.0, Vec2(5.0, 7.5)));
  // Depth 4.5 in column 0, and at x = -1 (wraps to 5: column 2, 8 - 3.5): layer 4, mean 2.
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.0, Vec2(1.0, 5.5)));
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 3.0, 0.0, Vec2(-1.0, 3.5)));
  const std::vector<double> normalised = depth_normalised_forces(snapshot, TextureSettings{});
  const std::vector<double> expected{1.0 / 3.0, 1.0, 5.0 / 3.0, 0.5, 1.5};
  ASSERT_EQ(normalised.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(normalised[i], expected[i], kTight) << "contact " << i;
  }
}

TEST(TextureDepth, BaseContactsExcludedFromTheLayerMean) {
  Snapshot snapshot = flat_bed();
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.5));
  snapshot.contacts.push_back(make_contact(1, 2, Vec2(0, 1), 3.0, 0.0));
  snapshot.contacts.push_back(make_contact(4, 0, Vec2(0, 1), 8.0, 0.0));  // grain 4 is fixed
  const std::vector<double> with_base = depth_normalised_forces(snapshot, TextureSettings{});
  EXPECT_NEAR(with_base[0], 0.25, kTight);  // mean 4
  EXPECT_NEAR(with_base[2], 2.0, kTight);

  TextureSettings no_base;
  no_base.include_base_contacts = false;
  const std::vector<double> without = depth_normalised_forces(snapshot, no_base);
  EXPECT_NEAR(without[0], 0.5, kTight);  // mean 2
  EXPECT_NEAR(without[1], 1.5, kTight);

  const TextureReport report = analyse(snapshot, no_base);
  EXPECT_FALSE(report.includes_base_contacts);
  EXPECT_EQ(report.contacts, 2);
  EXPECT_NEAR(report.p_xi[0], 0.5, kTight);
  EXPECT_NEAR(*report.strong_fraction, 0.5, kTight);
  EXPECT_EQ(analyse(snapshot).contacts, 3);

  const NetworkView view = network_view(snapshot, no_base);
  EXPECT_EQ(view.grains.size(), snapshot.grains.size());
  ASSERT_EQ(view.contacts.size(), 2u);
  EXPECT_NEAR(view.contacts[1].normalised_force, 1.5, kTight);
}

TEST(TextureForces, WeakFractionsAndPdfNormalisation) {
  Snapshot snapshot = flat_bed();
  // One layer; f_N sum 20 over 5 contacts: F_h = 4 -> F / F_h = 0.125, 0.25, 0.5, 1, 3.125.
  snapshot.contacts.push_back(with_eta(1.0, Vec2(0, 1), Vec2(1, 9.5), 0.5));
  snapshot.contacts.push_back(with_eta(0.96, Vec2(0, 1), Vec2(1, 9.5), 1.0));
  snapshot.contacts.push_back(with_eta(0.95, Vec2(0, 1), Vec2(1, 9.5), 2.0));
  snapshot.contacts.push_back(with_eta(1.0, Vec2(0, 1), Vec2(1, 9.5), 4.0));
  snapshot.contacts.push_back(with_eta(0.1, Vec2(0, 1), Vec2(1, 9.5), 12.5));
  const TextureReport report = analyse(snapshot);
  // C_0.05 = the first four.
  EXPECT_NEAR(*report.weak_fraction_c005, 0.75, kTight);      // < 1 excludes 1
  EXPECT_NEAR(*report.very_weak_fraction_c005, 0.5, kTight);  // <= 0.25 includes 0.25
  EXPECT_NEAR(*report.strong_fraction, 0.2, kTight);          // 3.125 of all five
  EXPECT_NEAR(*report.mean_force[5], (0.125 + 0.25 + 0.5 + 1.0) / 4.0, kTight);
  EXPECT_NEAR(*report.mean_force[0], (0.125 + 1.0) / 2.0, kTight);

  const ForcePdf& pdf = report.force_pdf;
  EXPECT_EQ(pdf.xi, 0.05);
  ASSERT_EQ(pdf.density.size(), 60u);  // [0, 3] in bins of 0.05
  ASSERT_EQ(pdf.edges.size(), 61u);
  EXPECT_NEAR(pdf.edges.back(), 3.0, 1e-12);
  EXPECT_NEAR(pdf.edges[1] - pdf.edges[0], 0.05, 1e-15);
  EXPECT_NEAR(pdf.density[2], 1.0 / (4 * 0.05), 1e-9);  // 0.125 in [0.1, 0.15)
  const double integral = 0.05 * std::accumulate(pdf.density.begin(), pdf.density.end(), 0.0);
  EXPECT_NEAR(integral, 1.0, 1e-12);

  // Over every contact (pdf_xi = 1) the top value 3.125 stretches the range to 3.15.
  TextureSettings everything;
  everything.pdf_xi = 1.0;
  const ForcePdf wide = analyse(snapshot, everything).force_pdf;
  ASSERT_EQ(wide.density.size(), 63u);
  EXPECT_NEAR(wide.edges.back(), 3.15, 1e-12);
  EXPECT_NEAR(wide.density[62], 1.0 / (5 * 0.05), 1e-9);
  EXPECT_NEAR(0.05 * std::accumulate(wide.density.begin(), wide.density.end(), 0.0), 1.0, 1e-12);

  // An empty C_0.05: the edges stay, every density is 0, the fractions are null.
  Snapshot calm = flat_bed();
  calm.contacts.push_back(with_eta(0.3));
  const TextureReport quiet = analyse(calm);
  EXPECT_EQ(quiet.force_pdf.density.size(), 60u);
  EXPECT_EQ(std::accumulate(quiet.force_pdf.density.begin(), quiet.force_pdf.density.end(), 0.0),
            0.0);
  EXPECT_FALSE(quiet.weak_fraction_c005.has_value());
  EXPECT_FALSE(quiet.very_weak_fraction_c005.has_value());
}

TEST(TextureStress, VerticalContactsAndThePeriodicSeam) {
  // Two vertical contacts between stacked grains: sigma = diag(0, 2) / A, direction 90.
  Snapshot stack = flat_bed();
  stack.grains = {{Vec2(1, 0.5), 0.5, false},
                  {Vec2(1, 1.5), 0.5, false},
                  {Vec2(3, 0.5), 0.5, false},
                  {Vec2(3, 1.5), 0.5, false}};
  stack.contacts.push_back(make_contact(0, 1, Vec2(0, 1), 1.0, 0.0, Vec2(1, 1)));
  stack.contacts.push_back(make_contact(2, 3, Vec2(0, 1), 1.0, 0.0, Vec2(3, 1)));
  const PrincipalValues vertical = *analyse(stack).stress;
  EXPECT_NEAR(vertical.direction_degrees, 90.0, 1e-9);
  // A = 4 D wide x surface 2 D high = 8.
  EXPECT_NEAR(vertical.lambda1, 2.0 / 8.0, kTight);
  EXPECT_NEAR(vertical.lambda2, 0.0, kTight);

  // Across the seam of a 4 D bed: a at x = 3.8, b at x = 0.2, l = (0.4, 0), not (-3.6, 0).
  Snapshot seam = flat_bed();
  seam.grains = {{Vec2(3.8, 0.5), 0.5, false},
                 {Vec2(0.2, 0.5), 0.5, false},
                 {Vec2(2.0, 0.5), 0.5, false},
                 {Vec2(2.0, 1.5), 0.5, false}};
  seam.contacts.push_back(make_contact(0, 1, Vec2(1, 0), 10.0, 0.0, Vec2(0.0, 0.5)));
  seam.contacts.push_back(make_contact(2, 3, Vec2(0, 1), 1.0, 0.0, Vec2(2.0, 1.0)));
  const PrincipalValues across = *analyse(seam).stress;
  // sigma = diag(4, 1) / A; columns [0, 2) top 1 and [2, 4) top 2: A = 4 x 1.5 = 6.
  EXPECT_NEAR(across.direction_degrees, 0.0, 1e-9);
  EXPECT_NEAR(across.lambda1, 4.0 / 6.0, kTight);
  EXPECT_NEAR(across.lambda2, 1.0 / 6.0, kTight);

  // The tangential force counts: f = f_N n + f_T t = (1, 1) for n = (0, 1), f_T = -1, on
  // l = (0, 1): symmetric part [[0, 1/2], [1/2, 1]], major direction 67.5.
  Snapshot sheared = stack;
  sheared.contacts = {make_contact(0, 1, Vec2(0, 1), 1.0, -1.0, Vec2(1, 1))};
  const PrincipalValues shear = *analyse(sheared).stress;
  EXPECT_NEAR(shear.direction_degrees, 67.5, 1e-9);
  EXPECT_NEAR(shear.lambda1 / shear.lambda2, (0.5 + std::sqrt(0.5)) / (0.5 - std::sqrt(0.5)), 1e-9);

  // Pooling two copies keeps the tensor (sums over contacts and over areas).
  const std::vector<Snapshot> twice{stack, stack};
  const TextureReport pooled = analyse_texture(twice, std::nullopt, 17.0, 20.0).value();
  EXPECT_NEAR(pooled.stress->lambda1, 2.0 / 8.0, kTight);
  EXPECT_EQ(pooled.contacts, 4);
  EXPECT_EQ(pooled.snapshots, 2);
  EXPECT_FALSE(pooled.theta_c.has_value());
}

TEST(TextureNetwork, ContactsCarryNormalisedForceAndEta) {
  Snapshot snapshot = flat_bed();
  snapshot.step = 42;
  snapshot.contacts.push_back(make_contact(0, 1, Vec2(1, 0), 1.0, 0.25));
  snapshot.contacts.push_back(make_contact(2, 3, Vec2(1, 0), 3.0, -1.5));
  const NetworkView view = network_view(snapshot);
  EXPECT_EQ(view.theta_degrees, 20.0);
  EXPECT_EQ(view.width, 4.0);
  ASSERT_EQ(view.grains.size(), 6u);
  EXPECT_TRUE(view.grains[4].fixed);
  ASSERT_EQ(view.contacts.size(), 2u);
  EXPECT_EQ(view.contacts[1].a, 2);
  EXPECT_EQ(view.contacts[1].b, 3);
  EXPECT_NEAR(view.contacts[0].normalised_force, 0.5, kTight);
  EXPECT_NEAR(view.contacts[1].normalised_force, 1.5, kTight);
  EXPECT_NEAR(view.contacts[0].eta, 0.5, kTight);
  EXPECT_NEAR(view.contacts[1].eta, 1.0, kTight);
}

TEST(TextureErrors, FrictionMismatchAndEmptyInputNameTheField) {
  const std::vector<Snapshot> none;
  const Result<TextureReport> empty = analyse_texture(none, 20.0, 17.0, 20.0);
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(names_field(empty.status(), "snapshots"));

  Snapshot first = flat_bed(0.5);
  first.contacts.push_back(with_eta(0.5));
  Snapshot second = flat_bed(0.4);
  second.contacts.push_back(with_eta(0.5));
  const std::vector<Snapshot> mixed{first, second};
  const Result<TextureReport> mismatch = analyse_texture(mixed, 20.0, 17.0, 20.0);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_TRUE(names_field(mismatch.status(), "friction"));

  Snapshot broken = flat_bed();
  broken.contacts.push_back(make_contact(0, 17, Vec2(0, 1), 1.0, 0.0));
  const std::vector<Snapshot> bad_index{broken};
  EXPECT_TRUE(names_field(analyse_texture(bad_index, 20.0, 17.0, 20.0).status(),
                          "snapshots[0].contacts[0]"));

  const std::vector<Snapshot> good{first};
  EXPECT_TRUE(names_field(analyse_texture(good, 20.0, 21.0, 20.0).status(), "window"));
  TextureSettings bad;
  bad.xi_count = 1;
  EXPECT_TRUE(names_field(analyse_texture(good, 20.0, 17.0, 20.0, bad).status(), "xi_count"));
}

TEST(TextureSettingsValidation, EveryBadFieldIsNamed) {
  EXPECT_TRUE(validate(TextureSettings{}).ok());
  TextureSettings fine;
  fine.sector_degrees = 7.5;  // 24 sectors
  fine.xi_count = 2;
  fine.pdf_xi = 1.0;
  fine.threshold_tolerance = 0.0;
  EXPECT_TRUE(validate(fine).ok()) << validate(fine).to_string();

  TextureSettings bad;
  bad.threshold_tolerance = 0.01;
  bad.xi_count = 10002;
  bad.sector_degrees = 7.0;  // does not divide 180
  bad.layer_thickness = 0.0;
  bad.surface_column_width = -1.0;
  bad.pdf_xi = 1.5;
  bad.pdf_bin_width = std::nan("");
  const Status status = validate(bad);
  for (const char* field : {"threshold_tolerance", "xi_count", "sector_degrees", "layer_thickness",
                            "surface_column_width", "pdf_xi", "pdf_bin_width"}) {
    EXPECT_TRUE(names_field(status, field)) << field;
  }
  EXPECT_EQ(status.errors().size(), 7u);
}

}  // namespace
}  // namespace nscd
