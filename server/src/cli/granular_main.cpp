// granular: one tilt experiment without the server (SPEC section 6).
//   granular run [params.json] --out run.h5 [--texture texture.json] [--bed FILE]
//                [--bed-cache DIR] [--result result.json] [--progress progress.json]
//                [--resume [--checkpoint-every S]]
//   granular bed [params.json] --out bed.json|bed.h5 [--bed-cache DIR]
//   granular analyse FILE.h5 [--texture texture.json] (cli/analyse_command.hpp)
// Same parameters, defaults and validation as POST /runs. Progress goes to stderr, one line
// every couple of seconds (readable in a terminal and in a log); the texture document goes to
// stdout unless --texture names a file. Beds are exchanged as the bed document of
// api/include/nscd/api/bed_document.hpp, in JSON or in its HDF5 variant (root attribute
// `width`, root datasets grain_position N x 2, grain_radius N, grain_fixed N uint8).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>

#include "cli/analyse_command.hpp"
#include "jobs/experiment.hpp"
#include "nscd/api/bed_document.hpp"
#include "nscd/api/run_params.hpp"
#include "storage/bed_document_hdf5.hpp"
#include "storage/checkpoint_file.hpp"
#include "storage/partial_files.hpp"
#include "storage/uploaded_beds.hpp"

namespace {

constexpr const char* kUsage =
    "usage: granular run [params.json] --out run.h5 [--texture texture.json] [--bed FILE]\n"
    "                    [--bed-cache DIR] [--no-bed-cache] [--result FILE] [--progress FILE]\n"
    "                    [--resume [--checkpoint-every S]]\n"
    "       granular bed [params.json] --out bed.json|bed.h5 [--bed-cache DIR] [--no-bed-cache]\n"
    "       granular analyse FILE.h5 [--texture OUT.json] [options: granular analyse --help]\n"
    "       granular --help\n"
    "\n"
    "run: one tilt experiment of Staron & Radjai (2005): prepares a bed (or takes --bed), tilts "
    "it\n"
    "by rotating gravity until it avalanches, analyses the contacts of the window below\n"
    "theta_c, and writes the run's HDF5 file.\n"
    "bed: prepares the bed of the parameters (as run would) and writes it as a bed\n"
    "document, for --bed, POST /beds or another code; its summary (id, grains, height, solid\n"
    "fraction, and its fabric at rest at the parameters' friction) goes to standard output.\n"
    "analyse: the onset criterion and the texture analysis applied to any HDF5 file in the\n"
    "layout of SPEC section 5 (a run file, or another code's tilt written in that layout).\n"
    "params.json holds any of the parameters of POST /runs (every one optional, the paper's\n"
    "values by default); '-' reads it from standard input.\n"
    "\n"
    "  --out FILE        run: the run's HDF5 file; bed: the bed document, JSON, or HDF5 if FILE\n"
    "                    ends in .h5 (required)\n"
    "  --texture FILE    run: write the texture JSON there instead of standard output\n"
    "  --bed FILE        run: tilt this bed document (.json, or .h5) instead of preparing one; its "
    "id\n"
    "                    becomes the parameter bed (grains and width are the bed's). A params\n"
    "                    bed without --bed is looked for in DIR/uploaded (the server's uploads)\n"
    "  --bed-cache DIR   cache of prepared beds (default: data/beds, shared with the server)\n"
    "  --no-bed-cache    always prepare a new bed\n"
    "  --threads N       threads that step the run together, 1 to 64 (default: the machine's\n"
    "                    cores); the result is the same bits on any number\n"
    "  --result FILE     run: write the run's result (the `result` of GET /runs/{id}) there\n"
    "  --progress FILE   run: keep {phase, fraction, step, theta} there, rewritten every second\n"
    "                    or so (the server's Slurm executor follows its jobs through it)\n"
    "  --resume          run: keep a checkpoint beside --out (run.h5: run.checkpoint.h5) and\n"
    "                    go on from it if it is there, with the bits of an uninterrupted run;\n"
    "                    SIGTERM or SIGINT then writes one and exits with status 3 (a Slurm\n"
    "                    requeue resumes there). The checkpoint goes once the run file is written\n"
    "  --checkpoint-every S  run --resume: seconds of wall time between checkpoints (default 60)\n";

int default_threads() {
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
}

struct Options {
  std::optional<std::string> params_file;
  std::string out;
  std::optional<std::string> texture;
  std::optional<std::string> bed;
  std::string bed_cache = "data/beds";
  bool use_cache = true;
  int threads = default_threads();
  std::optional<std::string> result;
  std::optional<std::string> progress;
  bool resume = false;
  double checkpoint_every = 60.0;
};

// What a flag's value sets; the message says what was wrong with it (nullopt: taken).
using ApplyFlag = std::optional<std::string> (*)(Options&, const std::string& value);

// One flag of `granular run` and `granular bed`, as the server's flags are a table
// (app/application.cpp): its name, the commands that take it, what its value is (nullptr for a
// flag without one) and what it sets.
struct CliFlag {
  std::string_view name;
  bool for_run;
  bool for_bed;
  const char* value;  ///< "a file", ...: the message of a missing value
  ApplyFlag apply;
};

std::optional<std::string> set_threads(Options& options, const std::string& text) {
  char* end = nullptr;
  const long threads = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || threads < 1 || threads > 64) {
    return "--threads needs an integer from 1 to 64";
  }
  options.threads = static_cast<int>(threads);
  return std::nullopt;
}

