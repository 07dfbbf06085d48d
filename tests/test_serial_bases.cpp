// Tests of the serial robot bases (examples/drivers/duty_base.hpp, steering_base.hpp) against the
// base emulator on a pseudo-terminal (tests/support/base_emulator.hpp): the duty line protocol byte
// for byte, driving, H<pos># commands, the command watchdog, line noise, silence and the port
// closing.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <thread>

#include "drivers/duty_base.hpp"
#include "drivers/steering_base.hpp"
#include "pfollow/rgbd_follower.hpp"
#include "support/alloc_counter.hpp"
#include "support/base_emulator.hpp"

using pfollow::SteeringCommand;
using pfollow::drivers::DeviceStatus;
using pfollow::drivers::DutyBase;
using pfollow::drivers::DutyBaseConfig;
using pfollow::drivers::SteeringBase;
using pfollow::drivers::SteeringBaseConfig;
using pfollow::drivers::WheelSpeeds;
using pfollow::test::BaseEmulator;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
void sleep_ms(int ms) {
  std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

constexpr int kWatchdogMs = 200;

BaseEmulator::Config emu_config(BaseEmulator::Protocol p) {
  BaseEmulator::Config c;
  c.protocol = p;
  c.watchdog_ms = kWatchdogMs;
  return c;
}

DutyBaseConfig duty_config(const BaseEmulator& emu) {
  DutyBaseConfig c;
  c.serial = {emu.device_path(), 115200};
  c.watchdog_ms = kWatchdogMs;
  c.reply_timeout_s = 0.2;
  c.speeds_max_age_s = 0.02;
  return c;
}

SteeringBaseConfig steering_config(const BaseEmulator& emu) {
  SteeringBaseConfig c;
  c.serial = {emu.device_path(), 9600};
  c.watchdog_ms = kWatchdogMs;
  return c;
}

/// Drives `duty` for `seconds`, one command every 20 ms (well within the watchdog's half); returns
/// when the last command's reply arrived.
Clock::time_point drive_for(DutyBase& base, double left, double right, double seconds) {
  const auto t0 = Clock::now();
  Clock::time_point last = t0;
  while (seconds_since(t0) < seconds) {
    REQUIRE(base.drive_duty(left, right) == DeviceStatus::Ok);
    last = Clock::now();
    sleep_ms(20);
  }
  return last;
}

/// Waits (bounded) until both emulated wheels are below `mps`; returns the time waited [s].
double wait_stopped(const BaseEmulator& emu, double mps, double limit_s) {
  const auto t0 = Clock::now();
  while (seconds_since(t0) < limit_s) {
    const auto v = emu.wheel_speeds();
    if (std::abs(v.first) < mps && std::abs(v.second) < mps) break;
    sleep_ms(2);
  }
  return seconds_since(t0);
}

}  // namespace

TEST_CASE("duty protocol: the D line byte for byte, rounding to 3 decimals", "[serial_bases]") {
  using pfollow::drivers::encode_duty_command;
  auto str = [](const auto& a) { return std::string(a.data(), a.size()); };
  CHECK(str(encode_duty_command(0.5, -0.25)) == "D +0.500 -0.250\n");
  CHECK(str(encode_duty_command(1.0, -1.0)) == "D +1.000 -1.000\n");
  // Saturated; NaN writes 0 (DutyBase refuses both before encoding).
  CHECK(str(encode_duty_command(7.0, -1e300)) == "D +1.000 -1.000\n");
  CHECK(str(encode_duty_command(std::nan(""), 0.0)) == "D +0.000 +0.000\n");
  CHECK(str(encode_duty_command(0.0, 0.0)) == "D +0.000 +0.000\n");
  CHECK(str(encode_duty_command(0.12349, -0.0006)) == "D +0.123 -0.001\n");
  CHECK(str(encode_duty_command(0.9996, 0.0004)) == "D +1.000 +0.000\n");
}

