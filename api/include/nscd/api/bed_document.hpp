// The bed document: the exchange format of a packing, so that a run can tilt a bed made
// elsewhere (another code, LMGC90) or exported from here (`granular bed`). The body of
// `POST /beds`, the answer of `GET /beds/{id}/data.json` and the file `granular run --bed`
// reads; the names are those of a snapshot's datasets (SPEC section 5):
//
//   {"width": 50.0,                        periodic width W, in D, in [4, 400]
//    "grain_position": [[x, y], ...],      N pairs, in D, x in [0, W), |y| <= 1e6
//    "grain_radius": [r, ...],             N, in D
//    "grain_fixed": [1, 0, ...],           N, 1 (or true): a grain of the rough base
//    "grain_velocity": [[vx, vy], ...],    optional: N pairs, in sqrt(g D)
//    "grain_angular_velocity": [w, ...]}   optional: N, in sqrt(g / D)
//
// Every key is required, an unknown key is an error (named), and every error is collected and
// reported under the key at fault ("grain_radius: has 1999 entries, grain_position has 2000");
// the packing itself (radii, the period, overlaps deeper than 0.01 D) is checked by
// nscd::import_bed, whose errors name the grains under the field "grains". The velocities are
// optional (absent: at rest, |v| at most 1e3): a bed exported by `granular bed` carries the
// rain's last velocities, so that a run on it tilts to the bits of the run that rained it.
//
// The id of a bed: 16 lower-case hex digits of the 64-bit FNV-1a (fnv1a_hex) of the canonical
// document, bed_to_json(...).dump(): sorted keys, no spaces, shortest round-trip numbers and
// grain_fixed as 0/1. The same grains always get the same id, whatever the spelling of the file
// (50 or 50.0, true or 1, spaces, key order), so an upload is idempotent and the CLI and the
// server agree.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "nscd/experiment/bed_fabric.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/status.hpp"

namespace nscd::api {

/// A bed of the document, imported: its grains (base first as given), measured, and its id.
struct ImportedBed {
  std::string id;      ///< bed_id(bed, width)
  double width = 0.0;  ///< periodic width, in D
  BedState bed;
};

/// Most free grains of a bed: the range of the run parameter `grains`.
inline constexpr int kMaxBedFreeGrains = 20000;
/// Most grains of a document, base included.
inline constexpr std::size_t kMaxBedGrains = 40000;
/// The range of the width, in D: that of the run parameter `width`.
inline constexpr double kMinBedWidth = 4.0;
inline constexpr double kMaxBedWidth = 400.0;
/// Largest |y| of a grain, in D.
inline constexpr double kMaxBedHeight = 1e6;

/// Reads and imports a bed document; every error is named by its key. Never throws.
Result<ImportedBed> parse_bed_document(const nlohmann::json& document);

/// The canonical document of a bed: grains in the order of bed.disks, their velocities when
/// any grain moves (a bed at rest keeps the document and id it had without them).
nlohmann::json bed_to_json(const BedState& bed, double width);

/// The id of a bed: fnv1a_hex(bed_to_json(bed, width).dump()).
std::string bed_id(const BedState& bed, double width);

/// What the API says of a bed: {id, width, free_grains, base_grains, height, solid_fraction},
/// and its fabric (bed_fabric_to_json) when it is given.
nlohmann::json bed_summary_json(const ImportedBed& bed, const BedFabric* fabric = nullptr);

/// The bed's own state before any tilt (experiment/bed_fabric.hpp):
///   {friction, contacts, coordination, rattler_fraction,
///    fabric_all {contacts, lambda1, lambda2, anisotropy, direction}, fabric_strong {...},
///    layer_thickness, solid_fraction_profile [per layer from the base up], sweeps, converged}
nlohmann::json bed_fabric_to_json(const BedFabric& fabric);

}  // namespace nscd::api
