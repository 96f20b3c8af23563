// The solve order: each group's contacts in batches of four that share no moving body (the
// vector update solves a batch at once), the rest after them, against a hand-laid-out key set
// and on a dense random cloud.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "collision/cell_list.hpp"
#include "contact/contact_set.hpp"
#include "nscd/random.hpp"

namespace nscd::detail {
namespace {

std::vector<int> solve_order(const ContactSet& contacts) {
  std::vector<int> key_at_slot(contacts.size());
  for (int k = 0; k < contacts.size(); ++k) {
    key_at_slot[&contacts.constraint_of(k) - contacts.constraints().data()] = k;
  }
  return key_at_slot;
}

// Ten disks in one strip, ten disk pairs and two wall contacts. Greedily from the front:
// batch 1 takes (0,1), skips the other pairs of 0 and 1, takes (2,5), (3,4), (6,7); batch 2
// takes (0,2), (1,4), (5,6), (8,9); of the four left, (0,3) and (1,2) share nothing, but the
// wall contacts of disks 0 and 3 share their disks with them: no third batch.
TEST(ContactOrder, BatchesOfFourThatShareNoBody) {
  std::vector<PairKey> keys = {{0, 1, false}, {0, 2, false}, {0, 3, false}, {1, 2, false},
                               {1, 4, false}, {2, 5, false}, {3, 4, false}, {5, 6, false},
                               {6, 7, false}, {8, 9, false}, {0, 0, true},  {3, 0, true}};
  const std::vector<std::int32_t> strips(10, 0);
  ContactSet contacts;
  contacts.rebuild(keys, strips, 1);
  EXPECT_EQ(solve_order(contacts), (std::vector<int>{0, 5, 6, 8, 1, 4, 7, 9, 2, 3, 10, 11}));
  ASSERT_EQ(contacts.batched_end().size(), 2U);
  EXPECT_EQ(contacts.batched_end()[0], 8);   // the strip: two batches
  EXPECT_EQ(contacts.batched_end()[1], 12);  // no contacts between strips
}

// Two strips: bodies 0-7 and 8-15, with (7,8) between them. Strip 0: (0,1), (2,3), (4,5),
// (6,7) make a batch and (0,2) is left; strip 1: (8,9), (10,11) and the wall contacts of 12
// and 13 make one; the group between strips is too small for a batch.
TEST(ContactOrder, EachGroupIsLaidOutOnItsOwn) {
  std::vector<PairKey> keys = {{0, 1, false}, {0, 2, false}, {2, 3, false}, {4, 5, false},
                               {6, 7, false}, {7, 8, false}, {8, 9, false}, {10, 11, false},
                               {12, 0, true}, {13, 0, true}};
  std::vector<std::int32_t> strips(16, 0);
  std::fill(strips.begin() + 8, strips.end(), 1);
  ContactSet contacts;
  contacts.rebuild(keys, strips, 2);
  EXPECT_EQ(std::vector<int>(contacts.group_start().begin(), contacts.group_start().end()),
            (std::vector<int>{0, 5, 9, 10}));
  EXPECT_EQ(std::vector<int>(contacts.batched_end().begin(), contacts.batched_end().end()),
            (std::vector<int>{4, 9, 9}));
  EXPECT_EQ(solve_order(contacts), (std::vector<int>{0, 2, 3, 4, 1, 6, 7, 8, 9, 5}));
}

// 3,000 disks packed at random over 40 x 40 D in four strips, with a wall: every batch is four
// contacts on distinct bodies, the wall's shared identity state apart, and almost every contact
// is in a batch.
TEST(ContactOrder, ADenseCloudIsAlmostAllInBatches) {
  constexpr double kWidth = 40.0;
  Random random(3);
  BodySet bodies;
  for (int i = 0; i < 3000; ++i) {
    bodies.add(Vec2(random.uniform(0.0, kWidth), random.uniform(0.0, 40.0)),
               random.uniform(0.4, 0.6), Vec2::Zero(), 0.0, false);
  }
  CellList cells;
  std::vector<DiskPair> pairs;
  cells.find_pairs({bodies.predicted, bodies.radius, bodies.fixed, kWidth, 0.05}, pairs);
  std::vector<PairKey> keys;
  keys.reserve(pairs.size());
  for (const DiskPair& pair : pairs) keys.push_back({pair.a, pair.b, false});
  std::vector<std::int32_t> strips(3000);
  for (int i = 0; i < 3000; ++i) {
    strips[i] = std::min(3, static_cast<int>(bodies.position[i].x() / 10.0));
    if (bodies.position[i].y() < 1.0) keys.push_back({i, 0, true});
  }
  ContactSet contacts;
  contacts.rebuild(keys, strips, 4);
  const WallGeometry floor{Vec2::Zero(), Vec2(0.0, 1.0)};
  contacts.update_geometry(bodies, {&floor, 1}, kWidth, 0.0031);
  const auto constraints = contacts.constraints();
  int batched = 0;
  for (std::size_t g = 0; g + 1 < contacts.group_start().size(); ++g) {
    const int start = contacts.group_start()[g];
    const int end = contacts.batched_end()[g];
    ASSERT_EQ((end - start) % kBatchLanes, 0);
    for (int first = start; first < end; first += kBatchLanes) {
      std::set<std::int32_t> touched;
      int bodies_in_batch = 0;
      for (int k = first; k < first + kBatchLanes; ++k) {
        touched.insert(constraints[k].a);
        ++bodies_in_batch;
        if (constraints[k].b != bodies.identity_index()) {
          touched.insert(constraints[k].b);
          ++bodies_in_batch;
        }
      }
      EXPECT_EQ(static_cast<int>(touched.size()), bodies_in_batch) << "batch at " << first;
    }
    batched += end - start;
  }
  EXPECT_GT(contacts.size(), 5000);
  EXPECT_GT(batched, contacts.size() * 99 / 100);
}

}  // namespace
}  // namespace nscd::detail