TEST_CASE("duty protocol: E replies parse strictly", "[serial_bases]") {
  using pfollow::drivers::EncoderReply;
  using pfollow::drivers::parse_encoder_reply;
  auto parse = [](const std::string& s, EncoderReply& e) {
    return parse_encoder_reply(s.data(), s.size(), e);
  };
  EncoderReply e;
  REQUIRE(parse("E +0.600 -0.300 12345", e));
  CHECK(e.left_mps == Approx(0.6));
  CHECK(e.right_mps == Approx(-0.3));
  CHECK(e.stamp_ms == 12345u);
  REQUIRE(parse("E 1.5 0 4294967295", e));
  CHECK(e.left_mps == Approx(1.5));
  CHECK(e.stamp_ms == 4294967295u);
  for (const char* bad : {"", "E", "E ", "E +0.600 -0.300", "E +0.600 -0.300 ", "e +0.6 0 1",
                          "E +0.6  0 1", "E #?~600 -0.300 1", "E +0.6 0 4294967296", "E +. 0 1",
                          "E +0.6 0 1 2", "E nan 0 1", "E +0.600 -0.300 12x", "!bad command"})
    CHECK_FALSE(parse(bad, e));
}

TEST_CASE("duty base: duties drive the wheels to the first-order model's speeds",
          "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  const auto t0 = Clock::now();
  drive_for(base, 0.5, -0.25, 0.6);
  const double t = seconds_since(t0);
  // v(t) = G d (1 - exp(-t / tau)), G = 1.2 m/s, tau = 0.25 s; the last reply is <= 25 ms old.
  const double f = 1.0 - std::exp(-t / 0.25);
  const auto v = emu.wheel_speeds();
  CHECK(v.first == Approx(0.6 * f).margin(0.02));
  CHECK(v.second == Approx(-0.3 * f).margin(0.02));
  WheelSpeeds w;
  REQUIRE(base.wheel_speeds(w) == DeviceStatus::Ok);
  CHECK(w.left_mps == Approx(v.first).margin(0.02));
  CHECK(w.right_mps == Approx(v.second).margin(0.02));
  CHECK(w.left_mps > 0.5);
  CHECK(emu.lines().back() == "Q");  // the cached speeds were too old: the driver asked
  const auto lines = emu.lines();
  REQUIRE(lines.size() >= 3);
  CHECK(lines[1] == "D +0.500 -0.250");
  CHECK(base.stop() == DeviceStatus::Ok);
  CHECK(emu.braking());
  CHECK(wait_stopped(emu, 0.01, 0.5) < 0.3);
}

TEST_CASE("duty base: NaN and out-of-range duties are InvalidArgument and not sent",
          "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  const int n0 = emu.commands();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(base.drive_duty(nan, 0) == DeviceStatus::InvalidArgument);
  CHECK(base.drive_duty(0, nan) == DeviceStatus::InvalidArgument);
  CHECK(base.drive_duty(1.001, 0) == DeviceStatus::InvalidArgument);
  CHECK(base.drive_duty(0, -1.5) == DeviceStatus::InvalidArgument);
  CHECK(base.drive_duty(inf, 0) == DeviceStatus::InvalidArgument);
  CHECK_FALSE(base.last_error().empty());
  sleep_ms(20);
  CHECK(emu.commands() == n0);
  CHECK(emu.lines().size() == 1);                         // the start()'s Q only
  CHECK(base.drive_duty(1.0, -1.0) == DeviceStatus::Ok);  // the limits themselves are valid
  CHECK(base.stop() == DeviceStatus::Ok);
}

