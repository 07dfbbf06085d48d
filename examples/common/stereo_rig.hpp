/// @file
/// [P1]'s rig on real devices: the rig file (cv::FileStorage YAML: baseline, mounting, both
/// cameras, both pan/tilt units and the base), the devices it names opened as the driver
/// interfaces (OpenCvCamera, ViscaPtu, DutyBase), and the `check` a robot team runs first: every
/// device opened, what it gave printed, each pan/tilt unit moved a little and back.
///
/// Device specs: cameras `0`, `/dev/videoN`, `file:PATH`, `folder:PATH`
/// (drivers/opencv_camera.hpp); pan/tilt units `/dev/ttyUSB0` (RS-232, ptu_baud) or `udp:HOST:PORT`
/// (VISCA over IP); the base a serial device (drivers/duty_base.hpp's protocol).
///
/// Rig file (examples/config/stereo_rig.yaml is a complete one):
///
///     baseline_m: 0.30        # between the pan axes (required)
///     forward_m: 0.0          # baseline midpoint ahead of the base origin
///     height_m: 1.2           # pan axes above the floor
///     left:  { camera: "/dev/video0", width: 640, height: 480, fps: 30,
///              ptu: "/dev/ttyUSB0", ptu_baud: 9600, ptu_mode: "evi-d100", ptu_framing: "header",
///              ptu_address: 1 }
///     right: { ... }
///     base:  { device: "/dev/ttyUSB2", baud: 115200, track_width_m: 0.40, watchdog_ms: 300 }
///
/// Every field but baseline_m has a default; a field of the wrong type or out of range is an error
/// naming the file and the field ("rig.yaml: left.ptu_baud: must be one of 1200 ... 115200").
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include <opencv2/core.hpp>

#include "common/stereo_loop.hpp"
#include "drivers/duty_base.hpp"
#include "drivers/interfaces.hpp"
#include "drivers/opencv_camera.hpp"
#include "drivers/visca_ptu.hpp"

namespace pfollow::examples {

/// One side of the rig: its camera and its pan/tilt unit.
struct RigSide {
  std::string camera;  ///< camera spec
  int width_px = 640, height_px = 480;
  double fps = 30;
  std::string ptu;  ///< pan/tilt spec
  int ptu_baud = 9600;
  drivers::visca::PositionMode ptu_mode = drivers::visca::PositionMode::EviD100;
  drivers::visca::IpFraming ptu_framing = drivers::visca::IpFraming::SonyHeader;
  int ptu_address = 1;
};

/// The base of the rig.
struct RigBase {
  std::string device;
  int baud = 115200;
  double track_width_m = 0.40;
  int watchdog_ms = 300;
};

/// What a rig file says.
struct RigFile {
  std::string path;
  double baseline_m = 0.30;
  double forward_m = 0.0, height_m = 1.2;
  std::array<RigSide, 2> side;
  RigBase base;
};

inline const char* const kRigSide[2] = {"left", "right"};

/// Degrees for printing (no "-0.00").
[[nodiscard]] inline double print_deg(double rad) {
  const double d = rad * 180.0 / M_PI;
  return std::abs(d) < 0.005 ? 0.0 : d;
}

namespace detail {

/// Reads one optional field of `node`; a present field of the wrong type or outside [lo, hi]
/// sets `error` ("FILE: FIELD: why").
class RigReader {
 public:
  explicit RigReader(std::string path) : path_(std::move(path)) {}
  [[nodiscard]] const std::string& error() const { return error_; }
  void number(const cv::FileNode& n, const std::string& field, double lo, double hi, double& out) {
    if (n.empty() || !error_.empty()) return;
    if (!n.isReal() && !n.isInt()) return fail(field, "not a number");
    const double x = static_cast<double>(n);
    if (!std::isfinite(x) || x < lo || x > hi)
      return fail(field, "must be in [" + text(lo) + ", " + text(hi) + "], got " + text(x));
    out = x;
  }
  void integer(const cv::FileNode& n, const std::string& field, int lo, int hi, int& out) {
    if (n.empty() || !error_.empty()) return;
    if (!n.isInt()) return fail(field, "not an integer");
    const int x = static_cast<int>(n);
    if (x < lo || x > hi)
      return fail(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                             "], got " + std::to_string(x));
    out = x;
  }
  void string(const cv::FileNode& n, const std::string& field, std::string& out) {
    if (n.empty() || !error_.empty()) return;
    if (!n.isString()) return fail(field, "not a string");
    out = static_cast<std::string>(n);
  }
  void fail(const std::string& field, const std::string& why) {
    if (error_.empty()) error_ = path_ + ": " + field + ": " + why;
  }

