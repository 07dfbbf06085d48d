/// @file
/// ViscaPtu: the Sony EVI-D100 as a drivers::PanTiltUnit, over a serial port (RS-232 daisy chain)
/// or UDP (VISCA over IP, raw or with Sony's 8-byte header). Protocol in visca.hpp.
///
/// Behaviour:
/// - start(): opens the transport; serial: AddressSet (88 30 01 FF, the reply must count the
///   configured camera); UDP with header: the control command resetting the sequence number; then
///   IF_Clear. A Network Change reply (x0 38 FF) makes the next call re-initialise the same way.
/// - Every command waits for its ACK (or error) up to reply_timeout_s and returns; the move's
///   Completion on its socket is tracked asynchronously: is_moving() drains what has arrived
///   without blocking and reports whether a tracked socket is still busy.
/// - Error replies are never success; last_error() carries the reply in hex. Mapping:
///   | reply | status |
///   |---|---|
///   | 60 02 syntax error | NotSupported (the model does not know the command) |
///   | 6y 41 not executable, to a move | OutOfRange (the driver checked its own limits first, so
///   the
///     camera disagrees with them: a wrong PositionMode, another model) |
///   | 6y 41 not executable, otherwise | NotSupported |
///   | 60 03 buffer full, 6y 04 cancelled, 6y 05 no socket | BadReply |
///   | IP control reply 0F 01 / 0F 02 | BadReply (the sequence number is reset before the next
///   send) | An error that arrives on a tracked socket after its ACK is reported by the next
///   is_moving().
/// - position(): at most one PanTiltPosInq in flight; a new one only after inquiry_interval_s
///   (faster calls return the last value) or once a move has completed. An inquiry whose reply has
///   not come within reply_timeout_s counts as lost (Timeout); a late reply still updates the
///   value.
/// - No reply within reply_timeout_s: Timeout; undecodable bytes seen instead: BadReply (the parser
///   resynchronises on the next frame, so the following command works); the port gone: Disconnected
///   (sticky until start() again).
/// - Decided: an AbsolutePosition while both sockets are busy (the camera would answer buffer
///   full) is not sent at once: the newest such target waits and goes out as soon as a socket is
///   free (the next call that drains the replies sends it; is_moving() reports it as moving).
///   A tracker commanding every frame gets its latest target, never a stale queue; a failure of
///   the deferred send is reported by the call that sent it ("AbsolutePosition (deferred)").
///   Relative moves cannot be merged: with both sockets busy the camera's buffer-full reply is
///   BadReply.
/// - Decided: garbage while a move is tracked makes is_moving() report BadReply once and forget the
///   move (its Completion may have been the garbled frame); the caller re-commands if it must.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "drivers/interfaces.hpp"
#include "drivers/io_status.hpp"
#include "drivers/serial_port.hpp"
#include "drivers/udp_socket.hpp"
#include "drivers/visca.hpp"

namespace pfollow::drivers {

/// A byte link to VISCA cameras: commands go out one message at a time, replies come back as a
/// byte stream (the serial line, or the VISCA payloads of the datagrams).
class ViscaTransport {
 public:
  virtual ~ViscaTransport() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  /// True on an RS-232 daisy chain (AddressSet applies).
  [[nodiscard]] virtual bool daisy_chain() const = 0;
  /// Opens the link (and resets the IP sequence number), waiting at most `timeout_ms`.
  [[nodiscard]] virtual IoStatus open(int timeout_ms) = 0;
  [[nodiscard]] virtual IoStatus send(const visca::Message& m, bool inquiry, int timeout_ms) = 0;
  /// Reply bytes, waiting at most `timeout_ms` for the first (0: do not wait).
  [[nodiscard]] virtual IoStatus receive(std::uint8_t* buf, std::size_t cap, std::size_t& n,
                                         int timeout_ms) = 0;
  /// A framing-level error seen by receive() since the last call (IP control replies, malformed
  /// headers); false if none.
  [[nodiscard]] virtual bool take_framing_error(std::string& detail) {
    (void)detail;
    return false;
  }
  [[nodiscard]] virtual std::string last_error() const = 0;
};

/// VISCA over a serial port (9600 baud 8N1 for the EVI-D100).
class SerialViscaTransport final : public ViscaTransport {
 public:
  explicit SerialViscaTransport(SerialConfig config) : config_(std::move(config)) {}
  [[nodiscard]] std::string name() const override { return config_.device; }
  [[nodiscard]] bool daisy_chain() const override { return true; }
  [[nodiscard]] IoStatus open(int) override {
    return port_.open(config_) ? IoStatus::Ok : IoStatus::Closed;
  }
  [[nodiscard]] IoStatus send(const visca::Message& m, bool, int timeout_ms) override {
    return port_.write_all(m.data(), m.size, timeout_ms);
  }
  [[nodiscard]] IoStatus receive(std::uint8_t* buf, std::size_t cap, std::size_t& n,
                                 int timeout_ms) override {
    return port_.read_some(buf, cap, n, timeout_ms);
  }
  [[nodiscard]] std::string last_error() const override { return port_.last_error(); }

