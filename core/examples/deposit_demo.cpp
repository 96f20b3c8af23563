// granular-demo: rains a small deposit on the rough base and prints per-step figures. It is
// the engine's smoke run from a terminal: `granular-demo --grains 300 --width 20`.
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string_view>

#include "nscd/experiment/bed.hpp"
#include "nscd/world.hpp"

namespace {

bool parse_flag(std::string_view text, double& value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size();
}

int usage(std::FILE* stream) {
  std::fprintf(stream,
               "usage: granular-demo [--grains N] [--width W] [--friction MU] [--seed S] "
               "[--every K]\n"
               "Rains N grains (default 300) on a rough base, periodic width W (default 20 D),\n"
               "settles them and prints a line every K steps (default 50).\n");
  return stream == stdout ? 0 : 2;
}

}  // namespace

int main(int argc, char** argv) {
  double grains = 300;
  double width = 20;
  double friction = 0.5;
  double seed = 1;
  double every = 50;
  for (int i = 1; i < argc; ++i) {
    const std::string_view flag = argv[i];
    if (flag == "--help" || flag == "-h") return usage(stdout);
    double* target = flag == "--grains"     ? &grains
                     : flag == "--width"    ? &width
                     : flag == "--friction" ? &friction
                     : flag == "--seed"     ? &seed
                     : flag == "--every"    ? &every
                                            : nullptr;
    if (target == nullptr || i + 1 >= argc || !parse_flag(argv[++i], *target)) {
      std::fprintf(stderr, "granular-demo: bad argument '%s'\n", argv[i]);
      return usage(stderr);
    }
  }
  if (!(every >= 1)) return usage(stderr);

  nscd::WorldSettings world_settings;
  world_settings.periodic_width = width;
  world_settings.friction = friction;
  nscd::Result<nscd::World> world = nscd::World::create(world_settings);
  if (!world.ok()) {
    std::fprintf(stderr, "granular-demo: %s\n", world.status().to_string().c_str());
    return 2;
  }

  nscd::BedSettings bed;
  bed.grains = static_cast<int>(grains);
  bed.width = width;
  bed.seed = static_cast<std::uint64_t>(seed);
  nscd::SettleProgress progress;
  progress.every = static_cast<int>(every);
  progress.callback = [](const nscd::StepReport& step, double energy) {
    std::printf(
        "step %7lld  energy/grain %.3e  candidates %6d  active %6d  sweeps %5d  "
        "residual %.2e  detect %6.3f ms  solve %7.3f ms\n",
        static_cast<long long>(step.step), energy, step.candidates, step.active_contacts,
        step.sweeps, step.residual, static_cast<double>(step.detection_time.count()) * 1e-6,
        static_cast<double>(step.solve_time.count()) * 1e-6);
  };
  std::printf("raining %d grains on a rough base, width %.1f D, mu %.2f, h %.3f\n", bed.grains,
              width, friction, world_settings.time_step);
  nscd::Result<nscd::BedReport> report = nscd::prepare_bed(world.value(), bed, progress);
  if (!report.ok()) {
    std::fprintf(stderr, "granular-demo: %s\n", report.status().to_string().c_str());
    return 2;
  }
  const nscd::BedReport& r = report.value();
  std::printf(
      "%s after %lld steps: %d free + %d base grains, height %.2f D, solid fraction "
      "%.3f, energy/grain %.2e\n",
      r.settled ? "settled" : "NOT settled", static_cast<long long>(r.settle_steps), r.free_grains,
      r.base_grains, r.height, r.solid_fraction, r.final_energy);
  return r.settled ? 0 : 1;
}
