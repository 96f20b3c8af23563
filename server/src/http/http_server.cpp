#include "http/http_server.hpp"

#include "http/compression.hpp"
#include "http/connection_loop.hpp"

#include <httplib.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <exception>
#include <fstream>
#include <regex>
#include <string>
#include <system_error>
#include <thread>

#include "nscd/api/errors.hpp"

namespace nscd::http {
namespace {

// Longest path served. libstdc++'s std::regex recurses once per character of the path: one
// route match of an 8 KiB path (httplib's bound on the request line) took 4.7 MB of a thread's
// stack, and the stack a thread has touched stays resident (48 threads: +200 MB RSS). The
// paths of this server are a few dozen bytes.
constexpr std::size_t kMaxPathBytes = 512;

std::string join_methods(const std::vector<std::string>& methods) {
  std::string text;
  for (const std::string& method : methods) {
    if (!text.empty()) text += ", ";
    text += method;
  }
  return text;
}

// Debian's libcpp-httplib0.11 is compiled with a listen backlog of 5 (CPPHTTPLIB_LISTEN_BACKLOG):
// 50 clients connecting at once overflow it, their SYNs are dropped (a 1 s retransmission) and
// some connections are reset. listen() on a listening socket only sets its backlog anew, so
// find httplib's socket (the one listening on our port) and give it the system's maximum.
bool widen_listen_backlog(int port) {
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/proc/self/fd", error)) {
    int fd = -1;
    const std::string name = entry.path().filename().string();
    if (std::from_chars(name.data(), name.data() + name.size(), fd).ec != std::errc()) continue;
    int listening = 0;
    socklen_t length = sizeof listening;
    if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &length) != 0 || !listening) {
      continue;
    }
    sockaddr_storage address{};
    length = sizeof address;
    if (::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) continue;
    const in_port_t network_port =
        address.ss_family == AF_INET    ? reinterpret_cast<sockaddr_in*>(&address)->sin_port
        : address.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&address)->sin6_port
                                        : 0;
    if (ntohs(network_port) == port) return ::listen(fd, SOMAXCONN) == 0;
  }
  return false;
}

void write_problem(httplib::Response& res, int status, std::string_view detail) {
  res.status = status;
  res.set_content(api::problem_json(status, api::status_title(status), detail).dump(),
                  std::string(api::kProblemContentType).c_str());
}

// A refusal sent before the body is read: the connection is closed after it (see
// HalfCloseSafeServer), since the unread body would otherwise be read as the next request.
void refuse_and_close(httplib::Response& res, int status, std::string_view detail) {
  write_problem(res, status, detail);
  res.set_header("Connection", "close");
}

// Range headers are ignored (RFC 9110 section 14.2 allows it): httplib 0.11 applies them to
// every response, so a problem document came out cut ("bytes=0-1") or wrapped in
// multipart/byteranges, an API answer cut but still 200, and a static file's 416 without a
// problem body. The Request is httplib's own non-const object; it reads the ranges later.
void ignore_ranges(const httplib::Request& req) {
  auto& request = const_cast<httplib::Request&>(req);
  request.ranges.clear();
  request.headers.erase("Range");  // httplib would still answer 206 to a static file
}

// Checked before any route is matched (see kMaxPathBytes).
bool refuse_unservable_path(const httplib::Request& req, httplib::Response& res) {
  if (req.path.size() > kMaxPathBytes) {
    refuse_and_close(res, 414,
                     "the path is longer than " + std::to_string(kMaxPathBytes) + " bytes");
    return true;
  }
  // httplib decodes %00 into the path, and opens a static file by its C string: /index.html%00.js
  // was served as index.html with the type of a script. No path of this server has a NUL.
  if (req.path.find('\0') != std::string::npos) {
    refuse_and_close(res, 400, "the path contains a NUL byte");
    return true;
  }
  return false;
}

// Any Transfer-Encoding, not only chunked: httplib 0.11 would read a chunked body without
// bound, and decodes no other (with "identity" and no Content-Length a POST /runs was read as
// an empty body, queueing the paper's run). `limit` is the body limit of the request's route.
bool refuse_transfer_encoding(const httplib::Request& req, httplib::Response& res,
                              std::size_t limit) {
  if (!req.has_header("Transfer-Encoding")) return false;
  refuse_and_close(res, 411,
                   (contains_token(req.get_header_value("Transfer-Encoding"), "chunked")
                        ? std::string("chunked request bodies are not accepted")
                        : "request bodies with a Transfer-Encoding are not accepted") +
                       "; send a Content-Length (at most " + std::to_string(limit) + " bytes)");
  return true;
}