 private:
  SerialConfig config_;
  SerialPort port_;
};

/// VISCA over UDP to HOST:PORT (camera port 52381), raw datagrams or Sony's 8-byte header.
class UdpViscaTransport final : public ViscaTransport {
 public:
  UdpViscaTransport(std::string host, int port, visca::IpFraming framing)
      : host_(std::move(host)), port_(port), framing_(framing) {}
  [[nodiscard]] std::string name() const override {
    return host_ + ":" + std::to_string(port_) +
           (framing_ == visca::IpFraming::Raw ? " (raw)" : " (header)");
  }
  [[nodiscard]] bool daisy_chain() const override { return false; }

  /// Connects; with the header, sends the sequence-reset control command and waits for its reply.
  [[nodiscard]] IoStatus open(int timeout_ms) override {
    if (!socket_.open(host_, port_)) return IoStatus::Closed;
    sequence_ = 0;
    reset_pending_ = false;
    if (framing_ == visca::IpFraming::Raw) return IoStatus::Ok;
    const visca::IpDatagram d = visca::reset_sequence_command();
    IoStatus s = socket_.send(d.data(), d.size);
    if (s != IoStatus::Ok) return s;
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      const int left = remaining_ms(deadline);
      std::size_t n = 0;
      s = socket_.receive(buf_.data(), buf_.size(), n, left);
      if (s != IoStatus::Ok) return s;
      visca::IpHeader h;
      if (visca::decode_ip(buf_.data(), n, h) &&
          h.payload_type == static_cast<std::uint16_t>(visca::PayloadType::ControlReply) &&
          visca::classify_control_reply(buf_.data() + visca::kIpHeaderBytes, h.payload_length) ==
              visca::ControlReply::ResetAck)
        return IoStatus::Ok;
      if (left == 0) return IoStatus::Timeout;
    }
  }

  [[nodiscard]] IoStatus send(const visca::Message& m, bool inquiry, int) override {
    if (framing_ == visca::IpFraming::Raw) return socket_.send(m.data(), m.size);
    if (reset_pending_) {  // after a sequence error: reset, its reply is consumed by receive()
      const visca::IpDatagram r = visca::reset_sequence_command();
      const IoStatus s = socket_.send(r.data(), r.size);
      if (s != IoStatus::Ok) return s;
      sequence_ = 0;
      reset_pending_ = false;
    }
    const visca::IpDatagram d = visca::encode_ip(
        inquiry ? visca::PayloadType::ViscaInquiry : visca::PayloadType::ViscaCommand, sequence_++,
        m);
    return socket_.send(d.data(), d.size);
  }

