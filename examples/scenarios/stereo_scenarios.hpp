/// @file
/// [P1]'s scenarios on the simulated PTU cameras `lut` (both cameras calibrate their
/// look-up tables on rendered images with pfollow::LutCalibration; pointing residual of the LUT
/// beside a single proportional gain), `distance-table` (Table I: a 30 x 30 cm blue sheet at 1.0
/// ... 4.0 m) and `follow-stereo` (the robot follows a person down the simulated hallway at 1.5 m).
/// Each returns a result struct; the binary (examples/stereo_follower.cpp) prints tables and writes
/// CSV and plots, the tests assert the figures.
///
/// The follower itself is examples/common/stereo_loop.hpp (the library bound to the driver
/// interfaces, the same code for real devices); this file adds only the simulated scenes, the
/// simulated rig and the ground truth.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/stereo_loop.hpp"
#include "drivers/interfaces.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/diff_drive.hpp"
#include "pfollow/follow_controller.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "pfollow/pid.hpp"
#include "pfollow/ptu_calibration.hpp"
#include "pfollow/ptu_lut.hpp"
#include "pfollow/ptu_tracker.hpp"
#include "pfollow/stereo_follower.hpp"
#include "pfollow/triangulation.hpp"
#include "pfollow/wheel_speed_loop.hpp"
#include "sim/driven_ptu_camera.hpp"
#include "sim/sim_base.hpp"
#include "sim/sim_stereo.hpp"
#include "sim/world.hpp"

