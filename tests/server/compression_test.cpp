// The codings of the HTTP layer (server/src/http/compression.hpp) against hand-worked headers,
// and their bodies decoded by zlib and brotli's own decoders.
#include "http/compression.hpp"

#include <brotli/decode.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <string>

namespace {

using nscd::http::coded_etag;
using nscd::http::compress_body;
using nscd::http::ContentCoding;
using nscd::http::identity_tags;
using nscd::http::is_compressible_type;
using nscd::http::negotiate_coding;

std::string gunzip(const std::string& data) {
  z_stream stream{};
  EXPECT_EQ(inflateInit2(&stream, 15 + 16), Z_OK);
  std::string out(1 << 20, '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(inflate(&stream, Z_FINISH), Z_STREAM_END);
  out.resize(stream.total_out);
  inflateEnd(&stream);
  return out;
}

std::string unbrotli(const std::string& data) {
  std::string out(1 << 20, '\0');
  std::size_t size = out.size();
  EXPECT_EQ(BrotliDecoderDecompress(data.size(), reinterpret_cast<const uint8_t*>(data.data()),
                                    &size, reinterpret_cast<uint8_t*>(out.data())),
            BROTLI_DECODER_RESULT_SUCCESS);
  out.resize(size);
  return out;
}

TEST(Compression, TheCodingIsTheClientsBestAccepted) {
  EXPECT_EQ(negotiate_coding(""), ContentCoding::identity);
  EXPECT_EQ(negotiate_coding("identity"), ContentCoding::identity);
  EXPECT_EQ(negotiate_coding("gzip"), ContentCoding::gzip);
  EXPECT_EQ(negotiate_coding("GZip"), ContentCoding::gzip);
  EXPECT_EQ(negotiate_coding("gzip, deflate, br"), ContentCoding::brotli);
  EXPECT_EQ(negotiate_coding("br;q=0.5, gzip"), ContentCoding::gzip);
  EXPECT_EQ(negotiate_coding("br;q=0, gzip;q=0"), ContentCoding::identity);
  EXPECT_EQ(negotiate_coding("gzip ; q=0.8 , br ; q=0.9"), ContentCoding::brotli);
  EXPECT_EQ(negotiate_coding("*"), ContentCoding::brotli);
  EXPECT_EQ(negotiate_coding("*;q=0.3, br;q=0"), ContentCoding::gzip);
  // A malformed q is no acceptance.
  EXPECT_EQ(negotiate_coding("gzip;q=lots"), ContentCoding::identity);
  EXPECT_EQ(negotiate_coding("gzip;q=2"), ContentCoding::identity);
}

TEST(Compression, OnlyTextAndJsonAreCompressed) {
  EXPECT_TRUE(is_compressible_type("application/json; charset=utf-8"));
  EXPECT_TRUE(is_compressible_type("application/problem+json"));
  EXPECT_TRUE(is_compressible_type("text/csv; charset=utf-8"));
  EXPECT_TRUE(is_compressible_type("Text/Plain"));
  EXPECT_FALSE(is_compressible_type("application/x-hdf5"));
  EXPECT_FALSE(is_compressible_type("image/png"));
  EXPECT_FALSE(is_compressible_type(""));
}

TEST(Compression, BodiesDecodeToThemselves) {
  std::string body;
  for (int i = 0; i < 20000; ++i) body += std::to_string(i * 7 % 1013) + ",";
  const auto gzipped = compress_body(body, ContentCoding::gzip);
  ASSERT_TRUE(gzipped);
  EXPECT_LT(gzipped->size(), body.size() / 2);
  EXPECT_EQ(gunzip(*gzipped), body);
  const auto brotlied = compress_body(body, ContentCoding::brotli);
  ASSERT_TRUE(brotlied);
  EXPECT_LT(brotlied->size(), body.size() / 2);
  EXPECT_EQ(unbrotli(*brotlied), body);
  EXPECT_EQ(compress_body(body, ContentCoding::identity), body);
  EXPECT_EQ(gunzip(*compress_body("", ContentCoding::gzip)), "");
}

TEST(Compression, EachCodingHasItsOwnEtag) {
  EXPECT_EQ(coded_etag("\"b418\"", ContentCoding::gzip), "\"b418-gzip\"");
  EXPECT_EQ(coded_etag("W/\"b418\"", ContentCoding::brotli), "W/\"b418-br\"");
  EXPECT_EQ(coded_etag("\"b418\"", ContentCoding::identity), "\"b418\"");
  EXPECT_EQ(coded_etag("unquoted", ContentCoding::gzip), "unquoted");

  // A condition naming coded tags reaches the route with the identity's.
  const auto tags = identity_tags("\"aa-gzip\", W/\"bb\" ,\"cc-br\"");
  EXPECT_EQ(tags.value, "\"aa\", W/\"bb\", \"cc\"");
  EXPECT_EQ(tags.named, ContentCoding::gzip);
  EXPECT_EQ(identity_tags("*").value, "*");
  EXPECT_EQ(identity_tags("*").named, ContentCoding::identity);
  // A tag that is only a suffix stays as it is.
  EXPECT_EQ(identity_tags("\"-gzip\"").value, "\"-gzip\"");
}

TEST(Compression, TheCacheNeverServesAnotherBody) {
  nscd::http::CompressedBodies cache(std::size_t{1} << 20);
  std::string first;
  for (int i = 0; first.size() < 200000; ++i) first += std::to_string(i) + ",";
  std::string second = first;
  second[100] = 'x';  // the same size, another body
  const auto a = cache.compress("/runs/1/series", first, ContentCoding::gzip);
  ASSERT_TRUE(a);
  EXPECT_EQ(gunzip(*a), first);
  EXPECT_EQ(cache.compress("/runs/1/series", first, ContentCoding::gzip), a);
  const auto b = cache.compress("/runs/1/series", second, ContentCoding::gzip);
  ASSERT_TRUE(b);
  EXPECT_EQ(gunzip(*b), second);
  // Each coding its own entry.
  EXPECT_EQ(unbrotli(*cache.compress("/runs/1/series", second, ContentCoding::brotli)), second);

  // Beyond its capacity the cache drops entries but still answers right.
  nscd::http::CompressedBodies small(1000);
  EXPECT_EQ(gunzip(*small.compress("/a", first, ContentCoding::gzip)), first);
  EXPECT_EQ(gunzip(*small.compress("/a", first, ContentCoding::gzip)), first);
}

}  // namespace