  [[nodiscard]] IoStatus receive(std::uint8_t* out, std::size_t cap, std::size_t& n,
                                 int timeout_ms) override {
    n = 0;
    std::size_t got = 0;
    const IoStatus s = socket_.receive(buf_.data(), buf_.size(), got, timeout_ms);
    if (s != IoStatus::Ok) return s;
    const std::uint8_t* payload = buf_.data();
    std::size_t len = got;
    if (framing_ == visca::IpFraming::SonyHeader) {
      visca::IpHeader h;
      if (!visca::decode_ip(buf_.data(), got, h)) {
        framing_error_ = "malformed VISCA-over-IP header: " + visca::to_hex(buf_.data(), got);
        return IoStatus::Ok;
      }
      payload = buf_.data() + visca::kIpHeaderBytes;
      len = h.payload_length;
      if (h.payload_type == static_cast<std::uint16_t>(visca::PayloadType::ControlReply)) {
        const visca::ControlReply c = visca::classify_control_reply(payload, len);
        if (c == visca::ControlReply::ResetAck) return IoStatus::Ok;
        framing_error_ = std::string("control reply ") + visca::to_hex(payload, len) +
                         (c == visca::ControlReply::SequenceAbnormal ? " (sequence number abnormal)"
                          : c == visca::ControlReply::MessageAbnormal ? " (message type abnormal)"
                                                                      : " (unknown)");
        if (c == visca::ControlReply::SequenceAbnormal) reset_pending_ = true;
        return IoStatus::Ok;
      }
      if (h.payload_type != static_cast<std::uint16_t>(visca::PayloadType::ViscaReply)) {
        framing_error_ = "unexpected payload type in " + visca::to_hex(buf_.data(), got);
        return IoStatus::Ok;
      }
    }
    n = std::min(len, cap);
    std::copy(payload, payload + n, out);
    return IoStatus::Ok;
  }

  [[nodiscard]] bool take_framing_error(std::string& detail) override {
    if (framing_error_.empty()) return false;
    detail = std::move(framing_error_);
    framing_error_.clear();
    return true;
  }
  [[nodiscard]] std::string last_error() const override { return socket_.last_error(); }

 private:
  using Clock = std::chrono::steady_clock;
  static int remaining_ms(Clock::time_point deadline) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    return static_cast<int>(std::max<long long>(0, left.count()));
  }
  std::string host_;
  int port_;
  visca::IpFraming framing_;
  UdpSocket socket_;
  std::uint32_t sequence_ = 0;
  bool reset_pending_ = false;
  std::string framing_error_;
  std::array<std::uint8_t, 64> buf_{};
};

/// Settings of a ViscaPtu.
struct ViscaPtuConfig {
  std::string name = "visca ptu";
  int camera_address = 1;  ///< 1-7 on the daisy chain; 1 over IP
  visca::PositionMode mode = visca::PositionMode::EviD100;
  double reply_timeout_s = 0.5;                        ///< ACK / reply wait of every call
  double inquiry_interval_s = 0.05;                    ///< minimum time between position inquiries
  double max_pan_speed_rad_s = 300.0 * M_PI / 180.0;   ///< at VV 18
  double max_tilt_speed_rad_s = 125.0 * M_PI / 180.0;  ///< at WW 14
};

/// Empty if `c` is usable, else the reason.
[[nodiscard]] inline std::string validate(const ViscaPtuConfig& c) {
  if (c.camera_address < 1 || c.camera_address > 7) return "camera_address must be in 1..7";
  if (!(c.reply_timeout_s > 0 && c.reply_timeout_s <= 60))
    return "reply_timeout_s must be in (0, 60]";
  if (!(c.inquiry_interval_s >= 0 && c.inquiry_interval_s <= 60))
    return "inquiry_interval_s must be in [0, 60]";
  if (!(c.max_pan_speed_rad_s > 0 && std::isfinite(c.max_pan_speed_rad_s)) ||
      !(c.max_tilt_speed_rad_s > 0 && std::isfinite(c.max_tilt_speed_rad_s)))
    return "maximum speeds must be positive and finite";
  return {};
}

/// The EVI-D100 over VISCA (see the file comment for the behaviour and the error mapping).
class ViscaPtu final : public PanTiltUnit {
 public:
  ViscaPtu(std::unique_ptr<ViscaTransport> transport, ViscaPtuConfig config)
      : transport_(std::move(transport)),
        config_(std::move(config)),
        scale_(visca::position_scale(config_.mode)) {}

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string last_error() const override { return last_error_; }
  /// Re-initialisations done after a Network Change reply.
  [[nodiscard]] int reinitialisations() const noexcept { return reinitialisations_; }
  /// AbsolutePosition commands held back because both sockets were busy (see the file comment).
  [[nodiscard]] long deferred_moves() const noexcept { return deferred_moves_; }
  [[nodiscard]] const visca::ReplyParser& parser() const noexcept { return parser_; }