std::optional<std::string> set_checkpoint_every(Options& options, const std::string& text) {
  char* end = nullptr;
  options.checkpoint_every = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !(options.checkpoint_every >= 0.1) ||
      !(options.checkpoint_every <= 86400.0)) {
    return "--checkpoint-every must be a number of seconds in [0.1, 86400]";
  }
  return std::nullopt;
}

constexpr CliFlag kCliFlags[] = {
    {"--out", true, true, "a file",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.out = v;
       return std::nullopt;
     }},
    {"--texture", true, false, "a file",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.texture = v;
       return std::nullopt;
     }},
    {"--bed", true, false, "a file",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.bed = v;
       return std::nullopt;
     }},
    {"--result", true, false, "a file",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.result = v;
       return std::nullopt;
     }},
    {"--progress", true, false, "a file",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.progress = v;
       return std::nullopt;
     }},
    {"--resume", true, false, nullptr,
     [](Options& o, const std::string&) -> std::optional<std::string> {
       o.resume = true;
       return std::nullopt;
     }},
    {"--checkpoint-every", true, false, "a number of seconds", set_checkpoint_every},
    {"--bed-cache", true, true, "a folder",
     [](Options& o, const std::string& v) -> std::optional<std::string> {
       o.bed_cache = v;
       return std::nullopt;
     }},
    {"--no-bed-cache", true, true, nullptr,
     [](Options& o, const std::string&) -> std::optional<std::string> {
       o.use_cache = false;
       return std::nullopt;
     }},
    {"--threads", true, true, "an integer from 1 to 64", set_threads},
};

// Raised by SIGTERM and SIGINT under --resume: the run writes a checkpoint and stops.
volatile std::sig_atomic_t stop_signal = 0;

void request_stop(int signal) {
  stop_signal = signal;
}

int fail(const std::string& message, int code) {
  std::fprintf(stderr, "granular: %s\n", message.c_str());
  return code;
}

std::optional<std::string> read_text(const std::string& path) {
  std::ostringstream text;
  if (path == "-") {
    text << std::cin.rdbuf();
    return text.str();
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) return std::nullopt;
  text << file.rdbuf();
  return text.str();
}

bool is_hdf5_name(const std::string& path) {
  const std::string extension = std::filesystem::path(path).extension().string();
  return extension == ".h5" || extension == ".hdf5";
}

// A bed document from a file (.h5/.hdf5: the HDF5 variant, else JSON), imported.
nscd::Result<nscd::api::ImportedBed> read_bed_document(const std::string& path) {
  nlohmann::json document;
  if (is_hdf5_name(path)) {
    nscd::Result<nlohmann::json> read = nscd::storage::read_bed_hdf5(path);
    if (!read.ok()) return read.status();
    document = std::move(read).value();
  } else {
    const std::optional<std::string> text = read_text(path);
    if (!text) return nscd::Status::failure("", "cannot read " + path);
    nscd::Result<nlohmann::json> parsed = nscd::api::parse_json_text(*text);
    if (!parsed.ok()) return nscd::Status::failure("", parsed.status().errors().front().message);
    document = std::move(parsed).value();
  }
  return nscd::api::parse_bed_document(document);
}

// "granular: <what> <field>: <message>", one line per error.
void print_errors(const std::string& what, const nscd::Status& status) {
  for (const nscd::FieldError& error : status.errors()) {
    const std::string where = error.field.empty() ? what : what + " " + error.field;
    std::fprintf(stderr, "granular: %s: %s\n", where.c_str(), error.message.c_str());
  }
}

