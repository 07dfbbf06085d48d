/// @file
/// Paper 1's scenarios on the simulated PTU cameras (issue 5): `lut` (both cameras calibrate their
/// look-up tables on rendered images with pfollow::LutCalibration; pointing residual of the LUT
/// beside a single proportional gain), `distance-table` (Table I: a 30 x 30 cm blue sheet at 1.0
/// ... 4.0 m) and `follow-stereo` (the robot follows a person down the simulated hallway at 1.5 m).
/// Each returns a result struct; the binary (examples/stereo_follower.cpp) prints tables and writes
/// CSV and plots, the tests assert the figures.
///
/// The per-camera pipeline (calibrate_camera, StereoTrack) sees only the driver interfaces, so the
/// same code drives real cameras; the scenario functions add the simulated scenes and the ground
/// truth.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "drivers/interfaces.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "pfollow/pid.hpp"
#include "pfollow/ptu_calibration.hpp"
#include "pfollow/ptu_lut.hpp"
#include "pfollow/triangulation.hpp"
#include "sim/sim_base.hpp"
#include "sim/sim_stereo.hpp"
#include "sim/world.hpp"

namespace pfollow::examples {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;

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

/// A StereoCamera bound to a simulated camera (render hints on).
[[nodiscard]] inline StereoCamera bind(sim::SimPtuCamera& cam) {
  StereoCamera c;
  c.source = &cam;
  c.ptu = &cam;
  c.render_hint = [&cam](const Rect& r) { cam.set_render_hint(r); };
  return c;
}

[[nodiscard]] inline ImageView view_of(const cv::Mat& m) {
  return *opencv::to_view(m, PixelFormat::Bgr8);
}

/// Mean and sample standard deviation.
struct MeanSd {
  double mean = std::nan("");
  double sd = std::nan("");
  std::size_t n = 0;
};
[[nodiscard]] inline MeanSd mean_sd(const std::vector<double>& x) {
  MeanSd r;
  r.n = x.size();
  if (x.empty()) return r;
  double s = 0;
  for (double v : x) s += v;
  r.mean = s / static_cast<double>(x.size());
  double q = 0;
  for (double v : x) q += (v - r.mean) * (v - r.mean);
  r.sd = x.size() > 1 ? std::sqrt(q / static_cast<double>(x.size() - 1)) : 0.0;
  return r;
}
[[nodiscard]] inline double median(std::vector<double> x) {
  if (x.empty()) return std::nan("");
  std::sort(x.begin(), x.end());
  return x[x.size() / 2];
}

// ------------------------------------------------------------------------------------------------
// LUT calibration on one camera (paper 1, Sec. III, Fig. 3)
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

/// The tracker config of the scenarios: the library's default, or paper 1's tracker as printed.
[[nodiscard]] inline ClutTrackerd::Config scenario_tracker_config(ClutModel model) {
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
  double bearing_offset_rad = 0;  ///< bearing_offset_of(lut): the blob straight ahead at bearing 0
};

/// Bearing offset of a camera whose LUT was calibrated with the blob straight ahead (bearing 0):
/// -(theta_ref.pan + the LUT's pan at the image centre), so that the per-frame bearing read.pan +
/// lookup(u, v).pan + offset is 0 for that blob centred from theta_ref through the same
/// interpolation. The LUT's value at the centre is 0 up to the noise of the nodes around it (0.1
/// mrad here, 0.2 cm of distance at 2.5 m); the blob is kept near the centre, so taking it into the
/// offset cancels that noise instead of adding it to every bearing.
[[nodiscard]] inline double bearing_offset_of(const PtuLutd& lut) {
  const LutGrid& g = lut.grid();
  const auto c = lut.lookup(g.centre_u(), g.centre_v());
  return -lut.data().reference.pan_rad - (c.ok() ? c.delta.pan_rad : 0.0);
}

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
  ClutTrackerd::Config tc = scenario_tracker_config(cfg.clut_model);
  tc.search_scale = cfg.search_scale;
  auto tracker = ClutTrackerd::create(tc);
  if (!calibration) {
    out.error = std::string("calibration config: ") + to_string(cc.validate());
    return out;
  }
  if (!tracker) {
    out.error = "tracker config invalid";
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
  out.bearing_offset_rad = bearing_offset_of(result->lut);
  return out;
}

// ------------------------------------------------------------------------------------------------
// Per-frame stereo tracking: CLUT in both cameras, LUT saccades, law-of-sines triangulation
// ------------------------------------------------------------------------------------------------

/// One camera's tracking state.
struct CameraTrack {
  std::optional<ClutTrackerd> tracker;
  std::optional<PtuLutd> lut;
  double bearing_offset_rad = 0;
  PanTiltd last_read{};
  double last_u = 0, last_v = 0;
  bool have_last = false;
};

/// What one camera saw in a frame.
struct CameraObservation {
  bool ok = false;  ///< tracked and the LUT answered: bearing valid
  ClutTrackStatus track = ClutTrackStatus::NotLearned;
  double u = std::nan(""), v = std::nan("");
  double bearing_rad = std::nan("");  ///< from the camera's pan axis, CCW from +x (robot frame)
  /// The blob's angular standard deviation along pan (rad, tangent units): the tracker's sigma_u
  /// times the LUT's pan angle per pixel at the centroid (central difference). NaN when the LUT
  /// does not answer there.
  double spread_rad = std::nan("");
  PanTiltd read{};
  Rect search_window;
};

/// Clamps a pan/tilt target into the unit's limits.
[[nodiscard]] inline PanTiltd clamp_to(const drivers::PanTiltLimits& l, PanTiltd p) {
  return {std::clamp(p.pan_rad, l.pan_min_rad, l.pan_max_rad),
          std::clamp(p.tilt_rad, l.tilt_min_rad, l.tilt_max_rad)};
}

/// The frame part of one camera's step, after grab(): read-back, search-window prediction from the
/// PTU's motion since the last frame (the LUT's reverse query), CLUT update, LUT centring move
/// (saccade, paper 1, Sec. III-IV), bearing = pan + LUT delta pan + offset. Returns the device
/// failure, if any.
[[nodiscard]] inline std::optional<DeviceFailure> track_camera(StereoCamera& cam, CameraTrack& ct,
                                                               const drivers::ColourFrame& frame,
                                                               CameraObservation& obs) {
  obs = CameraObservation{};
  PanTiltd read;
  if (auto s = cam.ptu->position(read); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{cam.ptu->name(), s, "position: " + cam.ptu->last_error()};
  obs.read = read;
  if (ct.have_last) {
    const auto pred = ct.lut->predict_pixel(ct.last_u, ct.last_v, read - ct.last_read);
    if (pred.ok()) (void)ct.tracker->set_search_centre(pred.u, pred.v);
  }
  ct.last_read = read;
  obs.search_window = ct.tracker->search_window();
  const auto tr = ct.tracker->update(view_of(frame.bgr));
  obs.track = tr.status;
  if (!tr.ok()) {
    ct.have_last = false;
    return std::nullopt;
  }
  obs.u = tr.u, obs.v = tr.v;
  const auto q = ct.lut->centring_move(tr.u, tr.v, read);
  if (!q.ok()) {
    ct.have_last = false;
    return std::nullopt;
  }
  const PanTiltd target = clamp_to(cam.ptu->limits(), read + q.delta);
  if (auto s = cam.ptu->move_absolute(target); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{cam.ptu->name(), s, "move: " + cam.ptu->last_error()};
  ct.last_u = tr.u, ct.last_v = tr.v, ct.have_last = true;
  obs.ok = true;
  obs.bearing_rad = read.pan_rad + q.delta.pan_rad + ct.bearing_offset_rad;
  if (std::isfinite(tr.sigma_u)) {  // tangent units: sigma_u times the LUT's pan per pixel there
    const auto a = ct.lut->lookup(tr.u - 1, tr.v), b = ct.lut->lookup(tr.u + 1, tr.v);
    if (a.ok() && b.ok())
      obs.spread_rad = tr.sigma_u * std::abs(a.delta.pan_rad - b.delta.pan_rad) / 2;
  }
  // The next frame's window: where the saccade should bring the blob, and where it is now (the move
  // may not end within a frame).
  if (cam.render_hint) {
    const Rect now = ct.tracker->search_window();
    const auto after = ct.lut->predict_pixel(tr.u, tr.v, target - read);
    Rect hint = now;
    if (after.ok()) {
      const Rect moved = Rect::centered(after.u, after.v, now.width, now.height);
      const int x0 = std::min(now.x, moved.x), y0 = std::min(now.y, moved.y);
      const int x1 = std::max(now.x + now.width, moved.x + moved.width);
      const int y1 = std::max(now.y + now.height, moved.y + moved.height);
      hint = Rect{x0, y0, x1 - x0, y1 - y0};
    }
    cam.render_hint(hint);
  }
  return std::nullopt;
}

/// What the tracked colour is on, for the triangulation.
enum class TargetShape {
  Round,  ///< a body (a person's torso): each camera's blob is centred on its own line of sight to
          ///< the body's axis, plain triangulate()
  Flat,   ///< a flat target facing the rig (paper 1's Table I sheet, a sign): the perspective
          ///< eccentricity of its centroid is corrected by triangulate_planar_target()
};

/// Both cameras' observations and the triangulated target of one frame.
struct StereoObservation {
  std::array<CameraObservation, 2> cam;
  std::optional<TriangulationResultd>
      target;  ///< set when both bearings are valid and the triangulation is Ok
  std::optional<TriangulationResultd>
      uncorrected;  ///< TargetShape::Flat only: plain triangulate() of the same bearings
  double stamp_s = 0;
};

/// Paper 1's per-frame pipeline for the pair: grab both, track both, saccade both, triangulate.
class StereoTrack {
 public:
  StereoTrack(StereoCamera left, StereoCamera right, double baseline_m)
      : cams_{std::move(left), std::move(right)} {
    rig_.baseline_m = baseline_m;
  }
  [[nodiscard]] CameraTrack& track(int i) { return tracks_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] StereoCamera& camera(int i) { return cams_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] const TriangulationConfigd& rig() const { return rig_; }
  void set_target_shape(TargetShape s) { shape_ = s; }
  void set_clut_model(ClutModel m) { clut_model_ = m; }
  [[nodiscard]] TargetShape target_shape() const { return shape_; }

  /// Learns the colour in `window[i]` of a fresh frame of each camera (the operator's window, paper
  /// 1, Sec. V). Returns an error text, empty on success.
  [[nodiscard]] std::string learn(const std::array<Rect, 2>& window, double search_scale,
                                  std::optional<DeviceFailure>& device) {
    for (std::size_t i = 0; i < 2; ++i) {
      StereoCamera& cam = cams_[i];
      CameraTrack& ct = tracks_[i];
      ClutTrackerd::Config tc = scenario_tracker_config(clut_model_);
      tc.search_scale = search_scale;
      ct.tracker = ClutTrackerd::create(tc);
      ct.have_last = false;
      if (cam.render_hint) cam.render_hint(window[i]);  // learning reads only its window
      drivers::ColourFrame f;
      if (auto s = cam.source->grab(f); s != drivers::DeviceStatus::Ok) {
        device = DeviceFailure{cam.source->name(), s, "grab: " + cam.source->last_error()};
        return device->describe();
      }
      last_frames_[i] = f;
      const auto r = ct.tracker->learn(view_of(f.bgr), window[i]);
      if (!r.ok()) return cam.name() + ": learning the colour failed: " + to_string(r.status);
      if (cam.render_hint) cam.render_hint(ct.tracker->search_window());
    }
    return {};
  }

  /// One frame: grab and track both cameras (they expose at the same instant), then triangulate.
  [[nodiscard]] std::optional<DeviceFailure> step(StereoObservation& out) {
    out = StereoObservation{};
    for (std::size_t i = 0; i < 2; ++i) {
      StereoCamera& cam = cams_[i];
      drivers::ColourFrame& f = last_frames_[i];
      if (auto s = cam.source->grab(f); s != drivers::DeviceStatus::Ok)
        return DeviceFailure{cam.source->name(), s, "grab: " + cam.source->last_error()};
      out.stamp_s = f.stamp_s;
      if (auto e = track_camera(cam, tracks_[i], f, out.cam[i])) return e;
    }
    if (out.cam[0].ok && out.cam[1].ok) {
      const auto r = triangulate(rig_, out.cam[0].bearing_rad, out.cam[1].bearing_rad);
      if (shape_ == TargetShape::Flat) {
        if (r.ok()) out.uncorrected = r;
        const auto c =
            triangulate_planar_target(rig_, out.cam[0].bearing_rad, out.cam[1].bearing_rad,
                                      out.cam[0].spread_rad, out.cam[1].spread_rad);
        if (c.ok()) out.target = c;
      } else if (r.ok()) {
        out.target = r;
      }
    }
    return std::nullopt;
  }
  [[nodiscard]] const drivers::ColourFrame& last_frame(int i) const {
    return last_frames_[static_cast<std::size_t>(i)];
  }

 private:
  std::array<StereoCamera, 2> cams_;
  std::array<CameraTrack, 2> tracks_;
  std::array<drivers::ColourFrame, 2> last_frames_;
  TriangulationConfigd rig_;
  TargetShape shape_ = TargetShape::Round;
  ClutModel clut_model_ = ClutModel::Discriminative;
};

// ------------------------------------------------------------------------------------------------
// Scenario helpers (simulation truth)
// ------------------------------------------------------------------------------------------------

/// Learning window: the central `shrink` part of the projected bounding box of 3-D points (base
/// frame) seen by `model` at head angles `p` (the operator drawing a window on the target).
[[nodiscard]] inline std::optional<Rect> projected_window(const sim::PtuCameraModel& model,
                                                          const PanTiltd& p,
                                                          const std::vector<Eigen::Vector3d>& pts,
                                                          double shrink) {
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const auto& x : pts) {
    const auto px = model.project(x, p.pan_rad, p.tilt_rad);
    if (!px) return std::nullopt;
    u0 = std::min(u0, px->x()), v0 = std::min(v0, px->y()), u1 = std::max(u1, px->x()),
    v1 = std::max(v1, px->y());
  }
  const int w = std::max(4, static_cast<int>((u1 - u0) * shrink));
  const int h = std::max(4, static_cast<int>((v1 - v0) * shrink));
  const Rect r =
      clip(Rect::centered((u0 + u1) / 2, (v0 + v1) / 2, w, h), model.width, model.height);
  if (r.empty()) return std::nullopt;
  return r;
}

[[nodiscard]] inline std::vector<Eigen::Vector3d> sheet_corners(const sim::Sheet& s) {
  const Eigen::Vector3d side(-std::sin(s.yaw_rad), std::cos(s.yaw_rad), 0.0);
  std::vector<Eigen::Vector3d> c;
  for (int a : {-1, 1})
    for (int b : {-1, 1})
      c.push_back(s.centre + a * side * s.width / 2 + Eigen::Vector3d(0, 0, b * s.height / 2));
  return c;
}

/// Moves the head to `target` and lets the clock run until it is there (setup, no tracking).
[[nodiscard]] inline std::optional<DeviceFailure> point_at(drivers::Clock& clock,
                                                           drivers::PanTiltUnit& ptu,
                                                           const PanTiltd& target) {
  if (auto s = ptu.move_absolute(clamp_to(ptu.limits(), target)); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{ptu.name(), s, "move: " + ptu.last_error()};
  clock.sleep_until(clock.now_s() + 1.0);
  return std::nullopt;
}

/// Both cameras' LUTs and bearing offsets (from the `lut` scenario, `calibrate` or the LUT files).
struct StereoLuts {
  PtuLutd left, right;
  double left_offset_rad = 0, right_offset_rad = 0;
  StereoLuts(PtuLutd l, PtuLutd r)
      : left(std::move(l)),
        right(std::move(r)),
        left_offset_rad(bearing_offset_of(left)),
        right_offset_rad(bearing_offset_of(right)) {}
  [[nodiscard]] const PtuLutd& lut(int i) const { return i == 0 ? left : right; }
  [[nodiscard]] double offset_rad(int i) const {
    return i == 0 ? left_offset_rad : right_offset_rad;
  }
};

/// The LUT a perfect calibration would measure on `model` (simulation oracle, for tests): the blob
/// straight ahead of the pan axis at `distance_m`, theta_ref the pose that puts it at the image
/// centre, LUT(node) = theta_ref - the pose that puts it at the node (paper 1, Sec. III); nodes the
/// model cannot reach are left to PtuLutBuilder's fill.
[[nodiscard]] inline std::optional<PtuLutd> model_lut(const sim::PtuCameraModel& model,
                                                      int grid_step_px, double distance_m = 2.5) {
  const LutGrid grid{model.width, model.height, grid_step_px};
  PtuLutBuilderd builder(grid);
  const Eigen::Vector3d blob = model.p_base_axes + Eigen::Vector3d(distance_m, 0, 0);
  const Eigen::Vector2d c = model.image_centre();
  const auto ref = model.angles_for_pixel(blob, c.x(), c.y(), {0, 0});
  if (!ref) return std::nullopt;
  for (int j = 0; j < grid.nodes_v(); ++j)
    for (int i = 0; i < grid.nodes_u(); ++i) {
      const auto a = model.angles_for_pixel(blob, grid.node_u(i), grid.node_v(j), *ref);
      if (a) builder.set_node(i, j, {ref->x() - a->x(), ref->y() - a->y()});
    }
  auto lut = builder.build_lut();
  if (!lut) return std::nullopt;
  auto data = lut->data();
  data.reference = {ref->x(), ref->y()};
  return PtuLutd::create(std::move(data));
}

/// The two simulated cameras of a scenario on one clock.
struct SimStereoRig {
  sim::StereoRigSpec spec;
  std::array<sim::SimPtuCameraSpec, 2> camera_specs;
  sim::SimPtuCamera left, right;
  SimStereoRig(const sim::StereoRigSpec& rig, drivers::Clock& clock, std::uint64_t seed)
      : spec(rig),
        camera_specs(sim::stereo_camera_specs(rig)),
        left(camera_specs[0], clock, {}, seed * 2 + 1),
        right(camera_specs[1], clock, {}, seed * 2 + 2) {}
  [[nodiscard]] sim::SimPtuCamera& cam(int i) { return i == 0 ? left : right; }
};

// ------------------------------------------------------------------------------------------------
// Scenario 1: lut
// ------------------------------------------------------------------------------------------------

struct LutScenarioConfig {
  int grid_step_px = 10;  ///< the paper's grid; tests use a coarser one
  double blob_distance_m =
      2.5;  ///< green 25 x 25 cm calibration sheet straight ahead of each camera
  double blob_size_m = 0.25;
  int residual_cell_px = 20;  ///< residual map resolution
  std::uint64_t seed = 1;
  sim::StereoRigSpec rig;
  ClutModel clut_model = ClutModel::Discriminative;
};

/// Pointing residual of one method over the image (px): where the pixel's target lands after one
/// move.
struct ResidualStats {
  double median_px = std::nan("");
  double max_px = std::nan("");
  std::size_t n = 0;
};

struct CameraLutReport {
  std::string name;
  CameraCalibration calibration;
  ResidualStats lut_centring;  ///< PtuLut::centring_move from a level pose (pfollow's saccade)
  ResidualStats lut_lookup;    ///< PtuLut::lookup (the paper's method as printed)
  ResidualStats
      single_gain;  ///< one proportional gain per axis, measured from the LUT at the centre
  double gain_pan_rad_per_px = 0, gain_tilt_rad_per_px = 0;
  cv::Mat map_centring, map_lookup, map_gain;  ///< CV_32F residual maps, one value per cell (px)
  double wall_s = 0;
};

struct LutScenarioResult {
  bool ok = false;
  std::string error;
  std::optional<DeviceFailure> device;
  std::array<CameraLutReport, 2> cameras;
  [[nodiscard]] StereoLuts luts() const {
    return {*cameras[0].calibration.lut, *cameras[1].calibration.lut};
  }
};

/// Residuals against the exact camera model after one move from a level pose (target at the
/// calibration distance), for the LUT's centring move, its plain lookup and a single gain.
inline void pointing_residuals(const sim::PtuCameraModel& model, const PtuLutd& lut,
                               double distance_m, int cell, CameraLutReport& rep) {
  const Eigen::Vector2d centre = model.image_centre();
  const double k_u = -(lut.lookup(centre.x() + 20, centre.y()).delta.pan_rad -
                       lut.lookup(centre.x() - 20, centre.y()).delta.pan_rad) /
                     40.0;
  const double k_v = (lut.lookup(centre.x(), centre.y() + 20).delta.tilt_rad -
                      lut.lookup(centre.x(), centre.y() - 20).delta.tilt_rad) /
                     40.0;
  rep.gain_pan_rad_per_px = k_u, rep.gain_tilt_rad_per_px = k_v;
  std::vector<double> rl, rc, rg;
  rep.map_lookup = cv::Mat(model.height / cell, model.width / cell, CV_32F, cv::Scalar(0));
  rep.map_centring = rep.map_lookup.clone();
  rep.map_gain = rep.map_lookup.clone();
  for (int v = cell / 2; v < model.height; v += cell)
    for (int u = cell / 2; u < model.width; u += cell) {
      const Eigen::Vector3d target = model.unproject(u, v, distance_m, 0, 0);
      const auto q = lut.lookup(u, v);
      const auto qc = lut.centring_move(u, v, {0.0, 0.0});
      if (!q.ok() || !qc.ok()) continue;
      const auto a = model.project(target, q.delta.pan_rad, q.delta.tilt_rad);
      const auto c = model.project(target, qc.delta.pan_rad, qc.delta.tilt_rad);
      const auto g = model.project(target, -k_u * (u - centre.x()), k_v * (v - centre.y()));
      const int row = v / cell, col = u / cell;
      if (row >= rep.map_lookup.rows || col >= rep.map_lookup.cols) continue;
      if (a)
        rl.push_back((*a - centre).norm()),
            rep.map_lookup.at<float>(row, col) = static_cast<float>(rl.back());
      if (c)
        rc.push_back((*c - centre).norm()),
            rep.map_centring.at<float>(row, col) = static_cast<float>(rc.back());
      if (g)
        rg.push_back((*g - centre).norm()),
            rep.map_gain.at<float>(row, col) = static_cast<float>(rg.back());
    }
  auto stats = [](std::vector<double> x) {
    ResidualStats s;
    s.n = x.size();
    if (x.empty()) return s;
    std::sort(x.begin(), x.end());
    s.median_px = x[x.size() / 2];
    s.max_px = x.back();
    return s;
  };
  rep.lut_lookup = stats(rl);
  rep.lut_centring = stats(rc);
  rep.single_gain = stats(rg);
}

/// Scenario `lut`: each camera of `rig` calibrates on a green sheet straight ahead of it; the LUTs
/// are left in result.cameras[i].calibration.lut.
[[nodiscard]] inline LutScenarioResult run_lut_scenario(SimStereoRig& rig, drivers::Clock& clock,
                                                        const LutScenarioConfig& cfg,
                                                        const ProgressFn& progress = {},
                                                        const StopFn& stop = {}) {
  LutScenarioResult out;
  for (int i = 0; i < 2; ++i) {
    sim::SimPtuCamera& cam = rig.cam(i);
    CameraLutReport& rep = out.cameras[static_cast<std::size_t>(i)];
    rep.name = cam.name();
    const auto t0 = std::chrono::steady_clock::now();
    sim::Scene scene;
    const sim::Sheet blob{
        {cfg.blob_distance_m, cam.model().p_base_axes.y(), cam.model().p_base_axes.z()},
        cfg.blob_size_m,
        cfg.blob_size_m,
        0.0,
        {40, 180, 40}};
    scene.sheets.push_back(blob);
    cam.set_render(sim::static_scene(scene));
    if (auto e = point_at(clock, cam, {0, 0})) {
      out.device = e;
      out.error = e->describe();
      return out;
    }
    const auto lw = projected_window(cam.model(), {0, 0}, sheet_corners(blob), 0.6);
    if (!lw) {
      out.error = rep.name + ": calibration blob not in view";
      return out;
    }
    CameraCalibrationConfig cc;
    cc.grid_step_px = cfg.grid_step_px;
    cc.learning_window = *lw;
    cc.clut_model = cfg.clut_model;
    StereoCamera sc = bind(cam);
    rep.calibration = calibrate_camera(sc, cc, progress, stop);
    rep.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!rep.calibration.ok) {
      out.device = rep.calibration.device;
      out.error = rep.name + ": " + rep.calibration.error;
      return out;
    }
    pointing_residuals(cam.model(), *rep.calibration.lut, cfg.blob_distance_m, cfg.residual_cell_px,
                       rep);
  }
  out.ok = true;
  return out;
}

// ------------------------------------------------------------------------------------------------
// Scenario 2: distance-table (paper 1, Table I)
// ------------------------------------------------------------------------------------------------

/// Paper 1, Table I: ground truth, mean and standard deviation of the estimated distance (m).
struct PaperTableRow {
  double true_m, mean_m, sd_m;
};
inline constexpr std::array<PaperTableRow, 7> kPaperTableI{{{1.0, 1.0228, 0.0067},
                                                            {1.5, 1.4935, 0.0125},
                                                            {2.0, 2.0250, 0.0216},
                                                            {2.5, 2.5037, 0.0302},
                                                            {3.0, 2.9771, 0.0334},
                                                            {3.5, 3.4754, 0.0643},
                                                            {4.0, 3.9493, 0.1052}}};

struct DistanceTableConfig {
  std::vector<double> distances_m{1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0};
  int frames = 50;         ///< estimates averaged per distance (paper: 50)
  int warmup_frames = 10;  ///< frames to centre both cameras first
  double sheet_size_m = 0.30;
  sim::Bgr colour{200, 60, 20};  ///< blue paper
  /// Flat: the sheet's centroid eccentricity is corrected (triangulate_planar_target), Round: plain
  /// triangulate() as in paper 1. Both are reported (DistanceTableRow::estimate / uncorrected).
  TargetShape shape = TargetShape::Flat;
  std::uint64_t seed = 1;
  ClutModel clut_model = ClutModel::Discriminative;
};

struct DistanceTableRow {
  double true_m = 0;
  MeanSd estimate;     ///< of the estimated distance (m), with DistanceTableConfig::shape
  MeanSd uncorrected;  ///< shape Flat: plain triangulate() of the same frames (paper 1's method)
  std::optional<PaperTableRow> paper;  ///< the paper's row at this distance, if any
  int frames_failed = 0;               ///< frames without an estimate
  std::string error;                   ///< learning failure
};

struct DistanceTableResult {
  bool ok = false;
  std::string error;
  std::optional<DeviceFailure> device;
  std::vector<DistanceTableRow> rows;
};

/// Scenario `distance-table`: a blue 30 x 30 cm sheet at each distance straight ahead of the rig's
/// midpoint (perpendicular to the baseline), both cameras centring it by LUT saccades, distance by
/// the law of sines. `luts` and `offsets` come from the `lut` scenario (or files).
[[nodiscard]] inline DistanceTableResult run_distance_table(
    SimStereoRig& rig, drivers::Clock& clock, const StereoLuts& luts,
    const DistanceTableConfig& cfg, const ProgressFn& progress = {}, const StopFn& stop = {}) {
  DistanceTableResult out;
  for (double d : cfg.distances_m) {
    DistanceTableRow row;
    row.true_m = d;
    for (const auto& p : kPaperTableI)
      if (std::abs(p.true_m - d) < 1e-9) row.paper = p;
    sim::Scene scene;
    const sim::Sheet sheet{{rig.spec.forward_m + d, 0.0, rig.spec.height_m},
                           cfg.sheet_size_m,
                           cfg.sheet_size_m,
                           0.0,
                           cfg.colour};
    scene.sheets.push_back(sheet);
    StereoTrack st(bind(rig.left), bind(rig.right), rig.spec.baseline_m);
    st.set_target_shape(cfg.shape);
    st.set_clut_model(cfg.clut_model);
    std::array<Rect, 2> windows;
    const auto b = predict_bearings(st.rig(), d, 0.0);
    for (int i = 0; i < 2; ++i) {
      sim::SimPtuCamera& cam = rig.cam(i);
      cam.set_render(sim::static_scene(scene));
      const double bearing = (i == 0 ? b.left_rad : b.right_rad) - luts.offset_rad(i);
      if (auto e = point_at(clock, cam, {bearing, 0.0})) {
        out.device = e;
        out.error = e->describe();
        return out;
      }
      PanTiltd p;
      (void)cam.position(p);
      const auto lw = projected_window(cam.model(), p, sheet_corners(sheet), 0.6);
      if (!lw) {
        row.error = cam.name() + ": sheet not in view";
        break;
      }
      windows[static_cast<std::size_t>(i)] = *lw;
      st.track(i).lut = luts.lut(i);
      st.track(i).bearing_offset_rad = luts.offset_rad(i);
    }
    if (row.error.empty()) {
      std::optional<DeviceFailure> dev;
      row.error = st.learn(windows, 2.0, dev);
      if (dev) {
        out.device = dev;
        out.error = dev->describe();
        return out;
      }
    }
    if (row.error.empty()) {
      std::vector<double> est, raw;
      for (int k = 0; k < cfg.warmup_frames + cfg.frames; ++k) {
        if (stop && stop()) {
          out.error = "stopped";
          return out;
        }
        StereoObservation obs;
        if (auto e = st.step(obs)) {
          out.device = e;
          out.error = e->describe();
          return out;
        }
        if (k < cfg.warmup_frames) continue;
        if (obs.target)
          est.push_back(obs.target->distance_m);
        else
          ++row.frames_failed;
        if (obs.uncorrected) raw.push_back(obs.uncorrected->distance_m);
      }
      row.estimate = mean_sd(est);
      row.uncorrected = mean_sd(raw);
    }
    out.rows.push_back(row);
    if (progress) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "distance table: %.1f m done (%zu of %zu)", d, out.rows.size(),
                    cfg.distances_m.size());
      progress(buf);
    }
  }
  out.ok = true;
  for (const auto& r : out.rows)
    if (!r.error.empty()) out.ok = false, out.error = r.error;
  return out;
}

