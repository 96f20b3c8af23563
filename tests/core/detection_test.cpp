// The cell list finds exactly the pairs a brute-force search finds, across the periodic seam,
// with few columns, without periodicity, and with a grain flung far from the others.
#include <gtest/gtest.h>

#include <vector>

#include "collision/cell_list.hpp"
#include "nscd/random.hpp"

namespace nscd::detail {
namespace {

struct Cloud {
  std::vector<Vec2> positions;
  std::vector<double> radii;
  std::vector<std::uint8_t> fixed;
};

Cloud random_cloud(int count, double width, double height, std::uint64_t seed) {
  Random random(seed);
  Cloud cloud;
  for (int i = 0; i < count; ++i) {
    double x = random.uniform(0.0, width);
    // A third of the disks crowd the seam, on both of its sides.
    if (i % 3 == 0)
      x = random.uniform() < 0.5 ? random.uniform(0.0, 0.7) : width - random.uniform(0.0, 0.7);
    cloud.positions.emplace_back(x, random.uniform(0.0, height));
    cloud.radii.push_back(random.uniform(0.4, 0.6));
    cloud.fixed.push_back(random.uniform() < 0.1 ? 1 : 0);
  }
  return cloud;
}

std::vector<DiskPair> brute_force(const Cloud& cloud, double width, double alert) {
  std::vector<DiskPair> pairs;
  const int n = static_cast<int>(cloud.positions.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (cloud.fixed[i] != 0 && cloud.fixed[j] != 0) continue;
      double dx = cloud.positions[j].x() - cloud.positions[i].x();
      if (width > 0.0) dx -= width * std::round(dx / width);
      const double dy = cloud.positions[j].y() - cloud.positions[i].y();
      const double reach = cloud.radii[i] + cloud.radii[j] + alert;
      if (dx * dx + dy * dy < reach * reach) pairs.push_back({i, j});
    }
  }
  return pairs;
}

std::vector<DiskPair> cell_list_pairs(const Cloud& cloud, double width, double alert) {
  PairQuery query{cloud.positions, cloud.radii, cloud.fixed, width, alert};
  CellList cells;
  std::vector<DiskPair> pairs;
  cells.find_pairs(query, pairs);
  return pairs;
}

int seam_pairs(const Cloud& cloud, const std::vector<DiskPair>& pairs, double width) {
  int count = 0;
  for (const DiskPair& p : pairs) {
    if (std::abs(cloud.positions[p.a].x() - cloud.positions[p.b].x()) > 0.5 * width) ++count;
  }
  return count;
}

TEST(CellList, EqualsBruteForceAcrossThePeriodicSeam) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const double width = 12.0;
    const Cloud cloud = random_cloud(400, width, 12.0, seed);
    const auto expected = brute_force(cloud, width, 0.05);
    EXPECT_EQ(cell_list_pairs(cloud, width, 0.05), expected) << "seed " << seed;
    EXPECT_GT(seam_pairs(cloud, expected, width), 10) << "the seam must be exercised";
  }
}

TEST(CellList, EqualsBruteForceWithTwoColumns) {
  const double width = 2.6;  // exactly two cells of 2 r_max + alert = 1.25 and a little
  const Cloud cloud = random_cloud(60, width, 20.0, 7);
  const auto expected = brute_force(cloud, width, 0.05);
  EXPECT_EQ(cell_list_pairs(cloud, width, 0.05), expected);
  EXPECT_GT(seam_pairs(cloud, expected, width), 0);
}

TEST(CellList, EqualsBruteForceWithoutPeriodicity) {
  const Cloud cloud = random_cloud(400, 15.0, 10.0, 11);
  EXPECT_EQ(cell_list_pairs(cloud, 0.0, 0.1), brute_force(cloud, 0.0, 0.1));
}

TEST(CellList, EqualsBruteForceWithAGrainFlungFarAway) {
  Cloud cloud = random_cloud(200, 10.0, 10.0, 13);
  // Far grains would need a huge grid: they end up in a clamped top row instead.
  cloud.positions.emplace_back(3.0, 1e6);
  cloud.radii.push_back(0.5);
  cloud.fixed.push_back(0);
  cloud.positions.emplace_back(3.2, 1e6 + 0.5);
  cloud.radii.push_back(0.5);
  cloud.fixed.push_back(0);
  const auto expected = brute_force(cloud, 10.0, 0.05);
  EXPECT_EQ(cell_list_pairs(cloud, 10.0, 0.05), expected);
  EXPECT_EQ(expected.back(), (DiskPair{200, 201}));
}

}  // namespace
}  // namespace nscd::detail