std::string format_seconds(double seconds) {
  char text[32];
  if (seconds < 120) {
    std::snprintf(text, sizeof text, "%.0fs", seconds);
  } else {
    std::snprintf(text, sizeof text, "%.0fm%02.0fs", std::floor(seconds / 60),
                  std::fmod(seconds, 60.0));
  }
  return text;
}

// Prints a progress line at most every two seconds, and at every change of phase.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(const nscd::TiltSettings& settings) : settings_(settings) {}

  void operator()(const nscd::TiltProgress& p) {
    const auto now = Clock::now();
    if (p.phase != phase_) {
      phase_ = p.phase;
      phase_start_ = now;
    } else if (now - last_ < std::chrono::seconds(2)) {
      return;
    }
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double in_phase = std::chrono::duration<double>(now - phase_start_).count();
    std::string left = "?";
    const double done = p.theta - settings_.theta_start;
    if (p.phase == nscd::TiltPhase::tilt && done > 0.0) {
      // The avalanche comes before theta_max: this bounds what is left.
      left = "<=" + format_seconds(in_phase * (settings_.theta_max - p.theta) / done);
    }
    std::fprintf(stderr,
                 "[%s] theta %.3f deg  step %lld  sweeps %d  energy/grain %.2e  elapsed %s  "
                 "left %s\n",
                 std::string(nscd::to_string(p.phase)).c_str(), p.theta,
                 static_cast<long long>(p.step), p.sweeps, p.mean_energy,
                 format_seconds(elapsed).c_str(), left.c_str());
  }

 private:
  using Clock = std::chrono::steady_clock;
  nscd::TiltSettings settings_;
  Clock::time_point start_ = Clock::now();
  Clock::time_point last_ = start_;
  Clock::time_point phase_start_ = start_;
  std::optional<nscd::TiltPhase> phase_;
};

// granular bed: the bed `params` prepares, written as a bed document; its summary (with its
// fabric at rest at the parameters' friction) to stdout.
int write_bed(const nscd::api::RunParams& params, const Options& options) {
  if (!params.bed.empty()) {
    return fail("parameter bed: granular bed rains the bed of the parameters; leave bed empty", 2);
  }
  ProgressPrinter printer(nscd::api::to_tilt_settings(params));
  nscd::TiltObserver observer;
  observer.progress_every = 50;
  observer.on_progress = [&printer](const nscd::TiltProgress& p) { printer(p); };
  nscd::Result<nscd::jobs::RainedBed> rained = nscd::jobs::rained_bed(
      params, options.use_cache ? options.bed_cache : std::string(), options.threads, observer);
  if (!rained.ok()) return fail(rained.status().to_string(), 1);

  // Through the importer, as a reader of the file will: the document is checked, and its id
  // and summary are those POST /beds gives.
  const nlohmann::json document = nscd::api::bed_to_json(rained.value().bed, params.width);
  nscd::Result<nscd::api::ImportedBed> imported = nscd::api::parse_bed_document(document);
  if (!imported.ok()) {
    print_errors("the rained bed", imported.status());
    return 1;
  }
  if (is_hdf5_name(options.out)) {
    if (!nscd::storage::write_bed_hdf5(options.out, imported.value().bed, params.width)) {
      return fail("cannot write " + options.out, 1);
    }
  } else {
    std::ofstream file(options.out, std::ios::binary | std::ios::trunc);
    file << document.dump() << '\n';
    if (!file) return fail("cannot write " + options.out, 1);
  }
  std::fprintf(stderr, "granular: bed %s (%s, %d free and %d base grains) written to %s\n",
               imported.value().id.c_str(), rained.value().from_cache ? "from cache" : "prepared",
               imported.value().bed.report.free_grains, imported.value().bed.report.base_grains,
               options.out.c_str());
  nscd::Result<nscd::BedFabric> fabric =
      nscd::storage::bed_fabric_at_rest(imported.value(), params);
  std::printf("%s\n",
              nscd::api::bed_summary_json(imported.value(), fabric.ok() ? &fabric.value() : nullptr)
                  .dump()
                  .c_str());
  return 0;
}

