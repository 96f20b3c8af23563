// The AVX2 update hands the processor back with the upper halves of its vector registers
// clean. The rest of the engine is plain x86-64 (SSE) code; while those halves are dirty, every
// SSE instruction waits on them, and a kernel that once left them dirty on one path out made
// the scalar update three times as slow (docs/performance.md): the bits stayed right, only the
// time showed it. The processor's own record of the state in use (XGETBV with ECX = 1) is
// read instead of a clock.
#include <gtest/gtest.h>

#include <vector>

#include "solver/batch_sweep.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <cpuid.h>
#include <immintrin.h>
#define NSCD_CAN_READ_VECTOR_STATE 1
#endif

namespace nscd::detail {
namespace {

#ifdef NSCD_CAN_READ_VECTOR_STATE

// CPUID leaf 0xD, sub-leaf 1, EAX bit 2: XGETBV reads the state-in-use bitmap with ECX = 1.
bool state_in_use_readable() {
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  if (__get_cpuid_count(0xd, 1, &eax, &ebx, &ecx, &edx) == 0) return false;
  return ((eax >> 2) & 1U) != 0;
}

// Bit 2 of the state in use: the upper halves of the YMM registers.
__attribute__((target("xsave"))) bool upper_halves_in_use() {
  return (_xgetbv(1) & 4U) != 0;
}

// Dirties the upper halves, reads the state, cleans them: in one function, since the compiler
// may clean them itself on the way out of a function that uses AVX.
__attribute__((target("avx,xsave"))) bool probe_sees_dirty_upper_halves() {
  asm volatile("vinsertf128 $1, %%xmm0, %%ymm0, %%ymm0" ::: "xmm0");
  const bool seen = (_xgetbv(1) & 4U) != 0;
  asm volatile("vzeroupper");
  return seen;
}

// Eight contacts of a small column, disks 2k on 2k + 1, the last on the wall's identity state
// (index 16), loaded by a downward velocity so that every update changes something.
std::vector<ContactConstraint> column_contacts() {
  std::vector<ContactConstraint> contacts;
  for (int k = 0; k < 2 * kBatchLanes; ++k) {
    ContactConstraint c{};
    c.a = 2 * k;
    c.b = k + 1 < 2 * kBatchLanes ? 2 * k + 1 : 16;
    c.ny = 1.0;
    c.lever_a = c.lever_b = 0.5;
    c.inv_mass_a = 1.0;
    c.inv_mass_b = c.b == 16 ? 0.0 : 1.0;
    c.spin_a = c.spin_b = 1.0;
    c.normal_mass = 1.0 / (c.inv_mass_a + c.inv_mass_b);
    c.tangent_mass = 0.25;
    contacts.push_back(c);
  }
  return contacts;
}

TEST(VectorUpdate, LeavesTheUpperHalvesOfTheVectorRegistersClean) {
  if (!vector_sweep_available()) GTEST_SKIP() << "this processor has no AVX2";
  if (!state_in_use_readable()) GTEST_SKIP() << "this processor does not report its state in use";
  // The probe sees a dirty state, and a clean one.
  ASSERT_TRUE(probe_sees_dirty_upper_halves());
  ASSERT_FALSE(upper_halves_in_use());

  const std::vector<ContactConstraint> contacts = column_contacts();
  for (const bool backward : {false, true}) {
    // The contacts are independent: one sweep solves them, the next one changes nothing.
    std::vector<ConstraintBatch> batches(contacts.size() / kBatchLanes);
    pack_batches(contacts, batches);
    std::vector<BodyState> states(17, BodyState{});
    for (int i = 0; i < 16; ++i) states[i].vy = i % 2 == 0 ? 0.1 : -0.2;
    CheckSums sums;
    sweep_batches(batches, states, backward, 0.5, &sums);
    EXPECT_FALSE(upper_halves_in_use()) << (backward ? "backward" : "forward") << ", with sums";
    EXPECT_GT(sums.change_squared, 0.0);  // the sweep did work
    sweep_batches(batches, states, backward, 0.5, nullptr);
    EXPECT_FALSE(upper_halves_in_use()) << (backward ? "backward" : "forward") << ", no sums";
  }
}

#else

TEST(VectorUpdate, LeavesTheUpperHalvesOfTheVectorRegistersClean) {
  GTEST_SKIP() << "no AVX2 update in this build";
}

#endif

}  // namespace
}  // namespace nscd::detail
