#include "app/auth.hpp"

#include <cstddef>
#include <string>
#include <string_view>

namespace nscd::app {
namespace {

// Constant-time comparison, so the token cannot be guessed byte by byte from timings.
bool same_secret(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  }
  return diff == 0;
}

}  // namespace

std::optional<http::Response> check_token(const ApiContext& context, const http::Request& request) {
  if (context.token.empty()) return std::nullopt;
  const std::string header = request.header("authorization").value_or("");
  // The scheme's name is case-insensitive (RFC 9110 section 11.1), the token is not.
  const std::string prefix = "bearer ";
  if (header.size() > prefix.size() && http::lower(header.substr(0, prefix.size())) == prefix &&
      same_secret(header.substr(prefix.size()), context.token)) {
    return std::nullopt;
  }
  http::Response response =
      http::problem_response(401, header.empty() ? "this endpoint needs an Authorization: "
                                                   "Bearer header"
                                                 : "the bearer token is not valid");
  response.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"granular-server\"");
  return response;
}

std::optional<http::Response> guard_writes(const ApiContext& context, const http::Request& request,
                                           const http::RouteInfo& route) {
  const std::string& method = route.method;
  if (method == "GET" || method == "HEAD" || method == "OPTIONS") return std::nullopt;
  for (const std::string_view open : kPublicWrites) {
    if (route.template_path == open) return std::nullopt;
  }
  return check_token(context, request);
}

}  // namespace nscd::app