// The flags of `granular run` or `granular bed` (argv[2] on) into `options`, by kCliFlags; an
// exit code when the command ends here (--help, a bad flag), nullopt to go on.
std::optional<int> parse_options(int argc, char** argv, bool bed_command, Options& options) {
  for (int i = 2; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    const CliFlag* flag = nullptr;
    for (const CliFlag& candidate : kCliFlags) {
      if (candidate.name == arg && (bed_command ? candidate.for_bed : candidate.for_run)) {
        flag = &candidate;
      }
    }
    if (flag != nullptr) {
      std::string value;
      if (flag->value != nullptr) {
        if (i + 1 >= argc) return fail(std::string(arg) + " needs " + flag->value, 2);
        value = argv[++i];
      }
      if (const std::optional<std::string> refused = flag->apply(options, value)) {
        return fail(*refused, 2);
      }
    } else if ((arg.empty() || arg[0] != '-' || arg == "-") && !options.params_file) {
      options.params_file = std::string(arg);
    } else {
      return fail("unknown argument '" + std::string(arg) + "'\n" + kUsage, 2);
    }
  }
  return std::nullopt;
}

int run_command(int argc, char** argv) {
  if (argc < 2) return fail(std::string("missing command\n") + kUsage, 2);
  const std::string_view command = argv[1];
  if (command == "--help" || command == "-h" || command == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (command == "analyse") return nscd::cli::analyse_command(argc - 1, argv + 1);
  if (command != "run" && command != "bed") {
    return fail("unknown command '" + std::string(command) + "'\n" + kUsage, 2);
  }
  const bool bed_command = command == "bed";

  Options options;
  if (const std::optional<int> code = parse_options(argc, argv, bed_command, options)) {
    return *code;
  }
  if (options.out.empty()) return fail(std::string("--out is required\n") + kUsage, 2);
  // Refuse an unwritable destination now, not after minutes of simulation.
  {
    const std::filesystem::path out = std::filesystem::absolute(options.out);
    if (::access(out.parent_path().c_str(), W_OK) != 0) {
      return fail("cannot write into " + out.parent_path().string(), 2);
    }
  }

  nlohmann::json body = nlohmann::json::object();
  if (options.params_file) {
    const std::optional<std::string> text = read_text(*options.params_file);
    if (!text) return fail("cannot read " + *options.params_file, 2);
    nscd::Result<nlohmann::json> parsed = nscd::api::parse_json_text(*text);
    if (!parsed.ok()) {
      return fail(*options.params_file + " " + parsed.status().errors().front().message, 2);
    }
    body = std::move(parsed).value();
  }
  nscd::Result<nscd::api::RunParams> params = nscd::api::parse_run_params(body);
  if (!params.ok()) {
    for (const nscd::FieldError& error : params.status().errors()) {
      std::fprintf(stderr, "granular: parameter %s: %s\n", error.field.c_str(),
                   error.message.c_str());
    }
    return 2;
  }
  if (bed_command) return write_bed(params.value(), options);

  // The bed: a document given with --bed (its id recorded as the parameter bed), a bed the
  // server received (params bed, looked for among its uploads), or the rain.
  nscd::jobs::ExperimentSetup setup;
  setup.threads = options.threads;
  if (options.use_cache) setup.bed_cache = options.bed_cache;
  setup.uploaded_beds = nscd::storage::uploaded_beds_dir(options.bed_cache);
  setup.run_file = options.out;
  std::optional<nscd::api::ImportedBed> bed;
  if (options.bed) {
    nscd::Result<nscd::api::ImportedBed> imported = read_bed_document(*options.bed);
    if (!imported.ok()) {
      print_errors("bed " + *options.bed, imported.status());
      return 2;
    }
    bed = std::move(imported).value();
    params.value().bed = bed->id;
  } else if (!params.value().bed.empty()) {
    nscd::Result<nscd::api::ImportedBed> uploaded =
        nscd::storage::load_uploaded_bed(setup.uploaded_beds, params.value().bed);
    if (!uploaded.ok()) {
      print_errors("parameter", uploaded.status());
      return 2;
    }
    bed = std::move(uploaded).value();
  }

  ProgressPrinter printer(bed ? nscd::jobs::tilt_settings_for(params.value(), *bed)
                              : nscd::api::to_tilt_settings(params.value()));
  nscd::TiltObserver observer;
  observer.progress_every = 50;
  auto last_progress = std::chrono::steady_clock::time_point{};
  std::optional<std::int64_t> resumed_from_step;  // told to the Slurm executor by --progress
  observer.on_progress = [&](const nscd::TiltProgress& p) {
    printer(p);
    const auto now = std::chrono::steady_clock::now();
    if (!options.progress || now - last_progress < std::chrono::seconds(1)) return;
    last_progress = now;
    nlohmann::json progress = {{"phase", std::string(nscd::to_string(p.phase))},
                               {"fraction", p.fraction},
                               {"step", p.step},
                               {"theta", p.theta}};
    if (resumed_from_step) progress["resumed_from_step"] = *resumed_from_step;
    // A reader sees the last whole document; a failed write only delays the next one.
    (void)nscd::storage::write_text_atomically(*options.progress, progress.dump() + "\n");
  };

  if (options.resume) {
    setup.checkpoint_file = nscd::storage::checkpoint_path(options.out);
    setup.checkpoint_interval = std::chrono::milliseconds(
        static_cast<std::int64_t>(std::llround(options.checkpoint_every * 1000.0)));
    setup.checkpoint_now = [] { return stop_signal != 0; };
    observer.should_stop = [] { return stop_signal != 0; };
    setup.on_resume = [&setup, &resumed_from_step](std::int64_t step) {
      resumed_from_step = step;
      std::fprintf(stderr, "granular: resumed from %s after tilt step %lld\n",
                   setup.checkpoint_file.c_str(), static_cast<long long>(step));
    };
    setup.on_checkpoint_refused = [&setup](const std::string& why) {
      std::fprintf(stderr, "granular: checkpoint %s refused (%s); starting from the bed\n",
                   setup.checkpoint_file.c_str(), why.c_str());
    };
    std::signal(SIGTERM, request_stop);
    std::signal(SIGINT, request_stop);
  }

  const auto run_start = std::chrono::steady_clock::now();
  nscd::Result<nscd::jobs::ExperimentOutcome> outcome =
      bed ? nscd::jobs::run_experiment(params.value(), *bed, setup, observer)
          : nscd::jobs::run_experiment(params.value(), setup, observer);
  if (stop_signal != 0) {
    std::fprintf(
        stderr, "granular: stopped by signal %d; %s\n", static_cast<int>(stop_signal),
        std::filesystem::exists(setup.checkpoint_file)
            ? ("run again with --resume to go on from " + setup.checkpoint_file.string()).c_str()
            : "no checkpoint was written yet (it is written during the tilt)");
    return 3;
  }
  if (!outcome.ok()) return fail(outcome.status().to_string(), 1);
  if (options.resume) (void)nscd::storage::remove_checkpoint(setup.checkpoint_file);

  const nscd::jobs::ExperimentOutcome& o = outcome.value();
  const nscd::TiltResult& r = o.result;
  const std::string origin = bed                ? "imported " + bed->id
                             : o.bed_from_cache ? "from cache"
                                                : "prepared";
  std::fprintf(stderr,
               "granular: %s; theta_c %s; bed %s (%d grains, height %.2f D, solid fraction "
               "%.3f); %zu snapshots in [%.3f, %.3f]\n",
               r.avalanched ? "avalanche" : "no avalanche before theta_max",
               r.theta_c ? std::to_string(*r.theta_c).c_str() : "none", origin.c_str(),
               r.bed.free_grains, r.bed.height, r.bed.solid_fraction, r.snapshots.size(),
               r.window_low, r.window_high);
  std::fprintf(stderr,
               "granular: wall time bed %.1fs, relax %.1fs (%lld steps), tilt %.1fs (%lld "
               "steps; %.1fs of them from theta_c on, %d episodes rerun), analysis %.2fs, write "
               "%.2fs\n",
               r.bed_seconds, r.relax_seconds, static_cast<long long>(r.relax_steps),
               r.tilt_seconds, static_cast<long long>(r.tilt_steps), r.avalanche_seconds,
               r.episodes_rerun, o.analysis_seconds, o.write_seconds);

  if (options.result) {
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
    const nscd::Status written = nscd::storage::write_text_atomically(
        *options.result, nscd::jobs::run_result_json(o, wall).dump() + "\n");
    if (!written.ok()) return fail(written.to_string(), 1);
  }
  if (options.texture) {
    std::ofstream file(*options.texture, std::ios::binary | std::ios::trunc);
    file << o.texture_json << '\n';
    if (!file) return fail("cannot write " + *options.texture, 1);
  } else {
    std::fwrite(o.texture_json.data(), 1, o.texture_json.size(), stdout);
    std::fputc('\n', stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // What the commands do not handle themselves (std::bad_alloc, a library's exception) ends
  // the program with a message and status 1, not std::terminate's abort.
  try {
    return run_command(argc, argv);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "granular: unexpected error: %s\n", error.what());
    return 1;
  }
}