// ------------------------------------------------------------------------------------------------
// Following: distance and bearing loops, wheel-speed PIDs (drivers only)
// ------------------------------------------------------------------------------------------------

/// Gains of the follower's loops. The distance loop is a PI on the triangulated distance (its
/// integral carries the person's walking speed, so a person walking at constant speed is followed
/// at the set distance without lag; paper 1's robot lagged: 166.7 cm for 150 cm); the bearing loop
/// a P on the triangulated bearing. Their outputs, v and omega, give the wheel speed setpoints v -+
/// omega * track / 2, each held by a pfollow::Pid on the measured wheel speed (duty out, with the
/// feed-forward setpoint / gain_mps_per_duty).
struct FollowConfig {
  double distance_m = 1.5;   ///< paper 1, Sec. VI-B
  double distance_kp = 2.0;  ///< (m/s) per m
  double distance_ki = 1.0;  ///< (m/s) per (m s)
  double max_forward_mps = 1.0;
  double max_backward_mps = 0.3;
  double bearing_kp = 1.8;  ///< (rad/s) per rad
  double max_turn_rad_s = 1.2;
  double wheel_kp = 0.6;                 ///< duty per (m/s)
  double wheel_ki = 3.0;                 ///< duty per (m/s s)
  double wheel_gain_mps_per_duty = 1.2;  ///< nominal motor gain, for the feed-forward
  int wheel_substeps = 3;                ///< wheel PID updates per camera frame (90 Hz at 30 fps)
  double lost_stop_s = 0.5;    ///< no estimate for this long: wheel setpoints 0 until found again
  double search_scale = 2.0;   ///< CLUT search window / learning window (paper 1: 2)
  double learn_shrink = 0.85;  ///< learning window = this part of the projected torso
};

