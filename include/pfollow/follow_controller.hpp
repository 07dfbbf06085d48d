/// @file
/// The follow controller: the target's distance and bearing (from either paper's sensor) into the
/// base's forward speed v and turn rate omega, with speed, acceleration and turn-rate limits and a
/// safety layer. No I/O: time comes in as an argument.
///
/// Loops ([P1] Sec. VI-B follows at a set distance; its controller is not given): a PI on the
/// distance error (its integral carries the person's walking speed, so a person walking at constant
/// speed is followed at the set distance; [P1]'s robot lagged, 166.7 cm for 150 cm) and a P on the
/// bearing. Each is a pfollow::Pid with explicit dt, updated once per new observation; both have a
/// dead band.
///
/// Safety layer, applied after the loops, in this order:
/// 1. watchdog: no new observation for target_timeout_s -> the target is lost: the loops are reset
///    and the lost-target policy runs: Stop (the papers), or Search: turn on the spot towards the
///    side where the target was going (its last bearing extrapolated by search_lookahead_s with
///    its angular rate) at search_turn_rad_s for search_max_s, then stop;
/// 2. obstacle: an obstacle nearer than obstacle_stop_m ahead -> no forward speed (turning and
///    backing off stay allowed);
/// 3. limits: |omega| <= max_turn_rad_s, v in [-max_backward_mps, max_forward_mps]; v changes by at
///    most max_accel_mps2 * dt when speeding up and max_decel_mps2 * dt when slowing down, omega by
///    max_turn_accel_rad_s2 * dt. So after the watchdog fires at speed v0 the base stops within
///    v0^2 / (2 max_decel_mps2) + v0 dt of travel.
/// A non-finite time is an emergency: v = omega = 0 at once (status InvalidTime).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "pfollow/expected.hpp"
#include "pfollow/pid.hpp"

namespace pfollow {

/// What the controller does once the target has been lost (no observation for target_timeout_s).
enum class LostTargetPolicy : std::uint8_t {
  Stop,    ///< brake to a stop and wait ([P1], [P2])
  Search,  ///< turn towards the side where the target was last seen, for a bounded time, then stop
};

[[nodiscard]] constexpr const char* to_string(LostTargetPolicy p) noexcept {
  switch (p) {
    case LostTargetPolicy::Stop:
      return "Stop";
    case LostTargetPolicy::Search:
      return "Search";
  }
  return "Unknown";
}

/// Why a FollowControllerConfig is invalid (Ok = valid). Checked in this order.
enum class FollowConfigError : std::uint8_t {
  Ok,
  InvalidDistance,      ///< distance_m not finite and > 0
  InvalidGains,         ///< a gain negative or not finite
  InvalidDeadband,      ///< a dead band negative or not finite
  InvalidSpeedLimits,   ///< a speed or turn-rate limit negative or not finite
  InvalidAccelLimits,   ///< an acceleration limit not finite and > 0
  InvalidTimeout,       ///< target_timeout_s not finite and > 0
  InvalidObstacleStop,  ///< obstacle_stop_m negative or not finite
  InvalidSearch,        ///< search_turn_rad_s or search_max_s negative or not finite, or a policy
                        ///< that holds no enumerator
};

[[nodiscard]] constexpr const char* to_string(FollowConfigError e) noexcept {
  switch (e) {
    case FollowConfigError::Ok:
      return "Ok";
    case FollowConfigError::InvalidDistance:
      return "InvalidDistance";
    case FollowConfigError::InvalidGains:
      return "InvalidGains";
    case FollowConfigError::InvalidDeadband:
      return "InvalidDeadband";
    case FollowConfigError::InvalidSpeedLimits:
      return "InvalidSpeedLimits";
    case FollowConfigError::InvalidAccelLimits:
      return "InvalidAccelLimits";
    case FollowConfigError::InvalidTimeout:
      return "InvalidTimeout";
    case FollowConfigError::InvalidObstacleStop:
      return "InvalidObstacleStop";
    case FollowConfigError::InvalidSearch:
      return "InvalidSearch";
  }
  return "Unknown";
}

/// Configuration of a FollowController (SI units, rad).
template <typename Scalar = double>
struct FollowControllerConfig {
  Scalar distance_m = Scalar(1.5);   ///< set-point distance ([P1] Sec. VI-B: 1.5 m)
  Scalar distance_kp = Scalar(2.0);  ///< (m/s) per m
  Scalar distance_ki = Scalar(1.0);  ///< (m/s) per (m s)
  Scalar bearing_kp = Scalar(1.8);   ///< (rad/s) per rad
  Scalar distance_deadband_m = 0;    ///< distance errors below this are 0
  Scalar bearing_deadband_rad = 0;   ///< bearing errors below this are 0
  Scalar max_forward_mps = Scalar(1.0);
  Scalar max_backward_mps = Scalar(0.3);
  Scalar max_turn_rad_s = Scalar(1.2);
  Scalar max_accel_mps2 = Scalar(2.0);         ///< speeding up
  Scalar max_decel_mps2 = Scalar(3.0);         ///< slowing down (braking)
  Scalar max_turn_accel_rad_s2 = Scalar(8.0);  ///< change of omega
  Scalar target_timeout_s = Scalar(0.5);       ///< watchdog
  Scalar obstacle_stop_m = Scalar(0.4);        ///< no forward speed with an obstacle nearer
  LostTargetPolicy lost_policy = LostTargetPolicy::Stop;
  Scalar search_turn_rad_s = Scalar(0.6);  ///< Search: turn rate (<= max_turn_rad_s applies)
  Scalar search_max_s = Scalar(8.0);       ///< Search: how long before giving up
  /// Search side: the sign of the last bearing extrapolated this far ahead by the target's angular
  /// rate (s; 0 = the last bearing alone). A person who walks out of view is searched for where
  /// they were going, not where they were last centred.
  Scalar search_lookahead_s = Scalar(0.5);