 private:
  static std::string text(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return b;
  }
  std::string path_, error_;
};

}  // namespace detail

/// Loads a rig file; nullopt with `error` naming the file (and the field) otherwise.
[[nodiscard]] inline std::optional<RigFile> load_rig_file(const std::string& path,
                                                          std::string& error) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    error = path + ": cannot open the rig file (no such file)";
    return std::nullopt;
  }
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML)) {
      error = path + ": cannot open the rig file";
      return std::nullopt;
    }
  } catch (const cv::Exception& e) {
    error = path + ": not a readable YAML rig file (" + e.msg + ")";
    return std::nullopt;
  }
  RigFile r;
  r.path = path;
  detail::RigReader rd(path);
  const cv::FileNode root = fs.root();
  if (root["baseline_m"].empty()) {
    error = path + ": baseline_m: missing (the distance between the pan axes, m)";
    return std::nullopt;
  }
  rd.number(root["baseline_m"], "baseline_m", 0.01, 10.0, r.baseline_m);
  rd.number(root["forward_m"], "forward_m", -5.0, 5.0, r.forward_m);
  rd.number(root["height_m"], "height_m", 0.0, 5.0, r.height_m);
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string k = kRigSide[i];
    const cv::FileNode s = root[k];
    if (s.empty()) continue;
    if (!s.isMap()) {
      rd.fail(k, "not a map of camera and pan/tilt settings");
      break;
    }
    RigSide& d = r.side[i];
    rd.string(s["camera"], k + ".camera", d.camera);
    rd.integer(s["width"], k + ".width", 1, 10000, d.width_px);
    rd.integer(s["height"], k + ".height", 1, 10000, d.height_px);
    rd.number(s["fps"], k + ".fps", 0.1, 1000, d.fps);
    rd.string(s["ptu"], k + ".ptu", d.ptu);
    rd.integer(s["ptu_baud"], k + ".ptu_baud", 1, 10000000, d.ptu_baud);
    if (rd.error().empty() && drivers::serial_speed(d.ptu_baud) == B0)
      rd.fail(k + ".ptu_baud", "must be one of 1200 2400 4800 9600 19200 38400 57600 115200, got " +
                                   std::to_string(d.ptu_baud));
    std::string mode = "evi-d100", framing = "header";
    rd.string(s["ptu_mode"], k + ".ptu_mode", mode);
    rd.string(s["ptu_framing"], k + ".ptu_framing", framing);
    if (mode == "evi-d100")
      d.ptu_mode = drivers::visca::PositionMode::EviD100;
    else if (mode == "d30")
      d.ptu_mode = drivers::visca::PositionMode::D30Compatible;
    else
      rd.fail(k + ".ptu_mode", "must be evi-d100 or d30, got '" + mode + "'");
    if (framing == "header")
      d.ptu_framing = drivers::visca::IpFraming::SonyHeader;
    else if (framing == "raw")
      d.ptu_framing = drivers::visca::IpFraming::Raw;
    else
      rd.fail(k + ".ptu_framing", "must be header or raw, got '" + framing + "'");
    rd.integer(s["ptu_address"], k + ".ptu_address", 1, 7, d.ptu_address);
  }
  const cv::FileNode b = root["base"];
  if (!b.empty() && !b.isMap()) rd.fail("base", "not a map of base settings");
  if (!b.empty() && b.isMap()) {
    rd.string(b["device"], "base.device", r.base.device);
    rd.integer(b["baud"], "base.baud", 1, 10000000, r.base.baud);
    if (rd.error().empty() && drivers::serial_speed(r.base.baud) == B0)
      rd.fail("base.baud", "must be one of 1200 2400 4800 9600 19200 38400 57600 115200, got " +
                               std::to_string(r.base.baud));
    rd.number(b["track_width_m"], "base.track_width_m", 0.05, 5.0, r.base.track_width_m);
    rd.integer(b["watchdog_ms"], "base.watchdog_ms", 20, 60000, r.base.watchdog_ms);
  }
  if (!rd.error().empty()) {
    error = rd.error();
    return std::nullopt;
  }
  return r;
}

/// The rig's devices, opened. Names: "left camera", "left ptu", ..., "base" (the LUT files and the
/// messages use them).
class HardwareRig {
 public:
  /// Prints one line per device as it opens (what it found).
  using PrintFn = std::function<void(const std::string&)>;

