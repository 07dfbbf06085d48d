/// @file
/// [P1]'s follower on the driver interfaces (examples/drivers/interfaces.hpp): the calibration
/// loop of one camera (pfollow::LutCalibration), the stereo head (pfollow::StereoFollower: grab and
/// read back both cameras, the library's step, both commands sent) and the follow loop
/// (pfollow::FollowController, the diff-drive kinematics and pfollow::WheelSpeedLoop between
/// frames). Only the binding lives here: every decision is the library's. The same code drives the
/// simulator and real devices.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <utility>

#include <opencv2/core.hpp>

#include "common/timing.hpp"
#include "drivers/interfaces.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/diff_drive.hpp"
#include "pfollow/follow_controller.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "pfollow/ptu_calibration.hpp"
#include "pfollow/ptu_lut.hpp"
#include "pfollow/ptu_tracker.hpp"
#include "pfollow/stereo_follower.hpp"
#include "pfollow/triangulation.hpp"
#include "pfollow/wheel_speed_loop.hpp"

namespace pfollow::examples {

/// Called with a one-line progress text now and then (the binary rewrites it in place on a
/// terminal).
using ProgressFn = std::function<void(const std::string& line)>;
/// Polled once a frame; true ends the run early (Ctrl-C).
using StopFn = std::function<bool()>;

/// A device call that did not return Ok: which device, what, and its last_error().
struct DeviceFailure {
  std::string device;
  drivers::DeviceStatus status = drivers::DeviceStatus::Ok;
  std::string message;
  [[nodiscard]] std::string describe() const {
    return device + ": " + drivers::to_string(status) +
           (message.empty() ? "" : " (" + message + ")");
  }
};

/// One camera as the follower pipeline sees it: a frame source and a pan/tilt unit, and (simulation
/// only) a hook told the region each next frame must contain (SimPtuCamera::set_render_hint).
struct StereoCamera {
  drivers::FrameSource* source = nullptr;
  drivers::PanTiltUnit* ptu = nullptr;
  std::function<void(const Rect&)> render_hint;
  [[nodiscard]] std::string name() const { return source ? source->name() : std::string("camera"); }
};

[[nodiscard]] inline ImageView view_of(const cv::Mat& m) {
  return *opencv::to_view(m, PixelFormat::Bgr8);
}

// ------------------------------------------------------------------------------------------------
// LUT calibration on one camera ([P1] Sec. III, Fig. 3)
// ------------------------------------------------------------------------------------------------

struct CameraCalibrationConfig {
  int grid_step_px = 10;  ///< paper 1, footnote 1
  /// The operator's learning window on the calibration blob, which stands straight ahead of the
  /// camera's pan axis (bearing 0): the bearing offset is then -theta_ref.pan (README, "Bearing
  /// offset").
  Rect learning_window;
  /// Nodes nearer the border than half the blob cannot be reached by its centroid: skipped and
  /// filled.
  double border_margin_px = 36;
  int settle_frames = 3;  ///< the tracker needs a frame or two to re-centre its window after a jump
  double search_scale = 2.5;
  ClutModel clut_model = ClutModel::Discriminative;  ///< Paper: ClutTrackerd::Config::paper()
};

/// The tracker config of a CLUT model: the library's default, or [P1]'s tracker as printed.
[[nodiscard]] inline ClutTrackerd::Config tracker_config_for(ClutModel model) {
  return model == ClutModel::Paper ? ClutTrackerd::Config::paper() : ClutTrackerd::Config{};
}

struct CameraCalibration {
  bool ok = false;
  std::string error;                    ///< why not ok (calibration failure, learning, device)
  std::optional<DeviceFailure> device;  ///< set when a device call failed
  bool stopped = false;                 ///< ended by StopFn
  CalibrationCounts counts;
  std::int64_t frames = 0;
  PanTiltd reference{};  ///< theta_ref, rad
  std::optional<PtuLutd> lut;
  double bearing_offset_rad =
      0;  ///< PtuLut::bearing_offset_rad(): the blob straight ahead at bearing 0
};

/// Runs LutCalibration closed loop on `cam`: learns the blob's colour in cfg.learning_window of the
/// first frame at the current pose, then feeds every frame (CLUT centroid + read-back) to the state
/// machine and executes its moves. Device failures end it (result.device).
[[nodiscard]] inline CameraCalibration calibrate_camera(StereoCamera& cam,
                                                        const CameraCalibrationConfig& cfg,
                                                        const ProgressFn& progress = {},
                                                        const StopFn& stop = {}) {
  CameraCalibration out;
  const auto fail_device = [&](const char* what, drivers::DeviceStatus s, drivers::Device& d) {
    out.device = DeviceFailure{d.name(), s, std::string(what) + ": " + d.last_error()};
    out.error = out.device->describe();
    return out;
  };
  const int w = cam.source->width_px(), h = cam.source->height_px();
  LutCalibrationConfigd cc;
  cc.grid = {w, h, cfg.grid_step_px};
  cc.settle_frames = cfg.settle_frames;
  cc.border_margin_px = cfg.border_margin_px;
  const drivers::PanTiltLimits lim = cam.ptu->limits();
  cc.pan_min_rad = lim.pan_min_rad, cc.pan_max_rad = lim.pan_max_rad;
  cc.tilt_min_rad = lim.tilt_min_rad, cc.tilt_max_rad = lim.tilt_max_rad;
  if (lim.pan_step_rad > 0) cc.position_tolerance_rad = lim.pan_step_rad;
  auto calibration = LutCalibration<double>::create(cc);
  ClutTrackerd::Config tc = tracker_config_for(cfg.clut_model);
  tc.search_scale = cfg.search_scale;
  auto tracker = ClutTrackerd::create(tc);
  if (!calibration) {
    out.error = std::string("calibration config: ") + to_string(calibration.error());
    return out;
  }
  if (!tracker) {
    out.error = std::string("tracker config: ") + to_string(tracker.error());
    return out;
  }
  drivers::ColourFrame frame;
  if (cam.render_hint) cam.render_hint(cfg.learning_window);  // learning reads only its window
  if (auto s = cam.source->grab(frame); s != drivers::DeviceStatus::Ok)
    return fail_device("grab", s, *cam.source);
  const auto learned = tracker->learn(view_of(frame.bgr), cfg.learning_window);
  if (!learned.ok()) {
    out.error = std::string("learning the blob's colour failed: ") + to_string(learned.status);
    return out;
  }
  CalibrationCommandKind kind = CalibrationCommandKind::Wait;
  int last_pct = -100;
  for (long k = 0; k < 5000000; ++k) {
    if (stop && stop()) {
      out.stopped = true;
      out.error = "stopped";
      return out;
    }
    if (cam.render_hint) cam.render_hint(tracker->search_window());
    if (auto s = cam.source->grab(frame); s != drivers::DeviceStatus::Ok)
      return fail_device("grab", s, *cam.source);
    const auto tr = tracker->update(view_of(frame.bgr));
    CalibrationFrame<double> f;
    if (auto s = cam.ptu->position(f.current); s != drivers::DeviceStatus::Ok)
      return fail_device("position", s, *cam.ptu);
    if (tr.ok()) f.blob = BlobCentroid<double>{tr.u, tr.v};
    const auto cmd = calibration->step(f);
    kind = cmd.kind;
    if (kind == CalibrationCommandKind::Finished || kind == CalibrationCommandKind::Failed) break;
    if (kind == CalibrationCommandKind::MoveTo) {
      // The driver knows where the machine wants the blob: centre the search window there.
      const auto p = calibration->progress();
      if (p.node_i >= 0)
        (void)tracker->set_search_centre(cc.grid.node_u(p.node_i), cc.grid.node_v(p.node_j));
      if (auto s = cam.ptu->move_absolute(cmd.target); s != drivers::DeviceStatus::Ok)
        return fail_device("move", s, *cam.ptu);
    }
    const auto p = calibration->progress();
    const int pct = p.nodes_total ? 100 * p.nodes_done / p.nodes_total : 0;
    if (progress && pct != last_pct) {
      last_pct = pct;
      progress(cam.name() + ": " + to_string(p.phase) + "  node " + std::to_string(p.nodes_done) +
               " / " + std::to_string(p.nodes_total) + "  frames " + std::to_string(p.frames_used));
    }
  }
  out.frames = calibration->progress().frames_used;
  if (kind != CalibrationCommandKind::Finished) {
    out.error = std::string("calibration failed: ") + to_string(calibration->failure());
    return out;
  }
  auto result = calibration->result();
  if (!result) {
    out.error = "calibration finished without a result";
    return out;
  }
  out.ok = true;
  out.counts = result->counts;
  out.reference = result->reference;
  out.lut = result->lut;
  out.bearing_offset_rad = result->lut.bearing_offset_rad();
  return out;
}

/// Both cameras' LUTs and bearing offsets (from the `lut` scenario, `calibrate` or the LUT files).
struct StereoLuts {
  PtuLutd left, right;
  double left_offset_rad = 0, right_offset_rad = 0;
  StereoLuts(PtuLutd l, PtuLutd r)
      : left(std::move(l)),
        right(std::move(r)),
        left_offset_rad(left.bearing_offset_rad()),
        right_offset_rad(right.bearing_offset_rad()) {}
  [[nodiscard]] const PtuLutd& lut(int i) const { return i == 0 ? left : right; }
  [[nodiscard]] double offset_rad(int i) const {
    return i == 0 ? left_offset_rad : right_offset_rad;
  }
};

// ------------------------------------------------------------------------------------------------
// Per-frame stereo tracking on drivers: pfollow::StereoFollower bound to two cameras and units
// ------------------------------------------------------------------------------------------------

using TargetShape = pfollow::TargetShape;

/// Clamps a pan/tilt target into the unit's limits.
[[nodiscard]] inline PanTiltd clamp_to(const drivers::PanTiltLimits& l, PanTiltd p) {
  return {std::clamp(p.pan_rad, l.pan_min_rad, l.pan_max_rad),
          std::clamp(p.tilt_rad, l.tilt_min_rad, l.tilt_max_rad)};
}

/// The unit's limits as the library's range.
[[nodiscard]] inline PanTiltRange<double> range_of(const drivers::PanTiltLimits& l) {
  return {l.pan_min_rad, l.pan_max_rad, l.tilt_min_rad, l.tilt_max_rad};
}

/// Both cameras' results and the target of one frame pair.
struct StereoObservation {
  StereoStepd step;
  double stamp_s = 0;
  double step_us = 0;      ///< wall time of the library's pair step (us)
  double step_cpu_us = 0;  ///< its thread CPU time (us)
  [[nodiscard]] bool tracked(int i) const { return i == 0 ? step.left.ok() : step.right.ok(); }
  /// The triangulated target, when the pair gave one.
  [[nodiscard]] std::optional<TriangulationResultd> target() const {
    if (!step.target.ok()) return std::nullopt;
    return step.target.target;
  }
  /// Flat targets: plain triangulate() of the same bearings, when it succeeded.
  [[nodiscard]] std::optional<TriangulationResultd> uncorrected() const {
    if (!step.target.uncorrected.ok()) return std::nullopt;
    return step.target.uncorrected;
  }
};

/// [P1]'s head on drivers: per frame both grabs and read-backs, pfollow::StereoFollower, both
/// commands sent. Only the binding lives here; every decision is the library's.
class StereoTrack {
 public:
  StereoTrack(StereoCamera left, StereoCamera right, double baseline_m)
      : cams_{std::move(left), std::move(right)} {
    config_.rig.baseline_m = baseline_m;
    config_.max_skew_s = 0.02;
  }
  void set_target_shape(TargetShape s) { config_.shape = s; }
  void set_clut_model(ClutModel m) { clut_model_ = m; }
  [[nodiscard]] TargetShape target_shape() const { return config_.shape; }
  [[nodiscard]] const TriangulationConfigd& rig() const { return config_.rig; }
  [[nodiscard]] StereoCamera& camera(int i) { return cams_[static_cast<std::size_t>(i)]; }
  /// The per-camera tracker settings (search window scale, search sweep) before learn().
  PtuSearchConfig<double> search{};