  /// Opens the transport and initialises the camera (see the file comment).
  [[nodiscard]] DeviceStatus start() {
    started_ = false;
    disconnected_ = false;
    if (const std::string why = validate(config_); !why.empty())
      return fail(DeviceStatus::InvalidArgument, "config: " + why);
    if (!transport_) return fail(DeviceStatus::InvalidArgument, "no transport");
    const IoStatus o = transport_->open(timeout_ms());
    if (o != IoStatus::Ok)
      return io_fail(o, "open " + transport_->name() + ": " + transport_->last_error());
    started_ = true;
    return initialise();
  }

  [[nodiscard]] PanTiltLimits limits() const override {
    const double deg = M_PI / 180.0;
    PanTiltLimits l;
    l.pan_max_rad = scale_.pan_max_counts / scale_.pan_counts_per_deg * deg;
    l.pan_min_rad = -l.pan_max_rad;
    l.tilt_max_rad = scale_.tilt_max_counts / scale_.tilt_counts_per_deg * deg;
    l.tilt_min_rad = -l.tilt_max_rad;
    l.max_pan_speed_rad_s = config_.max_pan_speed_rad_s;
    l.max_tilt_speed_rad_s = config_.max_tilt_speed_rad_s;
    l.pan_step_rad = deg / scale_.pan_counts_per_deg;
    l.tilt_step_rad = deg / scale_.tilt_counts_per_deg;
    return l;
  }

  /// AbsolutePosition; returns after the ACK. OutOfRange (not sent) beyond the limits by more than
  /// half a count, InvalidArgument for NaN or a speed fraction outside (0, 1].
  [[nodiscard]] DeviceStatus move_absolute(const PanTiltd& target,
                                           double speed_fraction = 1.0) override {
    std::int16_t p = 0, t = 0;
    if (const DeviceStatus s =
            to_counts(target, speed_fraction, scale_.pan_max_counts, scale_.tilt_max_counts, p, t);
        s != DeviceStatus::Ok)
      return s;
    const visca::Message m = visca::absolute_position(
        config_.camera_address, pan_code(speed_fraction), tilt_code(speed_fraction), p, t);
    if (const DeviceStatus s = service(); s != DeviceStatus::Ok) return s;
    if (sockets_[1] && sockets_[2]) {  // both busy: the newest target waits for a free socket
      deferred_ = m;
      ++deferred_moves_;
      return DeviceStatus::Ok;
    }
    deferred_.reset();
    return exchange(m, "AbsolutePosition", Await::Ack);
  }

  /// RelativePosition; returns after the ACK. A step beyond the full range is OutOfRange (not
  /// sent); one that would leave the range is refused by the camera (OutOfRange).
  [[nodiscard]] DeviceStatus move_relative(const PanTiltd& delta,
                                           double speed_fraction = 1.0) override {
    std::int16_t p = 0, t = 0;
    if (const DeviceStatus s = to_counts(delta, speed_fraction, 2 * scale_.pan_max_counts,
                                         2 * scale_.tilt_max_counts, p, t);
        s != DeviceStatus::Ok)
      return s;
    return move(visca::relative_position(config_.camera_address, pan_code(speed_fraction),
                                         tilt_code(speed_fraction), p, t),
                "RelativePosition");
  }

  /// Home (0, 0); returns after the ACK.
  [[nodiscard]] DeviceStatus home() { return move(visca::home(config_.camera_address), "Home"); }
  /// Pan-tilt drive stop; returns after the ACK.
  [[nodiscard]] DeviceStatus stop() {
    return move(visca::pan_tilt_stop(config_.camera_address), "PanTiltDrive stop");
  }

