/// @file
/// [P1]'s stereo step: two pan/tilt cameras' tracking results (PtuTracker) into the target's
/// distance and bearing by the law of sines ([P1] Eq. (1)-(2), triangulation.hpp), with the flat or
/// round centroid model chosen by the target's shape, and a check that the two frames were taken at
/// nearly the same time (a walking person moves 2 cm in 33 ms; a pair further apart than max_skew_s
/// is not triangulated). No I/O: the caller grabs both frames and sends both commands.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include "pfollow/expected.hpp"
#include "pfollow/image_view.hpp"
#include "pfollow/ptu_lut.hpp"
#include "pfollow/ptu_tracker.hpp"
#include "pfollow/triangulation.hpp"

namespace pfollow {

/// What the tracked colour is on.
enum class TargetShape : std::uint8_t {
  Round,  ///< a body (a person's torso): each blob is centred on its own line of sight to the
          ///< body's axis: plain triangulate()
  Flat,   ///< a flat target facing the rig ([P1] Table I's sheet): triangulate_planar_target()
          ///< corrects the perspective eccentricity of its centroid
};

[[nodiscard]] constexpr const char* to_string(TargetShape s) noexcept {
  switch (s) {
    case TargetShape::Round:
      return "Round";
    case TargetShape::Flat:
      return "Flat";
  }
  return "Unknown";
}

/// Why a StereoConfig is invalid (Ok = valid).
enum class StereoConfigError : std::uint8_t {
  Ok,
  InvalidRig,          ///< rig.validate() failed (baseline, max range)
  InvalidMaxSkew,      ///< max_skew_s negative or NaN
  InvalidShape,        ///< shape holds no enumerator
  InvalidLeftCamera,   ///< StereoFollower::create(): the left PtuTrackerConfig does not validate
  InvalidRightCamera,  ///< StereoFollower::create(): the right PtuTrackerConfig does not validate
};

[[nodiscard]] constexpr const char* to_string(StereoConfigError e) noexcept {
  switch (e) {
    case StereoConfigError::Ok:
      return "Ok";
    case StereoConfigError::InvalidRig:
      return "InvalidRig";
    case StereoConfigError::InvalidMaxSkew:
      return "InvalidMaxSkew";
    case StereoConfigError::InvalidShape:
      return "InvalidShape";
    case StereoConfigError::InvalidLeftCamera:
      return "InvalidLeftCamera";
    case StereoConfigError::InvalidRightCamera:
      return "InvalidRightCamera";
  }
  return "Unknown";
}

/// The rig and the triangulation choices.
template <typename Scalar = double>
struct StereoConfig {
  TriangulationConfig<Scalar> rig{};  ///< baseline between the pan axes ([P1]: 0.30 m), max range
  TargetShape shape = TargetShape::Round;
  /// Largest |left.stamp_s - right.stamp_s| that is triangulated (s); +inf disables the check.
  Scalar max_skew_s = Scalar(0.02);

  [[nodiscard]] StereoConfigError validate() const noexcept {
    if (rig.validate() != TriangulationStatus::Ok) return StereoConfigError::InvalidRig;
    if (!(max_skew_s >= 0)) return StereoConfigError::InvalidMaxSkew;
    if (shape != TargetShape::Round && shape != TargetShape::Flat)
      return StereoConfigError::InvalidShape;
    return StereoConfigError::Ok;
  }
};
using StereoConfigd = StereoConfig<double>;
using StereoConfigf = StereoConfig<float>;

/// Outcome of triangulate_pair().
enum class StereoStatus : std::uint8_t {
  Ok,                   ///< target valid
  NotTracking,          ///< a camera is not Tracking (see left_tracking / right_tracking)
  FramesTooFarApart,    ///< |skew_s| > max_skew_s (or a stamp is not finite)
  TriangulationFailed,  ///< both bearings valid but the triangulation refused them (see target)
};

[[nodiscard]] constexpr const char* to_string(StereoStatus s) noexcept {
  switch (s) {
    case StereoStatus::Ok:
      return "Ok";
    case StereoStatus::NotTracking:
      return "NotTracking";
    case StereoStatus::FramesTooFarApart:
      return "FramesTooFarApart";
    case StereoStatus::TriangulationFailed:
      return "TriangulationFailed";
  }
  return "Unknown";
}

/// The pair's target. When status is Ok, `target` is ok() (all its fields finite).
template <typename Scalar = double>
struct StereoTarget {
  StereoStatus status = StereoStatus::NotTracking;
  bool left_tracking = false;
  bool right_tracking = false;
  Scalar skew_s = 0;   ///< right.stamp_s - left.stamp_s (s)
  Scalar stamp_s = 0;  ///< mean of the two capture times (s)
  /// With the config's shape: triangulate() (Round) or triangulate_planar_target() (Flat).
  TriangulationResult<Scalar> target{TriangulationStatus::NonFiniteInput};
  /// Flat only: plain triangulate() of the same bearings ([P1]'s method as printed); for Round the
  /// same as target.
  TriangulationResult<Scalar> uncorrected{TriangulationStatus::NonFiniteInput};

