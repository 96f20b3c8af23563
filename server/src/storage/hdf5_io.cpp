#include "storage/hdf5_io.hpp"

#include <cstdio>
#include <limits>

#include "storage/partial_files.hpp"

namespace nscd::storage::hdf5 {

namespace {

std::mutex& library_mutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

LibraryLock::LibraryLock() : lock_(library_mutex()) {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

void write_series(Writer& w, hid_t file, std::span<const SeriesPoint> series) {
  Id group = w.group(file, "series");
  std::vector<std::int64_t> step, contacts, iterations, converged;
  std::vector<double> theta, mean_eta, energy, residual, penetration;
  for (const SeriesPoint& p : series) {
    step.push_back(p.step);
    theta.push_back(p.theta);
    mean_eta.push_back(p.mean_eta);
    energy.push_back(p.kinetic_energy);
    contacts.push_back(p.contacts);
    iterations.push_back(p.sweeps);
    residual.push_back(p.residual);
    converged.push_back(p.converged ? 1 : 0);
    penetration.push_back(p.penetration);
  }
  w.ints(group.get(), "step", step);
  w.doubles(group.get(), "theta", theta);
  w.doubles(group.get(), "mean_eta", mean_eta);
  w.doubles(group.get(), "kinetic_energy", energy);
  w.ints(group.get(), "contacts", contacts);
  w.ints(group.get(), "iterations", iterations);
  w.doubles(group.get(), "residual", residual);
  w.ints(group.get(), "converged", converged);
  w.doubles(group.get(), "penetration", penetration);
}

std::string snapshot_group_name(std::int64_t step) {
  char name[32];
  std::snprintf(name, sizeof name, "%06lld", static_cast<long long>(step));
  return name;
}

Id write_snapshot(Writer& w, hid_t parent, const Snapshot& snapshot) {
  Id group = w.group(parent, snapshot_group_name(snapshot.step).c_str());
  w.attribute(group.get(), "theta", snapshot.theta_degrees);
  w.attribute(group.get(), "step", static_cast<std::int64_t>(snapshot.step));
  w.attribute(group.get(), "width", snapshot.width);
  w.attribute(group.get(), "friction", snapshot.friction);
  std::vector<double> position, radius, velocity, angular_velocity;
  std::vector<std::uint8_t> fixed;
  for (const GrainRecord& g : snapshot.grains) {
    position.push_back(g.position.x());
    position.push_back(g.position.y());
    radius.push_back(g.radius);
    fixed.push_back(g.fixed ? 1 : 0);
    velocity.push_back(g.velocity.x());
    velocity.push_back(g.velocity.y());
    angular_velocity.push_back(g.angular_velocity);
  }
  w.doubles(group.get(), "grain_position", position, 2);
  w.doubles(group.get(), "grain_radius", radius);
  w.dataset(group.get(), "grain_fixed", H5T_NATIVE_UINT8, fixed.data(), fixed.size());
  w.doubles(group.get(), "grain_velocity", velocity, 2);
  w.doubles(group.get(), "grain_angular_velocity", angular_velocity);
  std::vector<std::int32_t> grains;
  std::vector<double> normal, force, point;
  for (const ContactRecord& c : snapshot.contacts) {
    grains.push_back(c.a);
    grains.push_back(c.b);
    normal.push_back(c.normal.x());
    normal.push_back(c.normal.y());
    force.push_back(c.normal_force);
    force.push_back(c.tangential_force);
    point.push_back(c.point.x());
    point.push_back(c.point.y());
  }
  w.dataset(group.get(), "contact_grains", H5T_NATIVE_INT32, grains.data(), grains.size() / 2, 2);
  w.doubles(group.get(), "contact_normal", normal, 2);
  w.doubles(group.get(), "contact_force", force, 2);
  w.doubles(group.get(), "contact_point", point, 2);
  return group;
}

Status write_atomically(const std::filesystem::path& path, const char* what,
                        const std::function<void(Writer& w, hid_t file)>& fill) {
  const LibraryLock library;
  const std::filesystem::path temporary = temporary_name(path);
  Writer w;
  {
    Id file(H5Fcreate(temporary.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    w.ok = file.ok();
    if (w.ok) {
      fill(w, file.get());
      w.ok = w.ok && H5Fflush(file.get(), H5F_SCOPE_GLOBAL) >= 0;
    }
  }
  return finish_atomically(w.ok, temporary, path, what);
}

std::optional<std::vector<hsize_t>> dataset_extent(hid_t parent, const char* name) {
  if (H5Lexists(parent, name, H5P_DEFAULT) <= 0) return std::nullopt;
  Id set(H5Dopen2(parent, name, H5P_DEFAULT), H5Dclose);
  if (!set.ok()) return std::nullopt;
  Id space(H5Dget_space(set.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) return std::nullopt;
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0) {
    return std::nullopt;
  }
  return dims;
}

bool read_doubles(hid_t parent, const char* name, std::vector<double>& out) {
  return read_values(parent, name, H5T_NATIVE_DOUBLE, out);
}

bool read_ints(hid_t parent, const char* name, std::vector<std::int64_t>& out) {
  return read_values(parent, name, H5T_NATIVE_INT64, out);
}

bool read_attribute(hid_t object, const char* name, double& out) {
  Id attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  return attribute.ok() && H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, &out) >= 0;
}

bool read_attribute(hid_t object, const char* name, std::int64_t& out) {
  Id attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  return attribute.ok() && H5Aread(attribute.get(), H5T_NATIVE_INT64, &out) >= 0;
}

bool read_attribute(hid_t object, const char* name, std::uint64_t& out) {
  Id attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  return attribute.ok() && H5Aread(attribute.get(), H5T_NATIVE_UINT64, &out) >= 0;
}

bool read_text(hid_t object, const char* name, bool dataset, std::string& out) {
  Id handle(dataset ? H5Dopen2(object, name, H5P_DEFAULT) : H5Aopen(object, name, H5P_DEFAULT),
            dataset ? H5Dclose : H5Aclose);
  if (!handle.ok()) return false;
  Id type(dataset ? H5Dget_type(handle.get()) : H5Aget_type(handle.get()), H5Tclose);
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0) return false;
  out.assign(size, '\0');
  const herr_t status =
      dataset ? H5Dread(handle.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data())
              : H5Aread(handle.get(), type.get(), out.data());
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return status >= 0;
}

Result<Id> open_file(const std::filesystem::path& path) {
  Id file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return Status::failure("storage", "cannot open " + path.filename().string());
  return file;
}

Result<std::vector<std::string>> snapshot_names(hid_t group) {
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) return Status::failure("storage", "bad snapshot group");
  std::vector<std::string> names;
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    char name[64];
    if (H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, name, sizeof name,
                           H5P_DEFAULT) < 0) {
      return Status::failure("storage", "bad snapshot name");
    }
    names.emplace_back(name);
  }
  return names;
}

