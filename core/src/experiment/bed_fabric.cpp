#include "nscd/experiment/bed_fabric.hpp"

#include "nscd/world.hpp"

namespace nscd {

Result<BedFabric> measure_bed_fabric(const BedState& bed, double width,
                                     const WorldSettings& world_settings) {
  WorldSettings settings = world_settings;
  settings.periodic_width = width;
  settings.gravity = Vec2(0.0, -1.0);
  BedState at_rest = bed;  // as a bed document holds it
  for (DiskDef& disk : at_rest.disks) {
    disk.velocity = Vec2::Zero();
    disk.angular_velocity = 0.0;
  }
  Result<World> created = world_from_bed(settings, at_rest);
  if (!created.ok()) return created.status();
  World& world = created.value();
  const StepReport step = world.step();

  BedFabric fabric;
  fabric.friction = settings.friction;
  fabric.sweeps = step.sweeps;
  fabric.converged = step.converged;
  fabric.contacts = bed_contacts(world.snapshot(0.0));
  const double height = bed.report.height;
  for (int k = 0; (k + 1) * fabric.layer_thickness <= height + 1e-12; ++k) {
    fabric.solid_fraction_profile.push_back(
        solid_fraction(world, k * fabric.layer_thickness, (k + 1) * fabric.layer_thickness));
  }
  return fabric;
}

}  // namespace nscd
