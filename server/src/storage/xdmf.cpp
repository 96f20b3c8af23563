#include "storage/xdmf.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <optional>
#include <vector>

#include "storage/hdf5_io.hpp"
#include "storage/partial_files.hpp"

namespace nscd::storage {

namespace {

using hdf5::Id;

// What one snapshot group holds, as far as the description needs it.
struct SnapshotLayout {
  std::string path;  ///< "/snapshots/000123"
  std::int64_t step = 0;
  double theta_degrees = 0.0;
  hsize_t grains = 0;
  hsize_t contacts = 0;
  bool velocity = false;
  bool angular_velocity = false;
  bool eta = false;
  bool normalised_force = false;
  bool crosses_seam = false;
};

bool has_rows(hid_t group, const char* name, hsize_t rows, hsize_t columns) {
  const auto dims = hdf5::dataset_extent(group, name);
  if (!dims || dims->empty() || (*dims)[0] != rows) return false;
  return columns == 0 ? dims->size() == 1 : dims->size() == 2 && (*dims)[1] == columns;
}

Result<SnapshotLayout> read_layout(hid_t parent, const std::string& group_name,
                                   const std::string& name) {
  Id one(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), H5Gclose);
  SnapshotLayout layout;
  layout.path = "/" + group_name + "/" + name;
  double step = 0.0;
  const auto position = one.ok() ? hdf5::dataset_extent(one.get(), "grain_position") : std::nullopt;
  const auto pairs = one.ok() ? hdf5::dataset_extent(one.get(), "contact_grains") : std::nullopt;
  if (!one.ok() || !hdf5::read_attribute(one.get(), "theta", layout.theta_degrees) ||
      !hdf5::read_attribute(one.get(), "step", step) || !position || position->size() != 2 ||
      (*position)[1] != 2 || !pairs || pairs->empty()) {
    return Status::failure("storage", "bad snapshot " + layout.path);
  }
  layout.step = static_cast<std::int64_t>(step);
  layout.grains = (*position)[0];
  layout.contacts = (*pairs)[0];
  const hid_t g = one.get();
  // An empty contact list is written as a 1-D dataset of no rows.
  if (layout.contacts > 0 && (!has_rows(g, "contact_grains", layout.contacts, 2) ||
                              !has_rows(g, "contact_force", layout.contacts, 2))) {
    return Status::failure("storage", "bad contacts in " + layout.path);
  }
  if (!has_rows(g, "grain_radius", layout.grains, 0) ||
      !has_rows(g, "grain_fixed", layout.grains, 0)) {
    return Status::failure("storage", "bad grains in " + layout.path);
  }
  layout.velocity = has_rows(g, "grain_velocity", layout.grains, 2);
  layout.angular_velocity = has_rows(g, "grain_angular_velocity", layout.grains, 0);
  layout.eta = has_rows(g, "contact_eta", layout.contacts, 0);
  layout.normalised_force = has_rows(g, "contact_normalised_force", layout.contacts, 0);
  layout.crosses_seam = has_rows(g, "contact_crosses_seam", layout.contacts, 0);
  return layout;
}

Result<std::vector<SnapshotLayout>> read_layouts(const std::filesystem::path& run_file) {
  const hdf5::LibraryLock library;
  Result<Id> file = hdf5::open_file(run_file);
  if (!file.ok()) return file.status();
  std::vector<SnapshotLayout> layouts;
  for (const char* group_name : {"survey", "snapshots"}) {
    if (H5Lexists(file.value().get(), group_name, H5P_DEFAULT) <= 0) continue;
    Id group(H5Gopen2(file.value().get(), group_name, H5P_DEFAULT), H5Gclose);
    if (!group.ok()) return Status::failure("storage", std::string("bad group /") + group_name);
    Result<std::vector<std::string>> names = hdf5::snapshot_names(group.get());
    if (!names.ok()) return names.status();
    for (const std::string& name : names.value()) {
      Result<SnapshotLayout> layout = read_layout(group.get(), group_name, name);
      if (!layout.ok()) return layout.status();
      layouts.push_back(std::move(layout).value());
    }
  }
  std::stable_sort(
      layouts.begin(), layouts.end(),
      [](const SnapshotLayout& a, const SnapshotLayout& b) { return a.step < b.step; });
  return layouts;
}

std::string escaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Writes the XML of one grid after another; `file` is the escaped name of the HDF5 file.
class Document {
 public:
  explicit Document(std::string file) : file_(std::move(file)) {}

  std::string text;