Result<Snapshot> read_snapshot_group(hid_t snapshots, const std::string& name) {
  Id one(H5Gopen2(snapshots, name.c_str(), H5P_DEFAULT), H5Gclose);
  Snapshot snapshot;
  double step = 0.0;
  std::vector<double> position, radius, normal, force, point;
  std::vector<std::int64_t> fixed, grains;
  // The width and the friction are the file's root attributes in files of other codes (SPEC
  // section 5 puts only theta and step on a snapshot); this program writes them on each too.
  Id root(one.ok() ? H5Gopen2(one.get(), "/", H5P_DEFAULT) : H5I_INVALID_HID, H5Gclose);
  const auto own_or_root = [&](const char* attribute, double& out) {
    return read_attribute(one.get(), attribute, out) ||
           (root.ok() && read_attribute(root.get(), attribute, out));
  };
  const bool ok = one.ok() && read_attribute(one.get(), "theta", snapshot.theta_degrees) &&
                  own_or_root("width", snapshot.width) &&
                  own_or_root("friction", snapshot.friction) &&
                  read_attribute(one.get(), "step", step) &&
                  read_doubles(one.get(), "grain_position", position) &&
                  read_doubles(one.get(), "grain_radius", radius) &&
                  read_ints(one.get(), "grain_fixed", fixed) &&
                  read_ints(one.get(), "contact_grains", grains) &&
                  read_doubles(one.get(), "contact_normal", normal) &&
                  read_doubles(one.get(), "contact_force", force) &&
                  read_doubles(one.get(), "contact_point", point);
  if (!ok || position.size() != 2 * radius.size() || fixed.size() != radius.size() ||
      normal.size() != grains.size() || force.size() != grains.size() ||
      point.size() != grains.size()) {
    return Status::failure("storage", "bad snapshot " + name);
  }
  snapshot.step = static_cast<std::int64_t>(step);
  // Velocities came later than the layout of SPEC section 5: files without them read as at rest.
  std::vector<double> velocity, angular_velocity;
  if (!read_doubles(one.get(), "grain_velocity", velocity) || velocity.size() != position.size()) {
    velocity.assign(position.size(), 0.0);
  }
  if (!read_doubles(one.get(), "grain_angular_velocity", angular_velocity) ||
      angular_velocity.size() != radius.size()) {
    angular_velocity.assign(radius.size(), 0.0);
  }
  for (std::size_t i = 0; i < radius.size(); ++i) {
    snapshot.grains.push_back({Vec2(position[2 * i], position[2 * i + 1]), radius[i], fixed[i] != 0,
                               Vec2(velocity[2 * i], velocity[2 * i + 1]), angular_velocity[i]});
  }
  for (std::size_t c = 0; c < grains.size() / 2; ++c) {
    snapshot.contacts.push_back(
        {static_cast<std::int32_t>(grains[2 * c]), static_cast<std::int32_t>(grains[2 * c + 1]),
         Vec2(point[2 * c], point[2 * c + 1]), Vec2(normal[2 * c], normal[2 * c + 1]), force[2 * c],
         force[2 * c + 1]});
  }
  return snapshot;
}

