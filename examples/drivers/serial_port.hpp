/// @file
/// A raw POSIX serial port (termios): 8 data bits, no parity, 1 stop bit, no flow control, no line
/// discipline, opened exclusively (TIOCEXCL) and flushed on open. Reads wait with a deadline (poll)
/// and never block longer; writes finish within a deadline. Generic: the VISCA pan/tilt driver and
/// serial robot bases use it; a pseudo-terminal's slave side works as well as a USB adapter.
///
/// Errors are values: open() returns false and read/write an IoStatus, with last_error() naming the
/// device, the call and the errno text. Nothing throws.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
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

/// Settings of a serial port.
struct SerialConfig {
  std::string device = "/dev/ttyUSB0";
  int baud = 9600;  ///< one of 1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200
};

/// termios speed constant of `baud`; B0 if unsupported.
[[nodiscard]] inline speed_t serial_speed(int baud) noexcept {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    default:
      return B0;
  }
}

/// An open serial port (move-only; closed by the destructor).
class SerialPort {
 public:
  SerialPort() = default;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  SerialPort(SerialPort&& o) noexcept
      : fd_(std::exchange(o.fd_, -1)), device_(std::move(o.device_)), error_(std::move(o.error_)) {}
  SerialPort& operator=(SerialPort&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = std::exchange(o.fd_, -1);
      device_ = std::move(o.device_);
      error_ = std::move(o.error_);
    }
    return *this;
  }
  ~SerialPort() { close(); }

  /// Opens `config.device` raw 8N1 at `config.baud`, exclusive, input and output flushed. False
  /// with last_error() on failure (unsupported baud, no such device, busy, not a terminal).
  [[nodiscard]] bool open(const SerialConfig& config) {
    close();
    device_ = config.device;
    const speed_t speed = serial_speed(config.baud);
    if (speed == B0) return fail("unsupported baud rate " + std::to_string(config.baud));
    const int fd = ::open(config.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return fail_errno("open");
    fd_ = fd;
    if (::ioctl(fd_, TIOCEXCL) != 0) return fail_close("ioctl(TIOCEXCL)");
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) return fail_close("tcgetattr");
    ::cfmakeraw(&tio);
    tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS | CSIZE);
    tio.c_cflag |= CS8 | CLOCAL | CREAD;
    tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0)
      return fail_close("cfsetspeed");
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) return fail_close("tcsetattr");
    if (::tcflush(fd_, TCIOFLUSH) != 0) return fail_close("tcflush");
    error_.clear();
    return true;
  }

  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] int fd() const noexcept { return fd_; }
  [[nodiscard]] const std::string& device() const noexcept { return device_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return error_; }

  void close() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  /// Discards unread input.
  void flush_input() noexcept {
    if (fd_ >= 0) (void)::tcflush(fd_, TCIFLUSH);
  }

  /// Writes all `n` bytes within `timeout_ms`. Timeout if the port would not take them in time.
  [[nodiscard]] IoStatus write_all(const std::uint8_t* data, std::size_t n, int timeout_ms) {
    if (fd_ < 0) return closed_status("write: port not open");
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    std::size_t done = 0;
    while (done < n) {
      const ssize_t w = ::write(fd_, data + done, n - done);
      if (w > 0) {
        done += static_cast<std::size_t>(w);
        continue;
      }
      if (w < 0 && errno == EINTR) continue;
      if (w < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return errno_status("write");
      const IoStatus p = wait(POLLOUT, deadline);
      if (p != IoStatus::Ok) return p;
    }
    return IoStatus::Ok;
  }

  /// Reads what is available, up to `cap` bytes, waiting at most `timeout_ms` for the first byte
  /// (0: do not wait). `n` is the count read; Timeout if none came.
  [[nodiscard]] IoStatus read_some(std::uint8_t* buf, std::size_t cap, std::size_t& n,
                                   int timeout_ms) {
    n = 0;
    if (fd_ < 0) return closed_status("read: port not open");
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      const ssize_t r = ::read(fd_, buf, cap);
      if (r > 0) {
        n = static_cast<std::size_t>(r);
        return IoStatus::Ok;
      }
      if (r == 0) {
        // A raw port with VMIN = VTIME = 0 reads 0 when empty; a hung-up one too. poll() tells.
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 0) > 0 && (p.revents & (POLLHUP | POLLERR)) != 0)
          return closed_status("read: hang-up on " + device_);
      } else if (errno == EIO) {
        return closed_status("read: " + device_ + ": " + std::strerror(errno));
      } else if (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK) {
        return errno_status("read");
      }
      const IoStatus p = wait(POLLIN, deadline);
      if (p != IoStatus::Ok) return p;
    }
  }

 private:
  using Clock = std::chrono::steady_clock;

  /// Waits for `events` until `deadline`: Ok when ready, Timeout, Closed on hang-up.
  IoStatus wait(short events, Clock::time_point deadline) {
    for (;;) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() < 0) return IoStatus::Timeout;
      pollfd p{fd_, events, 0};
      const int r = ::poll(&p, 1, static_cast<int>(left.count()));
      if (r < 0) {
        if (errno == EINTR) continue;
        return errno_status("poll");
      }
      if (r == 0) {
        if (Clock::now() >= deadline) return IoStatus::Timeout;
        continue;
      }
      if ((p.revents & events) != 0) return IoStatus::Ok;
      if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0)
        return closed_status("poll: hang-up on " + device_);
      return IoStatus::Ok;
    }
  }
  bool fail(const std::string& what) {
    error_ = device_ + ": " + what;
    return false;
  }
  bool fail_errno(const char* call) {
    return fail(std::string(call) + ": " + std::strerror(errno));
  }
  bool fail_close(const char* call) {
    const int e = errno;
    close();
    errno = e;
    return fail_errno(call);
  }
  IoStatus errno_status(const char* call) {
    error_ = device_ + ": " + call + ": " + std::strerror(errno);
    return IoStatus::Error;
  }
  IoStatus closed_status(std::string what) {
    error_ = std::move(what);
    return IoStatus::Closed;
  }

  int fd_ = -1;
  std::string device_;
  std::string error_;
};

}  // namespace pfollow::drivers
