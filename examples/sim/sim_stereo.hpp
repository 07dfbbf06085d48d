/// @file
/// [P1]'s two simulated pan/tilt cameras (Sony EVI-D100 model): each SimPtuCamera is a
/// drivers::FrameSource (640 x 480 colour frames on the run's Clock) and a drivers::PanTiltUnit
/// (absolute and relative moves at limited speed, read-back in whole counts of 0.0694 deg, pan
/// +-100 deg, tilt
/// +-25 deg, up to 300 deg/s pan). What a camera sees comes from a RenderFn (a static Scene for the
/// calibration and Table I, the SimWorld for following), rendered only around a region of interest
/// that the binary sets with set_render_hint() (the tracker's search window): the rest of the frame
/// is black, which a tracker that reads only its window cannot tell.
///
/// Frames: the rig is mounted on the robot base (REP-103); the cameras' pan axes stand at
/// (forward_m, +-baseline_m / 2, height_m) in the base frame (README: "stereo rig").
/// Decided (no numbers are given): frames every 1/30 s on the Clock, both cameras exposed at
/// the same instants (frame k at k / 30 s); a PTU command takes effect at once (no VISCA latency)
/// and the head moves at the commanded fraction of the maximum speed, without acceleration limit.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include <opencv2/core.hpp>

#include "drivers/interfaces.hpp"
#include "pfollow/image_view.hpp"
#include "sim/ptu_camera_model.hpp"
#include "sim/scene_renderer.hpp"

namespace pfollow::sim {

/// A Clock for runs without a world (static scenes): time advances only through sleep_until().
class ManualClock final : public drivers::Clock {
 public:
  [[nodiscard]] double now_s() const override { return t_s_; }
  void sleep_until(double t_s) override { t_s_ = std::max(t_s_, t_s); }

 private:
  double t_s_ = 0;
};

/// Renders what a camera sees with its head at (pan, tilt), only pixels inside `roi` (the rest
/// black).
using RenderFn = std::function<cv::Mat(SceneRenderer& renderer, double pan_rad, double tilt_rad,
                                       double noise_sigma, const cv::Rect& roi)>;

/// A RenderFn for a fixed scene given in the base frame (the robot at the world origin).
[[nodiscard]] inline RenderFn static_scene(const Scene& scene) {
  return
      [scene](SceneRenderer& r, double pan_rad, double tilt_rad, double noise_sigma,
              const cv::Rect& roi) { return r.render(scene, pan_rad, tilt_rad, noise_sigma, roi); };
}

/// One simulated PTU camera.
struct SimPtuCameraSpec {
  std::string name = "camera";
  PtuCameraModel model;  ///< lens, image size and the pan/tilt axes' position in the base frame
  PtuSpec ptu;           ///< EVI-D100 counts, limits, speeds
  double frame_period_s = 1.0 / 30.0;
  double noise_sigma = 3.0;  ///< per-channel gaussian pixel noise (8-bit levels)
  int roi_margin_px = 8;     ///< rendered around the render hint
};

/// The rig of [P1] Sec. VI: two different cameras (the LUT needs no identical cameras).
struct StereoRigSpec {
  double baseline_m = 0.30;  ///< distance between the pan axes (paper 1: 30 cm)
  double height_m = 1.2;     ///< pan/tilt axes above the floor
  double forward_m = 0.0;    ///< baseline midpoint ahead of the base origin
};

/// Left and right camera specs: focal lengths 700 / 680 px, k1 = -0.3 / -0.25, principal points
/// (331, 232) / (312, 247), optical centres 2 cm ahead of and 1.5 cm above the PTU axes.
[[nodiscard]] inline std::array<SimPtuCameraSpec, 2> stereo_camera_specs(
    const StereoRigSpec& rig = {}) {
  SimPtuCameraSpec l, r;
  l.name = "left camera";
  r.name = "right camera";
  l.model.p_base_axes = {rig.forward_m, rig.baseline_m / 2, rig.height_m};
  r.model.p_base_axes = {rig.forward_m, -rig.baseline_m / 2, rig.height_m};
  r.model.fx = r.model.fy = 680;
  r.model.cx = 312;
  r.model.cy = 247;
  r.model.k1 = -0.25;
  l.model.roll_rad = 1.5 * M_PI / 180.0;
  r.model.roll_rad = -1.0 * M_PI / 180.0;
  return {l, r};
}

/// A simulated EVI-D100 camera: frame source and pan/tilt unit on the run's Clock.
class SimPtuCamera final : public drivers::FrameSource, public drivers::PanTiltUnit {
 public:
  /// `clock` must outlive the camera; grab() sleeps on it until the next frame instant.
  SimPtuCamera(SimPtuCameraSpec spec, drivers::Clock& clock, RenderFn render, std::uint64_t seed)
      : spec_(std::move(spec)),
        clock_(&clock),
        render_(std::move(render)),
        renderer_(spec_.model, seed) {
    last_t_s_ = clock_->now_s();
  }

