// The one content hash of the API: 64-bit FNV-1a, printed as 16 lower-case hex digits. It
// names what is determined by its content (a cached bed's parameters, an uploaded bed's
// grains), so that the CLI and the server agree on it and a repeated upload is idempotent.
// Not a cryptographic hash: ids are names, not secrets.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "nscd/fnv1a.hpp"

namespace nscd::api {

/// 16 lower-case hex digits of the 64-bit FNV-1a of the bytes of `text`.
inline std::string fnv1a_hex(std::string_view text) {
  Fnv1a fnv;
  fnv.add(text);
  const std::uint64_t hash = fnv.value();
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex(16, '0');
  for (std::size_t i = 0; i < 16; ++i) hex[15 - i] = kHex[(hash >> (4 * i)) & 0xFu];
  return hex;
}

}  // namespace nscd::api
