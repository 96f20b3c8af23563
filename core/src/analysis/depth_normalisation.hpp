// Forces normalised by depth (SPEC section 3): each contact's F = f_N over F_h, the mean F of
// the contacts of its snapshot in the same depth layer below the local free surface.
//
// Choices where the SPEC is silent (also in analysis/texture.hpp):
// - Local free surface (free_surface.hpp): per snapshot, x is cut into
//   max(1, floor(W / surface_column_width)) equal columns; a column's surface is the highest
//   y + r of the free grains whose centre is in it; an empty column takes the mean of the
//   others. Without free grains the fixed ones are used; without grains the surface is y = 0.
//   A snapshot that is not periodic (W = 0) uses the grains' x extent [min(x - r), max(x + r)]
//   instead of [0, W).
// - Depth of a contact = surface of the column of its point - its y, clamped at 0; its layer
//   is floor(depth / layer_thickness); F_h is the mean f_N of the kept contacts of the same
//   snapshot and layer (a dropped base contact alone in its layer uses all of the layer's).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "free_surface.hpp"
#include "nscd/analysis/texture.hpp"
#include "nscd/snapshot.hpp"

namespace nscd::detail {

/// Whether the snapshot's x is periodic (a finite width > 0).
bool periodic(const Snapshot& snapshot);

/// Whether a contact takes part in the statistics: base contacts only when included.
bool kept(const Snapshot& snapshot, const ContactRecord& contact, const TextureSettings& settings);

/// The local free surface of one snapshot, every column filled.
struct SnapshotSurface {
  SurfaceColumns columns;
  std::vector<double> height;  ///< per column

  double at(double x) const { return height[columns.of(x)]; }
  /// Over every column, the filled ones included (the stress's area).
  double mean_height() const;
};

/// The surface of a snapshot (settings already sanitised or validated).
SnapshotSurface snapshot_surface(const Snapshot& snapshot, const TextureSettings& settings);

/// F / F_h of every contact of a snapshot, in its order, given its surface (settings already
/// sanitised or validated).
std::vector<double> normalised_forces(const Snapshot& snapshot, const SnapshotSurface& surface,
                                      const TextureSettings& settings);

}  // namespace nscd::detail