  [[nodiscard]] FollowConfigError validate() const noexcept {
    const auto nonneg = [](Scalar x) { return x >= 0 && std::isfinite(x); };
    const auto pos = [](Scalar x) { return x > 0 && std::isfinite(x); };
    if (!pos(distance_m)) return FollowConfigError::InvalidDistance;
    if (!nonneg(distance_kp) || !nonneg(distance_ki) || !nonneg(bearing_kp))
      return FollowConfigError::InvalidGains;
    if (!nonneg(distance_deadband_m) || !nonneg(bearing_deadband_rad))
      return FollowConfigError::InvalidDeadband;
    if (!nonneg(max_forward_mps) || !nonneg(max_backward_mps) || !nonneg(max_turn_rad_s))
      return FollowConfigError::InvalidSpeedLimits;
    if (!pos(max_accel_mps2) || !pos(max_decel_mps2) || !pos(max_turn_accel_rad_s2))
      return FollowConfigError::InvalidAccelLimits;
    if (!pos(target_timeout_s)) return FollowConfigError::InvalidTimeout;
    if (!nonneg(obstacle_stop_m)) return FollowConfigError::InvalidObstacleStop;
    if (!nonneg(search_turn_rad_s) || !nonneg(search_max_s) || !nonneg(search_lookahead_s) ||
        (lost_policy != LostTargetPolicy::Stop && lost_policy != LostTargetPolicy::Search))
      return FollowConfigError::InvalidSearch;
    return FollowConfigError::Ok;
  }
};
using FollowControllerConfigd = FollowControllerConfig<double>;
using FollowControllerConfigf = FollowControllerConfig<float>;

/// One observation of the target: where it was at capture time stamp_s (robot frame REP-103).
template <typename Scalar = double>
struct FollowTarget {
  Scalar distance_m = 0;   ///< from the sensor's reference point (m), > 0
  Scalar bearing_rad = 0;  ///< CCW from the robot's forward axis (rad)
  Scalar stamp_s = 0;      ///< capture time on the caller's clock (s)
};
using FollowTargetd = FollowTarget<double>;
using FollowTargetf = FollowTarget<float>;

/// What the controller is doing.
enum class FollowState : std::uint8_t {
  Idle,          ///< no target seen yet
  Following,     ///< an observation within target_timeout_s
  Stopping,      ///< target lost (policy Stop, or the search gave up): braking or stopped
  Searching,     ///< target lost, policy Search: turning towards its side
  ObstacleStop,  ///< following, but an obstacle holds the forward speed at 0
  InvalidTime,   ///< now_s not finite: emergency stop (v = omega = 0)
};

[[nodiscard]] constexpr const char* to_string(FollowState s) noexcept {
  switch (s) {
    case FollowState::Idle:
      return "Idle";
    case FollowState::Following:
      return "Following";
    case FollowState::Stopping:
      return "Stopping";
    case FollowState::Searching:
      return "Searching";
    case FollowState::ObstacleStop:
      return "ObstacleStop";
    case FollowState::InvalidTime:
      return "InvalidTime";
  }
  return "Unknown";
}

/// The command of one update. v_mps and omega_rad_s are always finite and within the limits.
template <typename Scalar = double>
struct FollowCommand {
  FollowState state = FollowState::Idle;
  Scalar v_mps = 0;        ///< forward speed (m/s), REP-103 x
  Scalar omega_rad_s = 0;  ///< turn rate (rad/s), CCW positive
  /// The newest accepted observation's age (s); 0 in Idle.
  Scalar target_age_s = 0;
  bool observation_used = false;      ///< this update's observation updated the loops
  bool observation_rejected = false;  ///< it had a non-finite or non-positive field
  bool stopped = true;                ///< v and omega are both 0
};
using FollowCommandd = FollowCommand<double>;
using FollowCommandf = FollowCommand<float>;

/// See the file comment. update() is noexcept and does not allocate.
template <typename Scalar = double>
class FollowController {
 public:
  using Config = FollowControllerConfig<Scalar>;