/// One control period of the follower: loop outputs and what was measured.
struct FollowSample {
  double t_s = 0;
  bool have_estimate = false;
  double est_distance_m = std::nan(""), est_bearing_rad = std::nan("");
  double v_mps = 0, omega_rad_s = 0;           ///< outer loops' outputs
  double left_set_mps = 0, right_set_mps = 0;  ///< wheel setpoints
  double left_mps = 0, right_mps = 0;          ///< measured wheel speeds
  double left_duty = 0, right_duty = 0;
  StereoObservation obs;
};

/// The outer loops and the wheel PIDs of the follower (driver-independent).
class FollowController {
 public:
  [[nodiscard]] static std::optional<FollowController> create(const FollowConfig& c) {
    PidConfigd d;
    d.kp = c.distance_kp, d.ki = c.distance_ki;
    d.action = PidAction::Reverse;  // farther than the set point -> forward
    d.output_min = -c.max_backward_mps, d.output_max = c.max_forward_mps;
    d.anti_windup = AntiWindup::Clamping;
    PidConfigd b;
    b.kp = c.bearing_kp;
    b.action = PidAction::Reverse;  // target to the left (bearing > 0) -> turn left
    b.output_min = -c.max_turn_rad_s, b.output_max = c.max_turn_rad_s;
    PidConfigd w;
    w.kp = c.wheel_kp, w.ki = c.wheel_ki;
    w.output_min = -1.0, w.output_max = 1.0;
    w.anti_windup = AntiWindup::Clamping;
    auto pd = Pidd::create(d), pb = Pidd::create(b), pl = Pidd::create(w), pr = Pidd::create(w);
    if (!pd || !pb || !pl || !pr || c.wheel_substeps < 1 || !(c.wheel_gain_mps_per_duty > 0))
      return std::nullopt;
    return FollowController(c, *pd, *pb, *pl, *pr);
  }

