// The depth law of a granular layer on an incline (Pouliquen, Phys. Fluids 11, 542, 1999): the
// thickness h_stop at which a flowing layer stops on a slope theta,
//   h_stop(theta) = A D (tan theta_2 - tan theta) / (tan theta - tan theta_1),
// infinite at theta_1 (below it every layer stops) and zero at theta_2 (above it none does); the
// same form fits the depth at which a layer at rest starts, h_start(theta). The fit is a
// nonlinear least squares in h over (tan theta_1, tan theta_2, A) by Eigen's Levenberg-Marquardt,
// its errors from the covariance of the residuals at the optimum.
#pragma once

#include <optional>
#include <span>

namespace nscd {

/// One measurement: the slope (degrees) at which a layer of depth `depth` (D) stopped or started.
struct DepthPoint {
  double theta = 0.0;
  double depth = 0.0;
};

struct DepthLawFit {
  double theta_1 = 0.0;  ///< degrees
  double theta_2 = 0.0;  ///< degrees
  double a = 0.0;        ///< A, dimensionless (depths in D)
  /// One standard error of each, from the residuals' variance over points - 3 degrees of
  /// freedom (0 for three points, which the curve goes through).
  double theta_1_error = 0.0;
  double theta_2_error = 0.0;
  double a_error = 0.0;
  double rms = 0.0;  ///< of the depth residuals, D
  int points = 0;
};

/// The fit of `points`; nullopt with fewer than three points, any slope outside (0, 90)
/// degrees or depth not positive, when the optimum leaves theta_1 < theta < theta_2 for some
/// point (the law has no branch through it), or when it runs off to theta_1 <= 0, theta_2 >= 89
/// degrees, A <= 0 or A >= 1e6 (points whose slopes spread more with depth, which the law
/// cannot bend through).
std::optional<DepthLawFit> fit_depth_law(std::span<const DepthPoint> points);

/// h(theta) of a fit, in D; +inf at or below theta_1, 0 at or above theta_2.
double depth_law(const DepthLawFit& fit, double theta);

}  // namespace nscd
