// The compressed answers of the HTTP layer: gzip (zlib) or brotli, whichever the client's
// Accept-Encoding prefers, for the JSON, CSV and text answers above a size.
//
// A compressed answer is another representation of the resource (RFC 9110 section 8.8.3): its
// strong ETag is the identity's with the coding appended ("abc" -> "abc-gzip"), and the
// answers that could be compressed say Vary: Accept-Encoding. A conditional request that names
// a coded ETag is handed to the route with the identity's, so the routes keep one ETag each.
#pragma once

#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace nscd::http {

enum class ContentCoding { identity, gzip, brotli };

/// The Content-Encoding token of `coding` ("gzip", "br"); empty for identity.
std::string_view coding_token(ContentCoding coding);

/// The coding to answer with for this Accept-Encoding header (RFC 9110 section 12.5.3):
/// brotli, then gzip, among those it accepts with a q above 0; identity if none.
ContentCoding negotiate_coding(std::string_view accept_encoding);

/// Whether answers of this media type are compressed (JSON, CSV, text; not HDF5 files, whose
/// datasets are deflated already, nor images).
bool is_compressible_type(std::string_view content_type);

/// Answers shorter than this go as they are: the coding's framing would eat the gain.
inline constexpr std::size_t kMinCompressedBytes = 1024;

/// `body` in `coding`; nullopt if the coder failed (the answer then goes uncompressed).
std::optional<std::string> compress_body(std::string_view body, ContentCoding coding);

/// The compressed bodies of the large answers, so that a finished run's series (2.6 MB of JSON,
/// 0.11 s to compress) is compressed once, not on every request. An entry is found by the
/// request's target and coding and used only while the body it was made from is the same
/// (its hash and size), so it can never serve a stale answer. Least recently used entries go
/// past `capacity_bytes`. Thread-safe.
class CompressedBodies {
 public:
  /// Bodies shorter than this are compressed on every request (they take microseconds).
  static constexpr std::size_t kMinCachedBytes = std::size_t{64} * 1024;

  explicit CompressedBodies(std::size_t capacity_bytes) : capacity_bytes_(capacity_bytes) {}

  /// `body` in `coding`, from the cache when `target` gave the same body before.
  std::optional<std::string> compress(const std::string& target, std::string_view body,
                                      ContentCoding coding);

 private:
  struct Entry {
    std::string key;
    std::size_t body_hash = 0;
    std::size_t body_size = 0;
    std::shared_ptr<const std::string> compressed;
  };
  std::size_t capacity_bytes_;
  std::size_t bytes_ = 0;
  std::mutex mutex_;
  std::list<Entry> entries_;  ///< most recently used first
  std::unordered_map<std::string, std::list<Entry>::iterator> index_;
};

/// The ETag of `coding`'s representation: the coding's token appended inside the quotes of
/// `etag` (weak or strong). Unchanged for identity or for a value that is not an entity-tag.
std::string coded_etag(std::string_view etag, ContentCoding coding);

/// An If-None-Match or If-Match value with the codings' suffixes taken off its entity-tags,
/// and the coding the first suffixed tag named (identity if none did).
struct IdentityTags {
  std::string value;
  ContentCoding named = ContentCoding::identity;
};
IdentityTags identity_tags(std::string_view condition);

}  // namespace nscd::http
