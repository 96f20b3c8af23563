// The routes of uploaded beds, which a run tilts instead of a rain of its own
// (its parameter "bed"):
//
//   POST   /beds                    upload a bed document: 201 + Location (200 if known)
//   GET    /beds/{id}               the bed's summary
//   GET    /beds/{id}/data.json     the bed document
#pragma once

#include "app/api_context.hpp"
#include "http/http_server.hpp"

namespace nscd::app {

void register_bed_routes(http::HttpServer& server, const ApiContext& context);

}  // namespace nscd::app
