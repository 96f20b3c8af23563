// The statistics of the texture analysis (SPEC section 3) over the pooled contacts: the
// whole-packing quantities and the stress, the nested subsets C_xi and their partial fabrics,
// the polar map of eta and the PDF of F/F_h. analyse_texture (analysis/texture.cpp) calls them
// in turn.
//
// Choices where the SPEC is silent (also in analysis/texture.hpp):
// - Stress: sigma = sum f l^T / A with A = (width) x (mean surface height), pooled as the sum
//   over the snapshots' contacts divided by the sum of their areas. Only its direction and
//   the ratio of its principal values are meaningful. A non-positive total area falls back to
//   one unit area per snapshot.
// - Mobilisation groups: eta >= 0.9, 0.3 <= eta < 0.9, eta < 0.3, each threshold lowered by
//   threshold_tolerance like C_xi, so the three shares sum to 1.
// - An isotropic tensor (lambda1 - lambda2 <= 1e-12 of its scale) has direction 0.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "nscd/analysis/texture.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/types.hpp"

namespace nscd::detail {

/// One kept contact, reduced to what the statistics need.
struct Sample {
  double eta;
  double phi;         ///< axial direction of the normal, degrees
  Vec2 normal;        ///< unit
  double normalised;  ///< F / F_h
};

/// The kept contacts of every snapshot, and the stress they carry.
struct PooledContacts {
  std::vector<Sample> samples;     ///< snapshot by snapshot, each in its contacts' order
  Mat2 stress_sum = Mat2::Zero();  ///< sum of f l^T over the samples
  double area = 0.0;               ///< sum of the snapshots' areas (never 0: see above)
};

/// The samples and the stress of validated snapshots (settings validated too).
PooledContacts pool_contacts(std::span<const Snapshot> snapshots, const TextureSettings& settings);

/// mean_eta, fabric_all, stress, strong_fraction and the three mobilisation groups.
void add_packing_statistics(TextureReport& report, const PooledContacts& pooled,
                            double threshold_tolerance);

/// xi, p_xi, mean_force, fabric and the anisotropy's minimum over the subsets C_xi.
void add_subset_statistics(TextureReport& report, std::span<const Sample> samples,
                           const TextureSettings& settings);

/// Mean eta per angular sector of the normals' axial direction over (-90, 90].
PolarMap polar_map(std::span<const Sample> samples, double sector_degrees);

/// force_pdf and the weak shares within C_pdf_xi.
void add_force_distribution(TextureReport& report, std::span<const Sample> samples,
                            const TextureSettings& settings);

}  // namespace nscd::detail
