#include "http/compression.hpp"

#include <brotli/encode.h>
#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <string>

#include "http/http_server.hpp"

namespace nscd::http {
namespace {

// Measured on the series of a paper-size run (docs/operations.md): brotli at quality 5 and
// gzip at level 6 each take tens of milliseconds for megabytes of JSON; brotli's top quality
// (httplib's own choice) takes seconds.
constexpr int kBrotliQuality = 5;
constexpr int kGzipLevel = 6;

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

// The q of one element of Accept-Encoding ("gzip;q=0.5"): 1 without a q, 0 when malformed.
double quality(std::string_view parameters) {
  while (!parameters.empty()) {
    const std::size_t semicolon = parameters.find(';');
    const std::string_view parameter = trim(parameters.substr(0, semicolon));
    if (parameter.size() > 2 && (parameter[0] == 'q' || parameter[0] == 'Q') &&
        parameter[1] == '=') {
      const std::string value(parameter.substr(2));
      char* end = nullptr;
      const double q = std::strtod(value.c_str(), &end);
      return end == value.c_str() + value.size() && q >= 0 && q <= 1 ? q : 0.0;
    }
    if (semicolon == std::string_view::npos) break;
    parameters.remove_prefix(semicolon + 1);
  }
  return 1.0;
}

std::optional<std::string> gzip(std::string_view body) {
  z_stream stream{};
  // 15 bits of window, +16 for the gzip wrapper (RFC 1952) rather than zlib's.
  if (deflateInit2(&stream, kGzipLevel, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    return std::nullopt;
  }
  std::string out(deflateBound(&stream, static_cast<uLong>(body.size())), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(body.data()));
  stream.avail_in = static_cast<uInt>(body.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  const int result = deflate(&stream, Z_FINISH);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  if (result != Z_STREAM_END) return std::nullopt;
  return out;
}

std::optional<std::string> brotli(std::string_view body) {
  std::size_t size = BrotliEncoderMaxCompressedSize(body.size());
  if (size == 0) return std::nullopt;
  std::string out(size, '\0');
  if (!BrotliEncoderCompress(kBrotliQuality, BROTLI_DEFAULT_WINDOW, BROTLI_MODE_TEXT, body.size(),
                             reinterpret_cast<const uint8_t*>(body.data()), &size,
                             reinterpret_cast<uint8_t*>(out.data()))) {
    return std::nullopt;
  }
  out.resize(size);
  return out;
}

}  // namespace

std::string_view coding_token(ContentCoding coding) {
  switch (coding) {
    case ContentCoding::gzip:
      return "gzip";
    case ContentCoding::brotli:
      return "br";
    case ContentCoding::identity:
      break;
  }
  return "";
}

ContentCoding negotiate_coding(std::string_view accept_encoding) {
  // -1: not named. "*" stands for every coding the header does not name.
  double gzip_q = -1;
  double brotli_q = -1;
  double any_q = -1;
  while (!accept_encoding.empty()) {
    const std::size_t comma = accept_encoding.find(',');
    const std::string_view element = trim(accept_encoding.substr(0, comma));
    const std::size_t semicolon = element.find(';');
    const std::string name = lower(trim(element.substr(0, semicolon)));
    const double q =
        semicolon == std::string_view::npos ? 1.0 : quality(element.substr(semicolon + 1));
    if (name == "gzip" || name == "x-gzip") gzip_q = std::max(gzip_q, q);
    if (name == "br") brotli_q = std::max(brotli_q, q);
    if (name == "*") any_q = q;
    if (comma == std::string_view::npos) break;
    accept_encoding.remove_prefix(comma + 1);
  }
  if (gzip_q < 0) gzip_q = any_q;
  if (brotli_q < 0) brotli_q = any_q;
  if (brotli_q > 0 && brotli_q >= gzip_q) return ContentCoding::brotli;
  if (gzip_q > 0) return ContentCoding::gzip;
  return ContentCoding::identity;
}

bool is_compressible_type(std::string_view content_type) {
  const std::string type = lower(trim(content_type.substr(0, content_type.find(';'))));
  return type == "application/json" || type == "application/problem+json" ||
         type == "application/xml" || type.starts_with("text/");
}

std::optional<std::string> compress_body(std::string_view body, ContentCoding coding) {
  switch (coding) {
    case ContentCoding::gzip:
      return gzip(body);
    case ContentCoding::brotli:
      return brotli(body);
    case ContentCoding::identity:
      break;
  }
  return std::string(body);
}

std::optional<std::string> CompressedBodies::compress(const std::string& target,
                                                      std::string_view body, ContentCoding coding) {
  if (body.size() < kMinCachedBytes || coding == ContentCoding::identity) {
    return compress_body(body, coding);
  }
  std::string key = target;
  key += '\n';
  key += coding_token(coding);
  const std::size_t hash = std::hash<std::string_view>{}(body);
  {
    const std::lock_guard lock(mutex_);
    if (const auto found = index_.find(key); found != index_.end()) {
      const Entry& entry = *found->second;
      if (entry.body_hash == hash && entry.body_size == body.size()) {
        entries_.splice(entries_.begin(), entries_, found->second);
        return *entry.compressed;
      }
    }
  }
  // Compressed outside the lock: other answers are not held up by this one.
  std::optional<std::string> compressed = compress_body(body, coding);
  if (!compressed || compressed->size() > capacity_bytes_) return compressed;
  const std::lock_guard lock(mutex_);
  if (const auto found = index_.find(key); found != index_.end()) {
    bytes_ -= found->second->compressed->size();
    entries_.erase(found->second);
    index_.erase(found);
  }
  entries_.push_front({key, hash, body.size(), std::make_shared<const std::string>(*compressed)});
  index_[key] = entries_.begin();
  bytes_ += compressed->size();
  while (bytes_ > capacity_bytes_ && !entries_.empty()) {
    bytes_ -= entries_.back().compressed->size();
    index_.erase(entries_.back().key);
    entries_.pop_back();
  }
  return compressed;
}

std::string coded_etag(std::string_view etag, ContentCoding coding) {
  if (coding == ContentCoding::identity || etag.size() < 2 || etag.back() != '"') {
    return std::string(etag);
  }
  std::string out(etag.substr(0, etag.size() - 1));
  out += '-';
  out += coding_token(coding);
  out += '"';
  return out;
}

IdentityTags identity_tags(std::string_view condition) {
  IdentityTags tags;
  while (!condition.empty()) {
    const std::size_t comma = condition.find(',');
    std::string tag(trim(condition.substr(0, comma)));
    for (const ContentCoding coding : {ContentCoding::gzip, ContentCoding::brotli}) {
      std::string suffix = "-";
      suffix.append(coding_token(coding));
      suffix.push_back('"');
      if (tag.size() > suffix.size() + 1 && tag.ends_with(suffix)) {
        tag.resize(tag.size() - suffix.size());
        tag.push_back('"');
        if (tags.named == ContentCoding::identity) tags.named = coding;
        break;
      }
    }
    if (!tags.value.empty()) tags.value += ", ";
    tags.value += tag;
    if (comma == std::string_view::npos) break;
    condition.remove_prefix(comma + 1);
  }
  return tags;
}

}  // namespace nscd::http