  [[nodiscard]] DeviceStatus position(PanTiltd& out) override {
    if (const DeviceStatus s = service(); s != DeviceStatus::Ok) return s;
    const Clock::time_point now = Clock::now();
    const auto interval = seconds(config_.inquiry_interval_s);
    if (have_position_ && !position_stale_ && !inquiry_in_flight_ &&
        now - inquiry_sent_ < interval) {
      out = position_;
      return DeviceStatus::Ok;
    }
    if (!inquiry_in_flight_ || now - inquiry_sent_ >= seconds(config_.reply_timeout_s)) {
      const visca::Message q = visca::pan_tilt_pos_inq(config_.camera_address);
      const IoStatus w = transport_->send(q, true, timeout_ms());
      if (w != IoStatus::Ok) return io_fail(w, "PanTiltPosInq: " + transport_->last_error());
      inquiry_in_flight_ = true;
      inquiry_sent_ = Clock::now();
      inquiry_error_.size = 0;
      position_stale_ = false;
    }
    const std::uint64_t skipped0 = parser_.skipped_bytes();
    const DeviceStatus s = pump([this] { return !inquiry_in_flight_; },
                                inquiry_sent_ + seconds(config_.reply_timeout_s));
    if (s != DeviceStatus::Ok) return s;
    if (!framing_error_.empty()) return take_framing("PanTiltPosInq");
    if (inquiry_in_flight_)
      return parser_.skipped_bytes() > skipped0
                 ? garbled("PanTiltPosInq")
                 : fail(DeviceStatus::Timeout,
                        "PanTiltPosInq: no reply within " + std::to_string(timeout_ms()) + " ms");
    if (inquiry_error_.size != 0) return error_status(inquiry_error_, "PanTiltPosInq", false);
    if (!have_position_) return garbled("PanTiltPosInq");
    out = position_;
    return DeviceStatus::Ok;
  }

  [[nodiscard]] DeviceStatus is_moving(bool& out) override {
    out = false;
    const std::uint64_t skipped0 = skipped_checked_;
    if (const DeviceStatus s = service(); s != DeviceStatus::Ok) return s;
    out = sockets_[1] || sockets_[2] || deferred_.has_value();
    if (async_error_.size != 0) {
      const visca::Message e = std::exchange(async_error_, visca::Message{});
      return error_status(e, "move", true);
    }
    if (!framing_error_.empty()) return take_framing("move");
    skipped_checked_ = parser_.skipped_bytes();
    if (skipped_checked_ > skipped0 && out) {
      sockets_[1] = sockets_[2] = false;
      out = false;
      return garbled("move");
    }
    return DeviceStatus::Ok;
  }

 private:
  using Clock = std::chrono::steady_clock;
  static Clock::duration seconds(double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  }
  int timeout_ms() const { return static_cast<int>(std::ceil(config_.reply_timeout_s * 1000.0)); }
  std::uint8_t pan_code(double f) const { return visca::speed_code(f, visca::kMaxPanSpeedCode); }
  std::uint8_t tilt_code(double f) const { return visca::speed_code(f, visca::kMaxTiltSpeedCode); }

  DeviceStatus to_counts(const PanTiltd& v, double speed_fraction, int pan_max, int tilt_max,
                         std::int16_t& p, std::int16_t& t) {
    if (!std::isfinite(v.pan_rad) || !std::isfinite(v.tilt_rad) ||
        !(speed_fraction > 0 && speed_fraction <= 1))
      return fail(DeviceStatus::InvalidArgument,
                  "move: NaN or infinite angle, or speed fraction outside (0, 1]");
    const double pc = -v.pan_rad * visca::kDegPerRad * scale_.pan_counts_per_deg;
    const double tc = -v.tilt_rad * visca::kDegPerRad * scale_.tilt_counts_per_deg;
    if (std::abs(pc) > pan_max + 0.5 || std::abs(tc) > tilt_max + 0.5)
      return fail(DeviceStatus::OutOfRange, "move: (" + std::to_string(v.pan_rad) + ", " +
                                                std::to_string(v.tilt_rad) +
                                                ") rad outside the limits (not sent)");
    p = static_cast<std::int16_t>(std::clamp<long>(std::lround(pc), -pan_max, pan_max));
    t = static_cast<std::int16_t>(std::clamp<long>(std::lround(tc), -tilt_max, tilt_max));
    return DeviceStatus::Ok;
  }

