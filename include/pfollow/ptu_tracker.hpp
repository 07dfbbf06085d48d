/// @file
/// One pan/tilt camera's tracking step ([P1] Sec. III-V): the CLUT tracker on the frame, the search
/// window moved by the unit's own motion since the last frame (the LUT's reverse query), the
/// centring move (saccade) through the LUT, the bearing of the target and its angular spread, and
/// the pan/tilt command to send. No I/O: the caller grabs the frame, reads the unit's pose back,
/// passes the capture time and sends the command it gets.
///
/// Bearing (robot frame REP-103, rad, CCW from the camera's forward axis):
///   bearing = read.pan + lookup(u, v).pan + bearing_offset_rad,
/// i.e. the pan at which the unit would centre the blob, plus the mounting offset of the
/// calibration (PtuLut::bearing_offset_rad()). [P1] Sec. IV uses the pan angles of the centred
/// heads; using the LUT's delta as well gives the bearing without waiting for the saccade to end.
///
/// Lost target: the CLUT window grows (ClutTracker) and, when PtuSearchConfig::enabled, the unit
/// sweeps in pan around the pose where the target was last seen, first towards the side of the
/// image where it was last seen, for a bounded time, then returns to that pose and waits. [P1] has
/// no search behaviour.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include "pfollow/clut_tracker.hpp"
#include "pfollow/expected.hpp"
#include "pfollow/image_view.hpp"
#include "pfollow/ptu_lut.hpp"

namespace pfollow {

/// Mechanical range of a pan/tilt unit (rad); commands are clamped into it.
template <typename Scalar = double>
struct PanTiltRange {
  Scalar pan_min_rad = -std::numeric_limits<Scalar>::infinity();
  Scalar pan_max_rad = std::numeric_limits<Scalar>::infinity();
  Scalar tilt_min_rad = -std::numeric_limits<Scalar>::infinity();
  Scalar tilt_max_rad = std::numeric_limits<Scalar>::infinity();

  /// Non-NaN limits with min <= max.
  [[nodiscard]] bool valid() const noexcept {
    return pan_min_rad <= pan_max_rad && tilt_min_rad <= tilt_max_rad;
  }
  /// p clamped into the range. Precondition: valid() and p finite.
  [[nodiscard]] PanTilt<Scalar> clamp(PanTilt<Scalar> p) const noexcept {
    return {std::clamp(p.pan_rad, pan_min_rad, pan_max_rad),
            std::clamp(p.tilt_rad, tilt_min_rad, tilt_max_rad)};
  }
};

/// Pan sweep of a unit that has lost its target (see the file comment).
template <typename Scalar = double>
struct PtuSearchConfig {
  bool enabled = false;
  Scalar start_after_s = Scalar(0.5);      ///< lost this long before the sweep starts (s), >= 0
  Scalar pan_amplitude_rad = Scalar(0.5);  ///< sweep half-width about the last pose (rad), > 0
  Scalar period_s = Scalar(4);             ///< one full sweep cycle (s), > 0
  Scalar max_duration_s = Scalar(8);       ///< sweep time before giving up (s), > 0
};

/// Why a PtuTrackerConfig is invalid (Ok = valid).
enum class PtuTrackerConfigError : std::uint8_t {
  Ok,
  InvalidTracker,        ///< the ClutTracker config does not validate
  InvalidBearingOffset,  ///< bearing_offset_rad not finite
  InvalidRange,          ///< range not valid()
  InvalidMinMove,        ///< min_move_rad negative or not finite
  InvalidSearch,         ///< a search field out of its range
};

[[nodiscard]] constexpr const char* to_string(PtuTrackerConfigError e) noexcept {
  switch (e) {
    case PtuTrackerConfigError::Ok:
      return "Ok";
    case PtuTrackerConfigError::InvalidTracker:
      return "InvalidTracker";
    case PtuTrackerConfigError::InvalidBearingOffset:
      return "InvalidBearingOffset";
    case PtuTrackerConfigError::InvalidRange:
      return "InvalidRange";
    case PtuTrackerConfigError::InvalidMinMove:
      return "InvalidMinMove";
    case PtuTrackerConfigError::InvalidSearch:
      return "InvalidSearch";
  }
  return "Unknown";
}

/// Configuration of a PtuTracker.
template <typename Scalar = double>
struct PtuTrackerConfig {
  ClutTrackerConfig<Scalar> tracker{};  ///< the CLUT tracker (search_scale: [P1] 2)
  /// Mounting offset of the calibration (PtuLut::bearing_offset_rad() for a LUT calibrated on a
  /// blob straight ahead), rad.
  Scalar bearing_offset_rad = 0;
  PanTiltRange<Scalar> range{};  ///< the unit's limits
  /// A centring move smaller than this in both axes is not sent (rad; 0 = send every move).
  Scalar min_move_rad = 0;
  /// Widen PtuTrackResult::next_window by where the move brings the blob (one more reverse LUT
  /// query, for cameras that capture a region of interest); otherwise it is the next search window.
  bool predict_next_window = false;
  PtuSearchConfig<Scalar> search{};