  /// Learns the colour in `window[i]` of a fresh frame of each camera (the operator's window,
  /// [P1] Sec. V) with the cameras' LUTs. Returns an error text, empty on success.
  [[nodiscard]] std::string learn(const StereoLuts& luts, const std::array<Rect, 2>& window,
                                  double search_scale, std::optional<DeviceFailure>& device) {
    std::array<PtuTrackerConfigd, 2> tc;
    for (std::size_t i = 0; i < 2; ++i) {
      tc[i].tracker = tracker_config_for(clut_model_);
      tc[i].tracker.search_scale = search_scale;
      tc[i].bearing_offset_rad = luts.offset_rad(static_cast<int>(i));
      tc[i].range = range_of(cams_[i].ptu->limits());
      tc[i].search = search;
      tc[i].predict_next_window = static_cast<bool>(cams_[i].render_hint);
    }
    follower_ = StereoFollowerd::create(config_, tc[0], luts.left, tc[1], luts.right);
    if (!follower_) return "invalid stereo configuration";
    for (std::size_t i = 0; i < 2; ++i) {
      StereoCamera& cam = cams_[i];
      if (cam.render_hint) cam.render_hint(window[i]);  // learning reads only its window
      drivers::ColourFrame& f = frames_[i];
      PanTiltd read;
      if (auto e = grab(cam, f, read)) {
        device = e;
        return e->describe();
      }
      PtuTrackerd& t = follower_->camera(static_cast<int>(i));
      const auto r = t.learn(view_of(f.bgr), window[i], read);
      if (!r.ok()) return cam.name() + ": learning the colour failed: " + to_string(r.status);
      if (cam.render_hint) cam.render_hint(t.clut().search_window());
    }
    return {};
  }

