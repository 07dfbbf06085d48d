/// @file
/// Differential-drive kinematics (REP-103 base frame: x forward, z up, CCW positive): the body's
/// forward speed v and turn rate omega to the two wheels' ground speeds and back,
///   left = v - omega w / 2,   right = v + omega w / 2,   v = (left + right) / 2,
///   omega = (right - left) / w,
/// with w the track width (distance between the wheels' contact points).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace pfollow {

/// The two wheels' ground speeds (m/s), forward positive.
template <typename Scalar = double>
struct WheelPair {
  Scalar left_mps = 0;
  Scalar right_mps = 0;
};
using WheelPaird = WheelPair<double>;
using WheelPairf = WheelPair<float>;

/// A base's geometry and wheel-speed limit.
template <typename Scalar = double>
struct DiffDriveConfig {
  Scalar track_width_m = 0;  ///< > 0, finite
  /// Largest |wheel speed| (m/s), > 0; +inf for none. Faster set points are scaled down together,
  /// so the path's curvature omega / v is kept.
  Scalar max_wheel_speed_mps = std::numeric_limits<Scalar>::infinity();

  [[nodiscard]] constexpr bool valid() const noexcept {
    return track_width_m > 0 && track_width_m < std::numeric_limits<Scalar>::infinity() &&
           max_wheel_speed_mps > 0;
  }
};
using DiffDriveConfigd = DiffDriveConfig<double>;
using DiffDriveConfigf = DiffDriveConfig<float>;

/// Wheel set points of (v, omega) (inverse kinematics), both scaled by the same factor when one
/// exceeds max_wheel_speed_mps. Non-finite inputs give {0, 0}. Precondition: config.valid().
template <typename Scalar>
[[nodiscard]] inline WheelPair<Scalar> wheel_setpoints(const DiffDriveConfig<Scalar>& config,
                                                       Scalar v_mps, Scalar omega_rad_s) noexcept {
  if (!std::isfinite(v_mps) || !std::isfinite(omega_rad_s)) return {};
  const Scalar half = omega_rad_s * config.track_width_m / 2;
  WheelPair<Scalar> w{v_mps - half, v_mps + half};
  const Scalar peak = std::max(std::abs(w.left_mps), std::abs(w.right_mps));
  if (!std::isfinite(peak)) return {};
  if (peak > config.max_wheel_speed_mps) {
    const Scalar k = config.max_wheel_speed_mps / peak;
    w.left_mps *= k, w.right_mps *= k;
  }
  return w;
}

/// The body's (v, omega) of two wheel speeds (forward kinematics).
template <typename Scalar = double>
struct BodyTwist {
  Scalar v_mps = 0;
  Scalar omega_rad_s = 0;
};
template <typename Scalar>
[[nodiscard]] inline BodyTwist<Scalar> body_twist(const DiffDriveConfig<Scalar>& config,
                                                  const WheelPair<Scalar>& wheels) noexcept {
  return {(wheels.left_mps + wheels.right_mps) / 2,
          (wheels.right_mps - wheels.left_mps) / config.track_width_m};
}

}  // namespace pfollow