TEST_CASE("duty base: the watchdog stops the base when the commands stop", "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  const auto last = drive_for(base, 0.6, 0.6, 0.3);
  REQUIRE(emu.wheel_speeds().first > 0.3);
  CHECK(emu.watchdog_trips() == 0);
  // Reading the speeds (Q) does not feed the watchdog.
  const auto t0 = Clock::now();
  while (seconds_since(t0) < 0.15) {
    WheelSpeeds w;
    REQUIRE(base.wheel_speeds(w) == DeviceStatus::Ok);
    sleep_ms(10);
  }
  wait_stopped(emu, 0.05, 1.0);
  const double stopped_after = seconds_since(last);
  CHECK(emu.watchdog_trips() == 1);
  const double trip_s = std::chrono::duration<double>(emu.last_trip() - last).count();
  CHECK(trip_s > kWatchdogMs / 1000.0 - 0.03);  // not before N (the base got the D just before)
  CHECK(trip_s < kWatchdogMs / 1000.0 + 0.1);
  CHECK(stopped_after < kWatchdogMs / 1000.0 + 0.2);  // N + brake + margin
  // The next command restarts it.
  CHECK(base.drive_duty(0.5, 0.5) == DeviceStatus::Ok);
  CHECK_FALSE(emu.braking());
  CHECK(base.stop() == DeviceStatus::Ok);
}

TEST_CASE("duty base: garbage on the line, a garbled reply and a refused command",
          "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  // Noise between commands: drained, the next call works.
  emu.inject_garbage(std::string("\x01\xFFzz\nE 9 9\n\x7F\0", 13));  // 13 bytes, a NUL last
  sleep_ms(10);
  CHECK(base.drive_duty(0.2, 0.2) == DeviceStatus::Ok);
  CHECK(base.drained_bytes() >= 13);
  // A garbled reply: BadReply at once, then the next call works.
  emu.garble_next_reply();
  const auto t0 = Clock::now();
  CHECK(base.drive_duty(0.2, 0.2) == DeviceStatus::BadReply);
  CHECK(seconds_since(t0) < 0.15);
  CHECK(base.last_error().find("garbled") != std::string::npos);
  CHECK(base.drive_duty(0.2, 0.2) == DeviceStatus::Ok);
  // Noise on the command: the base refuses it ('!'), BadReply with the base's text.
  emu.noise_next_received_byte();
  CHECK(base.drive_duty(0.2, 0.2) == DeviceStatus::BadReply);
  CHECK(base.last_error().find("refused: bad command") != std::string::npos);
  CHECK(base.drive_duty(0.3, 0.3) == DeviceStatus::Ok);
  // A stray byte before stop(): drained.
  emu.inject_garbage("x");
  CHECK(base.stop() == DeviceStatus::Ok);
}

TEST_CASE("duty base: silence is Timeout within the reply timeout", "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  emu.set_silent(true);
  auto t0 = Clock::now();
  CHECK(base.drive_duty(0.1, 0.1) == DeviceStatus::Timeout);
  double t = seconds_since(t0);
  CHECK(t >= 0.19);
  CHECK(t < 0.2 + 0.2);
  sleep_ms(30);
  WheelSpeeds w;
  t0 = Clock::now();
  CHECK(base.wheel_speeds(w) == DeviceStatus::Timeout);
  CHECK(seconds_since(t0) < 0.4);
  t0 = Clock::now();
  CHECK(base.stop() == DeviceStatus::Timeout);
  CHECK(seconds_since(t0) < 0.4);
  emu.set_silent(false);
  CHECK(base.drive_duty(0.1, 0.1) == DeviceStatus::Ok);
  CHECK(base.stop() == DeviceStatus::Ok);
}