  [[nodiscard]] PtuTrackerConfigError validate() const noexcept {
    if (tracker.validate() != ClutConfigError::Ok) return PtuTrackerConfigError::InvalidTracker;
    if (!std::isfinite(bearing_offset_rad)) return PtuTrackerConfigError::InvalidBearingOffset;
    if (!range.valid()) return PtuTrackerConfigError::InvalidRange;
    if (!(min_move_rad >= 0 && std::isfinite(min_move_rad)))
      return PtuTrackerConfigError::InvalidMinMove;
    const auto pos = [](Scalar x) { return x > 0 && std::isfinite(x); };
    if (!(search.start_after_s >= 0 && std::isfinite(search.start_after_s)) ||
        !pos(search.pan_amplitude_rad) || !pos(search.period_s) || !pos(search.max_duration_s))
      return PtuTrackerConfigError::InvalidSearch;
    return PtuTrackerConfigError::Ok;
  }
};
using PtuTrackerConfigd = PtuTrackerConfig<double>;
using PtuTrackerConfigf = PtuTrackerConfig<float>;

/// Outcome of PtuTracker::update().
enum class PtuTrackStatus : std::uint8_t {
  Tracking,      ///< the blob was found and the LUT answered: bearing and command valid
  Lost,          ///< too few target pixels (ClutTracker Lost); a search command may be set
  OutsideLut,    ///< the blob was found but the LUT does not answer there (no bearing, no command)
  InvalidPose,   ///< the read-back pose or the time is not finite (nothing changed)
  NotLearned,    ///< learn() has not succeeded
  InvalidImage,  ///< the frame was refused by the CLUT tracker (see blob.status)
};

[[nodiscard]] constexpr const char* to_string(PtuTrackStatus s) noexcept {
  switch (s) {
    case PtuTrackStatus::Tracking:
      return "Tracking";
    case PtuTrackStatus::Lost:
      return "Lost";
    case PtuTrackStatus::OutsideLut:
      return "OutsideLut";
    case PtuTrackStatus::InvalidPose:
      return "InvalidPose";
    case PtuTrackStatus::NotLearned:
      return "NotLearned";
    case PtuTrackStatus::InvalidImage:
      return "InvalidImage";
  }
  return "Unknown";
}

/// What to do with the lost target's unit this frame.
enum class PtuSearchPhase : std::uint8_t {
  None,      ///< tracking, or lost for less than start_after_s (or search disabled)
  Sweeping,  ///< the command is a point of the sweep
  GaveUp,    ///< the sweep ran max_duration_s: back at the last pose, waiting
};

[[nodiscard]] constexpr const char* to_string(PtuSearchPhase p) noexcept {
  switch (p) {
    case PtuSearchPhase::None:
      return "None";
    case PtuSearchPhase::Sweeping:
      return "Sweeping";
    case PtuSearchPhase::GaveUp:
      return "GaveUp";
  }
  return "Unknown";
}

/// One frame of one camera. When status is Tracking, every numeric field is finite.
template <typename Scalar = double>
struct PtuTrackResult {
  PtuTrackStatus status = PtuTrackStatus::NotLearned;
  ClutTrackResult<Scalar> blob{};  ///< the CLUT tracker's result (centroid, spread, window)
  PanTilt<Scalar> read{};          ///< the read-back pose this frame was taken at (rad)
  Scalar stamp_s = 0;              ///< capture time, as passed (s)
  /// Bearing of the target (see the file comment), rad; NaN unless Tracking.
  Scalar bearing_rad = std::numeric_limits<Scalar>::quiet_NaN();
  /// Angular standard deviation of the blob along pan (rad, tangent units): blob.sigma_u times
  /// the LUT's pan per pixel at the centroid; NaN unless Tracking.
  Scalar spread_rad = std::numeric_limits<Scalar>::quiet_NaN();
  bool has_command = false;  ///< send `command` to the unit (absolute pose, clamped to the range)
  PanTilt<Scalar> command{};
  /// The region the next update() will read: the next search window and, when a move is sent,
  /// the window where the move is expected to bring the blob (for cameras that can capture a
  /// region of interest).
  Rect next_window{};
  PtuSearchPhase search = PtuSearchPhase::None;
  Scalar lost_s = 0;  ///< time since the target was last tracked (s), 0 when Tracking