  /// Sends a socket command and waits for its ACK; the socket is tracked until its Completion.
  DeviceStatus move(const visca::Message& m, const char* what) {
    return command(m, what, Await::Ack);
  }

  enum class Await : std::uint8_t { Ack, Completion, Address };
  enum class Got : std::uint8_t { Nothing, Ack, Completion, Address, Error };

  /// Sends `m` and waits for the reply it is owed.
  DeviceStatus command(const visca::Message& m, const char* what, Await await) {
    if (const DeviceStatus s = service(); s != DeviceStatus::Ok) return s;
    return exchange(m, what, await);
  }

  DeviceStatus exchange(const visca::Message& m, const char* what, Await await) {
    if (!started_ || disconnected_) return not_connected(what);
    awaiting_ = await;
    got_ = Got::Nothing;
    ack_socket_ = 0;
    early_completion_ = {};
    const std::uint64_t skipped0 = parser_.skipped_bytes();
    const IoStatus w = transport_->send(m, false, timeout_ms());
    if (w != IoStatus::Ok) {
      awaiting_.reset();
      return io_fail(w, std::string(what) + ": " + transport_->last_error());
    }
    const DeviceStatus s = pump([this] { return got_ != Got::Nothing; },
                                Clock::now() + seconds(config_.reply_timeout_s));
    awaiting_.reset();
    if (s != DeviceStatus::Ok) return s;
    if (!framing_error_.empty()) return take_framing(what);
    if (got_ == Got::Error) return error_status(reply_.raw, what, await == Await::Ack);
    if (got_ == Got::Nothing) {
      if (parser_.skipped_bytes() > skipped0) {
        skipped_checked_ = parser_.skipped_bytes();
        return garbled(what);
      }
      return fail(DeviceStatus::Timeout,
                  std::string(what) + ": no reply within " + std::to_string(timeout_ms()) + " ms");
    }
    return DeviceStatus::Ok;
  }

  DeviceStatus initialise() {
    parser_.reset();
    sockets_ = {};
    deferred_.reset();
    inquiry_in_flight_ = false;
    async_error_.size = 0;
    reinit_needed_ = false;
    if (transport_->daisy_chain()) {
      const DeviceStatus s = exchange(visca::address_set(), "AddressSet", Await::Address);
      if (s != DeviceStatus::Ok) return s;
      if (reply_.next_address <= config_.camera_address)
        return fail(DeviceStatus::Disconnected,
                    "AddressSet: camera " + std::to_string(config_.camera_address) +
                        " not on the chain (reply " + visca::to_hex(reply_.raw) + ")");
    }
    const DeviceStatus s =
        exchange(visca::if_clear(config_.camera_address), "IF_Clear", Await::Completion);
    sockets_ = {};
    skipped_checked_ = parser_.skipped_bytes();
    return s;
  }

  /// Drains what has arrived (no wait) and re-initialises after a Network Change.
  DeviceStatus service() {
    if (!started_ || disconnected_) return not_connected("");
    const DeviceStatus s = pump([] { return true; }, Clock::now());
    if (s != DeviceStatus::Ok) return s;
    if (reinit_needed_) {
      ++reinitialisations_;
      return initialise();
    }
    if (deferred_ && (!sockets_[1] || !sockets_[2])) {
      const visca::Message m = *deferred_;
      deferred_.reset();
      return exchange(m, "AbsolutePosition (deferred)", Await::Ack);
    }
    return DeviceStatus::Ok;
  }