TEST_CASE("duty base: the port closing mid-run is Disconnected, stop() returns", "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Duty));
  DutyBase base(duty_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  drive_for(base, 0.3, 0.3, 0.05);
  emu.close_now();
  auto t0 = Clock::now();
  CHECK(base.drive_duty(0.3, 0.3) == DeviceStatus::Disconnected);
  CHECK(seconds_since(t0) < 0.4);
  CHECK_FALSE(base.last_error().empty());
  t0 = Clock::now();
  CHECK(base.stop() == DeviceStatus::Disconnected);
  WheelSpeeds w;
  CHECK(base.wheel_speeds(w) == DeviceStatus::Disconnected);
  CHECK(base.drive_duty(0, 0) == DeviceStatus::Disconnected);  // sticky
  CHECK(seconds_since(t0) < 0.1);
}

TEST_CASE("duty base: no port is Disconnected, a bad config InvalidArgument", "[serial_bases]") {
  DutyBaseConfig c;
  c.serial.device = "/nonexistent/tty";
  DutyBase a(c);
  CHECK(a.start() == DeviceStatus::Disconnected);
  CHECK(a.stop() == DeviceStatus::Disconnected);
  c.reply_timeout_s = std::numeric_limits<double>::quiet_NaN();
  DutyBase b(c);
  CHECK(b.start() == DeviceStatus::InvalidArgument);
  CHECK(b.drive_duty(0, 0) == DeviceStatus::Disconnected);
}

TEST_CASE("steering base: H<pos># commands give the base's wheel speeds", "[serial_bases]") {
  BaseEmulator::Config ec = emu_config(BaseEmulator::Protocol::Steering);
  ec.tau_s = 0.04;  // a stiff speed loop: each command settles in 0.2 s
  ec.watchdog_ms = 1000;
  BaseEmulator emu(ec);
  SteeringBaseConfig sc = steering_config(emu);
  sc.watchdog_ms = 1000;
  SteeringBase base(sc);
  REQUIRE(base.start() == DeviceStatus::Ok);
  WheelSpeeds w;
  CHECK(base.drive_duty(0.1, 0.1) == DeviceStatus::NotSupported);
  CHECK(base.wheel_speeds(w) == DeviceStatus::NotSupported);
  const pfollow::SteeringSpeedsd s{};
  struct Case {
    SteeringCommand c;
    double left, right;
  };
  // The base does not know the distance band: Left / Right turn in place.
  const Case cases[] = {{SteeringCommand::Forward, s.forward_speed_mps, s.forward_speed_mps},
                        {SteeringCommand::Left, -s.turn_wheel_speed_mps, s.turn_wheel_speed_mps},
                        {SteeringCommand::Right, s.turn_wheel_speed_mps, -s.turn_wheel_speed_mps},
                        {SteeringCommand::Backward, -s.backward_speed_mps, -s.backward_speed_mps},
                        {SteeringCommand::Stop, 0, 0}};
  for (const Case& k : cases) {
    CAPTURE(pfollow::to_string(k.c));
    REQUIRE(base.send_steering(k.c) == DeviceStatus::Ok);
    sleep_ms(220);
    const auto v = emu.wheel_speeds();
    CHECK(v.first == Approx(k.left).margin(0.02));
    CHECK(v.second == Approx(k.right).margin(0.02));
  }
  const auto cmds = emu.steering_commands();
  REQUIRE(cmds.size() == 5);
  for (std::size_t i = 0; i < 5; ++i) CHECK(cmds[i] == cases[i].c);
  CHECK(emu.discarded_bytes() == 0);
  CHECK(emu.watchdog_trips() == 0);
}

TEST_CASE("steering base: keep_alive() holds the command, the watchdog stops without it",
          "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Steering));
  SteeringBase base(steering_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  CHECK(base.keep_alive_due());
  REQUIRE(base.send_steering(SteeringCommand::Forward) == DeviceStatus::Ok);
  CHECK_FALSE(base.keep_alive_due());
  const auto t0 = Clock::now();
  Clock::time_point last = t0;
  while (seconds_since(t0) < 0.6) {  // 3 watchdog periods, fed every N/2 at most
    if (base.keep_alive_due()) {
      REQUIRE(base.keep_alive() == DeviceStatus::Ok);
      last = Clock::now();
    }
    sleep_ms(5);
  }
  CHECK(emu.watchdog_trips() == 0);
  CHECK(emu.wheel_speeds().first > 0.5);
  const auto cmds = emu.steering_commands();
  CHECK(cmds.size() >= 6);  // 0.6 s / 0.1 s
  for (const SteeringCommand c : cmds) CHECK(c == SteeringCommand::Forward);
  wait_stopped(emu, 0.05, 1.0);
  CHECK(seconds_since(last) < kWatchdogMs / 1000.0 + 0.2);
  CHECK(emu.watchdog_trips() == 1);
  const double trip_s = std::chrono::duration<double>(emu.last_trip() - last).count();
  CHECK(trip_s > kWatchdogMs / 1000.0 - 0.03);  // not before N after the last frame
  CHECK(trip_s < kWatchdogMs / 1000.0 + 0.1);
  CHECK(base.stop() == DeviceStatus::Ok);
  sleep_ms(10);
  CHECK(emu.steering_commands().back() == SteeringCommand::Stop);
}

TEST_CASE("steering base: line noise costs one frame, the next command works", "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Steering));
  SteeringBase base(steering_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  // Noise from the base (which sends nothing): drained and counted.
  emu.inject_garbage("\x02garbage\xFF");
  sleep_ms(10);
  CHECK(base.send_steering(SteeringCommand::Forward) == DeviceStatus::Ok);
  CHECK(base.discarded_bytes() == 9);
  sleep_ms(20);  // the base has read the frame (it sends no reply to wait for)
  REQUIRE(emu.steering_commands().size() == 1);
  // Noise on the command ('H' -> 'h'): the base drops that frame and takes the next.
  emu.noise_next_received_byte();
  CHECK(base.send_steering(SteeringCommand::Left) == DeviceStatus::Ok);
  CHECK(base.send_steering(SteeringCommand::Right) == DeviceStatus::Ok);
  sleep_ms(20);
  const auto cmds = emu.steering_commands();
  REQUIRE(cmds.size() == 2);
  CHECK(cmds[0] == SteeringCommand::Forward);
  CHECK(cmds[1] == SteeringCommand::Right);
  CHECK(emu.discarded_bytes() == 3);
  CHECK(base.stop() == DeviceStatus::Ok);
}

TEST_CASE("steering base: the port closing is Disconnected, stop() returns", "[serial_bases]") {
  BaseEmulator emu(emu_config(BaseEmulator::Protocol::Steering));
  SteeringBase base(steering_config(emu));
  REQUIRE(base.start() == DeviceStatus::Ok);
  REQUIRE(base.send_steering(SteeringCommand::Forward) == DeviceStatus::Ok);
  emu.close_now();
  const auto t0 = Clock::now();
  CHECK(base.send_steering(SteeringCommand::Forward) == DeviceStatus::Disconnected);
  CHECK(base.stop() == DeviceStatus::Disconnected);
  CHECK(base.keep_alive() == DeviceStatus::Disconnected);
  CHECK(seconds_since(t0) < 0.3);
  CHECK_FALSE(base.last_error().empty());
}

TEST_CASE("serial bases: drive_duty / send_steering do not allocate", "[serial_bases]") {
  BaseEmulator emu_d(emu_config(BaseEmulator::Protocol::Duty));
  BaseEmulator emu_s(emu_config(BaseEmulator::Protocol::Steering));
  DutyBase duty(duty_config(emu_d));
  SteeringBase steering(steering_config(emu_s));
  REQUIRE(duty.start() == DeviceStatus::Ok);
  REQUIRE(steering.start() == DeviceStatus::Ok);
  REQUIRE(duty.drive_duty(0.1, 0.1) == DeviceStatus::Ok);
  REQUIRE(steering.send_steering(SteeringCommand::Forward) == DeviceStatus::Ok);
  int ok = 0;
  pfollow::test::AllocationCounter counter;
  for (int i = 0; i < 10; ++i) {
    ok += duty.drive_duty(0.1 * (i % 3), -0.1) == DeviceStatus::Ok;
    ok += steering.send_steering(i % 2 ? SteeringCommand::Left : SteeringCommand::Right) ==
          DeviceStatus::Ok;
    WheelSpeeds w;
    ok += duty.wheel_speeds(w) == DeviceStatus::Ok;
  }
  const auto allocations = counter.allocations();
  CHECK(ok == 30);
  CHECK(allocations == 0);
  CHECK(duty.stop() == DeviceStatus::Ok);
  CHECK(steering.stop() == DeviceStatus::Ok);
}
