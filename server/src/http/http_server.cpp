#include "http/http_server.hpp"

#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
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

std::string lower(std::string_view text) {
  std::string out(text);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string join_methods(const std::vector<std::string>& methods) {
  std::string text;
  for (const std::string& method : methods) {
    if (!text.empty()) text += ", ";
    text += method;
  }
  return text;
}

bool contains_token(std::string_view header_value, std::string_view token) {
  return lower(header_value).find(token) != std::string::npos;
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

// Copies a handler's Response into httplib's; a file body is streamed from an open stream,
// which keeps the file readable even if it is deleted meanwhile.
void write_response(const Response& value, httplib::Response& res) {
  res.status = value.status;
  for (const auto& [name, header_value] : value.headers) res.set_header(name, header_value);
  if (!value.file) {
    if (!value.body.empty() || (value.status != 204 && value.status != 304)) {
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
        constexpr std::size_t kChunk = 64 * 1024;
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
           httplib::Response& res) {
  try {
    Request request;
    request.method = req.method;
    request.path = req.path;
    request.path_params = std::move(params);
    for (const auto& [name, value] : req.params) request.query.emplace(name, value);
    for (const auto& [name, value] : req.headers) request.headers.emplace(lower(name), value);
    request.body = req.body;
    write_response(handler(request), res);
  } catch (const std::exception& error) {
    write_problem(res, 500, std::string("internal error: ") + error.what());
  } catch (...) {
    write_problem(res, 500, "internal error");
  }
}

}  // namespace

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

  httplib::Server server;
  std::vector<CompiledRoute> compiled;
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
};

HttpServer::HttpServer(HttpOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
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

  // Before httplib reads a body: refuse the chunked ones (httplib 0.11 would read them without
  // bound) and announced lengths beyond the limit, and close the connection since the body is
  // left unread.
  server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    // Range headers are ignored (RFC 9110 section 14.2 allows it): httplib 0.11 applies them to
    // every response, so a problem document came out cut ("bytes=0-1") or wrapped in
    // multipart/byteranges, an API answer cut but still 200, and a static file's 416 without a
    // problem body. The Request is httplib's own non-const object; it reads the ranges later.
    auto& request = const_cast<httplib::Request&>(req);
    request.ranges.clear();
    request.headers.erase("Range");  // httplib would still answer 206 to a static file
    // Before any route is matched (see kMaxPathBytes); closed like the refusals below, since a
    // body would be left unread.
    if (req.path.size() > kMaxPathBytes) {
      write_problem(res, 414,
                    "the path is longer than " + std::to_string(kMaxPathBytes) + " bytes");
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    // httplib decodes %00 into the path, and opens a static file by its C string: /index.html%00.js
    // was served as index.html with the type of a script. No path of this server has a NUL.
    if (req.path.find('\0') != std::string::npos) {
      write_problem(res, 400, "the path contains a NUL byte");
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    // The body limit of the route the request goes to.
    const std::size_t limit = impl_->body_limit(req.method, req.path, options_.max_body_bytes);
    // Any Transfer-Encoding, not only chunked: httplib decodes no other, and with "identity"
    // and no Content-Length a POST /runs was read as an empty body, queueing the paper's run.
    if (req.has_header("Transfer-Encoding")) {
      write_problem(res, 411,
                    (contains_token(req.get_header_value("Transfer-Encoding"), "chunked")
                         ? std::string("chunked request bodies are not accepted")
                         : "request bodies with a Transfer-Encoding are not accepted") +
                        "; send a Content-Length (at most " + std::to_string(limit) + " bytes)");
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    // httplib reads the first of several Content-Length headers; RFC 9112 section 6.3: the
    // framing is invalid, answer 400 and close.
    if (req.get_header_value_count("Content-Length") > 1) {
      write_problem(res, 400, "the request has several Content-Length headers");
      res.set_header("Connection", "close");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Content-Length")) {
      const std::string value = req.get_header_value("Content-Length");
      const bool digits = !value.empty() && value.size() <= 19 &&
                          std::all_of(value.begin(), value.end(),
                                      [](unsigned char c) { return std::isdigit(c) != 0; });
      if (!digits || std::stoull(value) > limit) {
        write_problem(res, digits ? 413 : 400,
                      digits ? "the body is longer than " + std::to_string(limit) + " bytes"
                             : "the Content-Length header is not a number");
        res.set_header("Connection", "close");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // A POST without Content-Length nor Transfer-Encoding has no body (RFC 9112 section 6.3),
    // but httplib 0.11 would wait for one until its read timeout: dispatch it here.
    if (!req.has_header("Content-Length") &&
        (req.method == "POST" || req.method == "PUT" || req.method == "PATCH")) {
      std::smatch match;
      for (const Impl::CompiledRoute& route : impl_->compiled) {
        if (route.method == req.method && std::regex_match(req.path, match, route.pattern)) {
          std::vector<std::string> params;
          for (std::size_t i = 1; i < match.size(); ++i) params.push_back(match[i].str());
          serve(route.handler, req, std::move(params), res);
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      const std::vector<std::string> allowed = impl_->methods_for(req.path);
      if (allowed.empty()) {
        write_problem(res, 404, "nothing at " + req.path);
      } else {
        write_problem(res, 405, req.method + " is not allowed on " + req.path);
        res.set_header("Allow", join_methods(allowed));
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // A client that asks before sending a body (Expect: 100-continue) is told at once.
  server.set_expect_100_continue_handler(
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

  // Every error httplib produces by itself (no route, too long, unparsable) gets the problem
  // envelope; responses of the handlers already carry a body and are left alone.
  server.set_error_handler(httplib::Server::HandlerWithResponse(
      [this](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        if (res.status == 404) {
          const std::vector<std::string> allowed = impl_->methods_for(req.path);
          if (!allowed.empty()) {
            write_problem(res, 405, req.method + " is not allowed on " + req.path);
            res.set_header("Allow", join_methods(allowed));
            return httplib::Server::HandlerResponse::Handled;
          }
          write_problem(res, 404, "nothing at " + req.path);
          return httplib::Server::HandlerResponse::Handled;
        }
        write_problem(res, res.status, "the request could not be served");
        return httplib::Server::HandlerResponse::Handled;
      }));

  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        write_problem(res, 500, "internal error");
      });

  server.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    if (options_.log) options_.log(req.method + " " + req.path + " " + std::to_string(res.status));
  });
}

HttpServer::~HttpServer() {
  stop();
}

void HttpServer::add_route(std::string method, std::string pattern, std::string template_path,
                           Handler handler, std::size_t max_body_bytes) {
  impl_->compiled.push_back({method, std::regex(pattern), handler, max_body_bytes});
  if (max_body_bytes > 0) impl_->any_body_limit = true;
  if (max_body_bytes > impl_->largest_body) {
    // httplib's own bound only backs up the largest limit; the pre-routing handler refuses a
    // body beyond its route's limit by its Content-Length, before it is read.
    impl_->largest_body = max_body_bytes;
    impl_->server.set_payload_max_length(max_body_bytes);
  }
  routes_.push_back({method, pattern, std::move(template_path)});

  httplib::Server::Handler adapter = [handler](const httplib::Request& req,
                                               httplib::Response& res) {
    std::vector<std::string> params;
    for (std::size_t i = 1; i < req.matches.size(); ++i) params.push_back(req.matches[i].str());
    serve(handler, req, std::move(params), res);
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