  [[nodiscard]] std::string name() const override { return spec_.name; }
  [[nodiscard]] std::string last_error() const override { return last_error_; }

  // --- FrameSource -------------------------------------------------------------------------------
  /// The next frame at k * frame_period_s (frames that already passed are dropped), rendered with
  /// the head where it is at that instant, only inside the render hint (plus roi_margin_px).
  [[nodiscard]] drivers::DeviceStatus grab(drivers::ColourFrame& out) override {
    if (failed()) return disconnected();
    const double period = spec_.frame_period_s;
    const auto due = static_cast<std::int64_t>(std::ceil(clock_->now_s() / period - 1e-9));
    frame_index_ = std::max(frame_index_ + 1, due);
    const double t = static_cast<double>(frame_index_) * period;
    clock_->sleep_until(t);
    if (failed()) return disconnected();
    advance(t);
    cv::Rect roi(0, 0, spec_.model.width, spec_.model.height);
    if (!hint_.empty()) {
      const int m = spec_.roi_margin_px;
      roi = cv::Rect(hint_.x - m, hint_.y - m, hint_.width + 2 * m, hint_.height + 2 * m) & roi;
    }
    out.bgr = render_ ? render_(renderer_, pos_.pan_rad, pos_.tilt_rad, spec_.noise_sigma, roi)
                      : cv::Mat(spec_.model.height, spec_.model.width, CV_8UC3, cv::Scalar::all(0));
    out.stamp_s = t;
    return drivers::DeviceStatus::Ok;
  }
  [[nodiscard]] int width_px() const override { return spec_.model.width; }
  [[nodiscard]] int height_px() const override { return spec_.model.height; }

  // --- PanTiltUnit -------------------------------------------------------------------------------
  [[nodiscard]] drivers::PanTiltLimits limits() const override {
    const PtuSpec& p = spec_.ptu;
    return {p.pan_min_rad,         p.pan_max_rad,          p.tilt_min_rad, p.tilt_max_rad,
            p.max_pan_speed_rad_s, p.max_tilt_speed_rad_s, p.step_rad,     p.step_rad};
  }
  /// OutOfRange (not sent) beyond the limits by more than half a count; InvalidArgument for NaN or
  /// a speed fraction outside (0, 1].
  [[nodiscard]] drivers::DeviceStatus move_absolute(const PanTiltd& target,
                                                    double speed_fraction = 1.0) override {
    if (failed()) return disconnected();
    advance(clock_->now_s());
    if (!target.finite() || !(speed_fraction > 0 && speed_fraction <= 1)) {
      last_error_ = "move: NaN target or speed fraction outside (0, 1]";
      return drivers::DeviceStatus::InvalidArgument;
    }
    const PtuSpec& p = spec_.ptu;
    const double slack = 0.5 * p.step_rad;
    if (target.pan_rad < p.pan_min_rad - slack || target.pan_rad > p.pan_max_rad + slack ||
        target.tilt_rad < p.tilt_min_rad - slack || target.tilt_rad > p.tilt_max_rad + slack) {
      last_error_ = "move beyond the pan/tilt limits";
      return drivers::DeviceStatus::OutOfRange;
    }
    target_ = {p.quantize_pan(target.pan_rad), p.quantize_tilt(target.tilt_rad)};
    speed_fraction_ = speed_fraction;
    return drivers::DeviceStatus::Ok;
  }
  /// Relative to the current (read-back) position, as VISCA's relative move.
  [[nodiscard]] drivers::DeviceStatus move_relative(const PanTiltd& delta,
                                                    double speed_fraction = 1.0) override {
    if (failed()) return disconnected();
    advance(clock_->now_s());
    return move_absolute(read_back() + delta, speed_fraction);
  }
  [[nodiscard]] drivers::DeviceStatus position(PanTiltd& out) override {
    if (failed()) return disconnected();
    advance(clock_->now_s());
    out = read_back();
    return drivers::DeviceStatus::Ok;
  }
  [[nodiscard]] drivers::DeviceStatus is_moving(bool& out) override {
    if (failed()) return disconnected();
    advance(clock_->now_s());
    out = pos_.pan_rad != target_.pan_rad || pos_.tilt_rad != target_.tilt_rad;
    return drivers::DeviceStatus::Ok;
  }