  [[nodiscard]] constexpr bool ok() const noexcept { return status == PtuTrackStatus::Tracking; }
};
using PtuTrackResultd = PtuTrackResult<double>;
using PtuTrackResultf = PtuTrackResult<float>;

/// [P1]'s per-camera tracker on a calibrated pan/tilt unit. update() is noexcept and does not
/// allocate; create() copies the LUT.
template <typename Scalar = double>
class PtuTracker {
 public:
  using Config = PtuTrackerConfig<Scalar>;
  using Result = PtuTrackResult<Scalar>;

  /// A tracker for a valid config, else why not (config.validate()).
  [[nodiscard]] static Expected<PtuTracker, PtuTrackerConfigError> create(const Config& config,
                                                                          PtuLut<Scalar> lut) {
    if (const PtuTrackerConfigError e = config.validate(); e != PtuTrackerConfigError::Ok)
      return unexpected(e);
    auto tracker = ClutTracker<Scalar>::create(config.tracker);
    if (!tracker) return unexpected(PtuTrackerConfigError::InvalidTracker);
    return PtuTracker(config, std::move(lut), std::move(*tracker));
  }

  /// Learns the target's colour in `learning_window` of `image` ([P1] Sec. V: the operator's
  /// window) taken at pose `read`. On failure the previous model stays.
  [[nodiscard]] ClutLearnResult learn(const ImageView& image, const Rect& learning_window,
                                      PanTilt<Scalar> read) noexcept {
    const ClutLearnResult r = clut_.learn(image, learning_window);
    if (!r.ok()) return r;
    have_last_ = false;
    ever_tracked_ = false;
    last_read_ = read;
    return r;
  }

