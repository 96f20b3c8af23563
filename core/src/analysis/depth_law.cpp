#include "nscd/analysis/depth_law.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <unsupported/Eigen/LevenbergMarquardt>
#include <vector>

#include "nscd/types.hpp"

namespace nscd {
namespace {

double radians(double degrees) {
  return degrees * kPi / 180.0;
}
double degrees(double radians) {
  return radians * 180.0 / kPi;
}

// The residuals h_model(tan theta_i) - h_i and their Jacobian in x = (tan theta_1,
// tan theta_2, A), for Eigen's Levenberg-Marquardt.
struct DepthResiduals : Eigen::DenseFunctor<double> {
  DepthResiduals(std::vector<double> tangents, std::vector<double> depths)
      : Eigen::DenseFunctor<double>(3, static_cast<int>(tangents.size())),
        tangent(std::move(tangents)),
        depth(std::move(depths)) {}

  int operator()(const Eigen::VectorXd& x, Eigen::VectorXd& residual) const {
    for (int i = 0; i < values(); ++i) {
      const double t = tangent[static_cast<std::size_t>(i)];
      residual[i] = x[2] * (x[1] - t) / (t - x[0]) - depth[static_cast<std::size_t>(i)];
    }
    return 0;
  }

  int df(const Eigen::VectorXd& x, Eigen::MatrixXd& jacobian) const {
    for (int i = 0; i < values(); ++i) {
      const double t = tangent[static_cast<std::size_t>(i)];
      const double below = t - x[0];
      jacobian(i, 0) = x[2] * (x[1] - t) / (below * below);
      jacobian(i, 1) = x[2] / below;
      jacobian(i, 2) = (x[1] - t) / below;
    }
    return 0;
  }

  std::vector<double> tangent;
  std::vector<double> depth;
};

}  // namespace

double depth_law(const DepthLawFit& fit, double theta) {
  if (theta <= fit.theta_1) return std::numeric_limits<double>::infinity();
  if (theta >= fit.theta_2) return 0.0;
  const double t = std::tan(radians(theta));
  return fit.a * (std::tan(radians(fit.theta_2)) - t) / (t - std::tan(radians(fit.theta_1)));
}

std::optional<DepthLawFit> fit_depth_law(std::span<const DepthPoint> points) {
  if (points.size() < 3) return std::nullopt;
  std::vector<double> tangents, depths;
  double low = 90.0, high = 0.0;
  for (const DepthPoint& p : points) {
    if (!(p.theta > 0.0 && p.theta < 90.0 && p.depth > 0.0)) return std::nullopt;
    tangents.push_back(std::tan(radians(p.theta)));
    depths.push_back(p.depth);
    low = std::min(low, p.theta);
    high = std::max(high, p.theta);
  }
  // A start on the law's branch: theta_1 a degree below the lowest slope, theta_2 a degree
  // above the highest, and the A that fits best with them (linear in A).
  Eigen::VectorXd x(3);
  x << std::tan(radians(std::max(0.5 * low, low - 1.0))),
      std::tan(radians(std::min(89.0, high + 1.0))), 0.0;
  double shape_depth = 0.0, shape_shape = 0.0;
  for (std::size_t i = 0; i < tangents.size(); ++i) {
    const double shape = (x[1] - tangents[i]) / (tangents[i] - x[0]);
    shape_depth += shape * depths[i];
    shape_shape += shape * shape;
  }
  x[2] = shape_depth / shape_shape;

  DepthResiduals residuals(tangents, depths);
  Eigen::LevenbergMarquardt<DepthResiduals> solver(residuals);
  solver.setMaxfev(2000);
  solver.minimize(x);
  for (const double t : tangents) {
    if (!(x[0] < t && t < x[1])) return std::nullopt;
  }
  // Points the law cannot bend through (their slopes spread more with depth, not less) send
  // theta_1 towards -90 degrees, theta_2 towards 90 or A to 0 or without bound: no fit.
  if (!(x[0] > 0.0 && std::atan(x[1]) < radians(89.0) && x[2] > 0.0 && std::isfinite(x[2]) &&
        x[2] < 1e6)) {
    return std::nullopt;
  }

  Eigen::VectorXd r(residuals.values());
  residuals(x, r);
  Eigen::MatrixXd jacobian(residuals.values(), 3);
  residuals.df(x, jacobian);
  const int n = residuals.values();
  DepthLawFit fit;
  fit.points = n;
  fit.theta_1 = degrees(std::atan(x[0]));
  fit.theta_2 = degrees(std::atan(x[1]));
  fit.a = x[2];
  fit.rms = std::sqrt(r.squaredNorm() / n);
  if (n > 3) {
    const Eigen::Matrix3d covariance =
        (jacobian.transpose() * jacobian).inverse() * (r.squaredNorm() / (n - 3));
    // d theta = d tan(theta) / (1 + tan^2 theta), in degrees.
    fit.theta_1_error = degrees(std::sqrt(covariance(0, 0)) / (1.0 + x[0] * x[0]));
    fit.theta_2_error = degrees(std::sqrt(covariance(1, 1)) / (1.0 + x[1] * x[1]));
    fit.a_error = std::sqrt(covariance(2, 2));
  }
  return fit;
}

}  // namespace nscd
