#include "nscd/api/texture_json.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <vector>

#include "json_number.hpp"

namespace nscd::api {
namespace {

using nlohmann::json;

using detail::number;

json numbers(const std::vector<double>& values) {
  json out = json::array();
  for (const double value : values) out.push_back(number(value));
  return out;
}

/// values[i] for i < size, null past its end: arrays indexed like xi keep xi's length.
template <class T>
json column(const std::vector<T>& values, std::size_t size) {
  json out = json::array();
  for (std::size_t i = 0; i < size; ++i) {
    if (i < values.size()) {
      out.push_back(number(values[i]));
    } else {
      out.push_back(nullptr);
    }
  }
  return out;
}

json principal_columns(const std::vector<std::optional<PrincipalValues>>& fabric,
                       std::size_t size) {
  json lambda1 = json::array();
  json lambda2 = json::array();
  json anisotropy = json::array();
  json direction = json::array();
  for (std::size_t i = 0; i < size; ++i) {
    const std::optional<PrincipalValues> values =
        i < fabric.size() ? fabric[i] : std::optional<PrincipalValues>{};
    if (values) {
      lambda1.push_back(number(values->lambda1));
      lambda2.push_back(number(values->lambda2));
      anisotropy.push_back(number(values->anisotropy));
      direction.push_back(number(values->direction_degrees));
    } else {
      lambda1.push_back(nullptr);
      lambda2.push_back(nullptr);
      anisotropy.push_back(nullptr);
      direction.push_back(nullptr);
    }
  }
  return {{"lambda1", std::move(lambda1)},
          {"lambda2", std::move(lambda2)},
          {"anisotropy", std::move(anisotropy)},
          {"direction", std::move(direction)}};
}

}  // namespace

json principal_to_json(const std::optional<PrincipalValues>& values) {
  if (!values) {
    return {{"lambda1", nullptr},
            {"lambda2", nullptr},
            {"anisotropy", nullptr},
            {"direction", nullptr}};
  }
  return {{"lambda1", number(values->lambda1)},
          {"lambda2", number(values->lambda2)},
          {"anisotropy", number(values->anisotropy)},
          {"direction", number(values->direction_degrees)}};
}

json texture_to_json(const TextureReport& report) {
  const std::size_t n = report.xi.size();
  const PolarMap& polar = report.eta_polar;
  const std::size_t sectors = polar.phi_degrees.size();
  json count = json::array();
  for (std::size_t i = 0; i < sectors; ++i) {
    if (i < polar.count.size()) {
      count.push_back(polar.count[i]);
    } else {
      count.push_back(nullptr);
    }
  }

  json out = json::object();
  out["theta_c"] = number(report.theta_c);
  out["window"] = json::array({number(report.window_low), number(report.window_high)});
  out["snapshots"] = report.snapshots;
  out["contacts"] = report.contacts;
  out["mean_eta"] = number(report.mean_eta);
  out["xi"] = numbers(report.xi);
  out["p_xi"] = column(report.p_xi, n);
  out["mean_force"] = column(report.mean_force, n);
  out["fabric"] = principal_columns(report.fabric, n);
  out["fabric_all"] = principal_to_json(report.fabric_all);
  out["stress_direction"] =
      report.stress ? number(report.stress->direction_degrees) : json(nullptr);
  out["gravity_direction"] = number(report.gravity_direction_degrees);
  out["eta_polar"] = {{"phi", numbers(polar.phi_degrees)},
                      {"eta", column(polar.eta, sectors)},
                      {"count", std::move(count)}};
  out["force_pdf"] = {{"xi", number(report.force_pdf.xi)},
                      {"edges", numbers(report.force_pdf.edges)},
                      {"density", numbers(report.force_pdf.density)}};
  out["weak_fraction_c005"] = number(report.weak_fraction_c005);
  out["very_weak_fraction_c005"] = number(report.very_weak_fraction_c005);
  out["strong_fraction"] = number(report.strong_fraction);

  out["includes_base_contacts"] = report.includes_base_contacts;
  out["stress"] = principal_to_json(report.stress);
  out["groups"] = {{"high_mobilisation", number(report.high_mobilisation_fraction)},
                   {"intermediate", number(report.intermediate_fraction)},
                   {"low_mobilisation", number(report.low_mobilisation_fraction)}};
  out["anisotropy_min"] = {{"xi", number(report.anisotropy_min_xi)},
                           {"value", number(report.anisotropy_min)}};
  return out;
}

json series_to_json(std::span<const SeriesPoint> series, int every) {
  const std::size_t stride = static_cast<std::size_t>(std::max(every, 1));
  json step = json::array();
  json theta = json::array();
  json mean_eta = json::array();
  json kinetic_energy = json::array();
  json contacts = json::array();
  json iterations = json::array();
  json residual = json::array();
  json converged = json::array();
  json penetration = json::array();
  const auto keep = [&](const SeriesPoint& point) {
    step.push_back(point.step);
    theta.push_back(number(point.theta));
    mean_eta.push_back(number(point.mean_eta));
    kinetic_energy.push_back(number(point.kinetic_energy));
    contacts.push_back(point.contacts);
    iterations.push_back(point.sweeps);
    residual.push_back(number(point.residual));
    converged.push_back(point.converged);
    penetration.push_back(number(point.penetration));
  };
  const std::size_t size = series.size();
  std::size_t last_kept = size;  // none yet
  for (std::size_t i = 0; i < size; i += stride) {
    keep(series[i]);
    last_kept = i;
    if (stride > size - i) break;  // i + stride would pass the end (and must not overflow)
  }
  if (size > 0 && last_kept != size - 1) keep(series[size - 1]);
  return {{"every", static_cast<int>(stride)},
          {"step", std::move(step)},
          {"theta", std::move(theta)},
          {"mean_eta", std::move(mean_eta)},
          {"kinetic_energy", std::move(kinetic_energy)},
          {"contacts", std::move(contacts)},
          {"iterations", std::move(iterations)},
          {"residual", std::move(residual)},
          {"converged", std::move(converged)},
          {"penetration", std::move(penetration)}};
}

json network_to_json(const NetworkView& view) {
  json x = json::array();
  json y = json::array();
  json r = json::array();
  json fixed = json::array();
  for (const GrainRecord& grain : view.grains) {
    x.push_back(number(grain.position.x()));
    y.push_back(number(grain.position.y()));
    r.push_back(number(grain.radius));
    fixed.push_back(grain.fixed);
  }
  json a = json::array();
  json b = json::array();
  json force = json::array();
  json eta = json::array();
  for (const NetworkContact& contact : view.contacts) {
    a.push_back(contact.a);
    b.push_back(contact.b);
    force.push_back(number(contact.normalised_force));
    eta.push_back(number(contact.eta));
  }
  return {{"theta", number(view.theta_degrees)},
          {"width", number(view.width)},
          {"grains",
           {{"x", std::move(x)},
            {"y", std::move(y)},
            {"r", std::move(r)},
            {"fixed", std::move(fixed)}}},
          {"contacts",
           {{"a", std::move(a)},
            {"b", std::move(b)},
            {"force", std::move(force)},
            {"eta", std::move(eta)}}}};
}

}  // namespace nscd::api