  /// Reads and dispatches replies until `done()` or `deadline`; drains at least once. Ok unless
  /// the transport failed.
  template <typename Done>
  DeviceStatus pump(Done done, Clock::time_point deadline) {
    int wait_ms = 0;
    int drained = 0;
    for (int guard = 0; guard < 100000; ++guard) {
      std::size_t n = 0;
      const IoStatus r = transport_->receive(buf_.data(), buf_.size(), n, wait_ms);
      if (r == IoStatus::Closed || r == IoStatus::Error) {
        disconnected_ = true;
        disconnect_reason_ = transport_->name() + ": " + transport_->last_error();
        return fail(DeviceStatus::Disconnected, disconnect_reason_);
      }
      std::string framing;
      if (transport_->take_framing_error(framing)) framing_error_ = framing;
      for (std::size_t i = 0; i < n; ++i) {
        recent_[recent_pos_++ % recent_.size()] = buf_[i];
        visca::Reply rep;
        if (parser_.push(buf_[i], rep)) dispatch(rep);
      }
      const Clock::time_point now = Clock::now();
      if (n > 0 && (now < deadline || ++drained < 64)) {  // drain what is queued first
        wait_ms = 0;
        continue;
      }
      if (done() || !framing_error_.empty() || now >= deadline) return DeviceStatus::Ok;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now);
      wait_ms = static_cast<int>(std::max<long long>(1, left.count()));
    }
    return DeviceStatus::Ok;
  }

  void dispatch(const visca::Reply& r) {
    using visca::ReplyKind;
    switch (r.kind) {
      case ReplyKind::NetworkChange:
        reinit_needed_ = true;
        return;
      case ReplyKind::Address:
        if (awaiting_ == Await::Address) {
          reply_ = r;
          got_ = Got::Address;
        }
        return;
      case ReplyKind::Ack:
        if (awaiting_ == Await::Ack && got_ == Got::Nothing) {
          reply_ = r;
          got_ = Got::Ack;
          ack_socket_ = r.socket;
          // A Completion that overtook its ACK (datagrams may be reordered) ended the move already.
          sockets_[r.socket] = !early_completion_[r.socket];
          early_completion_[r.socket] = false;
        }
        return;
      case ReplyKind::Completion:
        if (r.payload_size() == 8) {  // PanTiltPosInq reply (also a late one)
          std::int16_t p = 0, t = 0;
          if (visca::decode_nibbles(r.payload(), p) && visca::decode_nibbles(r.payload() + 4, t)) {
            position_ = {visca::pan_counts_to_rad(p, scale_), visca::tilt_counts_to_rad(t, scale_)};
            have_position_ = true;
          }
          inquiry_in_flight_ = false;
          return;
        }
        if (r.socket >= 1 && r.socket <= 2) {
          if (sockets_[r.socket]) position_stale_ = true;
          if (!sockets_[r.socket] && awaiting_ == Await::Ack && got_ == Got::Nothing) {
            early_completion_[r.socket] = true;
            position_stale_ = true;
          }
          sockets_[r.socket] = false;
        } else if (r.socket == 0 && awaiting_ == Await::Completion && got_ == Got::Nothing) {
          reply_ = r;
          got_ = Got::Completion;
        }
        return;
      case ReplyKind::Error:
        if (r.socket >= 1 && r.socket <= 2 && sockets_[r.socket]) {
          sockets_[r.socket] = false;
          async_error_ = r.raw;
          return;
        }
        if (awaiting_ && got_ == Got::Nothing) {
          reply_ = r;
          got_ = Got::Error;
          return;
        }
        if (inquiry_in_flight_) {
          inquiry_error_ = r.raw;
          inquiry_in_flight_ = false;
          return;
        }
        async_error_ = r.raw;
        return;
    }
  }

  DeviceStatus error_status(const visca::Message& raw, const char* what, bool is_move) {
    const std::uint8_t code = raw.size >= 3 ? raw[2] : 0;
    DeviceStatus s = DeviceStatus::BadReply;
    if (code == 0x02) s = DeviceStatus::NotSupported;
    if (code == 0x41) s = is_move ? DeviceStatus::OutOfRange : DeviceStatus::NotSupported;
    return fail(s, std::string(what) + ": " + visca::error_text(code) + " (reply " +
                       visca::to_hex(raw) + ")");
  }
  DeviceStatus garbled(const char* what) {
    std::array<std::uint8_t, 16> last{};
    const std::size_t n = std::min<std::size_t>(recent_pos_, last.size());
    for (std::size_t i = 0; i < n; ++i) last[i] = recent_[(recent_pos_ - n + i) % recent_.size()];
    return fail(DeviceStatus::BadReply,
                std::string(what) +
                    ": garbled reply (last bytes received: " + visca::to_hex(last.data(), n) + ")");
  }
  DeviceStatus take_framing(const char* what) {
    const std::string f = std::exchange(framing_error_, std::string{});
    return fail(DeviceStatus::BadReply, std::string(what) + ": " + f);
  }
  DeviceStatus io_fail(IoStatus s, const std::string& what) {
    if (s == IoStatus::Timeout) return fail(DeviceStatus::Timeout, what);
    disconnected_ = true;
    disconnect_reason_ = what;
    return fail(DeviceStatus::Disconnected, what);
  }
  DeviceStatus fail(DeviceStatus s, std::string what) {
    last_error_ = std::move(what);
    return s;
  }
  /// Disconnected, with the reason of the disconnection (sticky until start()).
  DeviceStatus not_connected(const std::string& what) {
    const std::string head = what.empty() ? std::string() : what + ": ";
    return fail(
        DeviceStatus::Disconnected,
        head + (started_ ? "disconnected (" + disconnect_reason_ + ")" : "device not started"));
  }

  std::unique_ptr<ViscaTransport> transport_;
  ViscaPtuConfig config_;
  visca::PositionScale scale_;
  visca::ReplyParser parser_;
  std::array<std::uint8_t, 256> buf_{};
  std::array<std::uint8_t, 32> recent_{};
  std::size_t recent_pos_ = 0;
  bool started_ = false, disconnected_ = false, reinit_needed_ = false;
  std::string disconnect_reason_;
  int reinitialisations_ = 0;
  std::optional<Await> awaiting_;
  Got got_ = Got::Nothing;
  visca::Reply reply_;
  std::uint8_t ack_socket_ = 0;
  std::array<bool, 3> sockets_{};           ///< sockets 1, 2 with a move in progress
  std::array<bool, 3> early_completion_{};  ///< a Completion seen before its ACK
  visca::Message async_error_, inquiry_error_;
  std::optional<visca::Message> deferred_;
  long deferred_moves_ = 0;
  std::string framing_error_;
  std::uint64_t skipped_checked_ = 0;
  bool inquiry_in_flight_ = false, have_position_ = false, position_stale_ = false;
  Clock::time_point inquiry_sent_{};
  PanTiltd position_{};
  std::string last_error_;
};

