// The fabric of a bed before any tilt (SPEC section 4, GET /beds/{id}): how its contacts are
// oriented, all of them and the strong ones, and how many each grain has. A pure function of
// one snapshot of the bed at rest; experiment/bed_fabric.hpp takes that snapshot.
#pragma once

#include <cstdint>
#include <optional>

#include "nscd/analysis/texture.hpp"
#include "nscd/snapshot.hpp"

namespace nscd {

struct ContactFabric {
  std::int64_t contacts = 0;
  /// Of Phi = (1/N) sum n n^T over the contacts; nullopt without any. Anisotropy
  /// a = 2 (lambda1 - lambda2) as in SPEC section 3, direction in (-90, 90].
  std::optional<PrincipalValues> fabric;
};

struct BedContacts {
  int free_grains = 0;
  std::int64_t contacts = 0;  ///< active contacts, those with the base included
  /// Mean active contacts per free grain, (2 N_free-free + N_free-base) / N_free.
  double coordination = 0.0;
  /// Share of the free grains with fewer than two active contacts (they carry no load).
  double rattler_fraction = 0.0;
  ContactFabric all;
  /// The contacts with F / F_h > 1, F_h the mean normal force of their depth layer (SPEC 3).
  ContactFabric strong;
};

/// The contact statistics of a snapshot of a bed (every contact, the base's included);
/// settings give the depth layers and the surface of F / F_h.
BedContacts bed_contacts(const Snapshot& snapshot, const TextureSettings& settings = {});

}  // namespace nscd
