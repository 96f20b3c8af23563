#include "solver/batch_sweep.hpp"

#include <algorithm>
#include <cstddef>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define NSCD_AVX2_SWEEP 1
#endif

namespace nscd::detail {

static_assert(kBatchLanes == 4, "the vector update holds one batch in 4-double registers");
static_assert(sizeof(BodyState) == 4 * sizeof(double), "a state is one 4-double register");

void pack_batches(std::span<const ContactConstraint> contacts, std::span<ConstraintBatch> batches) {
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ContactConstraint& c = contacts[k];
    ConstraintBatch& batch = batches[k / kBatchLanes];
    const std::size_t lane = k % kBatchLanes;
    batch.a[lane] = c.a;
    batch.b[lane] = c.b;
    batch.nx[lane] = c.nx;
    batch.ny[lane] = c.ny;
    batch.lever_a[lane] = c.lever_a;
    batch.lever_b[lane] = c.lever_b;
    batch.inv_mass_a[lane] = c.inv_mass_a;
    batch.inv_mass_b[lane] = c.inv_mass_b;
    batch.spin_a[lane] = c.spin_a;
    batch.spin_b[lane] = c.spin_b;
    batch.normal_mass[lane] = c.normal_mass;
    batch.tangent_mass[lane] = c.tangent_mass;
    batch.bias[lane] = c.bias;
    batch.rn[lane] = c.rn;
    batch.rt[lane] = c.rt;
  }
}

void unpack_impulses(std::span<const ConstraintBatch> batches,
                     std::span<ContactConstraint> contacts) {
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const ConstraintBatch& batch = batches[k / kBatchLanes];
    contacts[k].rn = batch.rn[k % kBatchLanes];
    contacts[k].rt = batch.rt[k % kBatchLanes];
  }
}

#ifdef NSCD_AVX2_SWEEP

bool vector_sweep_available() {
  return __builtin_cpu_supports("avx2") != 0;
}

namespace {

// Rows of four states in, columns of one component out (and back: the transpose is its own
// inverse).
__attribute__((target("avx2"))) inline void transpose(__m256d& r0, __m256d& r1, __m256d& r2,
                                                      __m256d& r3) {
  const __m256d low01 = _mm256_unpacklo_pd(r0, r1);  // r0[0] r1[0] r0[2] r1[2]
  const __m256d high01 = _mm256_unpackhi_pd(r0, r1);
  const __m256d low23 = _mm256_unpacklo_pd(r2, r3);
  const __m256d high23 = _mm256_unpackhi_pd(r2, r3);
  r0 = _mm256_permute2f128_pd(low01, low23, 0x20);
  r1 = _mm256_permute2f128_pd(high01, high23, 0x20);
  r2 = _mm256_permute2f128_pd(low01, low23, 0x31);
  r3 = _mm256_permute2f128_pd(high01, high23, 0x31);
}

__attribute__((target("avx2"))) inline double* state(std::span<BodyState> states,
                                                     std::int32_t index) {
  return &states[static_cast<std::size_t>(index)].vx;
}

}  // namespace

