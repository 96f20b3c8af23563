// The state the texture analysis reads: grains and their active contacts at one step, in the
// bed frame of SPEC section 1 (x downhill and periodic, y up). It holds no solver internals.
#pragma once

#include <cstdint>
#include <vector>

#include "nscd/types.hpp"

namespace nscd {

struct GrainRecord {
  Vec2 position;  ///< x in [0, width) when periodic
  double radius;
  bool fixed;  ///< a grain of the rough base
  /// V_k at the end of the step, for viewers (ParaView colours grains by speed); the texture
  /// analysis reads none of it. Zero in snapshots of files written before it was stored.
  Vec2 velocity = Vec2::Zero();
  double angular_velocity = 0.0;  ///< anticlockwise, rad per sqrt(D/g)
};

/// An active contact (f_N > 0) between grains a and b (indices into Snapshot::grains).
struct ContactRecord {
  std::int32_t a;
  std::int32_t b;
  Vec2 point;
  Vec2 normal;              ///< unit, from a towards b, minimum image in x
  double normal_force;      ///< f_N > 0, the mean force over the step, in m g
  double tangential_force;  ///< f_T, signed along t = e_z x n
};

struct Snapshot {
  std::int64_t step = 0;
  double theta_degrees = 0.0;  ///< slope of the bed when it was taken
  double width = 0.0;          ///< periodic width W (0: not periodic)
  double friction = 0.0;       ///< mu of the contacts
  std::vector<GrainRecord> grains;
  std::vector<ContactRecord> contacts;
};

}  // namespace nscd
