// Narrow phase: where the two bodies of a candidate pair touch at the predicted configuration
// (their gap, normal, lever arms and contact point), and the effective masses of the pair's
// local problem (solver/gauss_seidel.hpp). Free functions of one pair and its bodies, with no
// memory of earlier steps: which pairs are candidates, the impulses they carry from step to
// step and the order they are solved in are ContactSet's (contact/contact_set.hpp).
//
// Every value here reaches the state hash that tests/core/determinism_test.cpp pins: the
// floating-point operations and their order are part of the engine's results.
//
// What ContactSet::update_geometry calls for every disk pair at every step is defined here,
// inline: out of line, the detection stage of a 2000-grain bed took 1.5 to 2 times as long. The
// walls (rare: the tilt has none) and the contact points (read for snapshots) are in
// narrow.cpp.
#pragma once

#include <algorithm>
#include <cmath>

#include "collision/cell_list.hpp"
#include "nscd/types.hpp"
#include "solver/gauss_seidel.hpp"

namespace nscd::detail {

/// Wall k as a half-plane; solid where (x - point) . normal < 0.
struct WallGeometry {
  Vec2 point;
  Vec2 normal;
};

/// Where a disk a touches a disk or a wall b.
struct ContactGeometry {
  double nx, ny;            // unit normal, a towards b (into the wall)
  double gap;               // distance between the surfaces along the normal; < 0: overlap
  double lever_a, lever_b;  // from each centre to the contact point: the radius, 0 for a wall
};

/// Disk a against disk b, the x difference folded to the minimum image of the period (0: not
/// periodic).
inline ContactGeometry disk_disk_geometry(const Vec2& centre_a, double radius_a,
                                          const Vec2& centre_b, double radius_b,
                                          double periodic_width) {
  const double dx = minimum_image(centre_b.x() - centre_a.x(), periodic_width);
  const double dy = centre_b.y() - centre_a.y();
  const double distance = std::sqrt(dx * dx + dy * dy);
  ContactGeometry geometry;
  // Coincident centres have no normal; any unit vector keeps the solve well defined.
  geometry.nx = distance > 0.0 ? dx / distance : 0.0;
  geometry.ny = distance > 0.0 ? dy / distance : 1.0;
  geometry.gap = distance - radius_a - radius_b;
  geometry.lever_a = radius_a;
  geometry.lever_b = radius_b;
  return geometry;
}

/// A disk against a wall.
ContactGeometry disk_wall_geometry(const Vec2& centre, double radius, const WallGeometry& wall);

/// The gap alone, for the broad phase's choice of wall candidates.
double disk_wall_gap(const Vec2& centre, double radius, const WallGeometry& wall);

/// The point reported for a contact: from a's centre along the normal, past its lever by half
/// the gap, so that it lies midway between the two surfaces.
Vec2 contact_point(const Vec2& centre_a, double lever_a, double gap, const Vec2& normal);

/// What a contact's local solve needs of one of its bodies; zero for a fixed disk and a wall,
/// which no impulse moves.
struct ContactInertia {
  double inv_mass = 0.0;
  double spin = 0.0;  // lever / inertia: angular velocity per unit tangential impulse
};

inline ContactInertia disk_inertia(double inv_mass, double inv_inertia, double lever) {
  return {inv_mass, inv_inertia * lever};
}

/// 1 / W_nn and 1 / W_tt of the pair's Delassus diagonal (solver/gauss_seidel.hpp):
/// W_nn = 1/m_a + 1/m_b, W_tt = W_nn + R_a^2/I_a + R_b^2/I_b.
struct EffectiveMasses {
  double normal;
  double tangent;
};

inline EffectiveMasses effective_masses(const ContactGeometry& geometry, const ContactInertia& a,
                                        const ContactInertia& b) {
  // The normal impulse passes through both centres: no torque, so W_nn has no rotational part.
  const double w_nn = a.inv_mass + b.inv_mass;
  const double w_tt = w_nn + a.spin * geometry.lever_a + b.spin * geometry.lever_b;
  return {1.0 / w_nn, 1.0 / w_tt};
}

/// Writes everything of `constraint` but its state indices and its impulses: the geometry, the
/// bodies' terms, the effective masses and the bias max(0, gap) / h that lets an open gap
/// close within the step.
inline void set_local_problem(ContactConstraint& constraint, const ContactGeometry& geometry,
                              const ContactInertia& a, const ContactInertia& b,
                              double inv_time_step) {
  constraint.nx = geometry.nx;
  constraint.ny = geometry.ny;
  constraint.lever_a = geometry.lever_a;
  constraint.lever_b = geometry.lever_b;
  constraint.inv_mass_a = a.inv_mass;
  constraint.inv_mass_b = b.inv_mass;
  constraint.spin_a = a.spin;
  constraint.spin_b = b.spin;
  const EffectiveMasses masses = effective_masses(geometry, a, b);
  constraint.normal_mass = masses.normal;
  constraint.tangent_mass = masses.tangent;
  constraint.bias = std::max(0.0, geometry.gap) * inv_time_step;
}

}  // namespace nscd::detail
