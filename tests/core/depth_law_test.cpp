// The depth law h(theta) = A (tan theta_2 - tan theta) / (tan theta - tan theta_1): a fit that
// recovers the known parameters of synthetic points, exactly without noise and within its own
// errors with noise, and refuses what the law cannot fit.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "nscd/analysis/depth_law.hpp"
#include "nscd/random.hpp"

namespace nscd {
namespace {

constexpr double kTheta1 = 21.0, kTheta2 = 33.0, kA = 1.8;

double law(double theta) {
  const double t = std::tan(theta * M_PI / 180.0);
  return kA * (std::tan(kTheta2 * M_PI / 180.0) - t) / (t - std::tan(kTheta1 * M_PI / 180.0));
}

TEST(DepthLaw, RecoversKnownParametersFromExactPoints) {
  std::vector<DepthPoint> points;
  for (double theta = 21.5; theta < 32.6; theta += 1.0) points.push_back({theta, law(theta)});
  const auto fit = fit_depth_law(points);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->theta_1, kTheta1, 1e-6);
  EXPECT_NEAR(fit->theta_2, kTheta2, 1e-6);
  EXPECT_NEAR(fit->a, kA, 1e-6);
  EXPECT_LT(fit->rms, 1e-8);
  EXPECT_EQ(fit->points, 12);
  EXPECT_NEAR(depth_law(*fit, 25.0), law(25.0), 1e-6);
  EXPECT_EQ(depth_law(*fit, 20.0), std::numeric_limits<double>::infinity());
  EXPECT_EQ(depth_law(*fit, 34.0), 0.0);
}

TEST(DepthLaw, NoisyPointsAreFitWithinTheirErrors) {
  // Depths off by up to 4 %, uniformly at random (a fixed seed), as seeds would scatter them.
  Random random(7);
  std::vector<DepthPoint> points;
  for (double theta = 21.5; theta < 32.6; theta += 0.25) {
    points.push_back({theta, law(theta) * (1.0 + random.uniform(-0.04, 0.04))});
  }
  const auto fit = fit_depth_law(points);
  ASSERT_TRUE(fit.has_value());
  EXPECT_GT(fit->theta_1_error, 0.0);
  EXPECT_GT(fit->a_error, 0.0);
  EXPECT_NEAR(fit->theta_1, kTheta1, 4.0 * fit->theta_1_error);
  EXPECT_NEAR(fit->theta_2, kTheta2, 4.0 * fit->theta_2_error);
  EXPECT_NEAR(fit->a, kA, 4.0 * fit->a_error);
  EXPECT_NEAR(fit->theta_1, kTheta1, 0.2);
  EXPECT_NEAR(fit->theta_2, kTheta2, 0.2);
  EXPECT_NEAR(fit->a, kA, 0.1);
}

TEST(DepthLaw, WhatTheLawCannotFitIsRefused) {
  EXPECT_FALSE(fit_depth_law(std::vector<DepthPoint>{{22, 10}, {25, 5}}).has_value());
  EXPECT_FALSE(fit_depth_law(std::vector<DepthPoint>{{22, 10}, {25, -5}, {28, 2}}).has_value());
  EXPECT_FALSE(fit_depth_law(std::vector<DepthPoint>{{0, 10}, {25, 5}, {28, 2}}).has_value());
  // Slopes that spread more with depth (the 50 D wide beds' theta_start at 10.6, 20.5 and
  // 38.9 D, docs/avalanches.md): the law bends the other way.
  EXPECT_FALSE(fit_depth_law(std::vector<DepthPoint>{{23.32, 10.6}, {22.49, 20.5}, {20.25, 38.9}})
                   .has_value());
}

}  // namespace
}  // namespace nscd