// Each line's scalar counterpart is in gauss_seidel.cpp's solve_one; keep them in step.
__attribute__((target("avx2"))) void sweep_batches(std::span<ConstraintBatch> batches,
                                                   std::span<BodyState> states, bool backward,
                                                   double friction, CheckSums* sums) {
  const __m256d mu = _mm256_set1_pd(friction);
  const __m256d sign = _mm256_set1_pd(-0.0);
  const __m256d zero = _mm256_setzero_pd();
  const std::size_t count = batches.size();
  for (std::size_t n = 0; n < count; ++n) {
    ConstraintBatch& c = batches[backward ? count - 1 - n : n];
    __m256d avx = _mm256_loadu_pd(state(states, c.a[0]));
    __m256d avy = _mm256_loadu_pd(state(states, c.a[1]));
    __m256d aw = _mm256_loadu_pd(state(states, c.a[2]));
    __m256d apad = _mm256_loadu_pd(state(states, c.a[3]));
    transpose(avx, avy, aw, apad);
    __m256d bvx = _mm256_loadu_pd(state(states, c.b[0]));
    __m256d bvy = _mm256_loadu_pd(state(states, c.b[1]));
    __m256d bw = _mm256_loadu_pd(state(states, c.b[2]));
    __m256d bpad = _mm256_loadu_pd(state(states, c.b[3]));
    transpose(bvx, bvy, bw, bpad);

    const __m256d nx = _mm256_load_pd(c.nx);
    const __m256d ny = _mm256_load_pd(c.ny);
    const __m256d dvx = _mm256_sub_pd(bvx, avx);
    const __m256d dvy = _mm256_sub_pd(bvy, avy);
    const __m256d un = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dvx, nx), _mm256_mul_pd(dvy, ny)),
                                     _mm256_load_pd(c.bias));
    const __m256d spin = _mm256_add_pd(_mm256_mul_pd(_mm256_load_pd(c.lever_a), aw),
                                       _mm256_mul_pd(_mm256_load_pd(c.lever_b), bw));
    const __m256d ut = _mm256_sub_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_xor_pd(dvx, sign), ny), _mm256_mul_pd(dvy, nx)), spin);

    const __m256d rn_old = _mm256_load_pd(c.rn);
    const __m256d rt_old = _mm256_load_pd(c.rt);
    const __m256d normal_mass = _mm256_load_pd(c.normal_mass);
    const __m256d tangent_mass = _mm256_load_pd(c.tangent_mass);
    const __m256d rn_trial = _mm256_sub_pd(rn_old, _mm256_mul_pd(un, normal_mass));
    const __m256d rt_trial = _mm256_sub_pd(rt_old, _mm256_mul_pd(ut, tangent_mass));
    // std::clamp(rt, -limit, limit) is (rt < -limit) ? -limit : (limit < rt) ? limit : rt;
    // min_pd(x, y) is x < y ? x : y and max_pd(x, y) is x > y ? x : y, zeros' signs included.
    const __m256d limit = _mm256_mul_pd(mu, rn_trial);
    const __m256d clamped =
        _mm256_max_pd(_mm256_xor_pd(limit, sign), _mm256_min_pd(limit, rt_trial));
    const __m256d loaded = _mm256_cmp_pd(rn_trial, zero, _CMP_GT_OQ);
    const __m256d rn = _mm256_and_pd(loaded, rn_trial);
    const __m256d rt = _mm256_and_pd(loaded, clamped);
    const __m256d dn = _mm256_sub_pd(rn, rn_old);
    const __m256d dt = _mm256_sub_pd(rt, rt_old);
    _mm256_store_pd(c.rn, rn);
    _mm256_store_pd(c.rt, rt);

    const __m256d px = _mm256_sub_pd(_mm256_mul_pd(dn, nx), _mm256_mul_pd(dt, ny));
    const __m256d py = _mm256_add_pd(_mm256_mul_pd(dn, ny), _mm256_mul_pd(dt, nx));
    const __m256d inv_mass_a = _mm256_load_pd(c.inv_mass_a);
    const __m256d inv_mass_b = _mm256_load_pd(c.inv_mass_b);
    avx = _mm256_sub_pd(avx, _mm256_mul_pd(inv_mass_a, px));
    avy = _mm256_sub_pd(avy, _mm256_mul_pd(inv_mass_a, py));
    aw = _mm256_sub_pd(aw, _mm256_mul_pd(_mm256_load_pd(c.spin_a), dt));
    bvx = _mm256_add_pd(bvx, _mm256_mul_pd(inv_mass_b, px));
    bvy = _mm256_add_pd(bvy, _mm256_mul_pd(inv_mass_b, py));
    bw = _mm256_sub_pd(bw, _mm256_mul_pd(_mm256_load_pd(c.spin_b), dt));

    transpose(avx, avy, aw, apad);
    _mm256_storeu_pd(state(states, c.a[0]), avx);
    _mm256_storeu_pd(state(states, c.a[1]), avy);
    _mm256_storeu_pd(state(states, c.a[2]), aw);
    _mm256_storeu_pd(state(states, c.a[3]), apad);
    // A body that does not move is not written (solve_one): the identity state is shared.
    transpose(bvx, bvy, bw, bpad);
    const int moving_b = _mm256_movemask_pd(_mm256_cmp_pd(inv_mass_b, zero, _CMP_NEQ_UQ));
    if ((moving_b & 1) != 0) _mm256_storeu_pd(state(states, c.b[0]), bvx);
    if ((moving_b & 2) != 0) _mm256_storeu_pd(state(states, c.b[1]), bvy);
    if ((moving_b & 4) != 0) _mm256_storeu_pd(state(states, c.b[2]), bw);
    if ((moving_b & 8) != 0) _mm256_storeu_pd(state(states, c.b[3]), bpad);

    if (sums != nullptr) {
      const __m256d change_n = _mm256_div_pd(dn, normal_mass);
      const __m256d change_t = _mm256_div_pd(dt, tangent_mass);
      const __m256d wn = _mm256_div_pd(rn, normal_mass);
      const __m256d wt = _mm256_div_pd(rt, tangent_mass);
      alignas(32) double change[kBatchLanes];
      alignas(32) double impulse[kBatchLanes];
      _mm256_store_pd(change, _mm256_add_pd(_mm256_mul_pd(change_n, change_n),
                                            _mm256_mul_pd(change_t, change_t)));
      _mm256_store_pd(impulse, _mm256_add_pd(_mm256_mul_pd(wn, wn), _mm256_mul_pd(wt, wt)));
      const int loaded_lanes = _mm256_movemask_pd(loaded);
      // In the order the scalar sweep visits the lanes: the sums are not associative.
      for (int k = 0; k < kBatchLanes; ++k) {
        const int lane = backward ? kBatchLanes - 1 - k : k;
        sums->change_squared += change[lane];
        sums->max_change_squared = std::max(sums->max_change_squared, change[lane]);
        if ((loaded_lanes >> lane & 1) != 0) {
          sums->impulse_squared += impulse[lane];
          ++sums->loaded;
        }
      }
    }
  }
  // Leave the upper halves of the vector registers clean for the plain x86-64 code that
  // follows (docs/performance.md): GCC inserts this itself only from -O2 on, and the
  // sanitizer build is -O1 (VectorUpdate.LeavesTheUpperHalvesOfTheVectorRegistersClean).
  _mm256_zeroupper();
}

#else

bool vector_sweep_available() {
  return false;
}

void sweep_batches(std::span<ConstraintBatch>, std::span<BodyState>, bool, double, CheckSums*) {}

#endif

}  // namespace nscd::detail