/// A ViscaPtu on `spec`: a serial device (`/dev/ttyUSB0`, at `baud`) or `udp:HOST:PORT` (VISCA
/// over IP with `framing`). Not started. nullptr (with `error`) for a malformed spec.
[[nodiscard]] inline std::unique_ptr<ViscaPtu> make_visca_ptu(const std::string& spec, int baud,
                                                              visca::IpFraming framing,
                                                              ViscaPtuConfig config,
                                                              std::string& error) {
  std::unique_ptr<ViscaTransport> t;
  if (spec.rfind("udp:", 0) == 0) {
    const std::string rest = spec.substr(4);
    const std::size_t colon = rest.rfind(':');
    int port = -1;
    if (colon != std::string::npos && colon > 0 && colon + 1 < rest.size() &&
        colon + 6 >= rest.size()) {
      port = 0;
      for (std::size_t i = colon + 1; i < rest.size(); ++i)
        port = rest[i] >= '0' && rest[i] <= '9' ? port * 10 + (rest[i] - '0') : -1000000;
    }
    if (port < 1 || port > 65535) {
      error = "'" + spec + "': expected udp:HOST:PORT with PORT in 1..65535";
      return nullptr;
    }
    t = std::make_unique<UdpViscaTransport>(rest.substr(0, colon), port, framing);
  } else {
    if (spec.empty()) {
      error = "empty pan/tilt device (expected /dev/ttyUSB0 or udp:HOST:PORT)";
      return nullptr;
    }
    if (serial_speed(baud) == B0) {
      error = "'" + spec + "': unsupported baud rate " + std::to_string(baud);
      return nullptr;
    }
    t = std::make_unique<SerialViscaTransport>(SerialConfig{spec, baud});
  }
  return std::make_unique<ViscaPtu>(std::move(t), std::move(config));
}

}  // namespace pfollow::drivers
