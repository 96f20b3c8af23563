// The bearer token of granular-server (--token): with one configured, every route that is not a
// read (GET, HEAD, OPTIONS) needs `Authorization: Bearer <token>` unless kPublicWrites names it
// (guard_writes, the HTTP server's route guard: denied by default, no handler has to ask), and
// with --reads token so do the GETs of runs and studies (bind_read_handler in
// route_helpers.hpp); /healthz, /params and the page never do.
#pragma once

#include <array>
#include <optional>
#include <string_view>

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

/// nullopt when the request may go on (no token configured, or the right one sent); else the
/// 401 to answer, with its WWW-Authenticate challenge.
std::optional<http::Response> check_token(const ApiContext& context, const http::Request& request);

/// The write routes (by their template) that need no token: none. A route belongs here only
/// when an anonymous client must be able to change the service's state with it.
inline constexpr std::array<std::string_view, 0> kPublicWrites{};

/// The route guard of the API: check_token for every route that is not a read and not in
/// kPublicWrites.
std::optional<http::Response> guard_writes(const ApiContext& context, const http::Request& request,
                                           const http::RouteInfo& route);

}  // namespace nscd::app