  /// New estimate (or none) at t_s: updates the outer loops' setpoints.
  void vision_update(double t_s, const std::optional<TriangulationResultd>& target, double dt_s,
                     FollowSample& s) {
    s.t_s = t_s;
    if (target) {
      last_seen_s_ = t_s;
      s.have_estimate = true;
      s.est_distance_m = target->distance_m;
      s.est_bearing_rad = target->bearing_rad;
      v_ = distance_pid_.update(cfg_.distance_m, target->distance_m, dt_s).output;
      omega_ = bearing_pid_.update(0.0, target->bearing_rad, dt_s).output;
    } else if (t_s - last_seen_s_ > cfg_.lost_stop_s) {
      v_ = omega_ = 0;  // lost: stand still (the trackers' windows grow until the person is found)
      distance_pid_.reset();
      bearing_pid_.reset();
    }
    s.v_mps = v_, s.omega_rad_s = omega_;
  }

  /// Wheel-speed PIDs: duty for each wheel from the measured speeds.
  void wheel_update(double left_mps, double right_mps, double dt_s, double track_m,
                    double& left_duty, double& right_duty, FollowSample* s = nullptr) {
    const double l = v_ - omega_ * track_m / 2, r = v_ + omega_ * track_m / 2;
    left_duty = left_pid_.update(l, left_mps, dt_s, l / cfg_.wheel_gain_mps_per_duty).output;
    right_duty = right_pid_.update(r, right_mps, dt_s, r / cfg_.wheel_gain_mps_per_duty).output;
    if (s) {
      s->left_set_mps = l, s->right_set_mps = r;
      s->left_mps = left_mps, s->right_mps = right_mps;
      s->left_duty = left_duty, s->right_duty = right_duty;
    }
  }
  [[nodiscard]] const FollowConfig& config() const { return cfg_; }

