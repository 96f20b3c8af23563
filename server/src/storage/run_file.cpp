#include "storage/run_file.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>

#include "nscd/analysis/texture.hpp"
#include "storage/hdf5_io.hpp"
#include "storage/xdmf.hpp"

namespace nscd::storage {

using hdf5::Id;
using hdf5::LibraryLock;
using hdf5::open_file;
using hdf5::read_attribute;
using hdf5::read_text;
using hdf5::Writer;

namespace {

double or_nan(const std::optional<double>& value) {
  return value.value_or(std::nan(""));
}

void write_principal(Writer& w, hid_t object, const char* prefix,
                     const std::optional<PrincipalValues>& values) {
  const std::string p(prefix);
  w.attribute(object, (p + "lambda1").c_str(), values ? values->lambda1 : std::nan(""));
  w.attribute(object, (p + "lambda2").c_str(), values ? values->lambda2 : std::nan(""));
  w.attribute(object, (p + "anisotropy").c_str(), values ? values->anisotropy : std::nan(""));
  w.attribute(object, (p + "direction").c_str(), values ? values->direction_degrees : std::nan(""));
}

void write_texture(Writer& w, hid_t file, const TextureReport& t, const std::string& document) {
  Id group = w.group(file, "texture");
  const hid_t g = group.get();
  w.attribute(g, "theta_c", or_nan(t.theta_c));
  w.attribute(g, "window_low", t.window_low);
  w.attribute(g, "window_high", t.window_high);
  w.attribute(g, "snapshots", static_cast<std::int64_t>(t.snapshots));
  w.attribute(g, "contacts", t.contacts);
  w.attribute(g, "includes_base_contacts", static_cast<std::int64_t>(t.includes_base_contacts));
  w.attribute(g, "mean_eta", or_nan(t.mean_eta));
  w.attribute(g, "gravity_direction", t.gravity_direction_degrees);
  w.attribute(g, "stress_direction", t.stress ? t.stress->direction_degrees : std::nan(""));
  write_principal(w, g, "fabric_all_", t.fabric_all);
  w.attribute(g, "weak_fraction_c005", or_nan(t.weak_fraction_c005));
  w.attribute(g, "very_weak_fraction_c005", or_nan(t.very_weak_fraction_c005));
  w.attribute(g, "strong_fraction", or_nan(t.strong_fraction));

  w.doubles(g, "xi", t.xi);
  w.doubles(g, "p_xi", t.p_xi);
  std::vector<double> mean_force, lambda1, lambda2, anisotropy, direction;
  for (const auto& f : t.mean_force) mean_force.push_back(or_nan(f));
  for (const auto& f : t.fabric) {
    lambda1.push_back(f ? f->lambda1 : std::nan(""));
    lambda2.push_back(f ? f->lambda2 : std::nan(""));
    anisotropy.push_back(f ? f->anisotropy : std::nan(""));
    direction.push_back(f ? f->direction_degrees : std::nan(""));
  }
  w.doubles(g, "mean_force", mean_force);
  Id fabric = w.group(g, "fabric");
  w.doubles(fabric.get(), "lambda1", lambda1);
  w.doubles(fabric.get(), "lambda2", lambda2);
  w.doubles(fabric.get(), "anisotropy", anisotropy);
  w.doubles(fabric.get(), "direction", direction);

  Id polar = w.group(g, "eta_polar");
  std::vector<double> eta;
  for (const auto& e : t.eta_polar.eta) eta.push_back(or_nan(e));
  w.doubles(polar.get(), "phi", t.eta_polar.phi_degrees);
  w.doubles(polar.get(), "eta", eta);
  w.ints(polar.get(), "count", t.eta_polar.count);

  Id pdf = w.group(g, "force_pdf");
  w.attribute(pdf.get(), "xi", t.force_pdf.xi);
  w.doubles(pdf.get(), "edges", t.force_pdf.edges);
  w.doubles(pdf.get(), "density", t.force_pdf.density);

  w.text_dataset(g, "document", document);
}

void write_clusters(Writer& w, hid_t file, const ClusterReport& report,
                    const std::string& document) {
  Id group = w.group(file, "clusters");
  const hid_t g = group.get();
  w.attribute(g, "xi", report.settings.xi);
  w.attribute(g, "theta_c", or_nan(report.theta_c));
  w.attribute(g, "exponent", report.fit ? report.fit->exponent : std::nan(""));
  w.attribute(g, "exponent_error", report.fit ? report.fit->exponent_error : std::nan(""));
  w.attribute(g, "susceptibility_peak", or_nan(report.susceptibility_peak));
  std::vector<double> theta, fraction, extent_x, extent_y, susceptibility, random_susceptibility,
      correlation;
  std::vector<std::int64_t> step, critical, clusters, largest_contacts, largest_grains;
  for (const ClusterSnapshot& s : report.snapshots) {
    theta.push_back(s.theta_degrees);
    step.push_back(s.step);
    critical.push_back(s.critical);
    fraction.push_back(s.critical_fraction);
    clusters.push_back(s.clusters);
    largest_contacts.push_back(s.largest_contacts);
    largest_grains.push_back(s.largest_grains);
    extent_x.push_back(s.largest_extent_x);
    extent_y.push_back(s.largest_extent_y);
    susceptibility.push_back(s.susceptibility);
    random_susceptibility.push_back(s.random_susceptibility);
    correlation.push_back(s.correlation_length);
  }
  w.doubles(g, "theta", theta);
  w.ints(g, "step", step);
  w.ints(g, "critical", critical);
  w.doubles(g, "critical_fraction", fraction);
  w.ints(g, "clusters", clusters);
  w.ints(g, "largest_contacts", largest_contacts);
  w.ints(g, "largest_grains", largest_grains);
  w.doubles(g, "largest_extent_x", extent_x);
  w.doubles(g, "largest_extent_y", extent_y);
  w.doubles(g, "susceptibility", susceptibility);
  w.doubles(g, "random_susceptibility", random_susceptibility);
  w.doubles(g, "correlation_length", correlation);
  w.text_dataset(g, "document", document);
}

void write_avalanches(Writer& w, hid_t file, const TiltResult& result,
                      const std::string& document) {
  Id group = w.group(file, "avalanches");
  const hid_t g = group.get();
  w.attribute(g, "end", std::string(to_string(result.end)));
  std::vector<double> theta_start, theta_stop, duration, peak_energy, energy_released,
      flowing_depth, rest_theta;
  std::vector<std::int64_t> start_step, stop_step, mobilised, arrested;
  for (const Avalanche& a : result.avalanches) {
    theta_start.push_back(a.theta_start);
    theta_stop.push_back(a.theta_stop);
    duration.push_back(a.duration);
    peak_energy.push_back(a.peak_energy);
    energy_released.push_back(a.energy_released);
    flowing_depth.push_back(a.flowing_depth);
    rest_theta.push_back(a.rest_theta);
    start_step.push_back(a.start_step);
    stop_step.push_back(a.stop_step);
    mobilised.push_back(a.mobilised);
    arrested.push_back(a.arrested ? 1 : 0);
  }
  w.doubles(g, "theta_start", theta_start);
  w.doubles(g, "theta_stop", theta_stop);
  w.doubles(g, "duration", duration);
  w.doubles(g, "peak_energy", peak_energy);
  w.doubles(g, "energy_released", energy_released);
  w.doubles(g, "flowing_depth", flowing_depth);
  w.doubles(g, "rest_theta", rest_theta);
  w.ints(g, "start_step", start_step);
  w.ints(g, "stop_step", stop_step);
  w.ints(g, "mobilised", mobilised);
  w.ints(g, "arrested", arrested);
  w.text_dataset(g, "document", document);
}

// What a viewer colours the contacts of a run file's snapshot by (docs/paraview.md): eta and
// F / F_h as the texture analysis computes them, and whether the line between the two
// centres would cross the periodic seam. Checkpoints, which only resume, carry none of it.
void write_contact_view(Writer& w, hid_t group, const Snapshot& snapshot,
                        const TextureSettings& settings) {
  std::vector<double> eta;
  std::vector<std::uint8_t> crosses_seam;
  for (const ContactRecord& contact : snapshot.contacts) {
    eta.push_back(mobilisation(contact, snapshot.friction));
    const double dx =
        snapshot.grains[contact.a].position.x() - snapshot.grains[contact.b].position.x();
    crosses_seam.push_back(snapshot.width > 0.0 && std::abs(dx) > 0.5 * snapshot.width ? 1 : 0);
  }
  w.doubles(group, "contact_eta", eta);
  w.doubles(group, "contact_normalised_force", depth_normalised_forces(snapshot, settings));
  w.dataset(group, "contact_crosses_seam", H5T_NATIVE_UINT8, crosses_seam.data(),
            crosses_seam.size());
}

const char* group_name(SnapshotGroup group) {
  return group == SnapshotGroup::survey ? "survey" : "snapshots";
}

}  // namespace

Status write_run_file(const std::filesystem::path& path, const RunFileContent& content) {
  Status written = hdf5::write_atomically(path, "run", [&](Writer& w, hid_t file) {
    // The snapshots, the survey and the series: 29 to 67 MB uncompressed at paper size
    // (docs/operations.md has the sizes and times).
    w.deflate_level = kRunFileDeflateLevel;
    w.attribute(file, "params_json", content.params_json);
    // Each parameter also as its own root attribute, for h5py users.
    const nlohmann::json params = nlohmann::json::parse(content.params_json, nullptr, false);
    if (params.is_object()) {
      for (const auto& [name, value] : params.items()) {
        if (value.is_number_integer()) {
          w.attribute(file, name.c_str(), value.get<std::int64_t>());
        } else if (value.is_number()) {
          w.attribute(file, name.c_str(), value.get<double>());
        } else if (value.is_string()) {
          w.attribute(file, name.c_str(), value.get<std::string>());
        } else if (value.is_boolean()) {
          w.attribute(file, name.c_str(), static_cast<std::int64_t>(value.get<bool>()));
        }
      }
    }
    w.attribute(file, "program_version", content.program_version);
    if (content.result != nullptr) {
      const TiltResult& r = *content.result;
      w.attribute(file, "theta_c", or_nan(r.theta_c));
      w.attribute(file, "avalanched", static_cast<std::int64_t>(r.avalanched));
      w.attribute(file, "bed_height", r.bed.height);
      w.attribute(file, "bed_solid_fraction", r.bed.solid_fraction);
      w.attribute(file, "unconverged_steps", r.unconverged_steps);
      w.attribute(file, "max_penetration", r.max_penetration);
      hdf5::write_series(w, file, r.series);
      for (const auto& [name, list] :
           {std::pair{"snapshots", &r.snapshots}, std::pair{"survey", &r.survey}}) {
        Id group = w.group(file, name);
        for (const Snapshot& snapshot : *list) {
          Id one = hdf5::write_snapshot(w, group.get(), snapshot);
          if (w.ok) write_contact_view(w, one.get(), snapshot, content.texture_settings);
        }
      }
    }
    if (content.clusters != nullptr) {
      write_clusters(w, file, *content.clusters, content.clusters_json);
    }
    if (content.texture != nullptr) {
      write_texture(w, file, *content.texture, content.texture_json);
    }
    if (content.result != nullptr && !content.avalanches_json.empty()) {
      write_avalanches(w, file, *content.result, content.avalanches_json);
    }
  });
  if (!written.ok()) return written;
  // The run file is whole without its description: GET /runs/{id}/data.xmf describes a run
  // file that lacks one, so a failure here is not the run's.
  (void)write_xdmf_file(path);
  return written;
}

namespace {

// A run file opened with one group of snapshots and their names; the caller holds the HDF5
// lock. A file without /survey (written before it) has an empty survey.
struct SnapshotsGroup {
  Id file;
  Id group;
  std::vector<std::string> names;
};

Result<SnapshotsGroup> open_snapshots(const std::filesystem::path& path, SnapshotGroup which) {
  Result<Id> file = open_file(path);
  if (!file.ok()) return file.status();
  const char* name = group_name(which);
  if (which == SnapshotGroup::survey && H5Lexists(file.value().get(), name, H5P_DEFAULT) <= 0) {
    return SnapshotsGroup{std::move(file).value(), Id(-1, H5Gclose), {}};
  }
  Id group(H5Gopen2(file.value().get(), name, H5P_DEFAULT), H5Gclose);
  if (!group.ok()) return Status::failure("storage", std::string("no /") + name + " in the file");
  Result<std::vector<std::string>> names = hdf5::snapshot_names(group.get());
  if (!names.ok()) return names.status();
  return SnapshotsGroup{std::move(file).value(), std::move(group), std::move(names).value()};
}

}  // namespace

Result<std::vector<Snapshot>> read_snapshots(const std::filesystem::path& path,
                                             SnapshotGroup which) {
  const LibraryLock library;
  Result<SnapshotsGroup> opened = open_snapshots(path, which);
  if (!opened.ok()) return opened.status();
  const Id& group = opened.value().group;
  std::vector<Snapshot> snapshots;
  for (const std::string& name : opened.value().names) {
    Result<Snapshot> snapshot = hdf5::read_snapshot_group(group.get(), name);
    if (!snapshot.ok()) return snapshot.status();
    snapshots.push_back(std::move(snapshot).value());
  }
  return snapshots;
}

Result<std::vector<SnapshotEntry>> list_snapshots(const std::filesystem::path& path,
                                                  SnapshotGroup which) {
  const LibraryLock library;
  Result<SnapshotsGroup> opened = open_snapshots(path, which);
  if (!opened.ok()) return opened.status();
  const Id& group = opened.value().group;
  std::vector<SnapshotEntry> entries;
  for (const std::string& name : opened.value().names) {
    Id one(H5Gopen2(group.get(), name.c_str(), H5P_DEFAULT), H5Gclose);
    SnapshotEntry entry;
    double step = 0.0;
    if (!one.ok() || !read_attribute(one.get(), "theta", entry.theta_degrees) ||
        !read_attribute(one.get(), "step", step)) {
      return Status::failure("storage", "bad snapshot " + name);
    }
    entry.step = static_cast<std::int64_t>(step);
    entries.push_back(entry);
  }
  return entries;
}

Result<Snapshot> read_snapshot(const std::filesystem::path& path, std::int64_t step,
                               SnapshotGroup which) {
  const LibraryLock library;
  Result<SnapshotsGroup> opened = open_snapshots(path, which);
  if (!opened.ok()) return opened.status();
  const Id& group = opened.value().group;
  if (!group.ok()) return Status::failure("step", "no snapshot at step " + std::to_string(step));
  const std::string name = hdf5::snapshot_group_name(step);
  if (H5Lexists(group.get(), name.c_str(), H5P_DEFAULT) <= 0) {
    return Status::failure("step", "no snapshot at step " + std::to_string(step));
  }
  return hdf5::read_snapshot_group(group.get(), name);
}

Result<std::vector<SeriesPoint>> read_series(const std::filesystem::path& path) {
  const LibraryLock library;
  Result<Id> file = open_file(path);
  if (!file.ok()) return file.status();
  Id group(H5Gopen2(file.value().get(), "series", H5P_DEFAULT), H5Gclose);
  if (!group.ok()) return Status::failure("storage", "bad /series in the file");
  return hdf5::read_series_group(group.get());
}

Result<double> read_root_attribute(const std::filesystem::path& path, const char* name) {
  const LibraryLock library;
  Result<Id> file = open_file(path);
  if (!file.ok()) return file.status();
  double value = 0.0;
  if (!read_attribute(file.value().get(), name, value)) {
    return Status::failure(name, std::string("no root attribute ") + name + " in the file");
  }
  return value;
}

Result<std::string> read_texture_json(const std::filesystem::path& path) {
  const LibraryLock library;
  Result<Id> file = open_file(path);
  if (!file.ok()) return file.status();
  Id group(H5Gopen2(file.value().get(), "texture", H5P_DEFAULT), H5Gclose);
  std::string document;
  if (!group.ok() || !read_text(group.get(), "document", true, document)) {
    return Status::failure("storage", "no /texture/document in the file");
  }
  return document;
}

namespace {

// The document of group `name`; nullopt for a file written before the group existed.
Result<std::optional<std::string>> read_optional_document(const std::filesystem::path& path,
                                                          const char* name) {
  const LibraryLock library;
  Result<Id> file = open_file(path);
  if (!file.ok()) return file.status();
  if (H5Lexists(file.value().get(), name, H5P_DEFAULT) <= 0) return std::optional<std::string>();
  Id group(H5Gopen2(file.value().get(), name, H5P_DEFAULT), H5Gclose);
  std::string document;
  if (!group.ok() || !read_text(group.get(), "document", true, document)) {
    return Status::failure("storage", std::string("no /") + name + "/document in the file");
  }
  return std::optional<std::string>(std::move(document));
}

}  // namespace

Result<std::optional<std::string>> read_clusters_json(const std::filesystem::path& path) {
  return read_optional_document(path, "clusters");
}

Result<std::optional<std::string>> read_avalanches_json(const std::filesystem::path& path) {
  return read_optional_document(path, "avalanches");
}

}  // namespace nscd::storage
