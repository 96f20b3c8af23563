// The HTTP layer of granular-server, and the only code that knows cpp-httplib.
//
// Handlers are plain functions from a Request to a Response value: they never see httplib's
// types and never throw (an exception that escapes one anyway is caught at the boundary and
// answered with a 500 problem). Routes and the static mount are registered before run(), and
// the table is fixed from then on (routes() exposes it, so a test can check that each route is
// documented in api/openapi.yaml).
//
// What the layer answers by itself, always as application/problem+json (SPEC section 4):
// - 404 for a path no route matches (and no static file), 405 with Allow for a path that a
//   route of another method matches;
// - 413 for a body longer than max_body_bytes, or than the limit of its route (httplib reads
//   no more than the largest of them);
// - 411 for a body sent with any Transfer-Encoding (httplib 0.11 does not bound chunked ones),
//   400 for several Content-Length headers or a NUL in the path, 414 for a path over 512
//   bytes;
// - 400 for a GET, HEAD or OPTIONS with a body (httplib would read that body as the next
//   request);
// - 400 for a request httplib cannot parse, 500 for a handler that threw.
// The refusals above that come before the body is read (411, 413, 414, the 400s for the
// Content-Length headers, the NUL and a GET's body, and httplib's own refusals but 404 and
// 405) say Connection: close, and so does httplib's answer to
// the last request a connection may carry and to a request that asks to close. After any
// answer that says Connection: close the connection serves no further request (httplib 0.11
// alone kept reading, and served a refused request's body, arriving later, as a request of its
// own: request smuggling). The server then sends its FIN, reads and discards what the client
// still sends until the client closes too, for at most 150 ms and 1 MiB (so that closing with
// unread bytes does not reset the connection and destroy the answer), and closes; it ends the
// connection after the answer to an HTTP/1.0 request the same way.
// Range headers are ignored. The listen backlog is widened from httplib's 5 to SOMAXCONN.
// A client that shuts down its write side once its request is written (`nc -N`, HTTP/1.0
// scripts) still gets its answer: httplib 0.11 dropped it, taking the read side's end for a
// dead peer; the connections are served through a socket stream of this layer instead.
// Handlers must not do slow work: simulations go to the worker pool.
#pragma once

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "nscd/status.hpp"

namespace nscd::http {

struct Request {
  std::string method;  ///< "GET", "POST", ... (HEAD is served by the GET routes)
  std::string path;    ///< without the query string
  /// The capture groups of the route's pattern, in order (e.g. the run id).
  std::vector<std::string> path_params;
  /// Query parameters; a parameter given twice keeps its first value.
  std::map<std::string, std::string> query;
  /// Request headers, names in lower case.
  std::map<std::string, std::string> headers;
  std::string body;

  std::optional<std::string> header(std::string_view lower_case_name) const;
  std::optional<std::string> query_param(std::string_view name) const;
};

struct Response {
  int status = 200;
  /// The charset parameter (meaningless for JSON, RFC 8259) keeps Debian's httplib, built with
  /// brotli, from compressing every answer at brotli's slowest quality: 2.5 s for the 1 MB
  /// network document of a paper-size run, against 0.08 s sent as it is.
  std::string content_type = "application/json; charset=utf-8";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  /// When set, the body is this file, streamed (the `body` field is ignored).
  std::optional<std::filesystem::path> file;
};

using Handler = std::function<Response(const Request&)>;

/// One registered route. `pattern` is an ECMAScript regular expression over the whole path
/// (e.g. "/runs/([^/]+)"); `template_path` is its OpenAPI spelling ("/runs/{id}").
struct RouteInfo {
  std::string method;
  std::string pattern;
  std::string template_path;
};

/// Asked before a route's handler with the request and the route it matched: an answer it gives
/// (a refusal) is sent instead of the handler's; nullopt lets the handler answer.
using RouteGuard = std::function<std::optional<Response>(const Request&, const RouteInfo&)>;

/// One answered request, for the metrics.
struct RequestRecord {
  std::string method;
  /// The route's RouteInfo::template_path; "static" for a file of the static folder,
  /// "unmatched" for a request no route nor file served.
  std::string route;
  int status = 0;
  /// From the request's headers (the pre-routing) to its answer's last byte.
  double seconds = 0;
};

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0 picks a free port
  /// Longest request body accepted, in bytes.
  std::size_t max_body_bytes = std::size_t{64} * 1024;
  /// Folder served at "/" (index.html for "/"); empty or missing: no static files.
  std::filesystem::path static_dir;
  /// Threads that serve connections.
  int threads = 8;
  /// The policy every route passes first (the token of the writes); empty: none.
  RouteGuard guard;
  /// Where one line per request goes (method, path, status, milliseconds); may be empty.
  /// Query strings and headers are not logged (no token ends up in a log).
  std::function<void(const std::string&)> log;
  /// Told of every answered request, after its answer is written; may be empty.
  std::function<void(const RequestRecord&)> observe;
};

/// A JSON problem response (RFC 9457), e.g. problem(404, "no run 'x'").
Response problem_response(int status, std::string_view detail);
/// A JSON response of `status`.
Response json_response(int status, std::string body);

/// `text` in ASCII lower case: header names and media types compare without case (RFC 9110).
std::string lower(std::string_view text);

class HttpServer {
 public:
  explicit HttpServer(HttpOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Registers a route; only before bind(). Routes are tried in registration order.
  /// `max_body_bytes`: the longest body of this route, 0 for HttpOptions::max_body_bytes.
  void add_route(const std::string& method, const std::string& pattern, std::string template_path,
                 const Handler& handler, std::size_t max_body_bytes = 0);
  const std::vector<RouteInfo>& routes() const { return routes_; }

  /// Binds and listens on the socket (connections queue from then on); returns the port.
  Result<int> bind();
  /// Accepts and serves connections until stop(); blocks. Call after bind().
  void run();
  /// True once run() accepts connections.
  bool is_running() const;
  /// Stops accepting, finishes the requests in flight and makes run() return. Thread-safe.
  void stop();

  int port() const { return port_; }

 private:
  class Impl;

  // The stages of the constructor, in order.
  /// Threads, keep-alive, timeouts and httplib's bound on bodies.
  void configure_connections();
  /// The refusals that come before a body is read, and the dispatch of bodiless POSTs.
  void install_pre_routing();
  /// The answer to Expect: 100-continue.
  void install_expect_continue();
  /// The problem envelope of httplib's own errors, and the 500 of an escaped exception.
  void install_error_handlers();
  /// The log line and the observer of every answered request.
  void install_logger();

  HttpOptions options_;
  std::vector<RouteInfo> routes_;
  std::unique_ptr<Impl> impl_;
  int port_ = 0;
  std::atomic<bool> run_started_{false};
  std::atomic<bool> run_finished_{false};
  std::atomic<bool> stopping_{false};
};

}  // namespace nscd::http