  /// One frame: grab and read back both cameras (they expose at the same instant), the library's
  /// step, then both units' commands.
  [[nodiscard]] std::optional<DeviceFailure> step(StereoObservation& out) {
    out = StereoObservation{};
    if (!follower_)
      return DeviceFailure{"stereo head", drivers::DeviceStatus::InvalidArgument, "not learned"};
    std::array<PanTiltd, 2> read;
    for (std::size_t i = 0; i < 2; ++i)
      if (auto e = grab(cams_[i], frames_[i], read[i])) return e;
    const StepTimer timer;
    out.step = follower_->update(view_of(frames_[0].bgr), read[0], frames_[0].stamp_s,
                                 view_of(frames_[1].bgr), read[1], frames_[1].stamp_s);
    out.step_us = timer.wall_us();
    out.step_cpu_us = timer.cpu_us();
    out.stamp_s = frames_[0].stamp_s;
    for (std::size_t i = 0; i < 2; ++i) {
      const PtuTrackResultd& r = i == 0 ? out.step.left : out.step.right;
      StereoCamera& cam = cams_[i];
      if (r.has_command)
        if (auto s = cam.ptu->move_absolute(r.command); s != drivers::DeviceStatus::Ok)
          return DeviceFailure{cam.ptu->name(), s, "move: " + cam.ptu->last_error()};
      if (cam.render_hint && !r.next_window.empty()) cam.render_hint(r.next_window);
    }
    return std::nullopt;
  }
  [[nodiscard]] const drivers::ColourFrame& last_frame(int i) const {
    return frames_[static_cast<std::size_t>(i)];
  }
  /// Camera i's present CLUT search window (empty before learn()).
  [[nodiscard]] Rect search_window(int i) const {
    return follower_ ? follower_->camera(i).clut().search_window() : Rect{};
  }

