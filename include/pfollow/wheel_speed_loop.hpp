/// @file
/// The wheel speed loop of a differential drive ([P2] Sec. 4.2: a discrete PID per wheel, there on
/// the base's microcontroller, here on the host): each wheel's duty from its set point and its
/// measured speed, duty = PID(set, measured) + feed_forward_duty_per_mps * set, clamped by the
/// PID's output limits. Gains come from pid_tuning.hpp on an identified motor model.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>

#include "pfollow/diff_drive.hpp"
#include "pfollow/expected.hpp"
#include "pfollow/pid.hpp"

namespace pfollow {

/// Why a WheelSpeedLoopConfig is invalid (Ok = valid).
enum class WheelLoopConfigError : std::uint8_t {
  Ok,
  InvalidPid,          ///< pid.validate() != PidConfigError::Ok
  InvalidFeedForward,  ///< feed_forward_duty_per_mps negative or not finite
};

[[nodiscard]] constexpr const char* to_string(WheelLoopConfigError e) noexcept {
  switch (e) {
    case WheelLoopConfigError::Ok:
      return "Ok";
    case WheelLoopConfigError::InvalidPid:
      return "InvalidPid";
    case WheelLoopConfigError::InvalidFeedForward:
      return "InvalidFeedForward";
  }
  return "Unknown";
}

/// Configuration of a WheelSpeedLoop.
template <typename Scalar = double>
struct WheelSpeedLoopConfig {
  /// Both wheels' PID (duty per m/s). Default: PI with Ti = 0.25 s (the simulated motor's time
  /// constant), duty limits +-1, clamping anti-windup.
  PidConfig<Scalar> pid = [] {
    PidConfig<Scalar> c;
    c.kp = Scalar(0.6);
    c.ki = Scalar(2.4);
    c.output_min = -1;
    c.output_max = 1;
    c.anti_windup = AntiWindup::Clamping;
    return c;
  }();
  /// 1 / the motor's steady-state gain (duty per m/s), >= 0.
  Scalar feed_forward_duty_per_mps = Scalar(1.0 / 1.2);
  /// Both set points exactly 0: duty 0 and both PIDs reset (the integral would otherwise creep on
  /// the encoder noise while the robot stands).
  bool zero_at_rest = true;

  [[nodiscard]] WheelLoopConfigError validate() const noexcept {
    if (pid.validate() != PidConfigError::Ok) return WheelLoopConfigError::InvalidPid;
    if (!(feed_forward_duty_per_mps >= 0) || !std::isfinite(feed_forward_duty_per_mps))
      return WheelLoopConfigError::InvalidFeedForward;
    return WheelLoopConfigError::Ok;
  }
  [[nodiscard]] bool valid() const noexcept { return validate() == WheelLoopConfigError::Ok; }
};
using WheelSpeedLoopConfigd = WheelSpeedLoopConfig<double>;
using WheelSpeedLoopConfigf = WheelSpeedLoopConfig<float>;

/// Outcome of WheelSpeedLoop::update().
enum class WheelLoopStatus : std::uint8_t {
  Ok,        ///< duties computed
  Rejected,  ///< a non-finite set point or speed, or a bad dt: duties 0, PIDs untouched
};

[[nodiscard]] constexpr const char* to_string(WheelLoopStatus s) noexcept {
  switch (s) {
    case WheelLoopStatus::Ok:
      return "Ok";
    case WheelLoopStatus::Rejected:
      return "Rejected";
  }
  return "Unknown";
}

/// One update's duties (in the PID's output limits, finite).
template <typename Scalar = double>
struct WheelDuty {
  WheelLoopStatus status = WheelLoopStatus::Ok;
  Scalar left = 0;
  Scalar right = 0;
  [[nodiscard]] constexpr bool ok() const noexcept { return status == WheelLoopStatus::Ok; }
};
using WheelDutyd = WheelDuty<double>;
using WheelDutyf = WheelDuty<float>;

/// Two wheel speed PIDs with feed-forward. update() is noexcept and does not allocate.
template <typename Scalar = double>
class WheelSpeedLoop {
 public:
  using Config = WheelSpeedLoopConfig<Scalar>;
  /// A loop for a valid config, else why not (c.validate()).
  [[nodiscard]] static Expected<WheelSpeedLoop, WheelLoopConfigError> create(
      const Config& c) noexcept {
    if (const WheelLoopConfigError e = c.validate(); e != WheelLoopConfigError::Ok)
      return unexpected(e);
    auto l = Pid<Scalar>::create(c.pid);
    auto r = Pid<Scalar>::create(c.pid);
    if (!l || !r) return unexpected(WheelLoopConfigError::InvalidPid);
    return WheelSpeedLoop(c, *l, *r);
  }

  /// One period of dt_s (s): duties from the set points and the measured speeds (m/s).
  [[nodiscard]] WheelDuty<Scalar> update(const WheelPair<Scalar>& setpoint,
                                         const WheelPair<Scalar>& measured, Scalar dt_s) noexcept {
    WheelDuty<Scalar> out;
    if (!std::isfinite(setpoint.left_mps) || !std::isfinite(setpoint.right_mps) ||
        !std::isfinite(measured.left_mps) || !std::isfinite(measured.right_mps) ||
        !(dt_s > 0 && std::isfinite(dt_s))) {
      out.status = WheelLoopStatus::Rejected;
      return out;
    }
    if (config_.zero_at_rest && setpoint.left_mps == 0 && setpoint.right_mps == 0) {
      left_.reset();
      right_.reset();
      return out;
    }
    const Scalar ff = config_.feed_forward_duty_per_mps;
    const auto l = left_.update(setpoint.left_mps, measured.left_mps, dt_s, ff * setpoint.left_mps);
    const auto r =
        right_.update(setpoint.right_mps, measured.right_mps, dt_s, ff * setpoint.right_mps);
    if (!l.ok() || !r.ok() || !std::isfinite(l.output) || !std::isfinite(r.output)) {
      out.status = WheelLoopStatus::Rejected;
      return out;
    }
    out.left = l.output;
    out.right = r.output;
    return out;
  }

  void reset() noexcept {
    left_.reset();
    right_.reset();
  }
  [[nodiscard]] const Config& config() const noexcept { return config_; }

 private:
  WheelSpeedLoop(const Config& c, Pid<Scalar> l, Pid<Scalar> r) : config_(c), left_(l), right_(r) {}
  Config config_;
  Pid<Scalar> left_, right_;
};

using WheelSpeedLoopd = WheelSpeedLoop<double>;
using WheelSpeedLoopf = WheelSpeedLoop<float>;

}  // namespace pfollow
