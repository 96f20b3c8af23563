// The one content hash of the API: 64-bit FNV-1a, printed as 16 lower-case hex digits. It
// names what is determined by its content (a cached bed's parameters, an uploaded bed's
// grains), so that the CLI and the server agree on it and a repeated upload is idempotent.
// Not a cryptographic hash: ids are names, not secrets.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace nscd::api {

/// 16 lower-case hex digits of the 64-bit FNV-1a of the bytes of `text`.
inline std::string fnv1a_hex(std::string_view text) {
  std::uint64_t hash = 0xcbf29ce484222325ull;  // the FNV offset basis
  for (const char c : text) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001b3ull;  // the FNV prime
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex(16, '0');
  for (std::size_t i = 0; i < 16; ++i) hex[15 - i] = kHex[(hash >> (4 * i)) & 0xFu];
  return hex;
}

}  // namespace nscd::api