Result<std::vector<SeriesPoint>> read_series_group(hid_t group) {
  std::vector<std::int64_t> step, contacts, iterations, converged;
  std::vector<double> theta, mean_eta, energy, residual, penetration;
  const bool ok =
      read_ints(group, "step", step) && read_doubles(group, "theta", theta) &&
      read_doubles(group, "mean_eta", mean_eta) && read_doubles(group, "kinetic_energy", energy) &&
      read_ints(group, "contacts", contacts) && read_ints(group, "iterations", iterations) &&
      read_doubles(group, "residual", residual);
  const std::size_t n = step.size();
  // The solver's record came later than the series, and other codes may not write it: a
  // file without it reads as converged steps of unknown penetration.
  if (!read_ints(group, "converged", converged)) converged.assign(n, 1);
  if (!read_doubles(group, "penetration", penetration)) {
    penetration.assign(n, std::numeric_limits<double>::quiet_NaN());
  }
  if (!ok || theta.size() != n || mean_eta.size() != n || energy.size() != n ||
      contacts.size() != n || iterations.size() != n || residual.size() != n ||
      converged.size() != n || penetration.size() != n) {
    return Status::failure("storage", "bad /series in the file");
  }
  std::vector<SeriesPoint> series(n);
  for (std::size_t k = 0; k < n; ++k) {
    series[k] = {step[k],
                 theta[k],
                 mean_eta[k],
                 energy[k],
                 static_cast<std::int32_t>(contacts[k]),
                 static_cast<std::int32_t>(iterations[k]),
                 residual[k],
                 converged[k] != 0,
                 penetration[k]};
  }
  return series;
}

}  // namespace nscd::storage::hdf5
