// Where every file of a data folder (--data DIR) lives, in one place:
//   DIR/runs.sqlite3                     the runs and studies (RunStore)
//   DIR/runs/<id>.h5                     a succeeded run's file (SPEC section 5)
//   DIR/runs/<id>.xmf                    its XDMF description, for ParaView
//   DIR/runs/<id>.checkpoint.h5          the checkpoint of a run in its tilt
//   DIR/runs/<id>.checkpoint.snapshots/  that checkpoint's snapshots, one file each
//   DIR/beds/                            prepared beds, shared by the runs (the bed cache)
//   DIR/beds/uploaded/<id>.h5, <id>.json a bed of POST /beds and its summary
//   DIR/slurm/<id>/                      a run's job folder under the Slurm executor
// The CLI uses the same names beside its --out file and in its --bed-cache.
#pragma once

#include <filesystem>
#include <string>

namespace nscd::storage {

/// <runs_dir>/<id>.h5.
inline std::filesystem::path run_file_path(const std::filesystem::path& runs_dir,
                                           const std::string& id) {
  return runs_dir / (id + ".h5");
}

/// The XDMF description beside a run file: <stem>.xmf.
inline std::filesystem::path xdmf_path(const std::filesystem::path& run_file) {
  std::filesystem::path path = run_file;
  return path.replace_extension(".xmf");
}

/// The checkpoint beside a run file: <stem>.checkpoint.h5.
inline std::filesystem::path checkpoint_path(const std::filesystem::path& run_file) {
  return run_file.parent_path() / (run_file.stem().string() + ".checkpoint.h5");
}

/// The folder of a checkpoint's snapshots: <stem>.checkpoint.snapshots beside it.
inline std::filesystem::path checkpoint_snapshots_dir(const std::filesystem::path& checkpoint) {
  std::filesystem::path dir = checkpoint;
  return dir.replace_extension(".snapshots");
}

/// The folder of uploaded beds beside a bed cache: <bed_cache>/uploaded.
inline std::filesystem::path uploaded_beds_dir(const std::filesystem::path& bed_cache) {
  return bed_cache / "uploaded";
}

/// An uploaded bed's files in `dir`: <id>.h5 (its grains) and <id>.json (its summary).
inline std::filesystem::path uploaded_bed_file(const std::filesystem::path& dir,
                                               const std::string& id) {
  return dir / (id + ".h5");
}
inline std::filesystem::path uploaded_bed_summary(const std::filesystem::path& dir,
                                                  const std::string& id) {
  return dir / (id + ".json");
}

}  // namespace nscd::storage