// httplib reads the first of several Content-Length headers; RFC 9112 section 6.3: the
// framing is invalid, answer 400 and close.
bool refuse_several_content_lengths(const httplib::Request& req, httplib::Response& res) {
  if (req.get_header_value_count("Content-Length") <= 1) return false;
  refuse_and_close(res, 400, "the request has several Content-Length headers");
  return true;
}

// A Content-Length that is not a number, or announces more than `limit` bytes.
bool refuse_content_length(const httplib::Request& req, httplib::Response& res, std::size_t limit) {
  if (!req.has_header("Content-Length")) return false;
  const std::string value = req.get_header_value("Content-Length");
  const bool digits =
      !value.empty() && value.size() <= 19 &&
      std::all_of(value.begin(), value.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
  if (digits && std::stoull(value) <= limit) return false;
  refuse_and_close(res, digits ? 413 : 400,
                   digits ? "the body is longer than " + std::to_string(limit) + " bytes"
                          : "the Content-Length header is not a number");
  return true;
}

// httplib reads a body for POST, PUT, PATCH, DELETE and PRI only: the body of a GET would be
// read as the next request on the connection (a POST /runs smuggled in it was served). No
// route here takes one. Called once refuse_content_length() has passed the header.
bool refuse_body_of_bodiless_method(const httplib::Request& req, httplib::Response& res) {
  if (!req.has_header("Content-Length")) return false;
  const bool body_is_read = req.method == "POST" || req.method == "PUT" || req.method == "PATCH" ||
                            req.method == "DELETE";
  if (body_is_read || std::stoull(req.get_header_value("Content-Length")) == 0) return false;
  refuse_and_close(res, 400, "a " + req.method + " request must not have a body");
  return true;
}

// A body held in memory, handed to httplib as a sized content provider: httplib compresses a
// text/* body it is given with set_content (at brotli's slowest quality, and a second time if
// this layer had compressed it), but it sends a sized provider's bytes as they are.
void write_body(std::shared_ptr<const std::string> body, const std::string& content_type,
                httplib::Response& res) {
  const std::size_t size = body->size();
  res.set_content_provider(
      size, content_type,
      [body = std::move(body)](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        return sink.write(body->data() + offset, length);
      });
}

// Copies a handler's Response into httplib's, in `coding` when the body is worth compressing;
// a file body is streamed from an open stream, which keeps the file readable even if it is
// deleted meanwhile. `named`: the coding whose ETag the request's condition named.
void write_response(Response value, ContentCoding coding, ContentCoding named,
                    const std::string& target, CompressedBodies& cache, httplib::Response& res) {
  res.status = value.status;
  const bool compressible = !value.file && is_compressible_type(value.content_type);
  if (compressible && (value.status == 200 || value.status == 304)) {
    value.headers.emplace_back("Vary", "Accept-Encoding");
  }
  ContentCoding used = ContentCoding::identity;
  if (compressible && coding != ContentCoding::identity && value.status == 200 &&
      value.body.size() >= kMinCompressedBytes) {
    if (std::optional<std::string> compressed = cache.compress(target, value.body, coding)) {
      value.body = *std::move(compressed);
      used = coding;
    }
  }
  // A 304 names the representation the client holds, the one its condition named.
  const ContentCoding tagged = value.status == 304 ? named : used;
  for (auto& [name, header_value] : value.headers) {
    if (lower(name) == "etag") header_value = coded_etag(header_value, tagged);
    res.set_header(name, header_value);
  }
  if (used != ContentCoding::identity) {
    res.set_header("Content-Encoding", std::string(coding_token(used)));
  }
  if (!value.file) {
    if (value.body.empty() && (value.status == 204 || value.status == 304)) return;
    // Only successes: httplib's error handler takes a refusal without a body for its own.
    if (compressible && value.status == 200 && !value.body.empty()) {
      write_body(std::make_shared<const std::string>(std::move(value.body)), value.content_type,
                 res);
    } else {
      res.set_content(value.body, value.content_type.c_str());
    }
    return;
  }
  auto stream = std::make_shared<std::ifstream>(*value.file, std::ios::binary);
  std::error_code error;
  const auto size = std::filesystem::file_size(*value.file, error);
  if (!*stream || error) {
    write_problem(res, 404, "the file is gone");
    return;
  }
  res.set_content_provider(
      static_cast<std::size_t>(size), value.content_type,
      [stream](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
        constexpr std::size_t kChunk = std::size_t{64} * 1024;
        std::string buffer(std::min(length, kChunk), '\0');
        stream->seekg(static_cast<std::streamoff>(offset));
        stream->read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        const std::streamsize got = stream->gcount();
        if (got <= 0) return false;
        return sink.write(buffer.data(), static_cast<std::size_t>(got));
      });
}

// The boundary: a handler's exception becomes a 500 problem, never a crash or a hang.
void serve(const Handler& handler, const httplib::Request& req, std::vector<std::string> params,
           CompressedBodies& cache, httplib::Response& res) {
  try {
    Request request;
    request.method = req.method;
    request.path = req.path;
    request.path_params = std::move(params);
    for (const auto& [name, value] : req.params) request.query.emplace(name, value);
    for (const auto& [name, value] : req.headers) request.headers.emplace(lower(name), value);
    request.body = req.body;
    const ContentCoding coding = negotiate_coding(request.header("accept-encoding").value_or(""));
    // The routes know their identity's ETag only.
    ContentCoding named = ContentCoding::identity;
    for (const char* condition : {"if-none-match", "if-match"}) {
      const auto it = request.headers.find(condition);
      if (it == request.headers.end()) continue;
      IdentityTags tags = identity_tags(it->second);
      it->second = std::move(tags.value);
      if (named == ContentCoding::identity) named = tags.named;
    }
    write_response(handler(request), coding, named, req.target, cache, res);
  } catch (const std::exception& error) {
    write_problem(res, 500, std::string("internal error: ") + error.what());
  } catch (...) {
    write_problem(res, 500, "internal error");
  }
}

// What the observer of the request being served on this thread is told: httplib serves a
// request on one thread, from its pre-routing handler to its logger.
struct RequestInFlight {
  std::chrono::steady_clock::time_point start;
  std::string route;  ///< empty until a route's handler runs
};
thread_local RequestInFlight request_in_flight;

}  // namespace

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::optional<std::string> Request::header(std::string_view lower_case_name) const {
  const auto it = headers.find(std::string(lower_case_name));
  if (it == headers.end()) return std::nullopt;
  return it->second;
}

