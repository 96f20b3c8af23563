// lattice_drop (experiment/preparation.hpp): the first protocol of this project, kept bit for
// bit, and the diameters every protocol draws.
#include <algorithm>

#include "experiment/preparation.hpp"

namespace nscd::detail {

double draw_diameter(Random& random, double size_ratio) {
  const double smallest = 2.0 / (1.0 + size_ratio);  // so that the mean diameter is 1
  return random.uniform(smallest, size_ratio * smallest);
}

double largest_diameter(double size_ratio) {
  const double smallest = 2.0 / (1.0 + size_ratio);
  return size_ratio * smallest;  // in this order: the lattice's spacing keeps its bits
}

Status add_lattice_drop(World& world, const BedSettings& settings, Random& random) {
  const double largest = largest_diameter(settings.size_ratio);
  const double spacing = 1.1 * largest;
  const int per_row = std::max(1, static_cast<int>(settings.width / spacing));
  const double pitch = settings.width / per_row;
  const double first_row = largest + spacing;  // above the base grains, whose tops are < d/2
  // Row by row from the bottom; the diameters and the jitter make the disorder.
  for (int i = 0; i < settings.grains; ++i) {
    const int row = i / per_row;
    const int column = i % per_row;
    const double d = draw_diameter(random, settings.size_ratio);
    const double room = 0.5 * (pitch - d);
    DiskDef def;
    def.radius = 0.5 * d;
    def.position =
        Vec2((column + 0.5) * pitch + random.uniform(-room, room) * 0.9, first_row + row * spacing);
    def.velocity = Vec2(random.uniform(-0.1, 0.1), random.uniform(-0.1, 0.1));
    Result<BodyId> added = world.add_disk(def);
    if (!added.ok()) return added.status();
  }
  return {};
}

}  // namespace nscd::detail
