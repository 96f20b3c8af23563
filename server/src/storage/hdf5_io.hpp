// The HDF5 plumbing shared by the files of storage/ (run files, beds, checkpoints): scoped
// identifiers, a writer that remembers the first failure, readers of datasets and attributes,
// the series and snapshot groups of SPEC section 5, and the atomic write (a partial file
// renamed into place, partial_files.hpp).
// Every use of HDF5 holds a LibraryLock: the library may be built without thread safety.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "nscd/experiment/tilt.hpp"
#include "nscd/snapshot.hpp"
#include "nscd/status.hpp"

namespace nscd::storage::hdf5 {

/// Held around every use of the HDF5 library: one thread at a time in the process, and
/// HDF5's own printing of its error stack off (this module reports errors itself).
class LibraryLock {
 public:
  LibraryLock();

 private:
  std::lock_guard<std::mutex> lock_;
};

// An HDF5 identifier closed on scope exit.
class Id {
 public:
  Id(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  Id(Id&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  Id& operator=(Id&&) = delete;
  ~Id() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

class Writer {
 public:
  bool ok = true;
  /// 0: every dataset contiguous. 1 to 9: the datasets of kCompressedFrom elements or more are
  /// chunked, byte-shuffled and deflated at this level (SPEC section 5 allows it; HDF5 readers,
  /// h5py and ParaView's included, undo it themselves).
  int deflate_level = 0;
  static constexpr hsize_t kCompressedFrom = 4096;
  /// Elements per chunk, about 64 KiB of doubles: large enough for deflate, small enough that
  /// a reader of a few rows reads little.
  static constexpr hsize_t kChunkElements = 8192;

  Id group(hid_t parent, const char* name) {
    Id id(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    ok = ok && id.ok();
    return id;
  }

  template <class T>
  void dataset(hid_t parent, const char* name, hid_t type, const T* data, hsize_t rows,
               hsize_t columns = 1) {
    const hsize_t dims[2] = {rows, columns};
    const int rank = columns == 1 ? 1 : 2;
    Id space(H5Screate_simple(rank, dims, nullptr), H5Sclose);
    Id creation(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    if (deflate_level > 0 && rows * columns >= kCompressedFrom &&
        H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0 && H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0) {
      const hsize_t chunk[2] = {std::min(rows, std::max<hsize_t>(1, kChunkElements / columns)),
                                columns};
      ok = ok && creation.ok() && H5Pset_chunk(creation.get(), rank, chunk) >= 0 &&
           H5Pset_shuffle(creation.get()) >= 0 &&
           H5Pset_deflate(creation.get(), static_cast<unsigned>(deflate_level)) >= 0;
    }
    Id set(H5Dcreate2(parent, name, type, space.get(), H5P_DEFAULT, creation.get(), H5P_DEFAULT),
           H5Dclose);
    ok = ok && space.ok() && set.ok();
    if (ok && rows * columns > 0) {
      ok = H5Dwrite(set.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
    }
  }
  void doubles(hid_t parent, const char* name, const std::vector<double>& values,
               hsize_t columns = 1) {
    dataset(parent, name, H5T_NATIVE_DOUBLE, values.data(), values.size() / columns, columns);
  }
  void ints(hid_t parent, const char* name, const std::vector<std::int64_t>& values,
            hsize_t columns = 1) {
    dataset(parent, name, H5T_NATIVE_INT64, values.data(), values.size() / columns, columns);
  }

  void attribute(hid_t object, const char* name, double value) {
    scalar_attribute(object, name, H5T_NATIVE_DOUBLE, &value);
  }
  void attribute(hid_t object, const char* name, std::int64_t value) {
    scalar_attribute(object, name, H5T_NATIVE_INT64, &value);
  }
  void attribute(hid_t object, const char* name, std::uint64_t value) {
    scalar_attribute(object, name, H5T_NATIVE_UINT64, &value);
  }
  void attribute(hid_t object, const char* name, const std::string& value) {
    Id type(H5Tcopy(H5T_C_S1), H5Tclose);
    ok = ok && type.ok() && H5Tset_size(type.get(), std::max<std::size_t>(1, value.size())) >= 0;
    ok = ok && H5Tset_cset(type.get(), H5T_CSET_UTF8) >= 0;
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    scalar_attribute(object, name, type.get(), padded.data());
  }

  // A string too large for an attribute's 64 KiB limit: a scalar dataset of a fixed string.
  void text_dataset(hid_t parent, const char* name, const std::string& value) {
    Id type(H5Tcopy(H5T_C_S1), H5Tclose);
    ok = ok && type.ok() && H5Tset_size(type.get(), std::max<std::size_t>(1, value.size())) >= 0;
    ok = ok && H5Tset_cset(type.get(), H5T_CSET_UTF8) >= 0;
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id set(H5Dcreate2(parent, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
           H5Dclose);
    ok = ok && set.ok();
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    if (ok) ok = H5Dwrite(set.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, padded.data()) >= 0;
  }

 private:
  void scalar_attribute(hid_t object, const char* name, hid_t type, const void* value) {
    Id space(H5Screate(H5S_SCALAR), H5Sclose);
    Id attribute(H5Acreate2(object, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    ok = ok && attribute.ok() && H5Awrite(attribute.get(), type, value) >= 0;
  }
};

void write_series(Writer& w, hid_t file, std::span<const SeriesPoint> series);
/// One snapshot as the group <NNNNNN> of `parent`; returns that group.
Id write_snapshot(Writer& w, hid_t parent, const Snapshot& snapshot);
/// The name of step `step`'s snapshot group: the step on six digits ("000420"), so that the
/// groups list in step order.
std::string snapshot_group_name(std::int64_t step);

/// Writes the HDF5 file `path` (the `what` file, for the message) with `fill`, under a
/// temporary name renamed into place once it is complete and flushed; holds a LibraryLock.
Status write_atomically(const std::filesystem::path& path, const char* what,
                        const std::function<void(Writer& w, hid_t file)>& fill);

// Reads a whole dataset of any shape, converted by HDF5 to the type of `out`.
template <class T>
bool read_values(hid_t parent, const char* name, hid_t memory_type, std::vector<T>& out) {
  Id set(H5Dopen2(parent, name, H5P_DEFAULT), H5Dclose);
  if (!set.ok()) return false;
  Id space(H5Dget_space(set.get()), H5Sclose);
  const hssize_t count = H5Sget_simple_extent_npoints(space.get());
  if (count < 0) return false;
  out.resize(static_cast<std::size_t>(count));
  return count == 0 ||
         H5Dread(set.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0;
}

/// The dimensions of dataset `name` of `parent` (none for a scalar); nullopt when `parent` has
/// no dataset of that name or its extent cannot be read.
std::optional<std::vector<hsize_t>> dataset_extent(hid_t parent, const char* name);

// The values with the dataset's dimensions; false when `parent` has no dataset `name` or it
// cannot be read.
template <class T>
bool read_values(hid_t parent, const char* name, hid_t memory_type, std::vector<T>& out,
                 std::vector<hsize_t>& dims) {
  std::optional<std::vector<hsize_t>> extent = dataset_extent(parent, name);
  if (!extent) return false;
  dims = std::move(*extent);
  return read_values(parent, name, memory_type, out);
}

bool read_doubles(hid_t parent, const char* name, std::vector<double>& out);
bool read_ints(hid_t parent, const char* name, std::vector<std::int64_t>& out);
bool read_attribute(hid_t object, const char* name, double& out);
bool read_attribute(hid_t object, const char* name, std::int64_t& out);
bool read_attribute(hid_t object, const char* name, std::uint64_t& out);
bool read_text(hid_t object, const char* name, bool dataset, std::string& out);
Result<Id> open_file(const std::filesystem::path& path);
/// The names of the snapshot groups under /snapshots or /survey, in increasing step (they are
/// zero-padded).
Result<std::vector<std::string>> snapshot_names(hid_t group);
/// The snapshot group `name` of `snapshots` (written by write_snapshot, or by another code).
Result<Snapshot> read_snapshot_group(hid_t snapshots, const std::string& name);
/// The series group written by write_series.
Result<std::vector<SeriesPoint>> read_series_group(hid_t group);

}  // namespace nscd::storage::hdf5