  /// Opens every device of `rig` (which must name them all); the first failure is returned naming
  /// the device and the call, and what was opened before stays open (the base stopped).
  [[nodiscard]] std::optional<DeviceFailure> open(const RigFile& rig, const PrintFn& print) {
    rig_ = rig;
    for (std::size_t i = 0; i < 2; ++i) {
      const RigSide& s = rig.side[i];
      drivers::OpenCvCameraConfig cc;
      cc.name = std::string(kRigSide[i]) + " camera";
      cc.spec = s.camera;
      cc.width_px = s.width_px;
      cc.height_px = s.height_px;
      cc.fps = s.fps;
      cameras_[i] = std::make_unique<drivers::OpenCvCamera>(cc);
      if (const auto st = cameras_[i]->open(); st != drivers::DeviceStatus::Ok)
        return DeviceFailure{cc.name, st, "open: " + cameras_[i]->last_error()};
      print(cc.name + ": " + cameras_[i]->description());
    }
    for (std::size_t i = 0; i < 2; ++i) {
      const RigSide& s = rig.side[i];
      drivers::ViscaPtuConfig pc;
      pc.name = std::string(kRigSide[i]) + " ptu";
      pc.mode = s.ptu_mode;
      pc.camera_address = s.ptu_address;
      std::string error;
      ptus_[i] = drivers::make_visca_ptu(s.ptu, s.ptu_baud, s.ptu_framing, pc, error);
      if (!ptus_[i])
        return DeviceFailure{pc.name, drivers::DeviceStatus::InvalidArgument, "open: " + error};
      if (const auto st = ptus_[i]->start(); st != drivers::DeviceStatus::Ok)
        return DeviceFailure{pc.name, st, "start: " + ptus_[i]->last_error()};
      PanTiltd p;
      if (const auto st = ptus_[i]->position(p); st != drivers::DeviceStatus::Ok)
        return DeviceFailure{pc.name, st, "position: " + ptus_[i]->last_error()};
      char b[160];
      std::snprintf(b, sizeof b, "%s: VISCA on %s (%s), at pan %.2f deg, tilt %.2f deg",
                    pc.name.c_str(), s.ptu.c_str(),
                    s.ptu_mode == drivers::visca::PositionMode::EviD100 ? "EVI-D100 positions"
                                                                        : "D30 positions",
                    print_deg(p.pan_rad), print_deg(p.tilt_rad));
      print(b);
    }
    drivers::DutyBaseConfig bc;
    bc.name = "base";
    bc.serial = {rig.base.device, rig.base.baud};
    bc.track_width_m = rig.base.track_width_m;
    bc.watchdog_ms = rig.base.watchdog_ms;
    base_ = std::make_unique<drivers::DutyBase>(bc);
    if (const auto st = base_->start(); st != drivers::DeviceStatus::Ok)
      return DeviceFailure{"base", st, "start: " + base_->last_error()};
    if (const auto st = base_->stop(); st != drivers::DeviceStatus::Ok)
      return DeviceFailure{"base", st, "stop: " + base_->last_error()};
    drivers::WheelSpeeds ws;
    if (const auto st = base_->wheel_speeds(ws); st != drivers::DeviceStatus::Ok)
      return DeviceFailure{"base", st, "wheel speeds: " + base_->last_error()};
    char b[160];
    std::snprintf(b, sizeof b, "base: %s at %d baud, track %.3f m, wheels %.3f / %.3f m/s",
                  rig.base.device.c_str(), rig.base.baud, rig.base.track_width_m, ws.left_mps,
                  ws.right_mps);
    print(b);
    return std::nullopt;
  }

  /// Stops the base if it was opened (any state); first in every failure path.
  void stop_base() {
    if (base_) (void)base_->stop();
  }

  [[nodiscard]] StereoCamera bind(int i) {
    StereoCamera c;
    c.source = cameras_[static_cast<std::size_t>(i)].get();
    c.ptu = ptus_[static_cast<std::size_t>(i)].get();
    return c;
  }
  [[nodiscard]] drivers::OpenCvCamera& camera(int i) {
    return *cameras_[static_cast<std::size_t>(i)];
  }
  [[nodiscard]] drivers::ViscaPtu& ptu(int i) { return *ptus_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] drivers::DutyBase& base() { return *base_; }
  [[nodiscard]] const RigFile& rig() const { return rig_; }

 private:
  RigFile rig_;
  std::array<std::unique_ptr<drivers::OpenCvCamera>, 2> cameras_;
  std::array<std::unique_ptr<drivers::ViscaPtu>, 2> ptus_;
  std::unique_ptr<drivers::DutyBase> base_;
};