 private:
  FollowController(const FollowConfig& c, Pidd d, Pidd b, Pidd l, Pidd r)
      : cfg_(c), distance_pid_(d), bearing_pid_(b), left_pid_(l), right_pid_(r) {}
  FollowConfig cfg_;
  Pidd distance_pid_, bearing_pid_, left_pid_, right_pid_;
  double v_ = 0, omega_ = 0;
  double last_seen_s_ = -1e9;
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

/// Runs the follower for `duration_s` on the drivers: per frame StereoTrack::step, the outer loops,
/// then `wheel_substeps` wheel-PID updates spread over the frame interval (the clock advanced
/// between them). On any device failure or stop request the base is stopped first. `observe`
/// (optional) is called after every frame (ground truth logging in the simulation). The trackers
/// must be learned.
struct FollowRun {
  FollowEnd end = FollowEnd::Completed;
  std::optional<DeviceFailure> device;
  std::string error;
  int frames = 0;
  int frames_with_estimate = 0;
};
inline FollowRun follow_loop(StereoTrack& st, drivers::RobotBase& base, drivers::Clock& clock,
                             FollowController& ctl, double duration_s,
                             const std::function<void(const FollowSample&)>& observe = {},
                             const StopFn& stop = {}, const ProgressFn& progress = {}) {
  FollowRun run;
  const auto stop_base = [&base] { (void)base.stop(); };
  const auto failed = [&](DeviceFailure f) {
    stop_base();
    run.end = FollowEnd::DeviceFailed;
    run.error = f.describe();
    run.device = std::move(f);
    return run;
  };
  const double t_start = clock.now_s();
  double last_vision_s = t_start;
  const double frame_dt = 1.0 / 30.0;
  const int n = ctl.config().wheel_substeps;
  const double track = base.track_width_m();
  while (clock.now_s() - t_start < duration_s) {
    if (stop && stop()) {
      stop_base();
      run.end = FollowEnd::Stopped;
      return run;
    }
    FollowSample s;
    if (auto e = st.step(s.obs)) return failed(*e);
    const double t = s.obs.stamp_s;
    ++run.frames;
    ctl.vision_update(t, s.obs.target, std::max(1e-3, t - last_vision_s), s);
    if (s.obs.target) ++run.frames_with_estimate;
    last_vision_s = t;
    for (int k = 0; k < n; ++k) {
      if (k > 0) clock.sleep_until(t + frame_dt * k / n);
      drivers::WheelSpeeds ws;
      if (auto st2 = base.wheel_speeds(ws); st2 != drivers::DeviceStatus::Ok)
        return failed({base.name(), st2, "wheel speeds: " + base.last_error()});
      double dl = 0, dr = 0;
      ctl.wheel_update(ws.left_mps, ws.right_mps, frame_dt / n, track, dl, dr,
                       k == 0 ? &s : nullptr);
      if (auto st2 = base.drive_duty(dl, dr); st2 != drivers::DeviceStatus::Ok)
        return failed({base.name(), st2, "drive: " + base.last_error()});
    }
    if (observe) observe(s);
    if (progress && run.frames % 30 == 0) {
      char buf[128];
      std::snprintf(buf, sizeof buf, "following: t = %5.1f / %.0f s, frames %d, estimate in %d",
                    t - t_start, duration_s, run.frames, run.frames_with_estimate);
      progress(buf);
    }
  }
  stop_base();
  return run;
}

// ------------------------------------------------------------------------------------------------
// Scenario 3: follow-stereo
// ------------------------------------------------------------------------------------------------

struct FollowStereoConfig {
  /// The target weaves down the hallway (+-0.7 m, 8 m wavelength) at 0.6 m/s after standing 4 s:
  /// both the distance and the bearing loop work (paper 1, Fig. 9: the person's and the robot's
  /// paths).
  sim::FollowSceneOptions scene = [] {
    sim::FollowSceneOptions o;
    o.path = sim::TargetPath::SCurve;
    o.duration_s = 40.0;
    o.speed_mps = 0.6;
    return o;
  }();
  double duration_s = -1;  ///< run length (s); <= 0: until the target's path ends
  double settle_s =
      5.0;  ///< statistics from the target's start walking + this (the start transient)
  FollowConfig follow;
  /// What the learned colour is on: a person's shirt (torso and sleeves) is Round by default.
  TargetShape shape = TargetShape::Round;
  sim::StereoRigSpec rig;
  std::uint64_t seed = 1;
  ClutModel clut_model = ClutModel::Discriminative;
  double fail_left_at_s = -1, fail_right_at_s = -1,
         fail_base_at_s = -1;  ///< simulated failures (< 0: none)
};

/// One frame of the trace (world frame, ground truth beside the estimates).
struct FollowTracePoint {
  double t_s;
  double true_distance_m, true_bearing_rad;  ///< target from the base origin (plane), REP-103
  double est_distance_m, est_bearing_rad;    ///< NaN without an estimate
  double robot_x_m, robot_y_m, robot_yaw_rad, person_x_m, person_y_m;
  double v_mps, omega_rad_s, left_set_mps, right_set_mps, left_mps, right_mps;
  bool tracked_left, tracked_right;
};

struct FollowStereoResult {
  FollowRun run;
  std::string error;
  std::vector<FollowTracePoint> trace;
  MeanSd true_distance;   ///< over the statistics window (settled, person walking)
  MeanSd estimate_error;  ///< estimated - true distance over the same window (m)
  double stats_from_s = 0, stats_to_s = 0;
  double tracked_fraction = 0;  ///< frames with a triangulated estimate / frames
  double travelled_m = 0;       ///< robot path length
  static constexpr double kPaperMeanM = 1.666920, kPaperSdM = 0.130456;  ///< paper 1, Sec. VI-B
};

/// Scenario `follow-stereo`: the simulated robot with the two PTU cameras follows the target of
/// sim::follow_walk_scene down the hallway with paper 1's pipeline, LUTs from `luts`. The cameras
/// are first pointed at the standing target and the operator's learning window (the central part of
/// the projected shirt) learns its colour.
[[nodiscard]] inline FollowStereoResult run_follow_stereo(const StereoLuts& luts,
                                                          const FollowStereoConfig& cfg,
                                                          const ProgressFn& progress = {},
                                                          const StopFn& stop = {}) {
  FollowStereoResult out;
  sim::SimWorld world(sim::follow_walk_scene(cfg.scene), cfg.seed);
  sim::SimRobotBase base(world);
  SimStereoRig rig(cfg.rig, world, cfg.seed);
  const sim::RenderFn render = [&world](sim::SceneRenderer& r, double pan, double tilt,
                                        double noise, const cv::Rect& roi) {
    return r.render(world.scene_in_base_frame(), pan, tilt, noise, roi);
  };
  rig.left.set_render(render);
  rig.right.set_render(render);
  if (cfg.fail_left_at_s >= 0) rig.left.fail_at(cfg.fail_left_at_s);
  if (cfg.fail_right_at_s >= 0) rig.right.fail_at(cfg.fail_right_at_s);
  if (cfg.fail_base_at_s >= 0) base.fail_at(cfg.fail_base_at_s);
  auto ctl = FollowController::create(cfg.follow);
  if (!ctl) {
    out.error = "invalid follow configuration";
    out.run.end = FollowEnd::SetupFailed;
    return out;
  }
  StereoTrack st(bind(rig.left), bind(rig.right), cfg.rig.baseline_m);
  st.set_target_shape(cfg.shape);
  st.set_clut_model(cfg.clut_model);
  // The operator points both cameras at the standing target and draws the learning window on the
  // shirt.
  const sim::PersonState p0 = world.person(0);
  const sim::BodyDims& body = world.person_spec(0).body;
  const Eigen::Vector3d target_base = world.robot_pose().to_base({p0.x_m, p0.y_m, 0.0});
  const auto b = predict_bearings(st.rig(), target_base.x() - cfg.rig.forward_m, target_base.y());
  std::array<Rect, 2> windows;
  const double torso_r = 0.42 * body.shoulder_width_m;
  for (int i = 0; i < 2; ++i) {
    sim::SimPtuCamera& cam = rig.cam(i);
    const double pan = (i == 0 ? b.left_rad : b.right_rad) - luts.offset_rad(i);
    if (auto e = point_at(world, cam, {pan, 0.0})) {
      out.run.end = FollowEnd::DeviceFailed;
      out.run.device = e;
      out.error = e->describe();
      return out;
    }
    std::vector<Eigen::Vector3d> torso;
    for (double z : {body.hip_height_m, body.shoulder_height_m()})
      for (double dy : {-torso_r, torso_r})
        torso.emplace_back(target_base.x() - torso_r, target_base.y() + dy, z);
    PanTiltd p;
    (void)cam.position(p);
    const auto lw = projected_window(cam.model(), p, torso, cfg.follow.learn_shrink);
    if (!lw) {
      out.error = cam.name() + ": the target is not in view";
      out.run.end = FollowEnd::SetupFailed;
      return out;
    }
    windows[static_cast<std::size_t>(i)] = *lw;
    st.track(i).lut = luts.lut(i);
    st.track(i).bearing_offset_rad = luts.offset_rad(i);
  }
  std::optional<DeviceFailure> dev;
  if (const std::string e = st.learn(windows, cfg.follow.search_scale, dev); !e.empty()) {
    out.error = e;
    out.run.end = dev ? FollowEnd::DeviceFailed : FollowEnd::SetupFailed;
    out.run.device = dev;
    return out;
  }
  const double path_end = world.person_spec(0).path.back().t_s;
  const double duration = cfg.duration_s > 0 ? cfg.duration_s : path_end - world.now_s() - 0.1;
  double last_x = world.robot_pose().x_m, last_y = world.robot_pose().y_m;
  const auto observe = [&](const FollowSample& s) {
    const sim::Pose2 rp = world.robot_pose();
    const sim::PersonState ps = world.person(0);
    const Eigen::Vector3d pb = rp.to_base({ps.x_m, ps.y_m, 0.0});
    FollowTracePoint q{s.t_s,
                       std::hypot(pb.x(), pb.y()),
                       std::atan2(pb.y(), pb.x()),
                       s.est_distance_m,
                       s.est_bearing_rad,
                       rp.x_m,
                       rp.y_m,
                       rp.yaw_rad,
                       ps.x_m,
                       ps.y_m,
                       s.v_mps,
                       s.omega_rad_s,
                       s.left_set_mps,
                       s.right_set_mps,
                       s.left_mps,
                       s.right_mps,
                       s.obs.cam[0].ok,
                       s.obs.cam[1].ok};
    out.travelled_m += std::hypot(rp.x_m - last_x, rp.y_m - last_y);
    last_x = rp.x_m, last_y = rp.y_m;
    out.trace.push_back(q);
  };
  out.run = follow_loop(st, base, world, *ctl, duration, observe, stop, progress);
  out.error = out.run.error;
  out.stats_from_s = cfg.scene.stand_s + cfg.settle_s;
  out.stats_to_s = out.trace.empty() ? 0.0 : out.trace.back().t_s;
  std::vector<double> d, e;
  for (const auto& q : out.trace) {
    if (q.t_s < out.stats_from_s) continue;
    d.push_back(q.true_distance_m);
    if (std::isfinite(q.est_distance_m)) e.push_back(q.est_distance_m - q.true_distance_m);
  }
  out.true_distance = mean_sd(d);
  out.estimate_error = mean_sd(e);
  out.tracked_fraction =
      out.run.frames > 0 ? static_cast<double>(out.run.frames_with_estimate) / out.run.frames : 0.0;
  return out;
}

}  // namespace pfollow::examples
