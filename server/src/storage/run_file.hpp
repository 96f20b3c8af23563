// The HDF5 file of one run (SPEC section 5), readable by h5py:
//   /                 attributes: every run parameter, "params_json", "program_version"
//   /series/<name>    1-D datasets of equal length: step, theta, mean_eta, kinetic_energy,
//                     contacts, iterations, residual
//   /snapshots/<NNNNNN>  (zero-padded tilt step) attributes theta, step; datasets
//                     grain_position (N x 2), grain_radius (N), grain_fixed (N, uint8),
//                     contact_grains (Nc x 2, int32), contact_normal (Nc x 2),
//                     contact_force (Nc x 2: f_N, f_T), contact_point (Nc x 2)
//   /survey/<NNNNNN>  the survey's snapshots outside the window (TiltSettings::survey_every),
//                     laid out like /snapshots
//   /clusters         the critical contacts' clusters of every snapshot (both groups) as
//                     datasets, and "document": the exact JSON of GET /runs/{id}/clusters
//   /avalanches       a run's avalanches to their arrest (cycles): one 1-D dataset per single
//                     number (theta_start, theta_stop, duration, ...; empty without cycles),
//                     attribute "end", and "document": the exact JSON of /runs/{id}/avalanches
//   /texture          the statistics of SPEC section 3 as datasets and attributes (a null of
//                     the JSON is NaN here), and "document": the exact JSON the API serves
// The datasets of 4096 elements or more are chunked, shuffled and deflated (level 4).
// Files are written under a temporary name and renamed into place (partial_files.hpp), so a
// reader never sees a partial file.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "nscd/analysis/clusters.hpp"
#include "nscd/analysis/texture.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"

namespace nscd::storage {

struct RunFileContent {
  std::string params_json;  ///< the run's full parameters as a JSON object
  std::string program_version;
  const TiltResult* result = nullptr;
  const TextureReport* texture = nullptr;
  std::string texture_json;  ///< the document of GET /runs/{id}/texture
  const ClusterReport* clusters = nullptr;
  std::string clusters_json;    ///< the document of GET /runs/{id}/clusters
  std::string avalanches_json;  ///< the document of GET /runs/{id}/avalanches; empty: none
  /// Those of the texture analysis, for each snapshot's F / F_h (the viewer's fields).
  TextureSettings texture_settings;
};

/// The two groups of snapshots of a run file: the window's (/snapshots, those the texture
/// pools) and the survey's (/survey, absent from files written before it: read as empty).
enum class SnapshotGroup { window, survey };

/// The deflate level of a run file's large datasets (chunked and byte-shuffled first).
inline constexpr int kRunFileDeflateLevel = 4;

Status write_run_file(const std::filesystem::path& path, const RunFileContent& content);

/// The snapshots stored in a run file, in increasing step.
Result<std::vector<Snapshot>> read_snapshots(const std::filesystem::path& path,
                                             SnapshotGroup group = SnapshotGroup::window);
/// Where a run file's snapshots were taken, in increasing step, without their data.
struct SnapshotEntry {
  std::int64_t step = 0;
  double theta_degrees = 0.0;
};
Result<std::vector<SnapshotEntry>> list_snapshots(const std::filesystem::path& path,
                                                  SnapshotGroup group = SnapshotGroup::window);
/// One snapshot of a run file, by its step.
Result<Snapshot> read_snapshot(const std::filesystem::path& path, std::int64_t step,
                               SnapshotGroup group = SnapshotGroup::window);
/// The series stored in a run file.
Result<std::vector<SeriesPoint>> read_series(const std::filesystem::path& path);
/// A numeric root attribute of a run file (a parameter such as "time_step").
Result<double> read_root_attribute(const std::filesystem::path& path, const char* name);
/// The texture document stored in a run file.
Result<std::string> read_texture_json(const std::filesystem::path& path);
/// The clusters document stored in a run file; nullopt for a file written before it.
Result<std::optional<std::string>> read_clusters_json(const std::filesystem::path& path);
/// The avalanches document stored in a run file; nullopt for a file written before it.
Result<std::optional<std::string>> read_avalanches_json(const std::filesystem::path& path);

}  // namespace nscd::storage