  /// One frame taken at pose `read` (the unit's read-back) and time `stamp_s` (s, any monotonic
  /// clock). See PtuTrackStatus.
  [[nodiscard]] Result update(const ImageView& image, PanTilt<Scalar> read,
                              Scalar stamp_s) noexcept {
    Result out;
    out.read = read;
    out.stamp_s = stamp_s;
    if (!clut_.learned()) return out;
    if (!read.finite() || !std::isfinite(stamp_s)) {
      out.status = PtuTrackStatus::InvalidPose;
      return out;
    }
    // The unit moved since the last frame: the blob moved in the image by the LUT's reverse query.
    if (have_last_) {
      const auto pred = lut_.predict_pixel(last_u_, last_v_, read - last_read_);
      if (pred.ok()) (void)clut_.set_search_centre(pred.u, pred.v);
    }
    last_read_ = read;
    out.blob = clut_.update(image);
    out.next_window = clut_.search_window();
    switch (out.blob.status) {
      case ClutTrackStatus::Tracking:
        break;
      case ClutTrackStatus::Lost:
        lost(out);
        return out;
      case ClutTrackStatus::NotLearned:
        return out;
      default:
        out.status = PtuTrackStatus::InvalidImage;
        return out;
    }
    const Scalar u = out.blob.u, v = out.blob.v;
    const auto q = lut_.centring_move(u, v, read);
    const auto k = lut_.angle_per_pixel(u, v);
    if (!q.ok() || !k.ok() || !std::isfinite(out.blob.sigma_u)) {
      out.status = PtuTrackStatus::OutsideLut;
      have_last_ = false;
      return out;
    }
    out.status = PtuTrackStatus::Tracking;
    out.bearing_rad = read.pan_rad + q.delta.pan_rad + config_.bearing_offset_rad;
    out.spread_rad = out.blob.sigma_u * k.delta.pan_rad;
    const PanTilt<Scalar> target = config_.range.clamp(read + q.delta);
    out.has_command = std::abs(q.delta.pan_rad) >= config_.min_move_rad ||
                      std::abs(q.delta.tilt_rad) >= config_.min_move_rad;
    if (out.has_command) out.command = target;
    last_u_ = u, last_v_ = v, have_last_ = true;
    ever_tracked_ = true;
    last_seen_s_ = stamp_s;
    last_seen_pose_ = read;
    last_side_ = u <= static_cast<Scalar>(lut_.grid().centre_u()) ? 1 : -1;  // left half: pan +
    // The next frame's window: the present one joined with where the saccade brings the blob.
    const auto after = config_.predict_next_window
                           ? lut_.predict_pixel(u, v, target - read)
                           : PixelPrediction<Scalar>{LutStatus::NotConverged, 0, 0};
    if (after.ok()) {
      const Rect now = out.next_window;
      const Rect moved = Rect::centered(after.u, after.v, now.width, now.height);
      if (!moved.empty()) {
        const int x0 = std::min(now.x, moved.x), y0 = std::min(now.y, moved.y);
        const int x1 = std::max(now.right(), moved.right());
        const int y1 = std::max(now.bottom(), moved.bottom());
        out.next_window =
            clip(Rect{x0, y0, x1 - x0, y1 - y0}, lut_.grid().image_width, lut_.grid().image_height);
      }
    }
    return out;
  }

  /// Forgets the last position (e.g. after moving the unit by hand); keeps the colour model.
  void forget_position() noexcept { have_last_ = false; }

  [[nodiscard]] const ClutTracker<Scalar>& clut() const noexcept { return clut_; }
  /// The CLUT tracker itself, e.g. to move its window to where a calibration expects the blob.
  [[nodiscard]] ClutTracker<Scalar>& clut() noexcept { return clut_; }
  [[nodiscard]] const PtuLut<Scalar>& lut() const noexcept { return lut_; }
  [[nodiscard]] const Config& config() const noexcept { return config_; }

 private:
  PtuTracker(const Config& c, PtuLut<Scalar> lut, ClutTracker<Scalar> clut)
      : config_(c), lut_(std::move(lut)), clut_(std::move(clut)) {}

  void lost(Result& out) noexcept {
    out.status = PtuTrackStatus::Lost;
    have_last_ = false;
    if (!ever_tracked_) return;
    out.lost_s = std::max(Scalar(0), out.stamp_s - last_seen_s_);
    const PtuSearchConfig<Scalar>& s = config_.search;
    if (!s.enabled || out.lost_s < s.start_after_s) return;
    const Scalar t = out.lost_s - s.start_after_s;
    PanTilt<Scalar> p = last_seen_pose_;
    if (t < s.max_duration_s) {
      constexpr Scalar kTwoPi = Scalar(6.283185307179586476925);
      out.search = PtuSearchPhase::Sweeping;
      p.pan_rad +=
          static_cast<Scalar>(last_side_) * s.pan_amplitude_rad * std::sin(kTwoPi * t / s.period_s);
    } else {
      out.search = PtuSearchPhase::GaveUp;
    }
    out.has_command = true;
    out.command = config_.range.clamp(p);
  }

  Config config_;
  PtuLut<Scalar> lut_;
  ClutTracker<Scalar> clut_;
  PanTilt<Scalar> last_read_{};
  Scalar last_u_ = 0, last_v_ = 0;
  bool have_last_ = false;
  bool ever_tracked_ = false;
  Scalar last_seen_s_ = 0;
  PanTilt<Scalar> last_seen_pose_{};
  int last_side_ = 1;
};

using PtuTrackerd = PtuTracker<double>;
using PtuTrackerf = PtuTracker<float>;

}  // namespace pfollow