std::optional<std::string> Request::query_param(std::string_view name) const {
  const auto it = query.find(std::string(name));
  if (it == query.end()) return std::nullopt;
  return it->second;
}

Response problem_response(int status, std::string_view detail) {
  Response response;
  response.status = status;
  response.content_type = std::string(api::kProblemContentType);
  response.body = api::problem_json(status, api::status_title(status), detail).dump();
  return response;
}

Response json_response(int status, std::string body) {
  Response response;
  response.status = status;
  response.body = std::move(body);
  return response;
}

class HttpServer::Impl {
 public:
  struct CompiledRoute {
    std::string method;
    std::regex pattern;
    Handler handler;
    std::size_t max_body_bytes = 0;  ///< 0: the server's
  };

  HalfCloseSafeServer server;
  std::vector<CompiledRoute> compiled;
  /// The compressed bodies of large answers (64 MiB of them at most).
  mutable CompressedBodies compressed{std::size_t{64} << 20};
  bool any_body_limit = false;   ///< a route has a limit of its own
  std::size_t largest_body = 0;  ///< httplib's payload limit: the largest of all

  // The longest body a request may send: its route's limit, else `fallback`.
  std::size_t body_limit(const std::string& method, const std::string& path,
                         std::size_t fallback) const {
    if (!any_body_limit) return fallback;
    for (const CompiledRoute& route : compiled) {
      if (route.method == method && std::regex_match(path, route.pattern)) {
        return route.max_body_bytes > 0 ? route.max_body_bytes : fallback;
      }
    }
    return fallback;
  }

  // The methods of the routes whose pattern matches `path`, for 405 and Allow.
  std::vector<std::string> methods_for(const std::string& path) const {
    std::vector<std::string> methods;
    for (const CompiledRoute& route : compiled) {
      if (std::regex_match(path, route.pattern) &&
          std::find(methods.begin(), methods.end(), route.method) == methods.end()) {
        methods.push_back(route.method);
      }
    }
    if (std::find(methods.begin(), methods.end(), "GET") != methods.end()) {
      methods.push_back("HEAD");
    }
    return methods;
  }

  // No route of the request's method matches its path: 405 with Allow if a route of another
  // method does, else 404.
  void write_no_route(const httplib::Request& req, httplib::Response& res) const {
    const std::vector<std::string> allowed = methods_for(req.path);
    if (allowed.empty()) {
      write_problem(res, 404, "nothing at " + req.path);
    } else {
      write_problem(res, 405, req.method + " is not allowed on " + req.path);
      res.set_header("Allow", join_methods(allowed));
    }
  }

