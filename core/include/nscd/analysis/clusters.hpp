// Critical contacts as the avalanche's order parameter (Staron, Vilotte & Radjai, Phys. Rev.
// Lett. 89, 204302, 2002): per snapshot, the contacts whose friction is fully mobilised, their
// clusters (two critical contacts are connected when they share a grain, periodic in x), and
// how those grow as the slope nears theta_c; and the bursts of kinetic energy before theta_c.
// Pure functions over snapshots and the series, like the texture analysis; definitions in
// docs/clusters.md.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "nscd/experiment/tilt.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"

namespace nscd {

struct ClusterSettings {
  /// Critical contacts: eta >= 1 - xi - threshold_tolerance (SPEC section 2). Range [0, 1].
  double xi = 0.0;
  /// Range [0, 1e-3]. SPEC: 1e-9.
  double threshold_tolerance = 1e-9;
  /// Contacts with the fixed base are critical contacts like the others when true.
  bool include_base_contacts = true;
  /// Random placements of the critical contacts per snapshot for random_susceptibility.
  /// Range [0, 1000]; 0: none. Default 20.
  int shuffles = 20;
  /// The power law of the susceptibility is fitted where theta_c - theta lies in
  /// [fit_low, fit_high] degrees. Range 0 < fit_low < fit_high <= 90. Defaults 0.1 and 5.
  double fit_low = 0.1;
  double fit_high = 5.0;
};

Status validate(const ClusterSettings& settings);

/// The size distribution of one snapshot's clusters in logarithmic bins [2^k, 2^(k+1)) of
/// their number of contacts.
struct ClusterSizeDistribution {
  std::vector<std::int64_t> edges;  ///< 1, 2, 4, ...: bins + 1 values
  std::vector<std::int64_t> count;  ///< clusters per bin
  std::vector<double> density;      ///< count / (clusters x bin width)
};

/// The critical contacts of one snapshot and their clusters.
struct ClusterSnapshot {
  std::int64_t step = 0;
  double theta_degrees = 0.0;
  std::int64_t contacts = 0;  ///< the contacts considered (without the base's when excluded)
  std::int64_t critical = 0;
  double critical_fraction = 0.0;  ///< critical / contacts (0 without contacts)
  std::int64_t clusters = 0;
  std::int64_t largest_contacts = 0;  ///< of the largest cluster (most contacts; 0 if none)
  std::int64_t largest_grains = 0;
  double largest_extent_x = 0.0;  ///< of its grains' centres, in D, unwrapped across the seam
  double largest_extent_y = 0.0;
  /// Sum of s^2 over sum of s (s: contacts of a cluster): the mean size of the cluster a
  /// critical contact belongs to. 0 without critical contacts.
  double susceptibility = 0.0;
  /// Radii of gyration of the clusters' contact points, averaged with the weights s / sum s.
  double correlation_length = 0.0;
  /// The susceptibility of as many critical contacts placed at random among the snapshot's
  /// contacts (mean over ClusterSettings::shuffles placements): what it is without
  /// correlations. 0 without critical contacts.
  double random_susceptibility = 0.0;
  ClusterSizeDistribution distribution;
};

/// For each contact of the snapshot, in its order: the index of its cluster, clusters
/// numbered by decreasing size (0 is the largest; ties by the lowest contact index), or -1 for
/// a contact that is not critical (or a base contact when those are excluded).
std::vector<std::int32_t> label_clusters(const Snapshot& snapshot, const ClusterSettings& settings);

/// The statistics above for one snapshot.
ClusterSnapshot analyse_clusters(const Snapshot& snapshot, const ClusterSettings& settings);

/// chi ~ (theta_c - theta)^-exponent, least squares of log chi on log(theta_c - theta) over
/// the snapshots in the fit range with chi > 0; needs at least three of them.
struct PowerLawFit {
  double exponent = 0.0;
  double exponent_error = 0.0;  ///< standard error of the slope
  double prefactor = 0.0;       ///< chi at theta_c - theta = 1 degree
  double low = 0.0;             ///< the theta_c - theta range of the points used
  double high = 0.0;
  int points = 0;
};
std::optional<PowerLawFit> fit_susceptibility(std::span<const ClusterSnapshot> snapshots,
                                              double theta_c, const ClusterSettings& settings);

/// A burst of kinetic energy before theta_c, found in the series.
struct PrecursorSettings {
  /// The baseline at a step is the median energy of the series over the preceding
  /// `baseline_window` degrees (frozen while a burst lasts). Range (0, 20]. Default 1.
  double baseline_window = 1.0;
  /// A burst starts where E exceeds factor x baseline and ends where it falls back below.
  /// Range (1, 1e6]. Default 10.
  double factor = 10.0;
  /// ...and only above this energy, well above a converged solve's floor, in m g D per free
  /// grain. Range [0, 1]. Default 1e-6.
  double floor_energy = 1e-6;
  /// A grain moved during a burst when its centre went farther than this between the
  /// snapshots around the burst, in D. Range (0, 100]. Default 0.1.
  double moved_distance = 0.1;
};

Status validate(const PrecursorSettings& settings);

struct PrecursorBurst {
  double theta_start = 0.0;  ///< first step above the threshold
  double theta_peak = 0.0;
  double theta_end = 0.0;    ///< last step above the threshold
  double baseline = 0.0;     ///< the median energy before it, m g D per free grain
  double peak_energy = 0.0;  ///< m g D per free grain
  /// The kinetic energy the burst gained, the sum of the rises of E while it lasted (what the
  /// bed's potential energy gave), m g D per free grain.
  double energy_released = 0.0;
  /// Grains that moved more than moved_distance between the last snapshot at or before the
  /// start and the first at or after the end; nullopt when no snapshots surround it.
  std::optional<std::int64_t> grains_moved;
  std::optional<double> snapshot_before;  ///< the slopes of those two snapshots
  std::optional<double> snapshot_after;
};

/// The bursts of the series that ended before theta_c (all of them without theta_c), in
/// increasing theta. `snapshots` (increasing theta, the grains in the same order in each)
/// give grains_moved.
std::vector<PrecursorBurst> detect_precursors(std::span<const SeriesPoint> series,
                                              std::optional<double> theta_c,
                                              std::span<const Snapshot* const> snapshots,
                                              const PrecursorSettings& settings = {});

/// The whole analysis of a run: every snapshot (the survey's and the window's) in increasing
/// theta, the fit and the precursors.
struct ClusterReport {
  std::optional<double> theta_c;
  ClusterSettings settings;
  PrecursorSettings precursor_settings;
  std::vector<ClusterSnapshot> snapshots;
  std::optional<PowerLawFit> fit;
  /// The largest susceptibility and its slope (nullopt without snapshots).
  std::optional<double> susceptibility_peak;
  std::optional<double> susceptibility_peak_theta;
  std::vector<PrecursorBurst> precursors;
};

/// `snapshots` in any order, all of one run; they are analysed in increasing theta.
Result<ClusterReport> analyse_run_clusters(std::span<const Snapshot* const> snapshots,
                                           std::span<const SeriesPoint> series,
                                           std::optional<double> theta_c,
                                           const ClusterSettings& settings = {},
                                           const PrecursorSettings& precursor_settings = {});

}  // namespace nscd
