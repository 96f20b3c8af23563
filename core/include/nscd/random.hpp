// A small, fully specified random generator (SplitMix64, Steele, Lea & Flood 2014), so that
// the same seed gives the same stream with any compiler and standard library: the standard
// distributions are implementation-defined and would break reproducibility across builds.
#pragma once

#include <cstdint>

namespace nscd {

class Random {
 public:
  /// A seed, or a state() saved earlier: the generator goes on from it.
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t state() const { return state_; }

  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  /// Uniform in [0, 1), from the top 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double low, double high) { return low + (high - low) * uniform(); }

  /// Uniform integer in [0, bound), bound > 0 (Lemire's multiply-shift; the bias is below
  /// 2^-32 for the bounds used here and is the same on every platform).
  std::uint32_t below(std::uint32_t bound) {
    return static_cast<std::uint32_t>(((next() >> 32) * static_cast<std::uint64_t>(bound)) >> 32);
  }

 private:
  std::uint64_t state_;
};

}  // namespace nscd
