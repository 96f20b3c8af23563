// The bed's own state before any tilt (GET /beds/{id}, granular bed, a run's result): its
// contacts' fabric and coordination (analysis/bed_fabric.hpp) and its solid fraction layer by
// layer. A bed document holds positions only, so its contacts and the forces that hold it are
// found the same way for every bed, rained here or imported: one step of the bed from rest
// under gravity at theta = 0, at a given friction.
#pragma once

#include <vector>

#include "nscd/analysis/bed_fabric.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/settings.hpp"
#include "nscd/status.hpp"

namespace nscd {

struct BedFabric {
  double friction = 0.0;  ///< mu of the step that found the contacts
  BedContacts contacts;
  /// Solid fraction of the layers [k, k + 1) D above y = 0, k = 0 .. while the layer's top is
  /// at most the bed's height (its mean free surface): the base's layer first.
  std::vector<double> solid_fraction_profile;
  double layer_thickness = 1.0;  ///< D
  int sweeps = 0;                ///< of the step
  bool converged = false;
};

/// `world` gives the step's friction, time step and solver (its gravity and periodic width are
/// the bed's: (0, -1) and `width`). Fails only on a bed the world refuses.
Result<BedFabric> measure_bed_fabric(const BedState& bed, double width, const WorldSettings& world);

}  // namespace nscd
