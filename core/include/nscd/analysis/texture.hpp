// The texture analysis of Staron & Radjai (2005), as pure functions over contact snapshots:
// friction mobilisation eta, the subsets C_xi, their partial fabric tensors, the polar map of
// eta, forces normalised by depth, and the network view of the paper's Fig. 6. Definitions in
// SPEC section 3; every statistic pools the contacts of all the snapshots it is given.
// The analysis reads Snapshot only: it knows nothing of the solver.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"
#include "nscd/types.hpp"

namespace nscd {

struct TextureSettings {
  /// Contacts with eta >= 1 - xi - threshold_tolerance belong to C_xi (SPEC section 2): the
  /// allowance keeps a contact on the Coulomb cone in C_0 despite rounding (its |f_T| / mu f_N
  /// may come out just below 1); the mobilisation groups' thresholds carry it too. Range
  /// [0, 1e-3]. Default 1e-9.
  double threshold_tolerance = 1e-9;
  /// Number of xi values, evenly spaced over [0, 1]. Range [2, 10001]. Default 101 (SPEC).
  int xi_count = 101;
  /// Width of the angular sectors of eta_phi over (-90, 90], in degrees. Range [0.01, 180], and
  /// it must divide 180. Default 10.
  double sector_degrees = 10.0;
  /// Thickness of the depth layers in which F_h is averaged, in D. Range (0, 1e6]. Default 1.
  double layer_thickness = 1.0;
  /// Width of the columns in which the local free surface is found, in D. Range (0, 1e6].
  /// Default 2, as the bed's height (experiment/bed.hpp, surface_height).
  double surface_column_width = 2.0;
  /// The subset C_pdf_xi whose F/F_h distribution and weak shares are reported. Range [0, 1].
  /// Default 0.05 (the paper's C_0.05).
  double pdf_xi = 0.05;
  /// Bin width of that PDF, in units of F_h. Range [1e-4, 10]. Default 0.05.
  double pdf_bin_width = 0.05;
  /// Contacts with the fixed base count in every statistic when true. Default true.
  bool include_base_contacts = true;
};

/// Every out-of-range field, by name ("xi_count"). analyse_texture refuses them;
/// depth_normalised_forces and network_view, which return no Status, use the default of an
/// invalid threshold_tolerance, layer_thickness or surface_column_width instead.
Status validate(const TextureSettings& settings);

/// Eigen-decomposition of a symmetric 2x2 tensor (fabric or stress).
struct PrincipalValues {
  double lambda1 = 0.0;          ///< largest eigenvalue
  double lambda2 = 0.0;          ///< smallest eigenvalue
  double anisotropy = 0.0;       ///< 2 (lambda1 - lambda2) / (lambda1 + lambda2) (SPEC 3)
  double direction_degrees = 0;  ///< of lambda1's eigenvector, anticlockwise from +x, (-90, 90]
};

struct PolarMap {
  std::vector<double> phi_degrees;         ///< sector centres
  std::vector<std::optional<double>> eta;  ///< mean eta per sector; empty sector: nullopt
  std::vector<std::int64_t> count;
};

struct ForcePdf {
  double xi = 0.05;
  std::vector<double> edges;    ///< bin edges of F/F_h, size bins + 1
  std::vector<double> density;  ///< count / (N * bin width)
};

struct TextureReport {
  std::optional<double> theta_c;  ///< nullopt when the bed did not avalanche by theta_max
  double window_low = 0.0;
  double window_high = 0.0;
  int snapshots = 0;
  std::int64_t contacts = 0;  ///< pooled over the snapshots
  bool includes_base_contacts = true;
  std::optional<double> mean_eta;

  std::vector<double> xi;
  std::vector<double> p_xi;
  std::vector<std::optional<double>> mean_force;       ///< F^xi: mean F/F_h over C_xi
  std::vector<std::optional<PrincipalValues>> fabric;  ///< of Phi^xi over C_xi
  std::optional<PrincipalValues> fabric_all;           ///< over all contacts
  std::optional<PrincipalValues> stress;               ///< of sigma over all contacts
  double gravity_direction_degrees = 0.0;  ///< -(90 - theta), axial; theta = window_high

  PolarMap eta_polar;
  ForcePdf force_pdf;
  std::optional<double> weak_fraction_c005;       ///< share of C_pdf_xi with F/F_h < 1
  std::optional<double> very_weak_fraction_c005;  ///< share of C_pdf_xi with F/F_h <= 0.25
  std::optional<double> strong_fraction;          ///< share of all contacts with F/F_h > 1
  /// The paper's three groups: eta >= 0.9 (xi -> 0), 0.3 <= eta < 0.9, eta < 0.3 (xi -> 1).
  std::optional<double> high_mobilisation_fraction;
  std::optional<double> intermediate_fraction;
  std::optional<double> low_mobilisation_fraction;
  /// Where a_xi is smallest, over the xi whose subset is not empty.
  std::optional<double> anisotropy_min_xi;
  std::optional<double> anisotropy_min;
};

/// Friction mobilisation |f_T| / (mu f_N) of one contact, clamped to [0, 1].
double mobilisation(const ContactRecord& contact, double friction);

/// Axial direction of a unit vector in degrees, in (-90, 90].
double axial_direction_degrees(const Vec2& direction);

/// Principal values of a symmetric 2x2 tensor (only its symmetric part is used).
PrincipalValues principal_values(const Mat2& tensor);

/// F / F_h for every contact of the snapshot, in its order: F = f_N, F_h the mean F of the
/// contacts of the snapshot in the same depth layer below the local free surface (the highest
/// top of the free grains in columns about surface_column_width wide). With
/// include_base_contacts false, F_h averages the other contacts only. An invalid setting
/// falls back to its default here (validate() reports it).
std::vector<double> depth_normalised_forces(const Snapshot& snapshot,
                                            const TextureSettings& settings);

/// Every quantity of SPEC section 3 over the pooled snapshots, which must share one friction.
/// theta_c is reported as given; the gravity direction uses window_high.
Result<TextureReport> analyse_texture(std::span<const Snapshot> snapshots,
                                      std::optional<double> theta_c, double window_low,
                                      double window_high, const TextureSettings& settings = {});

/// The paper's Fig. 6 for one snapshot: grains, and contacts with F/F_h and eta (without the
/// base contacts when include_base_contacts is false).
struct NetworkContact {
  std::int32_t a;
  std::int32_t b;
  double normalised_force;  ///< F / F_h
  double eta;
};
struct NetworkView {
  double theta_degrees = 0.0;
  double width = 0.0;
  std::vector<GrainRecord> grains;
  std::vector<NetworkContact> contacts;
};
NetworkView network_view(const Snapshot& snapshot, const TextureSettings& settings = {});

}  // namespace nscd
