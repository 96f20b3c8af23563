#include "http/connection_loop.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "http/http_server.hpp"

namespace nscd::http {

bool contains_token(std::string_view header_value, std::string_view token) {
  return lower(header_value).find(token) != std::string::npos;
}

namespace detail {

// A client may shut down its write side once its request is written (`nc -N`, HTTP/1.0
// scripts: sendall, shutdown(SHUT_WR), then read): it sends no more, but it still reads.
// httplib 0.11's detail::SocketStream::write() first asks is_writable(), which after the
// select() for writing calls detail::is_socket_alive(): a recv(MSG_PEEK) that takes the
// client's FIN (a read of 0 bytes) for a dead peer. write() then returns -1 without sending,
// after the handler has run: 592 of 600 such requests went unanswered, and each POST /runs of
// them queued a run whose id its client never learned. (Whether the FIN is in before the answer
// is written is a race, hence "often, at random".) This stream is httplib's SocketStream (the
// same timeouts, the same 4 KiB read-ahead) without that check: a client that is really gone
// shows as POLLERR/POLLHUP (a reset) or as the error of send() itself.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(socket_t sock, time_t read_timeout_sec, time_t read_timeout_usec,
                   time_t write_timeout_sec, time_t write_timeout_usec)
      : sock_(sock),
        read_timeout_ms_(milliseconds(read_timeout_sec, read_timeout_usec)),
        write_timeout_ms_(milliseconds(write_timeout_sec, write_timeout_usec)) {}

  bool is_readable() const override { return wait_for(POLLIN, read_timeout_ms_) != 0; }

  // Writable within the write timeout, and not reset. A read side at its end (POLLIN with
  // nothing to read) is not a reason to drop the answer.
  bool is_writable() const override {
    const short events = wait_for(POLLOUT, write_timeout_ms_);
    return (events & POLLOUT) != 0 && (events & (POLLERR | POLLHUP)) == 0;
  }

  ssize_t read(char* ptr, std::size_t size) override {
    if (read_ahead_used_ < read_ahead_size_) {
      const std::size_t count = std::min(size, read_ahead_size_ - read_ahead_used_);
      std::memcpy(ptr, read_ahead_.data() + read_ahead_used_, count);
      read_ahead_used_ += count;
      return static_cast<ssize_t>(count);
    }
    if (!is_readable()) return -1;
    // httplib's line reader asks for one byte at a time: read ahead, as SocketStream does.
    if (size >= read_ahead_.size()) return receive(ptr, size);
    const ssize_t got = receive(read_ahead_.data(), read_ahead_.size());
    if (got <= 0) return got;
    const std::size_t count = std::min(size, static_cast<std::size_t>(got));
    std::memcpy(ptr, read_ahead_.data(), count);
    read_ahead_used_ = count;
    read_ahead_size_ = static_cast<std::size_t>(got);
    return static_cast<ssize_t>(count);
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    ssize_t sent = 0;
    do {
      sent = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    } while (sent < 0 && errno == EINTR);
    return sent;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_and_port(&::getpeername, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_and_port(&::getsockname, ip, port);
  }
  socket_t socket() const override { return sock_; }

 private:
  static int milliseconds(time_t sec, time_t usec) {
    return static_cast<int>(sec * 1000 + usec / 1000);
  }

  // The events of `wanted` (plus POLLERR/POLLHUP) once the socket has one, 0 after
  // `timeout_ms` without any. poll(), not select(): no limit on the descriptor's number.
  short wait_for(short wanted, int timeout_ms) const {
    pollfd descriptor{sock_, wanted, 0};
    int ready = 0;
    do {
      ready = ::poll(&descriptor, 1, timeout_ms);
    } while (ready < 0 && errno == EINTR);
    return ready > 0 ? descriptor.revents : short{0};
  }

  ssize_t receive(char* ptr, std::size_t size) {
    ssize_t got = 0;
    do {
      got = ::recv(sock_, ptr, size, 0);
    } while (got < 0 && errno == EINTR);
    return got;
  }

  // The numeric address and the port, as httplib's detail::get_ip_and_port gives them.
  void address_and_port(int (*get_name)(int, sockaddr*, socklen_t*), std::string& ip,
                        int& port) const {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (get_name(sock_, reinterpret_cast<sockaddr*>(&address), &length) != 0) return;
    if (address.ss_family == AF_INET) {
      port = ntohs(reinterpret_cast<const sockaddr_in*>(&address)->sin_port);
    } else if (address.ss_family == AF_INET6) {
      port = ntohs(reinterpret_cast<const sockaddr_in6*>(&address)->sin6_port);
    } else {
      return;
    }
    std::array<char, NI_MAXHOST> host{};
    if (::getnameinfo(reinterpret_cast<const sockaddr*>(&address), length, host.data(),
                      static_cast<socklen_t>(host.size()), nullptr, 0, NI_NUMERICHOST) == 0) {
      ip = host.data();
    }
  }

  socket_t sock_;
  int read_timeout_ms_;
  int write_timeout_ms_;
  std::array<char, 4096> read_ahead_{};
  std::size_t read_ahead_used_ = 0;
  std::size_t read_ahead_size_ = 0;
};

}  // namespace detail