/// Waits (real time, at most `limit_s`) until `ptu` reports its move ended.
[[nodiscard]] inline drivers::DeviceStatus wait_move_end(drivers::PanTiltUnit& ptu,
                                                         double limit_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    bool moving = false;
    const drivers::DeviceStatus s = ptu.is_moving(moving);
    if (s != drivers::DeviceStatus::Ok || !moving) return s;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s)
      return drivers::DeviceStatus::Timeout;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

/// The rig check on opened devices: a frame from each camera, each pan/tilt unit moved by
/// `nudge_rad` in pan and back to where it was (read back both times), the base's wheel speeds.
/// Prints what it saw; the first failure is returned naming the device and the call.
[[nodiscard]] inline std::optional<DeviceFailure> check_rig(HardwareRig& rig, double nudge_rad,
                                                            const HardwareRig::PrintFn& print,
                                                            const StopFn& stop = {}) {
  for (int i = 0; i < 2; ++i) {
    drivers::OpenCvCamera& cam = rig.camera(i);
    drivers::ColourFrame f;
    if (const auto s = cam.grab(f); s != drivers::DeviceStatus::Ok)
      return DeviceFailure{cam.name(), s, "grab: " + cam.last_error()};
    const cv::Scalar m = cv::mean(f.bgr);
    char b[160];
    std::snprintf(b, sizeof b, "%s: frame %d x %d, mean BGR (%.0f, %.0f, %.0f)", cam.name().c_str(),
                  f.bgr.cols, f.bgr.rows, m[0], m[1], m[2]);
    print(b);
  }
  for (int i = 0; i < 2; ++i) {
    if (stop && stop()) return std::nullopt;
    drivers::ViscaPtu& ptu = rig.ptu(i);
    const auto failed = [&](const char* call, drivers::DeviceStatus s) {
      return DeviceFailure{ptu.name(), s, std::string(call) + ": " + ptu.last_error()};
    };
    PanTiltd home, moved, back;
    if (const auto s = ptu.position(home); s != drivers::DeviceStatus::Ok)
      return failed("position", s);
    const drivers::PanTiltLimits lim = ptu.limits();
    const double dir = home.pan_rad + nudge_rad <= lim.pan_max_rad ? 1.0 : -1.0;
    const PanTiltd target{home.pan_rad + dir * nudge_rad, home.tilt_rad};
    if (const auto s = ptu.move_absolute(target, 0.5); s != drivers::DeviceStatus::Ok)
      return failed("move", s);
    if (const auto s = wait_move_end(ptu, 5.0); s != drivers::DeviceStatus::Ok)
      return failed("is_moving", s);
    if (const auto s = ptu.position(moved); s != drivers::DeviceStatus::Ok)
      return failed("position", s);
    if (const auto s = ptu.move_absolute(home, 0.5); s != drivers::DeviceStatus::Ok)
      return failed("move back", s);
    if (const auto s = wait_move_end(ptu, 5.0); s != drivers::DeviceStatus::Ok)
      return failed("is_moving", s);
    if (const auto s = ptu.position(back); s != drivers::DeviceStatus::Ok)
      return failed("position", s);
    char b[200];
    std::snprintf(b, sizeof b, "%s: moved pan %+.2f deg to %.2f deg and back to %.2f deg (%s)",
                  ptu.name().c_str(), print_deg(dir * nudge_rad), print_deg(moved.pan_rad),
                  print_deg(back.pan_rad),
                  std::abs(moved.pan_rad - target.pan_rad) <= lim.pan_step_rad &&
                          std::abs(back.pan_rad - home.pan_rad) <= lim.pan_step_rad
                      ? "ok"
                      : "NOT where commanded");
    print(b);
    if (std::abs(moved.pan_rad - target.pan_rad) > lim.pan_step_rad ||
        std::abs(back.pan_rad - home.pan_rad) > lim.pan_step_rad)
      return DeviceFailure{ptu.name(), drivers::DeviceStatus::BadReply,
                           "move: the read-back is not where the unit was commanded"};
  }
  drivers::WheelSpeeds ws;
  if (const auto s = rig.base().wheel_speeds(ws); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{"base", s, "wheel speeds: " + rig.base().last_error()};
  if (const auto s = rig.base().stop(); s != drivers::DeviceStatus::Ok)
    return DeviceFailure{"base", s, "stop: " + rig.base().last_error()};
  print("base: stopped, wheels " + std::to_string(ws.left_mps) + " / " +
        std::to_string(ws.right_mps) + " m/s");
  return std::nullopt;
}

/// Calibration on the rig: each unit homed (0, 0), the calibration blob straight ahead of its pan
/// axis, learned in a centred square window ([P1] Sec. III).
struct RigCalibrationConfig {
  int grid_step_px = 10;
  int learning_window_px = 40;
  ClutModel clut_model = ClutModel::Discriminative;
};

[[nodiscard]] inline std::array<CameraCalibration, 2> calibrate_rig(HardwareRig& rig,
                                                                    const RigCalibrationConfig& cfg,
                                                                    const ProgressFn& progress = {},
                                                                    const StopFn& stop = {}) {
  std::array<CameraCalibration, 2> out;
  for (int i = 0; i < 2; ++i) {
    CameraCalibration& c = out[static_cast<std::size_t>(i)];
    StereoCamera cam = rig.bind(i);
    const auto home = cam.ptu->move_absolute({0.0, 0.0});
    const auto waited = home == drivers::DeviceStatus::Ok ? wait_move_end(*cam.ptu, 5.0) : home;
    if (waited != drivers::DeviceStatus::Ok) {
      c.device = DeviceFailure{cam.ptu->name(), waited, "move home: " + cam.ptu->last_error()};
      c.error = c.device->describe();
      return out;
    }
    CameraCalibrationConfig cc;
    cc.grid_step_px = cfg.grid_step_px;
    cc.clut_model = cfg.clut_model;
    const int w = cam.source->width_px(), h = cam.source->height_px(), k = cfg.learning_window_px;
    cc.learning_window = Rect{(w - k) / 2, (h - k) / 2, k, k};
    c = calibrate_camera(cam, cc, progress, stop);
    if (!c.ok) return out;
  }
  return out;
}

/// Following on the rig: the person stands `start_distance_m` straight ahead; both heads are
/// pointed there, the shirt's colour is learned in a centred window, then the follow loop runs on
/// the steady clock until `duration_s`, a stop request or a device failure (the base stopped
/// first).
struct RigFollowConfig {
  FollowConfig follow;
  double start_distance_m = 1.5;
  double window_width_fraction = 1.0 / 8, window_height_fraction = 1.0 / 5;
  double duration_s = 1e9;
  TargetShape shape = TargetShape::Round;
  ClutModel clut_model = ClutModel::Discriminative;
};

[[nodiscard]] inline FollowRun follow_rig(HardwareRig& rig, const StereoLuts& luts,
                                          const RigFollowConfig& cfg,
                                          const ProgressFn& progress = {},
                                          const StopFn& stop = {}) {
  FollowRun run;
  StereoTrack st(rig.bind(0), rig.bind(1), rig.rig().baseline_m);
  st.set_target_shape(cfg.shape);
  st.set_clut_model(cfg.clut_model);
  st.search = cfg.follow.head_search;
  const auto failed = [&](DeviceFailure f) {
    rig.stop_base();
    run.end = FollowEnd::DeviceFailed;
    run.error = f.describe();
    run.device = std::move(f);
    return run;
  };
  const auto b = predict_bearings(st.rig(), cfg.start_distance_m, 0.0);
  std::array<Rect, 2> windows;
  for (int i = 0; i < 2; ++i) {
    StereoCamera& cam = st.camera(i);
    const PanTiltd target = clamp_to(
        cam.ptu->limits(), {(i == 0 ? b.left_rad : b.right_rad) - luts.offset_rad(i), 0.0});
    if (const auto s = cam.ptu->move_absolute(target); s != drivers::DeviceStatus::Ok)
      return failed({cam.ptu->name(), s, "move: " + cam.ptu->last_error()});
    if (const auto s = wait_move_end(*cam.ptu, 5.0); s != drivers::DeviceStatus::Ok)
      return failed({cam.ptu->name(), s, "is_moving: " + cam.ptu->last_error()});
    const int w = cam.source->width_px(), h = cam.source->height_px();
    const int ww = std::max(4, static_cast<int>(w * cfg.window_width_fraction));
    const int wh = std::max(4, static_cast<int>(h * cfg.window_height_fraction));
    windows[static_cast<std::size_t>(i)] = Rect{(w - ww) / 2, (h - wh) / 2, ww, wh};
  }
  std::optional<DeviceFailure> dev;
  if (const std::string e = st.learn(luts, windows, cfg.follow.search_scale, dev); !e.empty()) {
    if (dev) return failed(*dev);
    rig.stop_base();
    run.end = FollowEnd::SetupFailed;
    run.error = e;
    return run;
  }
  drivers::SteadyClock clock;
  return follow_loop(st, rig.base(), clock, cfg.follow, cfg.duration_s, {}, stop, progress);
}

}  // namespace pfollow::examples