  // A POST without Content-Length nor Transfer-Encoding has no body (RFC 9112 section 6.3),
  // but httplib 0.11 would wait for one until its read timeout: such a request is served here,
  // before httplib tries to read. False for any other request.
  bool serve_bodiless_request(const httplib::Request& req, httplib::Response& res) const {
    if (req.has_header("Content-Length") ||
        (req.method != "POST" && req.method != "PUT" && req.method != "PATCH")) {
      return false;
    }
    std::smatch match;
    for (const CompiledRoute& route : compiled) {
      if (route.method == req.method && std::regex_match(req.path, match, route.pattern)) {
        std::vector<std::string> params;
        for (std::size_t i = 1; i < match.size(); ++i) params.push_back(match[i].str());
        serve(route.handler, req, std::move(params), compressed, res);
        return true;
      }
    }
    write_no_route(req, res);
    return true;
  }
};

HttpServer::HttpServer(HttpOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  configure_connections();
  install_pre_routing();
  install_expect_continue();
  install_error_handlers();
  install_logger();
}

void HttpServer::configure_connections() {
  httplib::Server& server = impl_->server;
  const int threads = std::max(1, options_.threads);
  server.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(threads));
  };
  server.set_payload_max_length(options_.max_body_bytes);
  impl_->largest_body = options_.max_body_bytes;
  server.set_keep_alive_timeout(5);
  // httplib closes a kept-alive connection after 5 requests by default: a polling page or a
  // script pays a new connection every fifth request. A bound still rotates the connections
  // over the thread pool when there are more clients than threads.
  server.set_keep_alive_max_count(100);
  // Headers and body go out in two writes: without TCP_NODELAY, Nagle's algorithm holds the
  // second until the client's delayed ACK, 40 ms per response on a kept-alive connection.
  server.set_tcp_nodelay(true);
  server.set_read_timeout(10);
  server.set_write_timeout(30);
}

// Before httplib reads a body: refuse the requests whose body would be read wrongly (without
// bound, as the next request, or not at all) or is too long, and close the connection since
// the body is left unread; serve a bodiless POST at once.
void HttpServer::install_pre_routing() {
  impl_->server.set_pre_routing_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        using Outcome = httplib::Server::HandlerResponse;
        request_in_flight = {std::chrono::steady_clock::now(), {}};
        ignore_ranges(req);
        // The path first: body_limit() runs the route patterns over it.
        if (refuse_unservable_path(req, res)) return Outcome::Handled;
        const std::size_t limit = impl_->body_limit(req.method, req.path, options_.max_body_bytes);
        if (refuse_transfer_encoding(req, res, limit) || refuse_several_content_lengths(req, res) ||
            refuse_content_length(req, res, limit) || refuse_body_of_bodiless_method(req, res) ||
            impl_->serve_bodiless_request(req, res)) {
          return Outcome::Handled;
        }
        return Outcome::Unhandled;
      });
}

// A client that asks before sending a body (Expect: 100-continue) is told at once.
void HttpServer::install_expect_continue() {
  impl_->server.set_expect_100_continue_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        // httplib writes this response without adding a Content-Length: set it here.
        const auto refuse = [&res](int status, const std::string& detail) {
          write_problem(res, status, detail);
          res.set_header("Content-Length", std::to_string(res.body.size()));
          res.set_header("Connection", "close");
          return status;
        };
        if (req.has_header("Transfer-Encoding")) {
          return refuse(411, "chunked request bodies are not accepted");
        }
        const std::size_t limit = impl_->body_limit(req.method, req.path, options_.max_body_bytes);
        if (req.get_header_value<std::uint64_t>("Content-Length") > limit) {
          return refuse(413, "the body is longer than " + std::to_string(limit) + " bytes");
        }
        return 100;
      });
}

void HttpServer::install_error_handlers() {
  httplib::Server& server = impl_->server;
  // Every error httplib produces by itself (no route, too long, unparsable) gets the problem
  // envelope; responses of the handlers already carry a body and are left alone.
  server.set_error_handler(httplib::Server::HandlerWithResponse(
      [this](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        if (res.status == 404) {
          impl_->write_no_route(req, res);
          return httplib::Server::HandlerResponse::Handled;
        }
        // httplib's own refusals (an unparsable request, a request line over 8 KiB, a Range it
        // cannot parse) come before the body is read: close, so that it is not read as a
        // request of its own.
        refuse_and_close(res, res.status, "the request could not be served");
        return httplib::Server::HandlerResponse::Handled;
      }));

  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, const std::exception_ptr&) {
        write_problem(res, 500, "internal error");
      });
}