using detail::ConnectionStream;

HalfCloseSafeServer::HalfCloseSafeServer() {
  // httplib calls the post-routing handler with every final answer (the handlers' ones, its own
  // errors, the 100-continue handler's refusals) just before it writes it, once it has added
  // its own Connection header: the one place that sees whether the answer closes. It is called
  // on the thread that serves the connection, inside process_request(), hence the
  // thread_local. HttpServer must not set another post-routing handler.
  set_post_routing_handler([](const httplib::Request&, httplib::Response& res) {
    answer_closes_connection = contains_token(res.get_header_value("Connection"), "close");
  });
}

bool HalfCloseSafeServer::process_and_close_socket(socket_t sock) {
  bool served = false;
  bool closing_after_answer = false;
  for (std::size_t requests_left = keep_alive_max_count_;
       requests_left > 0 && svr_sock_ != INVALID_SOCKET && next_request_arrives(sock);
       --requests_left) {
    ConnectionStream stream(sock, read_timeout_sec_, read_timeout_usec_, write_timeout_sec_,
                            write_timeout_usec_);
    bool connection_closed = false;
    answer_closes_connection = false;
    served = process_request(stream, requests_left == 1, connection_closed, nullptr);
    closing_after_answer = served && (connection_closed || answer_closes_connection);
    if (!served || closing_after_answer) break;
  }
  if (closing_after_answer) {
    close_after_answer(sock);
  } else {
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
  }
  return served;
}

void HalfCloseSafeServer::close_after_answer(socket_t sock) {
  constexpr auto kLingerTime = std::chrono::milliseconds(150);
  constexpr std::size_t kLingerBytes = std::size_t{1024} * 1024;
  ::shutdown(sock, SHUT_WR);
  const auto deadline = std::chrono::steady_clock::now() + kLingerTime;
  std::array<char, std::size_t{16} * 1024> discarded{};
  std::size_t discarded_bytes = 0;
  while (discarded_bytes < kLingerBytes) {
    const auto left =
        std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd descriptor{sock, POLLIN, 0};
    const int ready = ::poll(&descriptor, 1, static_cast<int>(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) break;
    const ssize_t got = ::recv(sock, discarded.data(), discarded.size(), MSG_DONTWAIT);
    if (got < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
    if (got <= 0) break;  // the client's FIN, or the connection is gone
    discarded_bytes += static_cast<std::size_t>(got);
  }
  ::close(sock);
}

bool HalfCloseSafeServer::next_request_arrives(socket_t sock) const {
  constexpr int kStopCheckMs = 50;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(keep_alive_timeout_sec_);
  for (;;) {
    pollfd descriptor{sock, POLLIN, 0};
    const int ready = ::poll(&descriptor, 1, kStopCheckMs);
    if (ready > 0) return true;
    if (ready < 0 && errno != EINTR) return false;
    if (svr_sock_ == INVALID_SOCKET || std::chrono::steady_clock::now() >= deadline) {
      return false;
    }
  }
}

}  // namespace nscd::http
