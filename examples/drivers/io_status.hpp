/// @file
/// Outcome of a byte-level read or write on a driver transport (serial port, UDP socket), shared by
/// the transports of examples/drivers/. The device drivers map it to a DeviceStatus.
#pragma once

#include <cstdint>

namespace pfollow::drivers {

/// Outcome of a transport call.
enum class IoStatus : std::uint8_t {
  Ok,
  Timeout,  ///< nothing (or not everything) moved before the deadline
  Closed,   ///< the other end went away (hang-up, EOF, port closed, connection refused)
  Error,    ///< any other system error (the transport's last_error() has the errno text)
};

[[nodiscard]] inline const char* to_string(IoStatus s) noexcept {
  switch (s) {
    case IoStatus::Ok:
      return "ok";
    case IoStatus::Timeout:
      return "timeout";
    case IoStatus::Closed:
      return "closed";
    case IoStatus::Error:
      return "error";
  }
  return "unknown";
}

}  // namespace pfollow::drivers