void HttpServer::install_logger() {
  impl_->server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    if (options_.log) options_.log(req.method + " " + req.path + " " + std::to_string(res.status));
    if (options_.observe) {
      RequestInFlight& request = request_in_flight;
      std::string route = std::move(request.route);
      if (route.empty()) route = res.status < 400 ? "static" : "unmatched";
      // A request httplib refused before its pre-routing has no start: 0 seconds.
      const double seconds =
          request.start == std::chrono::steady_clock::time_point{}
              ? 0.0
              : std::chrono::duration<double>(std::chrono::steady_clock::now() - request.start)
                    .count();
      request = {};
      options_.observe({req.method, std::move(route), res.status, seconds});
    }
  });
}

HttpServer::~HttpServer() {
  stop();
}

void HttpServer::add_route(const std::string& method, const std::string& pattern,
                           std::string template_path, const Handler& handler,
                           std::size_t max_body_bytes) {
  routes_.push_back({method, pattern, std::move(template_path)});
  // The guard runs first, for every route alike and on every way in (the bodiless POSTs of
  // the pre-routing too): no handler has to remember it.
  const Handler guarded = [handler, guard = options_.guard,
                           route = routes_.back()](const Request& request) {
    request_in_flight.route = route.template_path;
    if (guard) {
      if (std::optional<Response> refused = guard(request, route)) return *std::move(refused);
    }
    return handler(request);
  };
  impl_->compiled.push_back({method, std::regex(pattern), guarded, max_body_bytes});
  if (max_body_bytes > 0) impl_->any_body_limit = true;
  if (max_body_bytes > impl_->largest_body) {
    // httplib's own bound only backs up the largest limit; the pre-routing handler refuses a
    // body beyond its route's limit by its Content-Length, before it is read.
    impl_->largest_body = max_body_bytes;
    impl_->server.set_payload_max_length(max_body_bytes);
  }

  httplib::Server::Handler adapter = [guarded, cache = &impl_->compressed](
                                         const httplib::Request& req, httplib::Response& res) {
    std::vector<std::string> params;
    for (std::size_t i = 1; i < req.matches.size(); ++i) params.push_back(req.matches[i].str());
    serve(guarded, req, std::move(params), *cache, res);
  };

  httplib::Server& server = impl_->server;
  if (method == "GET") {
    server.Get(pattern, std::move(adapter));
  } else if (method == "POST") {
    server.Post(pattern, std::move(adapter));
  } else if (method == "PUT") {
    server.Put(pattern, std::move(adapter));
  } else if (method == "PATCH") {
    server.Patch(pattern, std::move(adapter));
  } else if (method == "DELETE") {
    server.Delete(pattern, std::move(adapter));
  } else {
    server.Options(pattern, std::move(adapter));
  }
}

Result<int> HttpServer::bind() {
  httplib::Server& server = impl_->server;
  if (!options_.static_dir.empty()) {
    std::error_code error;
    if (std::filesystem::is_directory(options_.static_dir, error)) {
      // httplib refuses paths with ".." and serves index.html for "/".
      server.set_mount_point("/", options_.static_dir.string(), {{"Cache-Control", "no-cache"}});
      // Debian's httplib compresses compressible types with brotli at its slowest quality on
      // every request: 15 s for the 4.8 MB plotting library. With a charset parameter the
      // type is not in httplib's compressible list, and the script goes out as it is.
      server.set_file_extension_and_mimetype_mapping("js", "application/javascript; charset=utf-8");
      server.set_file_extension_and_mimetype_mapping("mjs",
                                                     "application/javascript; charset=utf-8");
    } else if (options_.log) {
      options_.log("no static folder at " + options_.static_dir.string() + "; GET / is 404");
    }
  }
  if (options_.port == 0) {
    port_ = server.bind_to_any_port(options_.host);
  } else {
    port_ = server.bind_to_port(options_.host, options_.port) ? options_.port : -1;
  }
  if (port_ <= 0) {
    return Status::failure("port", "cannot listen on " + options_.host + ":" +
                                       std::to_string(options_.port) +
                                       " (in use, or not an address of this host?)");
  }
  if (!widen_listen_backlog(port_) && options_.log) {
    options_.log("could not widen the listen backlog: connections beyond 5 at once may wait");
  }
  return port_;
}

void HttpServer::run() {
  run_started_ = true;
  if (!stopping_) impl_->server.listen_after_bind();
  run_finished_ = true;
}

bool HttpServer::is_running() const {
  return impl_->server.is_running();
}

void HttpServer::stop() {
  stopping_ = true;
  if (!run_started_) return;
  // run() may not have entered httplib's accept loop yet: stopping before would be lost.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!impl_->server.is_running() && !run_finished_ &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  impl_->server.stop();
}

}  // namespace nscd::http