  /// A controller for a valid config, else why not (c.validate()).
  [[nodiscard]] static Expected<FollowController, FollowConfigError> create(
      const Config& c) noexcept {
    if (const FollowConfigError e = c.validate(); e != FollowConfigError::Ok) return unexpected(e);
    PidConfig<Scalar> d;
    d.kp = c.distance_kp, d.ki = c.distance_ki;
    d.action = PidAction::Reverse;  // farther than the set point -> forward
    d.output_min = -c.max_backward_mps, d.output_max = c.max_forward_mps;
    d.anti_windup = AntiWindup::Clamping;
    d.deadband = c.distance_deadband_m;
    PidConfig<Scalar> b;
    b.kp = c.bearing_kp;
    b.action = PidAction::Reverse;  // target to the left (bearing > 0) -> turn left
    b.output_min = -c.max_turn_rad_s, b.output_max = c.max_turn_rad_s;
    b.deadband = c.bearing_deadband_rad;
    if (c.max_backward_mps == 0 && c.max_forward_mps == 0) d.output_min = -1, d.output_max = 1;
    if (c.max_turn_rad_s == 0) b.output_min = -1, b.output_max = 1;
    auto pd = Pid<Scalar>::create(d);
    auto pb = Pid<Scalar>::create(b);
    // A config that validates gives valid PID configs; a gain is named should that ever break.
    if (!pd || !pb) return unexpected(FollowConfigError::InvalidGains);
    return FollowController(c, *pd, *pb);
  }

  /// One control step at time now_s (s) with the newest observation, if any (the same observation
  /// may be passed again: only a newer stamp updates the loops), and the distance to the nearest
  /// obstacle ahead (m; +inf or NaN when none is known).
  [[nodiscard]] FollowCommand<Scalar> update(
      Scalar now_s, const std::optional<FollowTarget<Scalar>>& observation,
      Scalar obstacle_distance_m = std::numeric_limits<Scalar>::infinity()) noexcept {
    FollowCommand<Scalar> out;
    if (!std::isfinite(now_s)) {
      emergency_stop();
      out.state = FollowState::InvalidTime;
      return out;
    }
    const Scalar dt = have_now_ ? std::clamp(now_s - last_now_s_, Scalar(0), kMaxStep) : Scalar(0);
    heading_rad_ += w_ * dt;  // the commanded turn, integrated: the target's angle in a fixed frame
    last_now_s_ = have_now_ ? std::max(last_now_s_, now_s) : now_s;
    have_now_ = true;
    if (observation) {
      const FollowTarget<Scalar>& o = *observation;
      const bool valid = std::isfinite(o.distance_m) && o.distance_m > 0 &&
                         std::isfinite(o.bearing_rad) && std::isfinite(o.stamp_s) &&
                         o.stamp_s <= now_s + kMaxStep;
      if (!valid) {
        out.observation_rejected = true;
      } else if (!have_target_ || o.stamp_s > last_stamp_s_) {
        accept(o);
        out.observation_used = true;
      }
    }
    // Desired command from the loops and the safety layer.
    Scalar v_want = 0, w_want = 0;
    if (!have_target_) {
      out.state = FollowState::Idle;
    } else {
      out.target_age_s = std::max(Scalar(0), last_now_s_ - last_stamp_s_);
      if (out.target_age_s <= config_.target_timeout_s) {
        out.state = FollowState::Following;
        v_want = v_loop_, w_want = w_loop_;
      } else {
        lose();
        const Scalar searched = out.target_age_s - config_.target_timeout_s;
        if (config_.lost_policy == LostTargetPolicy::Search && searched < config_.search_max_s) {
          out.state = FollowState::Searching;
          w_want = static_cast<Scalar>(last_side_) * config_.search_turn_rad_s;
        } else {
          out.state = FollowState::Stopping;
        }
      }
    }
    if (obstacle_distance_m < config_.obstacle_stop_m && v_want > 0) {
      v_want = 0;
      if (out.state == FollowState::Following) out.state = FollowState::ObstacleStop;
    }
    v_want = std::clamp(v_want, -config_.max_backward_mps, config_.max_forward_mps);
    w_want = std::clamp(w_want, -config_.max_turn_rad_s, config_.max_turn_rad_s);
    v_ = rate_limit(v_, v_want, config_.max_accel_mps2, config_.max_decel_mps2, dt);
    w_ = rate_limit(w_, w_want, config_.max_turn_accel_rad_s2, config_.max_turn_accel_rad_s2, dt);
    out.v_mps = v_, out.omega_rad_s = w_;
    out.stopped = v_ == 0 && w_ == 0;
    return out;
  }