  // A dataset of the HDF5 file: `dims` rows (and columns), of `type` ("Float 8", "Int 4" ...).
  void data(const std::string& indent, const std::string& dims, const char* number_type,
            int precision, const std::string& path) {
    text += indent + "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + number_type +
            "\" Precision=\"" + std::to_string(precision) + "\" Format=\"HDF\">" + file_ + ":" +
            path + "</DataItem>\n";
  }

  void attribute(const std::string& name, const char* type, const char* center,
                 const std::string& dims, const char* number_type, int precision,
                 const std::string& path) {
    text += "        <Attribute Name=\"" + name + "\" AttributeType=\"" + type + "\" Center=\"" +
            center + "\">\n";
    data("          ", dims, number_type, precision, path);
    text += "        </Attribute>\n";
  }

  void open_grid(const char* kind, const SnapshotLayout& s) {
    char time[32];
    std::snprintf(time, sizeof time, "%.10g", s.theta_degrees);
    text += "      <Grid Name=\"" + std::string(kind) + "_" + std::to_string(s.step) +
            "\" GridType=\"Uniform\">\n";
    text += "        <Time Value=\"" + std::string(time) + "\"/>\n";
  }

  void geometry(const SnapshotLayout& s) {
    text += "        <Geometry GeometryType=\"XY\">\n";
    data("          ", std::to_string(s.grains) + " 2", "Float", 8, s.path + "/grain_position");
    text += "        </Geometry>\n";
  }

 private:
  std::string file_;
};

void grains_grid(Document& d, const SnapshotLayout& s) {
  const std::string n = std::to_string(s.grains);
  d.open_grid("grains", s);
  d.text += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n +
            "\" NodesPerElement=\"1\"/>\n";
  d.geometry(s);
  d.attribute("radius", "Scalar", "Node", n, "Float", 8, s.path + "/grain_radius");
  d.attribute("fixed", "Scalar", "Node", n, "UChar", 1, s.path + "/grain_fixed");
  if (s.velocity) {
    d.attribute("velocity", "Vector", "Node", n + " 2", "Float", 8, s.path + "/grain_velocity");
  }
  if (s.angular_velocity) {
    d.attribute("angular_velocity", "Scalar", "Node", n, "Float", 8,
                s.path + "/grain_angular_velocity");
  }
  d.text += "      </Grid>\n";
}

void contacts_grid(Document& d, const SnapshotLayout& s) {
  const std::string n = std::to_string(s.contacts);
  d.open_grid("contacts", s);
  d.text += "        <Topology TopologyType=\"Polyline\" NumberOfElements=\"" + n +
            "\" NodesPerElement=\"2\">\n";
  d.data("          ", n + " 2", "Int", 4, s.path + "/contact_grains");
  d.text += "        </Topology>\n";
  d.geometry(s);
  // f_N and f_T as the two components of one array, read from the dataset itself: ParaView's
  // Xdmf3 readers skip a hyperslab that would split them into two arrays of their own.
  d.attribute("force", "Vector", "Cell", n + " 2", "Float", 8, s.path + "/contact_force");
  if (s.eta) d.attribute("eta", "Scalar", "Cell", n, "Float", 8, s.path + "/contact_eta");
  if (s.normalised_force) {
    d.attribute("F_over_F_h", "Scalar", "Cell", n, "Float", 8,
                s.path + "/contact_normalised_force");
  }
  if (s.crosses_seam) {
    d.attribute("crosses_seam", "Scalar", "Cell", n, "UChar", 1, s.path + "/contact_crosses_seam");
  }
  d.text += "      </Grid>\n";
}

}  // namespace

Result<std::string> describe_run_file(const std::filesystem::path& run_file,
                                      const std::string& data_file) {
  Result<std::vector<SnapshotLayout>> layouts = read_layouts(run_file);
  if (!layouts.ok()) return layouts.status();
  Document d(escaped(data_file));
  d.text = "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n";
  d.text += "    <Grid Name=\"grains\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const SnapshotLayout& s : layouts.value()) grains_grid(d, s);
  d.text += "    </Grid>\n";
  // A snapshot without contacts has no line to draw; ParaView refuses an empty topology.
  d.text += "    <Grid Name=\"contacts\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const SnapshotLayout& s : layouts.value()) {
    if (s.contacts > 0) contacts_grid(d, s);
  }
  d.text += "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return std::move(d.text);
}

Status write_xdmf_file(const std::filesystem::path& run_file) {
  Result<std::string> text = describe_run_file(run_file, run_file.filename().string());
  if (!text.ok()) return text.status();
  const std::filesystem::path path = xdmf_path(run_file);
  const std::filesystem::path temporary = temporary_name(path);
  bool ok = false;
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text.value();
    out.flush();
    ok = static_cast<bool>(out);
  }
  return finish_atomically(ok, temporary, path, "XDMF");
}

}  // namespace nscd::storage
