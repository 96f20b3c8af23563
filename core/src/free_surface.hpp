// The free surface of a packing, the one computation behind the bed's height
// (experiment/bed.cpp, surface_height) and the depth of the texture's contacts
// (analysis/depth_normalisation.cpp): x is cut into equal columns, and a column's surface is
// the highest top y + r of the grains whose centre lies in it.
//
// Here between the experiment and the analysis, which include it both: the analysis already
// builds on the experiment (analysis/clusters.hpp reads its TiltResult), never the other way.
//
// What the two callers do with the columns differs, and stays theirs (their results are
// pinned by tests and by the runs already served):
// - the bed uses the free grains only (a bed without any has height 0), folds no x (a World
//   keeps x in [0, W) already), and averages max(0, top) over the columns a grain reached;
// - the texture falls back on the fixed grains when no grain is free (a bare base still has
//   depths), folds x into the period (a snapshot from a file may hold any x), and gives an
//   empty column the mean of the others.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "nscd/snapshot.hpp"

namespace nscd::detail {

/// Equal columns over [x0, x0 + span).
struct SurfaceColumns {
  double x0 = 0.0;
  double span = 0.0;
  /// x is folded into [x0, x0 + span) first; otherwise an x outside falls in the first or the
  /// last column.
  bool wraps = false;
  std::size_t count = 1;

  /// The column of x: 0 for NaN, and whenever there is a single column or no span.
  std::size_t of(double x) const;
};

/// floor(span / column_width) columns, at least 1 and at most 1e6, over [x0, x0 + span).
SurfaceColumns surface_columns(double x0, double span, bool wraps, double column_width);

/// The grains whose tops make the surface.
enum class SurfaceGrains : std::uint8_t {
  free,                ///< the free grains only
  free_or_else_fixed,  ///< the free grains, or the fixed ones when none is free
};

/// The highest top y + r in each column of the grains chosen, -infinity in a column that none
/// of them reached.
std::vector<double> highest_tops(std::span<const GrainRecord> grains, const SurfaceColumns& columns,
                                 SurfaceGrains which);

}  // namespace nscd::detail
