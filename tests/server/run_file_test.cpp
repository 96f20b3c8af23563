// The run's HDF5 file has the layout of SPEC section 5, and every number of /texture can be
// recomputed from /snapshots: with the analysis, and by hand for a few of them.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "jobs/experiment.hpp"
#include "nscd/api/cluster_json.hpp"
#include "nscd/api/texture_json.hpp"
#include "storage/bed_file.hpp"
#include "storage/hdf5_io.hpp"
#include "storage/partial_files.hpp"
#include "storage/run_file.hpp"
#include "storage/xdmf.hpp"
#include "temporary_folder.hpp"

namespace nscd {
namespace {

namespace fs = std::filesystem;

using testing::TemporaryFolder;

api::RunParams tiny_run() {
  api::RunParams params;
  params.name = "tiny";
  params.grains = 120;
  params.width = 10.0;
  params.tilt_rate = 0.05;
  params.time_step = 0.02;  // quick: the file's layout is tested here, not the physics
  params.snapshot_every = 0.25;
  params.theta_max = 40.0;
  return params;
}

// One tiny experiment shared by the tests of a process; its folder goes at exit.
struct TinyRun {
  TinyRun() : file(folder.path() / "run.h5") {
    outcome = jobs::run_experiment(tiny_run(), {folder.path() / "beds", file}).value();
  }
  TemporaryFolder folder;
  fs::path file;
  jobs::ExperimentOutcome outcome;
};

const TinyRun& tiny() {
  static const TinyRun run;
  return run;
}

bool has_link(hid_t parent, const char* path) {
  return H5Lexists(parent, path, H5P_DEFAULT) > 0;
}

hsize_t rows_of(hid_t parent, const std::string& path, int* rank = nullptr) {
  const hid_t set = H5Dopen2(parent, path.c_str(), H5P_DEFAULT);
  EXPECT_GE(set, 0) << path;
  const hid_t space = H5Dget_space(set);
  hsize_t dims[2] = {0, 0};
  const int r = H5Sget_simple_extent_dims(space, dims, nullptr);
  if (rank != nullptr) *rank = r;
  H5Sclose(space);
  H5Dclose(set);
  return dims[0];
}

TEST(RunFile, HasTheSpecLayout) {
  const TinyRun& run = tiny();
  ASSERT_TRUE(fs::exists(run.file));
  for (const auto& entry : fs::directory_iterator(run.folder.path())) {
    EXPECT_EQ(entry.path().string().find(".partial"), std::string::npos) << entry.path();
  }
  const hid_t file = H5Fopen(run.file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  for (const char* attribute : {"params_json", "program_version", "grains", "friction", "tilt_rate",
                                "seed", "name", "theta_c"}) {
    EXPECT_GT(H5Aexists(file, attribute), 0) << attribute;
  }
  const std::size_t steps = run.outcome.result.series.size();
  for (const char* name :
       {"step", "theta", "mean_eta", "kinetic_energy", "contacts", "iterations", "residual"}) {
    EXPECT_EQ(rows_of(file, std::string("series/") + name), steps) << name;
  }
  ASSERT_TRUE(has_link(file, "snapshots"));
  ASSERT_FALSE(run.outcome.result.snapshots.empty());
  for (const Snapshot& snapshot : run.outcome.result.snapshots) {
    char name[32];
    std::snprintf(name, sizeof name, "snapshots/%06lld", static_cast<long long>(snapshot.step));
    ASSERT_TRUE(has_link(file, name)) << name;
    const hid_t group = H5Gopen2(file, name, H5P_DEFAULT);
    EXPECT_GT(H5Aexists(group, "theta"), 0);
    EXPECT_GT(H5Aexists(group, "step"), 0);
    int rank = 0;
    EXPECT_EQ(rows_of(group, "grain_position", &rank), snapshot.grains.size());
    EXPECT_EQ(rank, 2);
    EXPECT_EQ(rows_of(group, "grain_radius"), snapshot.grains.size());
    EXPECT_EQ(rows_of(group, "grain_fixed"), snapshot.grains.size());
    for (const char* contact :
         {"contact_grains", "contact_normal", "contact_force", "contact_point"}) {
      EXPECT_EQ(rows_of(group, contact, &rank), snapshot.contacts.size()) << contact;
      EXPECT_EQ(rank, 2) << contact;
    }
    H5Gclose(group);
  }
  for (const char* path :
       {"texture/xi", "texture/p_xi", "texture/mean_force", "texture/fabric/anisotropy",
        "texture/eta_polar/eta", "texture/force_pdf/density", "texture/document"}) {
    EXPECT_TRUE(has_link(file, path)) << path;
  }
  EXPECT_EQ(rows_of(file, "texture/p_xi"), 101u);
  // The survey's snapshots in /survey, laid out like the window's; /clusters has one row per
  // snapshot of both groups.
  ASSERT_FALSE(run.outcome.result.survey.empty());
  for (const Snapshot& snapshot : run.outcome.result.survey) {
    char name[32];
    std::snprintf(name, sizeof name, "survey/%06lld", static_cast<long long>(snapshot.step));
    ASSERT_TRUE(has_link(file, name)) << name;
    EXPECT_EQ(rows_of(file, std::string(name) + "/contact_force"), snapshot.contacts.size());
  }
  const std::size_t snapshots =
      run.outcome.result.survey.size() + run.outcome.result.snapshots.size();
  for (const char* name : {"theta", "step", "critical", "critical_fraction", "clusters",
                           "largest_contacts", "susceptibility", "correlation_length"}) {
    EXPECT_EQ(rows_of(file, std::string("clusters/") + name), snapshots) << name;
  }
  EXPECT_TRUE(has_link(file, "clusters/document"));
  H5Fclose(file);
}

TEST(RunFile, TextureIsRecomputedFromTheSnapshots) {
  const TinyRun& run = tiny();
  const Result<std::vector<Snapshot>> snapshots = storage::read_snapshots(run.file);
  ASSERT_TRUE(snapshots.ok()) << snapshots.status().to_string();
  const Result<std::string> stored = storage::read_texture_json(run.file);
  ASSERT_TRUE(stored.ok());
  const nlohmann::json document = nlohmann::json::parse(stored.value());
  EXPECT_EQ(document.dump(), run.outcome.texture_json);

  // With the analysis, from what the file holds: the same document, number for number.
  const std::optional<double> theta_c =
      document["theta_c"].is_null() ? std::nullopt
                                    : std::optional<double>(document["theta_c"].get<double>());
  const TextureReport recomputed =
      analyse_texture(snapshots.value(), theta_c, document["window"][0], document["window"][1])
          .value();
  EXPECT_EQ(api::texture_to_json(recomputed).dump(), stored.value());

  // By hand, from the raw contact forces: N_c, mean eta and p_xi at xi = 0 and 0.5.
  const double mu = tiny_run().friction;
  std::int64_t contacts = 0;
  std::int64_t at_threshold = 0;
  std::int64_t above_half = 0;
  double eta_sum = 0.0;
  for (const Snapshot& snapshot : snapshots.value()) {
    for (const ContactRecord& c : snapshot.contacts) {
      const double eta = std::min(1.0, std::abs(c.tangential_force) / (mu * c.normal_force));
      ++contacts;
      eta_sum += eta;
      at_threshold += eta >= 1.0 - 1e-9 ? 1 : 0;
      above_half += eta >= 0.5 - 1e-9 ? 1 : 0;
    }
  }
  ASSERT_GT(contacts, 0);
  EXPECT_EQ(document["contacts"].get<std::int64_t>(), contacts);
  EXPECT_NEAR(document["mean_eta"].get<double>(), eta_sum / static_cast<double>(contacts), 1e-12);
  EXPECT_NEAR(document["p_xi"][0].get<double>(),
              static_cast<double>(at_threshold) / static_cast<double>(contacts), 1e-12);
  EXPECT_NEAR(document["p_xi"][50].get<double>(),
              static_cast<double>(above_half) / static_cast<double>(contacts), 1e-12);
  EXPECT_EQ(document["snapshots"].get<int>(), static_cast<int>(snapshots.value().size()));
}

// /clusters from /survey, /snapshots and /series: the same document, and its critical
// fractions counted by hand from the raw forces of every snapshot.
TEST(RunFile, ClustersAreRecomputedFromBothGroupsOfSnapshots) {
  const TinyRun& run = tiny();
  const Result<std::optional<std::string>> stored = storage::read_clusters_json(run.file);
  ASSERT_TRUE(stored.ok() && stored.value());
  EXPECT_EQ(*stored.value(), run.outcome.clusters_json);
  const nlohmann::json document = nlohmann::json::parse(*stored.value());

  const Result<std::vector<Snapshot>> window = storage::read_snapshots(run.file);
  const Result<std::vector<Snapshot>> survey =
      storage::read_snapshots(run.file, storage::SnapshotGroup::survey);
  const Result<std::vector<SeriesPoint>> series = storage::read_series(run.file);
  ASSERT_TRUE(window.ok() && survey.ok() && series.ok());
  ASSERT_FALSE(survey.value().empty());
  std::vector<const Snapshot*> all;
  for (const Snapshot& snapshot : survey.value()) all.push_back(&snapshot);
  for (const Snapshot& snapshot : window.value()) all.push_back(&snapshot);
  const ClusterReport recomputed =
      analyse_run_clusters(all, series.value(), run.outcome.result.theta_c).value();
  EXPECT_EQ(api::clusters_to_json(recomputed, document["window"][0], document["window"][1]).dump(),
            *stored.value());

  // The survey's snapshots lie below the window and past theta_c: the document sorts by theta.
  ASSERT_EQ(document["snapshots"]["theta"].size(), all.size());
  std::stable_sort(all.begin(), all.end(), [](const Snapshot* a, const Snapshot* b) {
    return a->theta_degrees < b->theta_degrees;
  });
  const double mu = tiny_run().friction;
  for (std::size_t k = 0; k < all.size(); ++k) {
    const Snapshot& snapshot = *all[k];
    EXPECT_EQ(document["snapshots"]["theta"][k].get<double>(), snapshot.theta_degrees);
    std::int64_t critical = 0;
    for (const ContactRecord& c : snapshot.contacts) {
      critical += std::abs(c.tangential_force) / (mu * c.normal_force) >= 1.0 - 1e-9 ? 1 : 0;
    }
    EXPECT_EQ(document["snapshots"]["critical"][k].get<std::int64_t>(), critical);
    EXPECT_EQ(document["snapshots"]["contacts"][k].get<std::size_t>(), snapshot.contacts.size());
  }
}

TEST(RunFile, OneSnapshotIsReadByItsStep) {
  const TinyRun& run = tiny();
  const std::vector<storage::SnapshotEntry> entries = storage::list_snapshots(run.file).value();
  const std::vector<Snapshot>& kept = run.outcome.result.snapshots;
  ASSERT_EQ(entries.size(), kept.size());
  const std::size_t middle = kept.size() / 2;
  EXPECT_EQ(entries[middle].step, kept[middle].step);
  EXPECT_EQ(entries[middle].theta_degrees, kept[middle].theta_degrees);
  const Snapshot one = storage::read_snapshot(run.file, kept[middle].step).value();
  ASSERT_EQ(one.contacts.size(), kept[middle].contacts.size());
  EXPECT_EQ(one.contacts.back().tangential_force, kept[middle].contacts.back().tangential_force);
  EXPECT_EQ(one.grains.front().position, kept[middle].grains.front().position);
  EXPECT_FALSE(storage::read_snapshot(run.file, -5).ok());
}

// The grains' velocities are stored and read back; past theta_c the bed flows, so they are
// not all zero.
TEST(RunFile, SnapshotsKeepTheGrainsVelocities) {
  const TinyRun& run = tiny();
  const std::vector<Snapshot> survey =
      storage::read_snapshots(run.file, storage::SnapshotGroup::survey).value();
  const std::vector<Snapshot>& kept = run.outcome.result.survey;
  ASSERT_EQ(survey.size(), kept.size());
  double largest_speed = 0.0;
  for (std::size_t k = 0; k < kept.size(); ++k) {
    ASSERT_EQ(survey[k].grains.size(), kept[k].grains.size());
    for (std::size_t g = 0; g < kept[k].grains.size(); ++g) {
      EXPECT_EQ(survey[k].grains[g].velocity, kept[k].grains[g].velocity);
      EXPECT_EQ(survey[k].grains[g].angular_velocity, kept[k].grains[g].angular_velocity);
      largest_speed = std::max(largest_speed, kept[k].grains[g].velocity.norm());
    }
  }
  EXPECT_GT(largest_speed, 0.1);  // in D / sqrt(D / g): the avalanche
}

std::vector<double> read_column(hid_t group, const char* name) {
  std::vector<double> values;
  EXPECT_TRUE(storage::hdf5::read_doubles(group, name, values)) << name;
  return values;
}

// What ParaView colours the contacts by: eta and F / F_h as the analysis computes them, and
// the contacts whose line crosses the periodic seam, found here by hand.
TEST(RunFile, ContactViewFieldsAreThoseOfTheAnalysis) {
  const TinyRun& run = tiny();
  const hid_t file = H5Fopen(run.file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  int crossing = 0;
  for (const Snapshot& snapshot : run.outcome.result.snapshots) {
    char name[32];
    std::snprintf(name, sizeof name, "snapshots/%06lld", static_cast<long long>(snapshot.step));
    const hid_t group = H5Gopen2(file, name, H5P_DEFAULT);
    const std::vector<double> eta = read_column(group, "contact_eta");
    const std::vector<double> normalised = read_column(group, "contact_normalised_force");
    const std::vector<double> seam = read_column(group, "contact_crosses_seam");
    H5Gclose(group);
    const std::vector<double> expected = depth_normalised_forces(snapshot, {});
    ASSERT_EQ(eta.size(), snapshot.contacts.size());
    ASSERT_EQ(normalised, expected);
    ASSERT_EQ(seam.size(), snapshot.contacts.size());
    for (std::size_t c = 0; c < snapshot.contacts.size(); ++c) {
      const ContactRecord& contact = snapshot.contacts[c];
      EXPECT_EQ(eta[c], std::min(1.0, std::abs(contact.tangential_force) /
                                          (snapshot.friction * contact.normal_force)));
      const double a = snapshot.grains[contact.a].position.x();
      const double b = snapshot.grains[contact.b].position.x();
      const bool across = std::abs(a - b) > 0.5 * snapshot.width;
      EXPECT_EQ(seam[c], across ? 1.0 : 0.0) << c;
      crossing += across ? 1 : 0;
    }
  }
  H5Fclose(file);
  EXPECT_GT(crossing, 0);  // a periodic bed has contacts across its seam
}

// The value of the attribute `name` in the XML tag that starts at `tag` ("" if it has none).
std::string xml_attribute(const std::string& xml, std::size_t tag, const std::string& name) {
  const std::size_t close = xml.find('>', tag);
  const std::size_t at = xml.find(" " + name + "=\"", tag);
  if (at == std::string::npos || at > close) return "";
  const std::size_t first = at + name.size() + 3;
  return xml.substr(first, xml.find('"', first) - first);
}

// The .xmf beside the run file names, for every snapshot of both groups, datasets that exist
// with the shapes it gives, in increasing theta. (Read with find, not std::regex: GCC 12's
// regex trips -Wmaybe-uninitialized in the sanitizer build.)
TEST(Xdmf, NamesEveryDatasetWithItsShape) {
  const TinyRun& run = tiny();
  std::ifstream in(storage::xdmf_path(run.file));
  ASSERT_TRUE(in) << "no .xmf beside the run file";
  std::stringstream text;
  text << in.rdbuf();
  const std::string xml = text.str();
  EXPECT_EQ(xml, storage::describe_run_file(run.file, "run.h5").value());
  const hid_t file = H5Fopen(run.file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const std::string reference = "Format=\"HDF\">run.h5:";
  int items = 0;
  for (std::size_t at = xml.find(reference); at != std::string::npos;
       at = xml.find(reference, at + 1), ++items) {
    const std::size_t tag = xml.rfind("<DataItem", at);
    const std::size_t first = at + reference.size();
    const std::string path = xml.substr(first, xml.find('<', first) - first);
    ASSERT_TRUE(has_link(file, path.c_str())) << path;
    const hid_t set = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
    const hid_t space = H5Dget_space(set);
    hsize_t dims[2] = {0, 0};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    const hid_t type = H5Dget_type(set);
    const std::string shape = rank == 1 ? std::to_string(dims[0])
                                        : std::to_string(dims[0]) + " " + std::to_string(dims[1]);
    EXPECT_EQ(xml_attribute(xml, tag, "Dimensions"), shape) << path;
    EXPECT_EQ(xml_attribute(xml, tag, "Precision"), std::to_string(H5Tget_size(type))) << path;
    EXPECT_EQ(xml_attribute(xml, tag, "NumberType") == "Float", H5Tget_class(type) == H5T_FLOAT)
        << path;
    H5Tclose(type);
    H5Sclose(space);
    H5Dclose(set);
  }
  H5Fclose(file);
  const std::size_t snapshots =
      run.outcome.result.survey.size() + run.outcome.result.snapshots.size();
  // Per snapshot: position, radius, fixed, velocity and angular velocity of the grains; the
  // contacts' pairs, the positions again, force, eta, F / F_h and the seam flag.
  EXPECT_EQ(items, static_cast<int>(11 * snapshots));
  std::vector<double> times;
  for (std::size_t at = xml.find("<Time "); at != std::string::npos;
       at = xml.find("<Time ", at + 1)) {
    times.push_back(std::stod(xml_attribute(xml, at, "Value")));
  }
  ASSERT_EQ(times.size(), 2 * snapshots);
  EXPECT_TRUE(std::is_sorted(times.begin(), times.begin() + static_cast<long>(snapshots)));
  EXPECT_DOUBLE_EQ(times.front(), run.outcome.result.survey.front().theta_degrees);
}

TEST(RunFile, SeriesReadBackExactly) {
  const TinyRun& run = tiny();
  const std::vector<SeriesPoint> series = storage::read_series(run.file).value();
  const std::vector<SeriesPoint>& original = run.outcome.result.series;
  ASSERT_EQ(series.size(), original.size());
  for (std::size_t k = 0; k < series.size(); k += 7) {
    EXPECT_EQ(series[k].step, original[k].step);
    EXPECT_EQ(series[k].theta, original[k].theta);
    EXPECT_EQ(series[k].kinetic_energy, original[k].kinetic_energy);
    EXPECT_EQ(series[k].sweeps, original[k].sweeps);
  }
}

// A run file's large datasets are chunked, shuffled and deflated, and read back to the bits;
// the small ones stay contiguous.
TEST(RunFile, LargeDatasetsAreCompressedAndReadBackExactly) {
  TiltResult result;
  for (int k = 0; k < 12000; ++k) {
    SeriesPoint point{};
    point.step = k;
    point.theta = 1e-3 * k;
    point.kinetic_energy = 1e-9 * (1.0 + std::sin(0.01 * k));
    point.sweeps = 5 + k % 7;
    result.series.push_back(point);
  }
  TemporaryFolder folder;
  const fs::path file = folder.path() / "large.h5";
  storage::RunFileContent content;
  content.params_json = "{}";
  content.program_version = "test";
  content.result = &result;
  ASSERT_TRUE(storage::write_run_file(file, content).ok());

  const hid_t h5 = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(h5, 0);
  const hid_t set = H5Dopen2(h5, "series/theta", H5P_DEFAULT);
  const hid_t creation = H5Dget_create_plist(set);
  EXPECT_EQ(H5Pget_layout(creation), H5D_CHUNKED);
  std::vector<H5Z_filter_t> filters;
  for (int f = 0; f < H5Pget_nfilters(creation); ++f) {
    unsigned flags = 0;
    std::size_t count = 0;
    filters.push_back(H5Pget_filter2(creation, static_cast<unsigned>(f), &flags, &count, nullptr, 0,
                                     nullptr, nullptr));
  }
  EXPECT_EQ(filters, (std::vector<H5Z_filter_t>{H5Z_FILTER_SHUFFLE, H5Z_FILTER_DEFLATE}));
  // Deflated: far smaller than its 96,000 bytes.
  EXPECT_LT(H5Dget_storage_size(set), 48000u);
  H5Pclose(creation);
  H5Dclose(set);
  H5Fclose(h5);

  const std::vector<SeriesPoint> back = storage::read_series(file).value();
  ASSERT_EQ(back.size(), result.series.size());
  for (std::size_t k = 0; k < back.size(); ++k) {
    ASSERT_EQ(back[k].theta, result.series[k].theta);
    ASSERT_EQ(back[k].kinetic_energy, result.series[k].kinetic_energy);
    ASSERT_EQ(back[k].sweeps, result.series[k].sweeps);
  }
}

TEST(BedCache, RunDifferingOnlyInFrictionReusesTheBed) {
  const TinyRun& run = tiny();
  EXPECT_FALSE(run.outcome.bed_from_cache);
  api::RunParams slippery = tiny_run();
  slippery.friction = 0.1;
  TemporaryFolder out;
  jobs::ExperimentSetup paths{run.folder.path() / "beds", out.path() / "slippery.h5"};
  const jobs::ExperimentOutcome outcome = jobs::run_experiment(slippery, paths).value();
  EXPECT_TRUE(outcome.bed_from_cache);
  EXPECT_EQ(outcome.result.bed.height, run.outcome.result.bed.height);
  EXPECT_EQ(outcome.result.bed_seconds, 0.0);
  // A cached bed gives exactly the run a fresh rain gives.
  const jobs::ExperimentOutcome again =
      jobs::run_experiment(tiny_run(), {run.folder.path() / "beds", out.path() / "again.h5"})
          .value();
  EXPECT_TRUE(again.bed_from_cache);
  EXPECT_EQ(again.texture_json, run.outcome.texture_json);
}

TEST(BedCache, AFileForOtherParametersIsRefused) {
  const TinyRun& run = tiny();
  fs::path bed_file;
  for (const auto& entry : fs::directory_iterator(run.folder.path() / "beds")) {
    bed_file = entry.path();
  }
  ASSERT_FALSE(bed_file.empty());
  EXPECT_TRUE(storage::read_bed_file(bed_file, api::bed_cache_key(tiny_run())).ok());
  EXPECT_FALSE(storage::read_bed_file(bed_file, "another-key").ok());
  EXPECT_FALSE(storage::read_bed_file(run.folder.path() / "missing.h5", "k").ok());
}

TEST(RunFile, UnwritableDestinationFailsCleanly) {
  const TinyRun& run = tiny();
  storage::RunFileContent content;
  content.params_json = "{}";
  content.result = &run.outcome.result;
  const Status status = storage::write_run_file("/nonexistent-folder/run.h5", content);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.errors().front().field, "storage");
}

// A kill -9 in the middle of a write leaves <name>.<pid>-<thread>-<n>.partial behind: the
// files of dead writers go at the next start, those of live ones (a CLI sharing the bed
// cache) stay, and so does everything that is not such a temporary file.
TEST(RunFile, AbandonedTemporaryFilesAreRemoved) {
  TemporaryFolder folder;
  const pid_t dead = ::fork();
  ASSERT_GE(dead, 0);
  if (dead == 0) ::_exit(0);
  ASSERT_EQ(::waitpid(dead, nullptr, 0), dead);
  const pid_t live = ::getppid();
  const auto touch = [&](const std::string& name) {
    std::ofstream(folder.path() / name) << "x";
    return folder.path() / name;
  };
  const fs::path of_dead = touch("a.h5." + std::to_string(dead) + "-17-0.partial");
  const fs::path of_predecessor = touch("b.h5." + std::to_string(::getpid()) + "-3-9.partial");
  const fs::path of_live = touch("c.h5." + std::to_string(live) + "-17-0.partial");
  const fs::path run_file = touch("d.h5");
  const fs::path not_ours = touch("e.h5.notapid.partial");

  EXPECT_EQ(storage::remove_abandoned_partials(folder.path()), 2);
  EXPECT_FALSE(fs::exists(of_dead));
  EXPECT_FALSE(fs::exists(of_predecessor));
  EXPECT_TRUE(fs::exists(of_live));
  EXPECT_TRUE(fs::exists(run_file));
  EXPECT_TRUE(fs::exists(not_ours));
  EXPECT_EQ(storage::remove_abandoned_partials(folder.path() / "missing"), 0);
}

}  // namespace
}  // namespace nscd
