// 64-bit FNV-1a, the project's one non-cryptographic hash: the world's state hash runs it over
// the bits of every body, the API's content ids (api/hash.hpp) over a document's bytes.
#pragma once

#include <bit>
#include <cstdint>
#include <string_view>

namespace nscd {

class Fnv1a {
 public:
  void add_byte(std::uint8_t byte) {
    value_ ^= byte;
    value_ *= 0x100000001b3ull;  // the FNV prime
  }
  void add(std::string_view bytes) {
    for (const char c : bytes) add_byte(static_cast<std::uint8_t>(c));
  }
  /// The exact bits of `number`, least significant byte first (the same on every host).
  void add(double number) {
    const auto bits = std::bit_cast<std::uint64_t>(number);
    for (int byte = 0; byte < 8; ++byte) add_byte(static_cast<std::uint8_t>(bits >> (8 * byte)));
  }
  std::uint64_t value() const { return value_; }

 private:
  std::uint64_t value_ = 0xcbf29ce484222325ull;  // the FNV offset basis
};

}  // namespace nscd
