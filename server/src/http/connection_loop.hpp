// The connection loop of granular-server's HTTP layer: httplib 0.11's own loop over the requests
// of a connection (Server::process_and_close_socket), overridden for two faults of that
// version. It is written for Debian bookworm's libcpp-httplib 0.11.4, the dependency, and
// tests/server/http_transport_test.cpp names that version, so that an upgrade shows at once
// that this file must be looked at again.
//
// 1. A half-closed client gets no answer. httplib's SocketStream::is_writable() asks
//    detail::is_socket_alive() (added by yhirose/cpp-httplib#1373, in 0.11.x), a
//    recv(MSG_PEEK) that takes the client's FIN for a dead peer. The override can go once
//    upstream's SocketStream no longer treats the end of the read side as a dead connection
//    (#1373's own description leaves half-close detection open; no upstream release is known
//    here to have changed it).
// 2. Request smuggling: httplib's loop goes on reading after an answer that says
//    Connection: close, so the unread body of a refused request is served as a request of its
//    own. The override can go once upstream ends a connection after any such answer.
//
// Only http_server.cpp and the HTTP tests include this header (httplib.h's <resolv.h>, see
// server/CMakeLists.txt).
#pragma once

#include <httplib.h>

#include <string_view>

namespace nscd::http {

/// Whether a header's comma-separated value holds `token` (compared without case).
bool contains_token(std::string_view header_value, std::string_view token);

// httplib::Server with each connection served through a ConnectionStream. httplib's accept loop
// hands every accepted socket to the virtual process_and_close_socket() (httplib's SSLServer
// overrides it too); this override is httplib 0.11's own loop (process_and_close_socket and
// detail::process_server_socket_core: at most keep_alive_max_count_ requests, the last one
// answered with Connection: close, none once the server stops, then shutdown and close) with
// the stream changed, and with an end after every answer that says Connection: close. A new
// stream per request, as there, so what httplib read ahead beyond a request (a pipelined one) is
// still dropped with it.
//
// Request smuggling: httplib's loop only ends after the request asked for it (its Connection:
// close, or HTTP/1.0). The refusals of HttpServer (411 for a Transfer-Encoding, 400 for several
// Content-Length headers, 413, 414...) answer before the body is read and say Connection: close;
// httplib kept reading anyway, and a body that came in a later TCP segment was parsed and served
// as the next request (a chunked POST answered 411, then the POST /runs its "body" held answered
// 202 and queued a run). So the loop stops after an answer that says Connection: close,
// whoever set it (a refusal, httplib for the last request of keep_alive_max_count_ or for a
// request that asked to close; or after an HTTP/1.0 answer), and the rest of the connection is
// discarded, never parsed.
class HalfCloseSafeServer final : public httplib::Server {
 public:
  HalfCloseSafeServer();

 private:
  // Whether the answer httplib wrote last on this thread says Connection: close.
  static inline thread_local bool answer_closes_connection = false;

  bool process_and_close_socket(socket_t sock) override;

  // Closes a connection whose client may still be sending (the unread body of a refused
  // request). close() with unread bytes in the receive buffer, or with more arriving, sends a
  // TCP reset, and a reset can destroy the answer before the client has read it (RFC 9112
  // section 9.6). So send the FIN first (the answer is all written), then read and discard what
  // comes until the client closes too, for at most kLingerTime and kLingerBytes: a bound on
  // what a client that keeps sending costs a thread. Nothing read here is ever parsed.
  static void close_after_answer(socket_t sock);

  // httplib's detail::keep_alive(): true once the connection has something to read (a request,
  // or its end: process_request() then returns false), false after keep_alive_timeout_sec_ of
  // silence. Also false once the server stops (httplib waited out the timeout): stop() joins
  // this thread.
  bool next_request_arrives(socket_t sock) const;
};

}  // namespace nscd::http
