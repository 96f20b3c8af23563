#include "cli/analyse_command.hpp"

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "nscd/analysis/clusters.hpp"
#include "nscd/analysis/texture.hpp"
#include "nscd/api/cluster_json.hpp"
#include "nscd/api/texture_json.hpp"
#include "nscd/experiment/onset.hpp"
#include "storage/run_file.hpp"

namespace nscd::cli {
namespace {

constexpr const char* kUsage =
    "usage: granular analyse FILE.h5 [--texture OUT.json] [--window DEG] [--theta-c DEG]\n"
    "                        [--clusters OUT.json] [--xi XI]\n"
    "                        [--time-step H] [--onset-energy E] [--onset-flow-energy E]\n"
    "                        [--onset-persistence-time T]\n"
    "\n"
    "Applies the onset criterion (nscd/experiment/onset.hpp, the run parameters' defaults) to\n"
    "the file's /series (kinetic_energy, theta, step) and the texture analysis to its\n"
    "/snapshots in [theta_c - window, theta_c]; writes the texture document to standard output\n"
    "or OUT.json and a summary (theta_c, precursors) to standard error. The time step comes\n"
    "from the file's root attribute time_step unless --time-step is given; --theta-c skips the\n"
    "criterion. --clusters writes the critical contacts' clusters of every snapshot (/survey and\n"
    "/snapshots) and the precursor bursts of /series there, the document of\n"
    "GET /runs/{id}/clusters, with critical contacts at eta >= 1 - XI (default 0).\n";

int fail(const std::string& message) {
  std::fprintf(stderr, "granular analyse: %s\n", message.c_str());
  return 2;
}

std::optional<double> number(const char* text) {
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0') return std::nullopt;
  return value;
}

}  // namespace

int analyse_command(int argc, char** argv) {
  std::string file;
  std::optional<std::string> texture_out;
  std::optional<std::string> clusters_out;
  ClusterSettings clusters;
  std::optional<double> theta_c;
  std::optional<double> time_step;
  double window = 3.0;
  OnsetSettings onset;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    const bool valued = arg.rfind("--", 0) == 0;
    if (valued && i + 1 >= argc) return fail(std::string(arg) + " needs a value");
    if (arg == "--texture") {
      texture_out = argv[++i];
      continue;
    }
    if (arg == "--clusters") {
      clusters_out = argv[++i];
      continue;
    }
    if (!valued) {
      if (!file.empty()) return fail("one file only");
      file = std::string(arg);
      continue;
    }
    const std::optional<double> value = number(argv[++i]);
    if (!value) return fail(std::string(arg) + " needs a number");
    if (arg == "--window") {
      window = *value;
    } else if (arg == "--theta-c") {
      theta_c = *value;
    } else if (arg == "--time-step") {
      time_step = *value;
    } else if (arg == "--onset-energy") {
      onset.energy = *value;
    } else if (arg == "--onset-flow-energy") {
      onset.flow_energy = *value;
    } else if (arg == "--onset-persistence-time") {
      onset.persistence_time = *value;
    } else if (arg == "--xi") {
      clusters.xi = *value;
    } else {
      return fail("unknown option " + std::string(arg) + "\n" + kUsage);
    }
  }
  if (file.empty()) return fail(std::string("no file\n") + kUsage);

  // The series feeds the onset criterion and the precursor bursts: read once for both.
  std::vector<SeriesPoint> series;
  if (!theta_c || clusters_out) {
    Result<std::vector<SeriesPoint>> read = storage::read_series(file);
    if (!read.ok()) return fail(read.status().to_string());
    series = std::move(read).value();
  }
  if (!theta_c) {
    if (!time_step) {
      Result<double> stored = storage::read_root_attribute(file, "time_step");
      if (!stored.ok()) return fail(stored.status().to_string() + " (give --time-step)");
      time_step = stored.value();
    }
    OnsetDetector detector(onset, *time_step);
    for (const SeriesPoint& point : series) {
      detector.observe(point.theta, point.step, point.kinetic_energy);
    }
    if (!detector.confirmed()) return fail("no avalanche in the series by this criterion");
    theta_c = detector.theta_c();
    std::fprintf(stderr,
                 "granular analyse: theta_c %.3f (onset %.3g / %.3g m g D held %.3g), "
                 "%zu precursors\n",
                 *theta_c, onset.energy, onset.flow_energy, onset.persistence_time,
                 detector.precursors().size());
    for (const Precursor& p : detector.precursors()) {
      std::fprintf(stderr, "  precursor %.3f -> %.3f, peak %.3g at %.3f\n", p.theta_start,
                   p.theta_end, p.peak_energy, p.theta_peak);
    }
  }

  Result<std::vector<Snapshot>> snapshots = storage::read_snapshots(file);
  if (!snapshots.ok()) return fail(snapshots.status().to_string());
  if (clusters_out) {
    Result<std::vector<Snapshot>> survey =
        storage::read_snapshots(file, storage::SnapshotGroup::survey);
    if (!survey.ok()) return fail(survey.status().to_string());
    std::vector<const Snapshot*> all;
    for (const Snapshot& snapshot : survey.value()) all.push_back(&snapshot);
    for (const Snapshot& snapshot : snapshots.value()) all.push_back(&snapshot);
    Result<ClusterReport> report = analyse_run_clusters(all, series, theta_c, clusters);
    if (!report.ok()) return fail(report.status().to_string());
    std::ofstream out(*clusters_out, std::ios::binary);
    out << api::clusters_to_json(report.value(), *theta_c - window, *theta_c).dump() << '\n';
    if (!out) return fail("could not write " + *clusters_out);
    std::fprintf(stderr, "granular analyse: clusters of %zu snapshots (%zu of the survey)\n",
                 all.size(), survey.value().size());
  }
  std::vector<Snapshot> inside;
  for (Snapshot& snapshot : snapshots.value()) {
    if (snapshot.theta_degrees >= *theta_c - window - 1e-9 &&
        snapshot.theta_degrees <= *theta_c + 1e-9) {
      inside.push_back(std::move(snapshot));
    }
  }
  Result<TextureReport> texture = analyse_texture(inside, theta_c, *theta_c - window, *theta_c);
  if (!texture.ok()) return fail(texture.status().to_string());
  const std::string document = api::texture_to_json(texture.value()).dump();
  if (texture_out) {
    std::ofstream out(*texture_out, std::ios::binary);
    out << document << '\n';
    if (!out) return fail("could not write " + *texture_out);
  } else {
    std::fputs(document.c_str(), stdout);
    std::fputc('\n', stdout);
  }
  std::fprintf(stderr, "granular analyse: %zu snapshots in [%.3f, %.3f], %lld contacts\n",
               inside.size(), *theta_c - window, *theta_c,
               static_cast<long long>(texture.value().contacts));
  return 0;
}

}  // namespace nscd::cli