  /// Forgets the target and stops at once (e.g. when the operator says stop).
  void reset() noexcept {
    emergency_stop();
    have_target_ = false;
  }

  [[nodiscard]] const Config& config() const noexcept { return config_; }
  /// The present command (what the last update() returned).
  [[nodiscard]] Scalar v_mps() const noexcept { return v_; }
  [[nodiscard]] Scalar omega_rad_s() const noexcept { return w_; }

 private:
  /// Longest dt of one step (s): a paused caller does not get a huge rate-limit step.
  static constexpr Scalar kMaxStep = Scalar(0.25);

  FollowController(const Config& c, Pid<Scalar> d, Pid<Scalar> b)
      : config_(c), distance_pid_(d), bearing_pid_(b) {}

  /// The loops' dt is the time between observations (the first one after a loss: 1 ms, so that
  /// it gives the P terms only).
  void accept(const FollowTarget<Scalar>& o) noexcept {
    const Scalar dt =
        loops_live_ ? std::clamp(o.stamp_s - last_stamp_s_, Scalar(1e-3), config_.target_timeout_s)
                    : Scalar(1e-3);
    const auto d = distance_pid_.update(config_.distance_m, o.distance_m, dt);
    const auto b = bearing_pid_.update(Scalar(0), o.bearing_rad, dt);
    if (d.ok() && std::isfinite(d.output)) v_loop_ = d.output;
    if (b.ok() && std::isfinite(b.output)) w_loop_ = b.output;
    // The target's angular rate (low-pass, 0.2 s) in the frame of the integrated heading.
    const Scalar angle = o.bearing_rad + heading_rad_;
    if (loops_live_) {
      const Scalar raw = (angle - last_angle_rad_) / dt;
      if (std::isfinite(raw)) rate_rad_s_ += dt / (Scalar(0.2) + dt) * (raw - rate_rad_s_);
    } else {
      rate_rad_s_ = 0;
    }
    last_angle_rad_ = angle;
    const Scalar ahead = o.bearing_rad + config_.search_lookahead_s * rate_rad_s_;
    if (ahead != 0 && std::isfinite(ahead)) last_side_ = ahead > 0 ? 1 : -1;
    have_target_ = true;
    loops_live_ = true;
    last_stamp_s_ = o.stamp_s;
  }

  void lose() noexcept {
    if (!loops_live_) return;
    distance_pid_.reset();
    bearing_pid_.reset();
    v_loop_ = w_loop_ = 0;
    loops_live_ = false;
  }

  void emergency_stop() noexcept {
    lose();
    v_ = w_ = 0;
  }

  /// x moved towards want by at most up*dt when |x| grows (same sign) and down*dt otherwise.
  static Scalar rate_limit(Scalar x, Scalar want, Scalar up, Scalar down, Scalar dt) noexcept {
    const bool speeding_up = (x >= 0 && want > x) || (x <= 0 && want < x);
    const Scalar step = (speeding_up ? up : down) * dt;
    if (want > x) return std::min(want, x + step);
    return std::max(want, x - step);
  }

  Config config_;
  Pid<Scalar> distance_pid_, bearing_pid_;
  Scalar v_ = 0, w_ = 0;            // the command (rate-limited)
  Scalar v_loop_ = 0, w_loop_ = 0;  // the loops' outputs at the last observation
  bool have_now_ = false;
  Scalar last_now_s_ = 0;
  bool have_target_ = false;
  bool loops_live_ = false;
  Scalar last_stamp_s_ = 0;
  int last_side_ = 1;
  Scalar heading_rad_ = 0;     // integral of the commanded turn rate
  Scalar last_angle_rad_ = 0;  // the last observation's bearing + heading_rad_
  Scalar rate_rad_s_ = 0;      // the target's filtered angular rate
};

using FollowControllerd = FollowController<double>;
using FollowControllerf = FollowController<float>;

}  // namespace pfollow
