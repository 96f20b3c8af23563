// The input checks of the texture analysis (analysis/texture.hpp): what analyse_texture
// refuses, each error under the field at fault, and the settings the functions that return no
// Status fall back on.
#pragma once

#include <optional>
#include <span>

#include "nscd/analysis/texture.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"

namespace nscd::detail {

/// The settings with every invalid field replaced by its default, for the functions that
/// return no Status (depth_normalised_forces, network_view): they never divide by zero.
TextureSettings sanitised(const TextureSettings& settings);

/// The snapshots: at least one, one friction > 0 for all, and in each a finite width, finite
/// grains and contacts that name grains of the snapshot with finite forces, f_N >= 0. One error
/// per snapshot and kind at most.
Status validate_snapshots(std::span<const Snapshot> snapshots);

/// Everything analyse_texture checks before it starts: the settings, the snapshots, the window
/// and theta_c.
Status validate_texture_input(std::span<const Snapshot> snapshots, std::optional<double> theta_c,
                              double window_low, double window_high,
                              const TextureSettings& settings);

}  // namespace nscd::detail
