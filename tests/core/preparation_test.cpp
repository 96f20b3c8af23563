// The three preparations of a bed (experiment/bed.hpp) and the bed's own fabric
// (analysis/bed_fabric.hpp, experiment/bed_fabric.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "nscd/analysis/bed_fabric.hpp"
#include "nscd/experiment/bed.hpp"
#include "nscd/experiment/bed_fabric.hpp"
#include "nscd/experiment/tilt.hpp"
#include "nscd/world.hpp"

namespace nscd {
namespace {

// --- the bed's fabric on a hand-built contact set -------------------------------------------

ContactRecord contact(int a, int b, double angle_degrees, double normal_force) {
  const double angle = angle_degrees * kPi / 180.0;
  return {a, b, Vec2::Zero(), Vec2(std::cos(angle), std::sin(angle)), normal_force, 0.0};
}

// Five grains on a base of two, in one layer: grain 0 and 1 free and loaded, grain 2 free with
// one contact (a rattler), the rest free with none; seven contacts whose normals and forces
// give the tensors by hand.
TEST(BedFabric, HandBuiltContactSet) {
  Snapshot snapshot;
  snapshot.width = 0.0;  // not periodic: one surface column over the grains' extent
  snapshot.friction = 0.5;
  // Base grains 5 and 6; free grains 0 to 4. Every centre in the top layer of depth (the
  // surface is the highest top, 1.5), so that F_h is the mean of all the forces.
  snapshot.grains = {{Vec2(0.0, 1.0), 0.5, false}, {Vec2(1.0, 1.0), 0.5, false},
                     {Vec2(2.0, 1.0), 0.5, false}, {Vec2(3.0, 1.0), 0.5, false},
                     {Vec2(4.0, 1.0), 0.5, false}, {Vec2(0.0, 0.6), 0.5, true},
                     {Vec2(1.0, 0.6), 0.5, true}};
  // Normals at 90 (x3), 0 (x2), 45 and -45 degrees; forces 3, 3, 3, 1, 1, 1, 2 (mean 2).
  snapshot.contacts = {contact(5, 0, 90.0, 3.0), contact(6, 1, 90.0, 3.0), contact(0, 1, 90.0, 3.0),
                       contact(0, 1, 0.0, 1.0),  contact(1, 2, 0.0, 1.0),  contact(0, 1, 45.0, 1.0),
                       contact(0, 1, -45.0, 2.0)};
  const BedContacts report = bed_contacts(snapshot);
  EXPECT_EQ(report.free_grains, 5);
  EXPECT_EQ(report.contacts, 7);
  // Ends on free grains: 0 has 5, 1 has 6, 2 has 1: 12 over 5 free grains.
  EXPECT_DOUBLE_EQ(report.coordination, 12.0 / 5.0);
  // Grains 2 (one contact), 3 and 4 (none) are rattlers.
  EXPECT_DOUBLE_EQ(report.rattler_fraction, 3.0 / 5.0);
  // All: n n^T summed: 3 x diag(0, 1) + 2 x diag(1, 0) + [[0.5, 0.5], [0.5, 0.5]] +
  // [[0.5, -0.5], [-0.5, 0.5]] = diag(3, 4), over 7: lambda1 = 4/7 along y, lambda2 = 3/7.
  ASSERT_TRUE(report.all.fabric.has_value());
  EXPECT_NEAR(report.all.fabric->lambda1, 4.0 / 7.0, 1e-12);
  EXPECT_NEAR(report.all.fabric->lambda2, 3.0 / 7.0, 1e-12);
  EXPECT_NEAR(report.all.fabric->anisotropy, 2.0 / 7.0, 1e-12);
  EXPECT_NEAR(report.all.fabric->direction_degrees, 90.0, 1e-9);
  // Strong (F / F_h > 1 with F_h = 2): the three vertical ones: lambda1 = 1, anisotropy 2.
  EXPECT_EQ(report.strong.contacts, 3);
  ASSERT_TRUE(report.strong.fabric.has_value());
  EXPECT_NEAR(report.strong.fabric->anisotropy, 2.0, 1e-12);
  EXPECT_NEAR(report.strong.fabric->direction_degrees, 90.0, 1e-9);
}

TEST(BedFabric, NoContactsHaveNoFabric) {
  Snapshot snapshot;
  snapshot.grains = {{Vec2(0.0, 1.0), 0.5, false}};
  const BedContacts report = bed_contacts(snapshot);
  EXPECT_EQ(report.contacts, 0);
  EXPECT_FALSE(report.all.fabric.has_value());
  EXPECT_FALSE(report.strong.fabric.has_value());
  EXPECT_DOUBLE_EQ(report.rattler_fraction, 1.0);
}

// --- the protocols -----------------------------------------------------------------------------

BedSettings small_bed(Preparation preparation, std::uint64_t seed = 2) {
  BedSettings bed;
  bed.grains = 300;
  bed.width = 20.0;
  bed.seed = seed;
  bed.preparation = preparation;
  return bed;
}

struct PreparedBed {
  BedReport report;
  BedFabric fabric;
};

// Prepared at the rain's friction 0.1 (as the runs are), its fabric at mu = 0.5.
PreparedBed prepare(const BedSettings& bed, double friction = 0.1) {
  WorldSettings world;
  world.periodic_width = bed.width;
  world.friction = friction;
  TiltSettings tilt;
  tilt.bed = bed;
  tilt.world = world;
  tilt.preparation_friction = friction;
  const BedState state = prepare_tilt_bed(tilt).value();
  WorldSettings measured = world;
  measured.friction = 0.5;
  return {state.report, measure_bed_fabric(state, bed.width, measured).value()};
}

TEST(Preparation, DepositPlacesEachGrainOnTwoWithoutOverlap) {
  // Placed and stepped once (which moves a grain by about g h^2, 1e-5 D): every free grain
  // touches at least two grains and overlaps none.
  const BedSettings bed = small_bed(Preparation::deposit);
  WorldSettings settings;
  settings.periodic_width = bed.width;
  World world = World::create(settings).value();
  BedSettings placed_only = bed;
  placed_only.max_settle_time = 1e-9;  // one step
  ASSERT_TRUE(validate(placed_only).ok());
  const BedReport report = prepare_bed(world, placed_only).value();
  EXPECT_EQ(report.settle_steps, 1);
  const Snapshot s = world.snapshot(0.0);
  int free = 0;
  for (std::size_t i = 0; i < s.grains.size(); ++i) {
    if (s.grains[i].fixed) continue;
    ++free;
    int touching = 0;
    for (std::size_t j = 0; j < s.grains.size(); ++j) {
      if (j == i) continue;
      double dx = s.grains[j].position.x() - s.grains[i].position.x();
      dx -= bed.width * std::round(dx / bed.width);
      const double dy = s.grains[j].position.y() - s.grains[i].position.y();
      const double gap = std::hypot(dx, dy) - s.grains[i].radius - s.grains[j].radius;
      EXPECT_GT(gap, -1e-3) << "grains " << i << " and " << j;
      touching += gap < 1e-3 ? 1 : 0;
    }
    EXPECT_GE(touching, 2) << "grain " << i;
  }
  EXPECT_EQ(free, bed.grains);
}

TEST(Preparation, DepositOfEqualDisksOnAnEvenBaseIsTheirCradles) {
  // Equal disks (size ratio 1, d = 1) on a base of 20 equal disks with no gap: each grain of
  // the first layer sits in a cradle of two base grains, at height sqrt(3) / 2 above them.
  BedSettings bed = small_bed(Preparation::deposit);
  bed.size_ratio = 1.0;
  bed.grains = 20;
  WorldSettings settings;
  settings.periodic_width = bed.width;
  World world = World::create(settings).value();
  const BedReport report = prepare_bed(world, bed).value();
  EXPECT_EQ(report.base_grains, 20);
  for (int i = report.base_grains; i < world.body_count(); ++i) {
    EXPECT_NEAR(world.position(BodyId{i}).y(), std::sqrt(3.0) / 2.0, 1e-6) << i;
    const double x = world.position(BodyId{i}).x();
    EXPECT_NEAR(x, std::round(x), 1e-6) << "between two base grains centred at k + 1/2: " << i;
  }
  EXPECT_TRUE(report.settled);
}

// The small beds of docs/preparation.md (300 grains, W = 20 D, seed 2, prepared at mu = 0.1,
// measured at 0.5): each protocol comes to rest with its solid fraction, coordination and
// fabric. The engine gives the same bits in every build (determinism_test.cpp), so the
// tolerances only allow for the printing of the numbers in the doc.
TEST(Preparation, EachProtocolComesToRestWithItsPackingAndFabric) {
  struct Expected {
    Preparation preparation;
    double solid_fraction;
    double coordination;
    double anisotropy;
    double direction;
    double strong_anisotropy;
    double strong_direction;
  };
  for (const Expected& e :
       {Expected{Preparation::lattice_drop, 0.8264, 3.597, 0.1486, 80.2, 0.5751, 87.4},
        Expected{Preparation::rain, 0.8346, 3.603, 0.0111, -69.8, 0.4277, -87.5},
        Expected{Preparation::deposit, 0.8220, 3.670, 0.0347, -78.1, 0.4561, 80.8}}) {
    const PreparedBed bed = prepare(small_bed(e.preparation));
    const std::string name(to_string(e.preparation));
    EXPECT_TRUE(bed.report.settled) << name;
    EXPECT_NEAR(bed.report.solid_fraction, e.solid_fraction, 1e-4) << name;
    const BedContacts& contacts = bed.fabric.contacts;
    EXPECT_NEAR(contacts.coordination, e.coordination, 1e-3) << name;
    ASSERT_TRUE(contacts.all.fabric && contacts.strong.fabric) << name;
    EXPECT_NEAR(contacts.all.fabric->anisotropy, e.anisotropy, 1e-4) << name;
    EXPECT_NEAR(contacts.all.fabric->direction_degrees, e.direction, 0.1) << name;
    EXPECT_NEAR(contacts.strong.fabric->anisotropy, e.strong_anisotropy, 1e-4) << name;
    EXPECT_NEAR(contacts.strong.fabric->direction_degrees, e.strong_direction, 0.1) << name;
    EXPECT_TRUE(bed.fabric.converged) << name;
    // The profile covers the bed up to its height, each layer about as dense as the whole.
    EXPECT_EQ(bed.fabric.solid_fraction_profile.size(),
              static_cast<std::size_t>(std::floor(bed.report.height)))
        << name;
    for (std::size_t k = 2; k + 2 < bed.fabric.solid_fraction_profile.size(); ++k) {
      EXPECT_NEAR(bed.fabric.solid_fraction_profile[k], e.solid_fraction, 0.06) << name << k;
    }
  }
}

// The trend of docs/preparation.md, seed by seed: a rain of 0.1 grain per D per sqrt(D/g)
// packs denser than a shower of 10, and a preparation at mu = 0.5 looser and with fewer
// contacts per grain than one at 0.1.
TEST(Preparation, AGentlerRainPacksDenserAndFrictionLoosens) {
  for (const std::uint64_t seed : {2u, 3u, 4u}) {
    BedSettings gentle = small_bed(Preparation::rain, seed);
    gentle.rain_intensity = 0.1;
    BedSettings shower = gentle;
    shower.rain_intensity = 10.0;
    const PreparedBed gentle_rough = prepare(gentle, 0.5);
    const PreparedBed shower_rough = prepare(shower, 0.5);
    EXPECT_GT(gentle_rough.report.solid_fraction, shower_rough.report.solid_fraction + 0.003)
        << "seed " << seed;
    for (const Preparation preparation : {Preparation::lattice_drop, Preparation::rain}) {
      const PreparedBed smooth = prepare(small_bed(preparation, seed), 0.1);
      const PreparedBed rough = prepare(small_bed(preparation, seed), 0.5);
      EXPECT_GT(smooth.report.solid_fraction, rough.report.solid_fraction + 0.01)
          << to_string(preparation) << " seed " << seed;
      EXPECT_GT(smooth.fabric.contacts.coordination, rough.fabric.contacts.coordination + 0.2)
          << to_string(preparation) << " seed " << seed;
    }
  }
}

// A bed that does not come to rest within max_settle_time is not tilted: the run fails under
// the field that bounds it, whatever the protocol.
TEST(Preparation, AnUnsettledBedIsReportedAndNotTilted) {
  for (const Preparation preparation :
       {Preparation::lattice_drop, Preparation::rain, Preparation::deposit}) {
    TiltSettings tilt;
    tilt.bed = small_bed(preparation);
    tilt.bed.max_settle_time = 0.5;  // counted once the last grain has entered
    tilt.world.periodic_width = tilt.bed.width;
    const Result<BedState> bed = prepare_tilt_bed(tilt);
    ASSERT_FALSE(bed.ok()) << to_string(preparation);
    EXPECT_EQ(bed.status().errors().front().field, "bed.max_settle_time");
    EXPECT_NE(bed.status().errors().front().message.find("did not come to rest"),
              std::string::npos);
  }
}

TEST(Preparation, RainParametersAreChecked) {
  BedSettings bed = small_bed(Preparation::rain);
  bed.rain_intensity = 0.001;
  bed.rain_height = 0.5;
  Status status = validate(bed);
  ASSERT_EQ(status.errors().size(), 2u) << status.to_string();
  EXPECT_EQ(status.errors()[0].field, "rain_intensity");
  EXPECT_EQ(status.errors()[1].field, "rain_height");
  bed = small_bed(Preparation::rain);
  bed.grains = 100000;
  bed.rain_intensity = 0.01;  // 500000 sqrt(D/g) of rain
  status = validate(bed);
  ASSERT_EQ(status.errors().size(), 1u) << status.to_string();
  EXPECT_EQ(status.errors()[0].field, "rain_intensity");
  bed.preparation = static_cast<Preparation>(7);
  EXPECT_EQ(validate(bed).errors().front().field, "preparation");
}

}  // namespace
}  // namespace nscd