namespace pfollow::examples {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDeg = kPi / 180.0;

/// A StereoCamera bound to a simulated camera (render hints on).
[[nodiscard]] inline StereoCamera bind(sim::SimPtuCamera& cam) {
  StereoCamera c;
  c.source = &cam;
  c.ptu = &cam;
  c.render_hint = [&cam](const Rect& r) { cam.set_render_hint(r); };
  return c;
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

/// Moves the head to `target` and lets the clock run until it is there (setup, no tracking). A real
/// unit (hardware in the loop) moves on real time: then also waits, at most 5 s, until it reports
/// the move ended.
[[nodiscard]] inline std::optional<DeviceFailure> point_at(drivers::Clock& clock,
                                                           drivers::PanTiltUnit& ptu,
                                                           const PanTiltd& target) {
  if (auto s = ptu.move_absolute(clamp_to(ptu.limits(), target)); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{ptu.name(), s, "move: " + ptu.last_error()};
  clock.sleep_until(clock.now_s() + 1.0);
  for (int k = 0; k < 1000; ++k) {
    bool moving = false;
    if (auto s = ptu.is_moving(moving); s != drivers::DeviceStatus::Ok)
      return DeviceFailure{ptu.name(), s, "is_moving: " + ptu.last_error()};
    if (!moving) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return std::nullopt;
}

/// The LUT a perfect calibration would measure on `model` (simulation oracle, for tests): the blob
/// straight ahead of the pan axis at `distance_m`, theta_ref the pose that puts it at the image
/// centre, LUT(node) = theta_ref - the pose that puts it at the node ([P1] Sec. III); nodes the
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

/// The two simulated cameras of a scenario on one clock. Each head is the simulated one, or a real
/// pan/tilt unit attached with attach() (hardware in the loop: sim::DrivenPtuCamera renders the
/// frames where the unit reports it is, the follower drives the unit).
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
  /// Camera i's head becomes `unit` (which must outlive the rig).
  void attach(int i, drivers::PanTiltUnit& unit) {
    const auto k = static_cast<std::size_t>(i);
    hardware_[k] = &unit;
    driven_[k] = std::make_unique<sim::DrivenPtuCamera>(cam(i), unit);
  }
  /// Camera i's head: the attached unit, else the simulated one.
  [[nodiscard]] drivers::PanTiltUnit& ptu(int i) {
    const auto k = static_cast<std::size_t>(i);
    return hardware_[k] ? *hardware_[k] : static_cast<drivers::PanTiltUnit&>(cam(i));
  }
  /// Camera i as the follower sees it (render hints on).
  [[nodiscard]] StereoCamera bind(int i) {
    const auto k = static_cast<std::size_t>(i);
    StereoCamera c = examples::bind(cam(i));
    if (hardware_[k]) {
      c.source = driven_[k].get();
      c.ptu = &driven_[k]->head();
    }
    return c;
  }

 private:
  std::array<drivers::PanTiltUnit*, 2> hardware_{};
  std::array<std::unique_ptr<sim::DrivenPtuCamera>, 2> driven_;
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
    if (auto e = point_at(clock, rig.ptu(i), {0, 0})) {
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
    StereoCamera sc = rig.bind(i);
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
// Scenario 2: distance-table ([P1], Table I)
// ------------------------------------------------------------------------------------------------

/// [P1], Table I: ground truth, mean and standard deviation of the estimated distance (m).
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
  /// triangulate() as in [P1]. Both are reported (DistanceTableRow::estimate / uncorrected).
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
    StereoTrack st(rig.bind(0), rig.bind(1), rig.spec.baseline_m);
    st.set_target_shape(cfg.shape);
    st.set_clut_model(cfg.clut_model);
    std::array<Rect, 2> windows;
    const auto b = predict_bearings(st.rig(), d, 0.0);
    for (int i = 0; i < 2; ++i) {
      sim::SimPtuCamera& cam = rig.cam(i);
      cam.set_render(sim::static_scene(scene));
      const double bearing = (i == 0 ? b.left_rad : b.right_rad) - luts.offset_rad(i);
      if (auto e = point_at(clock, rig.ptu(i), {bearing, 0.0})) {
        out.device = e;
        out.error = e->describe();
        return out;
      }
      PanTiltd p;
      (void)rig.ptu(i).position(p);
      const auto lw = projected_window(cam.model(), p, sheet_corners(sheet), 0.6);
      if (!lw) {
        row.error = cam.name() + ": sheet not in view";
        break;
      }
      windows[static_cast<std::size_t>(i)] = *lw;
    }
    if (row.error.empty()) {
      std::optional<DeviceFailure> dev;
      row.error = st.learn(luts, windows, 2.0, dev);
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
        if (const auto t = obs.target())
          est.push_back(t->distance_m);
        else
          ++row.frames_failed;
        if (const auto u = obs.uncorrected()) raw.push_back(u->distance_m);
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
// Scenario 3: follow-stereo
// ------------------------------------------------------------------------------------------------

struct FollowStereoConfig {
  /// The target weaves down the hallway (+-0.7 m, 8 m wavelength) at 0.6 m/s after standing 4 s:
  /// both the distance and the bearing loop work ([P1], Fig. 9: the person's and the robot's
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
  /// Hardware in the loop: real pan/tilt units as the left and right heads (null: simulated).
  std::array<drivers::PanTiltUnit*, 2> ptus{};
};

/// One frame of the trace (world frame, ground truth beside the estimates).
struct FollowTracePoint {
  double t_s;
  double true_distance_m, true_bearing_rad;  ///< target from the base origin (plane), REP-103
  double est_distance_m, est_bearing_rad;    ///< NaN without an estimate
  double robot_x_m, robot_y_m, robot_yaw_rad, person_x_m, person_y_m;
  double v_mps, omega_rad_s, left_set_mps, right_set_mps, left_mps, right_mps;
  bool tracked_left, tracked_right;
  FollowState state;   ///< the controller's
  double step_us;      ///< wall time of the library's pair step
  double step_cpu_us;  ///< its thread CPU time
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
  /// The left camera's view at learning (noise-free), learning window yellow, search window cyan.
  cv::Mat learning_view;
  double end_left_duty = 0, end_right_duty = 0;  ///< the motors' duties when the run ended
  static constexpr double kPaperMeanM = 1.666920, kPaperSdM = 0.130456;  ///< paper 1, Sec. VI-B
};

/// Scenario `follow-stereo`: the simulated robot with the two PTU cameras follows the target of
/// sim::follow_walk_scene down the hallway with [P1]'s pipeline, LUTs from `luts`. The cameras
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
  for (int i = 0; i < 2; ++i)
    if (drivers::PanTiltUnit* u = cfg.ptus[static_cast<std::size_t>(i)]) rig.attach(i, *u);
  StereoTrack st(rig.bind(0), rig.bind(1), cfg.rig.baseline_m);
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
    if (auto e = point_at(world, rig.ptu(i), {pan, 0.0})) {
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
    (void)rig.ptu(i).position(p);
    const auto lw = projected_window(cam.model(), p, torso, cfg.follow.learn_shrink);
    if (!lw) {
      out.error = cam.name() + ": the target is not in view";
      out.run.end = FollowEnd::SetupFailed;
      return out;
    }
    windows[static_cast<std::size_t>(i)] = *lw;
  }
  std::optional<DeviceFailure> dev;
  if (const std::string e = st.learn(luts, windows, cfg.follow.search_scale, dev); !e.empty()) {
    out.error = e;
    out.run.end = dev ? FollowEnd::DeviceFailed : FollowEnd::SetupFailed;
    out.run.device = dev;
    return out;
  }
  out.learning_view = rig.left.snapshot();
  if (!out.learning_view.empty()) {
    const auto box = [&](const Rect& r, const cv::Scalar& c) {
      cv::rectangle(out.learning_view, cv::Rect(r.x, r.y, r.width, r.height), c, 2);
    };
    box(windows[0], {0, 230, 255});
    box(st.search_window(0), {255, 230, 0});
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
                       s.obs.tracked(0),
                       s.obs.tracked(1),
                       s.command.state,
                       s.obs.step_us,
                       s.obs.step_cpu_us};
    out.travelled_m += std::hypot(rp.x_m - last_x, rp.y_m - last_y);
    last_x = rp.x_m, last_y = rp.y_m;
    out.trace.push_back(q);
  };
  out.run = follow_loop(st, base, world, cfg.follow, duration, observe, stop, progress);
  out.end_left_duty = world.motor_duty_left();
  out.end_right_duty = world.motor_duty_right();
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