  [[nodiscard]] constexpr bool ok() const noexcept { return status == StereoStatus::Ok; }
};
using StereoTargetd = StereoTarget<double>;
using StereoTargetf = StereoTarget<float>;

/// Triangulates the target of one frame pair. Precondition: config.validate() == Ok. noexcept, no
/// allocation.
template <typename Scalar>
[[nodiscard]] inline StereoTarget<Scalar> triangulate_pair(
    const StereoConfig<Scalar>& config, const PtuTrackResult<Scalar>& left,
    const PtuTrackResult<Scalar>& right) noexcept {
  StereoTarget<Scalar> out;
  out.left_tracking = left.ok();
  out.right_tracking = right.ok();
  out.skew_s = right.stamp_s - left.stamp_s;
  out.stamp_s = left.stamp_s + out.skew_s / 2;
  if (!out.left_tracking || !out.right_tracking) return out;
  if (!(std::abs(out.skew_s) <= config.max_skew_s)) {
    out.status = StereoStatus::FramesTooFarApart;
    return out;
  }
  out.uncorrected = triangulate(config.rig, left.bearing_rad, right.bearing_rad);
  out.target = config.shape == TargetShape::Flat
                   ? triangulate_planar_target(config.rig, left.bearing_rad, right.bearing_rad,
                                               left.spread_rad, right.spread_rad)
                   : out.uncorrected;
  out.status = out.target.ok() ? StereoStatus::Ok : StereoStatus::TriangulationFailed;
  return out;
}

/// One frame of the pair: both cameras' results and the target.
template <typename Scalar = double>
struct StereoStep {
  PtuTrackResult<Scalar> left{};
  PtuTrackResult<Scalar> right{};
  StereoTarget<Scalar> target{};
};
using StereoStepd = StereoStep<double>;
using StereoStepf = StereoStep<float>;

/// Both cameras' trackers and the triangulation: [P1]'s robot head. update() is noexcept and
/// does not allocate.
template <typename Scalar = double>
class StereoFollower {
 public:
  /// A follower for valid configs, else why not: config.validate(), or which camera's
  /// PtuTrackerConfig does not validate (its own validate() gives the detail).
  [[nodiscard]] static Expected<StereoFollower, StereoConfigError> create(
      const StereoConfig<Scalar>& config, const PtuTrackerConfig<Scalar>& left,
      PtuLut<Scalar> left_lut, const PtuTrackerConfig<Scalar>& right, PtuLut<Scalar> right_lut) {
    if (const StereoConfigError e = config.validate(); e != StereoConfigError::Ok)
      return unexpected(e);
    auto l = PtuTracker<Scalar>::create(left, std::move(left_lut));
    if (!l) return unexpected(StereoConfigError::InvalidLeftCamera);
    auto r = PtuTracker<Scalar>::create(right, std::move(right_lut));
    if (!r) return unexpected(StereoConfigError::InvalidRightCamera);
    return StereoFollower(config, std::move(*l), std::move(*r));
  }

  /// One frame of each camera, with the pose each was taken at and its capture time.
  [[nodiscard]] StereoStep<Scalar> update(const ImageView& left_image, PanTilt<Scalar> left_read,
                                          Scalar left_stamp_s, const ImageView& right_image,
                                          PanTilt<Scalar> right_read,
                                          Scalar right_stamp_s) noexcept {
    StereoStep<Scalar> s;
    s.left = left_.update(left_image, left_read, left_stamp_s);
    s.right = right_.update(right_image, right_read, right_stamp_s);
    s.target = triangulate_pair(config_, s.left, s.right);
    return s;
  }

  [[nodiscard]] PtuTracker<Scalar>& camera(int i) noexcept { return i == 0 ? left_ : right_; }
  [[nodiscard]] const PtuTracker<Scalar>& camera(int i) const noexcept {
    return i == 0 ? left_ : right_;
  }
  [[nodiscard]] const StereoConfig<Scalar>& config() const noexcept { return config_; }

 private:
  StereoFollower(const StereoConfig<Scalar>& c, PtuTracker<Scalar> l, PtuTracker<Scalar> r)
      : config_(c), left_(std::move(l)), right_(std::move(r)) {}
  StereoConfig<Scalar> config_;
  PtuTracker<Scalar> left_, right_;
};

using StereoFollowerd = StereoFollower<double>;
using StereoFollowerf = StereoFollower<float>;

}  // namespace pfollow