  // --- simulation only ---------------------------------------------------------------------------
  /// The region the next frames must render (e.g. the tracker's search window); empty = the whole
  /// image. Persists until changed.
  void set_render_hint(const Rect& region) noexcept { hint_ = region; }
  void clear_render_hint() noexcept { hint_ = Rect{}; }
  /// From `t_s` on every call returns Disconnected (a cable pulled).
  void fail_at(double t_s) noexcept { fail_at_s_ = t_s; }
  void set_render(RenderFn render) { render_ = std::move(render); }
  /// True head angles (not quantised while moving), rad.
  [[nodiscard]] PanTiltd true_position() {
    advance(clock_->now_s());
    return pos_;
  }
  /// Puts the head at `p` at once (test setup; quantised, clamped).
  void teleport(const PanTiltd& p) noexcept {
    pos_ = target_ = {spec_.ptu.quantize_pan(p.pan_rad), spec_.ptu.quantize_tilt(p.tilt_rad)};
  }
  [[nodiscard]] const SimPtuCameraSpec& spec() const noexcept { return spec_; }
  [[nodiscard]] const PtuCameraModel& model() const noexcept { return spec_.model; }
  [[nodiscard]] SceneRenderer& renderer() noexcept { return renderer_; }
  /// The whole image at the head's present pose, noise-free, from a renderer of its own (the
  /// frames' noise sequence and the clock are not touched): for pictures.
  [[nodiscard]] cv::Mat snapshot() {
    advance(clock_->now_s());
    SceneRenderer still(spec_.model, 0);
    const cv::Rect all(0, 0, spec_.model.width, spec_.model.height);
    return render_ ? render_(still, pos_.pan_rad, pos_.tilt_rad, 0.0, all) : cv::Mat();
  }

 private:
  [[nodiscard]] bool failed() const { return clock_->now_s() >= fail_at_s_; }
  drivers::DeviceStatus disconnected() {
    last_error_ = "simulated disconnection at t = " + std::to_string(fail_at_s_) + " s";
    return drivers::DeviceStatus::Disconnected;
  }
  [[nodiscard]] PanTiltd read_back() const noexcept {
    return {spec_.ptu.quantize_pan(pos_.pan_rad), spec_.ptu.quantize_tilt(pos_.tilt_rad)};
  }
  /// Moves the head toward the target at the speed limits up to time t_s.
  void advance(double t_s) noexcept {
    const double dt = t_s - last_t_s_;
    if (!(dt > 0)) return;
    last_t_s_ = t_s;
    auto approach = [](double x, double goal, double max_step) {
      const double d = goal - x;
      return std::abs(d) <= max_step ? goal : x + std::copysign(max_step, d);
    };
    pos_.pan_rad = approach(pos_.pan_rad, target_.pan_rad,
                            speed_fraction_ * spec_.ptu.max_pan_speed_rad_s * dt);
    pos_.tilt_rad = approach(pos_.tilt_rad, target_.tilt_rad,
                             speed_fraction_ * spec_.ptu.max_tilt_speed_rad_s * dt);
  }

  SimPtuCameraSpec spec_;
  drivers::Clock* clock_;
  RenderFn render_;
  SceneRenderer renderer_;
  PanTiltd pos_{};
  PanTiltd target_{};
  double speed_fraction_ = 1.0;
  double last_t_s_ = 0;
  std::int64_t frame_index_ = -1;
  Rect hint_{};
  double fail_at_s_ = std::numeric_limits<double>::infinity();
  std::string last_error_;
};

}  // namespace pfollow::sim
