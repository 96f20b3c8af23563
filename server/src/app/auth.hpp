// The bearer token of granular-server (--token): with one configured, the mutating endpoints
// need `Authorization: Bearer <token>`, and with --reads token so do the GETs of runs and
// studies (bind_read_handler in route_helpers.hpp); /healthz, /params and the page never do.
#pragma once

#include <optional>

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

/// nullopt when the request may go on (no token configured, or the right one sent); else the
/// 401 to answer, with its WWW-Authenticate challenge.
std::optional<http::Response> check_token(const ApiContext& context, const http::Request& request);

}  // namespace nscd::app
