/// @file
/// A connected UDP socket to HOST:PORT (IPv4 or IPv6, resolved with getaddrinfo): one datagram per
/// send, reads wait with a deadline (poll). A connected socket receives only from its peer; an ICMP
/// port-unreachable (no one listening) shows as Closed on the next call. Nothing throws: errors are
/// values with last_error() naming the peer, the call and the errno text.
#pragma once

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <utility>

#include "drivers/io_status.hpp"

namespace pfollow::drivers {

/// A connected UDP socket (move-only; closed by the destructor).
class UdpSocket {
 public:
  UdpSocket() = default;
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;
  UdpSocket(UdpSocket&& o) noexcept
      : fd_(std::exchange(o.fd_, -1)), peer_(std::move(o.peer_)), error_(std::move(o.error_)) {}
  UdpSocket& operator=(UdpSocket&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = std::exchange(o.fd_, -1);
      peer_ = std::move(o.peer_);
      error_ = std::move(o.error_);
    }
    return *this;
  }
  ~UdpSocket() { close(); }

  /// Resolves `host` and connects to `port`. False with last_error() on failure.
  [[nodiscard]] bool open(const std::string& host, int port) {
    close();
    peer_ = host + ":" + std::to_string(port);
    if (port <= 0 || port > 65535) return fail("port out of range");
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    const int g = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
    if (g != 0) return fail(std::string("getaddrinfo: ") + ::gai_strerror(g));
    std::string err = "no address";
    for (addrinfo* a = res; a != nullptr; a = a->ai_next) {
      const int fd =
          ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
      if (fd < 0) {
        err = std::string("socket: ") + std::strerror(errno);
        continue;
      }
      if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) {
        fd_ = fd;
        break;
      }
      err = std::string("connect: ") + std::strerror(errno);
      ::close(fd);
    }
    ::freeaddrinfo(res);
    if (fd_ < 0) return fail(err);
    error_.clear();
    return true;
  }

  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] const std::string& peer() const noexcept { return peer_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return error_; }
  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  /// Sends one datagram.
  [[nodiscard]] IoStatus send(const std::uint8_t* data, std::size_t n) {
    if (fd_ < 0) return status(IoStatus::Closed, "send: socket not open");
    for (;;) {
      const ssize_t w = ::send(fd_, data, n, MSG_NOSIGNAL);
      if (w == static_cast<ssize_t>(n)) return IoStatus::Ok;
      if (w >= 0) return status(IoStatus::Error, "send: datagram truncated");
      if (errno == EINTR) continue;
      return errno_status("send");
    }
  }

  /// Receives one datagram (truncated to `cap`), waiting at most `timeout_ms` (0: do not wait).
  [[nodiscard]] IoStatus receive(std::uint8_t* buf, std::size_t cap, std::size_t& n,
                                 int timeout_ms) {
    n = 0;
    if (fd_ < 0) return status(IoStatus::Closed, "receive: socket not open");
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      const ssize_t r = ::recv(fd_, buf, cap, 0);
      if (r >= 0) {
        n = static_cast<std::size_t>(r);
        return IoStatus::Ok;
      }
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return errno_status("recv");
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() < 0) return IoStatus::Timeout;
      pollfd p{fd_, POLLIN, 0};
      const int k = ::poll(&p, 1, static_cast<int>(left.count()));
      if (k < 0 && errno != EINTR) return errno_status("poll");
      if (k == 0 && Clock::now() >= deadline) return IoStatus::Timeout;
    }
  }

 private:
  using Clock = std::chrono::steady_clock;
  bool fail(const std::string& what) {
    error_ = peer_ + ": " + what;
    return false;
  }
  IoStatus status(IoStatus s, const std::string& what) {
    error_ = peer_ + ": " + what;
    return s;
  }
  IoStatus errno_status(const char* call) {
    const bool refused = errno == ECONNREFUSED;
    error_ = peer_ + ": " + call + ": " + std::strerror(errno);
    return refused ? IoStatus::Closed : IoStatus::Error;
  }

  int fd_ = -1;
  std::string peer_;
  std::string error_;
};

}  // namespace pfollow::drivers