 private:
  static std::optional<DeviceFailure> grab(StereoCamera& cam, drivers::ColourFrame& f,
                                           PanTiltd& read) {
    if (auto s = cam.source->grab(f); s != drivers::DeviceStatus::Ok)
      return DeviceFailure{cam.source->name(), s, "grab: " + cam.source->last_error()};
    if (auto s = cam.ptu->position(read); s != drivers::DeviceStatus::Ok)
      return DeviceFailure{cam.ptu->name(), s, "position: " + cam.ptu->last_error()};
    return std::nullopt;
  }
  std::array<StereoCamera, 2> cams_;
  std::array<drivers::ColourFrame, 2> frames_;
  StereoConfigd config_;
  ClutModel clut_model_ = ClutModel::Discriminative;
  std::optional<StereoFollowerd> follower_;
};

// ------------------------------------------------------------------------------------------------
// Following on drivers: pfollow::FollowController and pfollow::WheelSpeedLoop bound to the base
// ------------------------------------------------------------------------------------------------

/// The follower's settings: the library's controller and wheel loop, and the binding's own.
struct FollowConfig {
  /// [P1] follows at 1.5 m (Sec. VI-B); PI on distance, P on bearing (see
  /// follow_controller.hpp).
  FollowControllerConfigd controller{};
  /// Wheel PIs on the measured wheel speeds, duty out, feed-forward set point / motor gain.
  WheelSpeedLoopConfigd wheels = [] {
    WheelSpeedLoopConfigd c;
    c.pid.kp = 0.6;
    c.pid.ki = 3.0;
    c.feed_forward_duty_per_mps = 1.0 / 1.2;
    return c;
  }();
  int wheel_substeps = 3;  ///< wheel loop updates per camera frame (90 Hz at 30 fps)
  /// Frame period used until two frames have been seen (s); then the frames' own stamps.
  double nominal_frame_period_s = 1.0 / 30.0;
  double search_scale = 2.0;              ///< CLUT search window / learning window (paper 1: 2)
  double learn_shrink = 0.85;             ///< learning window = this part of the projected torso
  PtuSearchConfig<double> head_search{};  ///< the heads' pan sweep when the target is lost
};

/// One control period of the follower: loop outputs and what was measured.
struct FollowSample {
  double t_s = 0;
  bool have_estimate = false;
  double est_distance_m = std::nan(""), est_bearing_rad = std::nan("");
  FollowCommandd command{};
  double v_mps = 0, omega_rad_s = 0;           ///< the controller's command
  double left_set_mps = 0, right_set_mps = 0;  ///< wheel setpoints
  double left_mps = 0, right_mps = 0;          ///< measured wheel speeds
  double left_duty = 0, right_duty = 0;
  StereoObservation obs;
};

/// How a follow run ended.
enum class FollowEnd : std::uint8_t { Completed, Stopped, DeviceFailed, SetupFailed };
[[nodiscard]] inline const char* to_string(FollowEnd e) {
  switch (e) {
    case FollowEnd::Completed:
      return "completed";
    case FollowEnd::Stopped:
      return "stopped by the user";
    case FollowEnd::DeviceFailed:
      return "device failure";
    case FollowEnd::SetupFailed:
      return "setup failed";
  }
  return "unknown";
}

struct FollowRun {
  FollowEnd end = FollowEnd::Completed;
  std::optional<DeviceFailure> device;
  std::string error;
  int frames = 0;
  int frames_with_estimate = 0;
};

/// Runs the follower for `duration_s` on the drivers: per frame StereoTrack::step, the controller,
/// then `wheel_substeps` wheel-loop updates spread over the frame period (the clock advanced
/// between them). On any device failure or stop request the base is stopped first. `observe`
/// (optional) is called after every frame. The trackers must be learned.
inline FollowRun follow_loop(StereoTrack& st, drivers::RobotBase& base, drivers::Clock& clock,
                             const FollowConfig& cfg, double duration_s,
                             const std::function<void(const FollowSample&)>& observe = {},
                             const StopFn& stop = {}, const ProgressFn& progress = {}) {
  FollowRun run;
  const auto failed = [&](DeviceFailure f) {
    (void)base.stop();
    run.end = FollowEnd::DeviceFailed;
    run.error = f.describe();
    run.device = std::move(f);
    return run;
  };
  auto ctl = FollowControllerd::create(cfg.controller);
  auto wheels = WheelSpeedLoopd::create(cfg.wheels);
  const DiffDriveConfigd drive{base.track_width_m()};
  if (!ctl || !wheels || !drive.valid() || cfg.wheel_substeps < 1) {
    (void)base.stop();
    run.end = FollowEnd::SetupFailed;
    run.error = "invalid follow configuration";
    return run;
  }
  const double t_start = clock.now_s();
  const int n = cfg.wheel_substeps;
  double last_t = std::nan("");
  while (clock.now_s() - t_start < duration_s) {
    if (stop && stop()) {
      (void)base.stop();
      run.end = FollowEnd::Stopped;
      return run;
    }
    FollowSample s;
    if (auto e = st.step(s.obs)) return failed(*e);
    const double t = s.obs.stamp_s;
    const double period =
        std::isfinite(last_t) ? std::clamp(t - last_t, 1e-3, 0.5) : cfg.nominal_frame_period_s;
    last_t = t;
    ++run.frames;
    s.t_s = t;
    std::optional<FollowTargetd> target;
    if (const auto tr = s.obs.target()) {
      target = FollowTargetd{tr->distance_m, tr->bearing_rad, s.obs.step.target.stamp_s};
      s.have_estimate = true;
      s.est_distance_m = tr->distance_m;
      s.est_bearing_rad = tr->bearing_rad;
      ++run.frames_with_estimate;
    }
    s.command = ctl->update(t, target);
    s.v_mps = s.command.v_mps, s.omega_rad_s = s.command.omega_rad_s;
    const WheelPaird set = wheel_setpoints(drive, s.v_mps, s.omega_rad_s);
    s.left_set_mps = set.left_mps, s.right_set_mps = set.right_mps;
    for (int k = 0; k < n; ++k) {
      if (k > 0) clock.sleep_until(t + period * k / n);
      drivers::WheelSpeeds ws;
      if (auto e = base.wheel_speeds(ws); e != drivers::DeviceStatus::Ok)
        return failed({base.name(), e, "wheel speeds: " + base.last_error()});
      const WheelDutyd duty = wheels->update(set, {ws.left_mps, ws.right_mps}, period / n);
      if (k == 0) {
        s.left_mps = ws.left_mps, s.right_mps = ws.right_mps;
        s.left_duty = duty.left, s.right_duty = duty.right;
      }
      if (auto e = base.drive_duty(duty.left, duty.right); e != drivers::DeviceStatus::Ok)
        return failed({base.name(), e, "drive: " + base.last_error()});
    }
    if (observe) observe(s);
    if (progress && run.frames % 30 == 0) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "following: t = %5.1f / %.0f s, frames %d, estimate in %d",
                    t - t_start, duration_s, run.frames, run.frames_with_estimate);
      progress(buf);
    }
  }
  (void)base.stop();
  return run;
}

}  // namespace pfollow::examples
