// stereo_demo: paper 1's whole pipeline end to end on generated images.
//
// Two simulated pan/tilt cameras (different lenses, radial distortion, off-centre principal
// points, optical centres off the PTU axes, Sony EVI-D100 quantisation, limits and speed) look
// down a rendered hallway. The demo
//   1. calibrates each camera's PTU look-up table with the library's state machine, the blob
//      centroid coming from the CLUT tracker on rendered frames (paper 1, Sec. III, Fig. 3);
//   2. repeats the paper's Table I: a 30 x 30 cm blue sheet at 1.0 ... 4.0 m, 50 frames each,
//      both cameras centring it by LUT saccades, distance by the law of sines (Sec. IV);
//   3. learns a walking person's shirt colour (Sec. V) and tracks them with both cameras,
//      printing true and estimated distance and bearing.
// It prints what it found and, with --out DIR, writes CSV files, the LUTs (YAML) and annotated frames.
// The simulator and this binary hold no algorithm: everything is pfollow's.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pfollow/opencv/image_view.hpp"
#include "pfollow/opencv/ptu_lut_io.hpp"
#include "pfollow/pfollow.hpp"
#include "pfollow/ptu_calibration.hpp"
#include "sim/scene_renderer.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kFrameDtS = 1.0 / 30.0;
constexpr double kBaselineM = 0.30;  // paper 1's rig
constexpr double kCameraHeightM = 1.2;

struct Options {
  int grid_step_px = 10;  // paper 1, footnote 1
  int walk_frames = 240;
  std::uint64_t seed = 1;
  std::string out_dir;
};

void usage(const char* argv0) {
  std::printf(
      "usage: %s [--grid-step PX] [--walk-frames N] [--seed S] [--out DIR]\n"
      "  --grid-step PX    LUT data-collection grid step (default 10, the paper's)\n"
      "  --walk-frames N   frames of the walking-person run (default 240, 8 s at 30 fps)\n"
      "  --seed S          simulation noise seed (default 1)\n"
      "  --out DIR         write CSV logs, the two LUTs (YAML) and annotated frames to DIR\n",
      argv0);
}

std::optional<Options> parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      usage(argv[0]);
      std::exit(0);
    } else if (a == "--grid-step" || a == "--walk-frames" || a == "--seed" || a == "--out") {
      const char* v = value(a.c_str());
      if (!v) return std::nullopt;
      char* end = nullptr;
      if (a == "--out") {
        o.out_dir = v;
        continue;
      }
      const long long n = std::strtoll(v, &end, 10);
      if (end == v || *end != '\0' || n < 0) {
        std::fprintf(stderr, "%s: not a non-negative integer: %s\n", a.c_str(), v);
        return std::nullopt;
      }
      if (a == "--grid-step") o.grid_step_px = static_cast<int>(n);
      if (a == "--walk-frames") o.walk_frames = static_cast<int>(n);
      if (a == "--seed") o.seed = static_cast<std::uint64_t>(n);
    } else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      usage(argv[0]);
      return std::nullopt;
    }
  }
  if (o.grid_step_px < 1 || o.grid_step_px > 200) {
    std::fprintf(stderr, "--grid-step must be in [1, 200]\n");
    return std::nullopt;
  }
  return o;
}

/// Simulated EVI-D100 pan/tilt unit: absolute moves at limited speed, quantised read-back.
class SimPtu {
 public:
  explicit SimPtu(const pfollow::sim::PtuSpec& spec) : spec_(spec) {}
  void command(pfollow::PanTiltd target) {
    target_ = {spec_.quantize_pan(target.pan_rad), spec_.quantize_tilt(target.tilt_rad)};
  }
  /// Advances the motors by one frame interval.
  void tick(double dt_s) {
    auto approach = [](double x, double goal, double max_step) {
      const double d = goal - x;
      return std::abs(d) <= max_step ? goal : x + std::copysign(max_step, d);
    };
    pos_.pan_rad = approach(pos_.pan_rad, target_.pan_rad, spec_.max_pan_speed_rad_s * dt_s);
    pos_.tilt_rad = approach(pos_.tilt_rad, target_.tilt_rad, spec_.max_tilt_speed_rad_s * dt_s);
  }
  /// Read-back: the position in whole counts.
  [[nodiscard]] pfollow::PanTiltd read() const {
    return {spec_.quantize_pan(pos_.pan_rad), spec_.quantize_tilt(pos_.tilt_rad)};
  }

 private:
  pfollow::sim::PtuSpec spec_;
  pfollow::PanTiltd pos_{};
  pfollow::PanTiltd target_{};
};

/// One simulated camera on its PTU, with its renderer and tracker.
struct Camera {
  std::string name;
  pfollow::sim::PtuCameraModel model;
  pfollow::sim::SceneRenderer renderer;
  SimPtu ptu;
  std::optional<pfollow::PtuLutd> lut;
  /// Bearing of the image centre's ray at pan 0 (principal point off the image centre, PTU zero
  /// not on the robot's x axis): known bearing of the calibration blob - theta_ref.pan.
  double bearing_offset_rad = 0;

  Camera(std::string n, const pfollow::sim::PtuCameraModel& m, std::uint64_t seed)
      : name(std::move(n)), model(m), renderer(m, seed), ptu(pfollow::sim::PtuSpec{}) {}

  /// Renders only around the tracker's search window (the rest stays black): fast and enough.
  cv::Mat render(const pfollow::sim::Scene& scene, const pfollow::Rect& window) {
    const pfollow::PanTiltd p = ptu.read();
    const pfollow::Rect roi{window.x - 8, window.y - 8, window.width + 16, window.height + 16};
    return renderer.render(scene, p.pan_rad, p.tilt_rad, 3.0, pfollow::opencv::to_cv(roi));
  }
};

/// Learning window: the inner part of the projected bounding box of a set of 3-D points.
std::optional<pfollow::Rect> learning_window(const Camera& cam, const std::vector<Eigen::Vector3d>& pts,
                                             double shrink) {
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  const pfollow::PanTiltd p = cam.ptu.read();
  for (const auto& x : pts) {
    const auto px = cam.model.project(x, p.pan_rad, p.tilt_rad);
    if (!px) return std::nullopt;
    u0 = std::min(u0, px->x()), v0 = std::min(v0, px->y()), u1 = std::max(u1, px->x()), v1 = std::max(v1, px->y());
  }
  const double cu = (u0 + u1) / 2, cv = (v0 + v1) / 2;
  const int w = std::max(4, static_cast<int>((u1 - u0) * shrink)), h = std::max(4, static_cast<int>((v1 - v0) * shrink));
  const pfollow::Rect r = pfollow::clip(pfollow::Rect::centered(cu, cv, w, h), cam.model.width, cam.model.height);
  if (r.empty()) return std::nullopt;
  return r;
}

std::vector<Eigen::Vector3d> sheet_corners(const pfollow::sim::Sheet& s) {
  const Eigen::Vector3d side(-std::sin(s.yaw_rad), std::cos(s.yaw_rad), 0.0);
  std::vector<Eigen::Vector3d> c;
  for (int a : {-1, 1})
    for (int b : {-1, 1}) c.push_back(s.centre + a * side * s.width / 2 + Eigen::Vector3d(0, 0, b * s.height / 2));
  return c;
}

pfollow::ImageView view_of(const cv::Mat& m) {
  return *pfollow::opencv::to_view(m, pfollow::PixelFormat::Bgr8);
}

/// Section 1: the LUT calibration procedure, closed loop on rendered frames.
bool calibrate(Camera& cam, const Options& opt, const pfollow::sim::Scene& scene, const pfollow::sim::Sheet& blob) {
  pfollow::LutCalibrationConfigd cfg;
  cfg.grid = {cam.model.width, cam.model.height, opt.grid_step_px};
  cfg.settle_frames = 3;  // the tracker needs a frame or two to re-centre its window after a jump
  cfg.border_margin_px = 36;  // half the blob (~70 px): nearer the border the image cuts it; filled instead
  auto calibration = pfollow::LutCalibration<double>::create(cfg);
  auto tracker_cfg = pfollow::ClutTrackerd::Config{};
  tracker_cfg.search_scale = 2.5;
  auto tracker = pfollow::ClutTrackerd::create(tracker_cfg);
  if (!calibration || !tracker) return false;

  // The operator's learning window on the calibration blob (paper: any single-coloured object).
  cam.ptu.command({0, 0});
  cam.ptu.tick(1.0);
  const auto lw = learning_window(cam, sheet_corners(blob), 0.6);
  if (!lw) {
    std::printf("  %s: calibration blob not in view\n", cam.name.c_str());
    return false;
  }
  const cv::Mat first = cam.renderer.render(scene, 0, 0);
  const auto learned = tracker->learn(view_of(first), *lw);
  if (!learned.ok()) {
    std::printf("  %s: learning the blob's colour failed: %s\n", cam.name.c_str(), pfollow::to_string(learned.status));
    return false;
  }

  const auto t0 = std::chrono::steady_clock::now();
  pfollow::CalibrationCommandKind kind = pfollow::CalibrationCommandKind::Wait;
  int last_reported = -100;
  const bool tty = isatty(fileno(stdout)) != 0;
  for (long frame = 0; frame < 2000000; ++frame) {
    cam.ptu.tick(kFrameDtS);
    const cv::Mat img = cam.render(scene, tracker->search_window());
    const auto tr = tracker->update(view_of(img));
    pfollow::CalibrationFrame<double> f;
    f.current = cam.ptu.read();
    if (tr.ok()) f.blob = pfollow::BlobCentroid<double>{tr.u, tr.v};
    const auto cmd = calibration->step(f);
    kind = cmd.kind;
    if (kind == pfollow::CalibrationCommandKind::Finished || kind == pfollow::CalibrationCommandKind::Failed) break;
    if (kind == pfollow::CalibrationCommandKind::MoveTo) {
      // The driver knows where the machine wants the blob: centre the search window there.
      const auto p = calibration->progress();
      if (p.node_i >= 0) {
        (void)tracker->set_search_centre(cfg.grid.node_u(p.node_i), cfg.grid.node_v(p.node_j));
      }
      cam.ptu.command(cmd.target);
    }
    const auto p = calibration->progress();
    const int pct = p.nodes_total ? 100 * p.nodes_done / p.nodes_total : 0;
    if (pct / 25 != last_reported / 25) {  // a progress line every quarter (in place on a terminal)
      last_reported = pct;
      std::printf("%s  %s: %-16s node %4d / %d  frames %6lld%s", tty ? "\r" : "", cam.name.c_str(),
                  pfollow::to_string(p.phase), p.nodes_done, p.nodes_total, static_cast<long long>(p.frames_used),
                  tty ? "" : "\n");
      std::fflush(stdout);
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto p = calibration->progress();
  std::printf("%s  %s: %-16s node %4d / %d  frames %6lld  (%.1f s)\n", tty ? "\r" : "", cam.name.c_str(),
              pfollow::to_string(p.phase),
              p.nodes_done, p.nodes_total, static_cast<long long>(p.frames_used), secs);
  if (kind != pfollow::CalibrationCommandKind::Finished) {
    std::printf("  %s: calibration failed: %s\n", cam.name.c_str(), pfollow::to_string(calibration->failure()));
    return false;
  }
  auto result = calibration->result();
  if (!result) return false;
  const auto c = result->counts;
  std::printf("  %s: %d measured, %d outside PTU limits, %d blob lost, %d timed out; theta_ref = (%.3f, %.3f) deg\n",
              cam.name.c_str(), c.measured, c.outside_limits, c.blob_lost, c.timed_out,
              result->reference.pan_rad / kDeg, result->reference.tilt_rad / kDeg);

  // How good is it? Residual after one LUT move for pixels over the image, against the exact model,
  // beside a single proportional gain (the alternative paper 1 rejects).
  const auto& lut = result->lut;
  const Eigen::Vector2d centre = cam.model.image_centre();
  const auto at_centre = lut.lookup(centre.x() + 20, centre.y());
  const auto at_centre_v = lut.lookup(centre.x(), centre.y() + 20);
  const double k_u = -(at_centre.delta.pan_rad - lut.lookup(centre.x() - 20, centre.y()).delta.pan_rad) / 40.0;
  const double k_v = (at_centre_v.delta.tilt_rad - lut.lookup(centre.x(), centre.y() - 20).delta.tilt_rad) / 40.0;
  std::vector<double> res_lut, res_comp, res_gain;
  constexpr int kCell = 20;  // residual map resolution (px)
  cv::Mat map_lut(cam.model.height / kCell, cam.model.width / kCell, CV_32F, cv::Scalar(0));
  cv::Mat map_comp = map_lut.clone(), map_gain = map_lut.clone();
  for (int v = kCell / 2; v < cam.model.height; v += kCell)
    for (int u = kCell / 2; u < cam.model.width; u += kCell) {
      const Eigen::Vector3d target = cam.model.unproject(u, v, 2.5, 0, 0);
      const auto q = lut.lookup(u, v);
      const auto qc = lut.centring_move(u, v, {0.0, 0.0});
      if (!q.ok() || !qc.ok()) continue;
      const auto a = cam.model.project(target, q.delta.pan_rad, q.delta.tilt_rad);
      const auto pc = cam.model.project(target, qc.delta.pan_rad, qc.delta.tilt_rad);
      const auto b = cam.model.project(target, -k_u * (u - centre.x()), k_v * (v - centre.y()));
      const int row = v / kCell, col = u / kCell;
      if (a) res_lut.push_back((*a - centre).norm()), map_lut.at<float>(row, col) = static_cast<float>(res_lut.back());
      if (pc) res_comp.push_back((*pc - centre).norm()), map_comp.at<float>(row, col) = static_cast<float>(res_comp.back());
      if (b) res_gain.push_back((*b - centre).norm()), map_gain.at<float>(row, col) = static_cast<float>(res_gain.back());
    }
  if (!opt.out_dir.empty()) {
    // One picture: the pointing residual over the image for each method, 0 (dark) to 10 px (bright).
    std::vector<cv::Mat> panels;
    const std::pair<const cv::Mat*, const char*> maps[] = {
        {&map_comp, "LUT centring_move"}, {&map_lut, "LUT lookup (paper)"}, {&map_gain, "single gain"}};
    for (const auto& [m, label] : maps) {
      cv::Mat scaled, coloured, big;
      m->convertTo(scaled, CV_8U, 255.0 / 10.0);  // saturates above 10 px
      cv::applyColorMap(scaled, coloured, cv::COLORMAP_INFERNO);
      cv::resize(coloured, big, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
      cv::putText(big, label, cv::Point(8, 22), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2);
      panels.push_back(big);
    }
    cv::Mat strip;
    cv::hconcat(panels, strip);
    cv::putText(strip, "pointing residual after one move from a level pose, 0 .. 10+ px", cv::Point(8, 232),
                cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1);
    cv::imwrite(opt.out_dir + "/pointing_residual_" + cam.name + ".png", strip);
  }
  auto stats = [](std::vector<double> x) {
    std::sort(x.begin(), x.end());
    return std::pair<double, double>{x.empty() ? 0 : x[x.size() / 2], x.empty() ? 0 : x.back()};
  };
  const auto [lut_med, lut_max] = stats(res_lut);
  const auto [comp_med, comp_max] = stats(res_comp);
  const auto [gain_med, gain_max] = stats(res_gain);
  std::printf("  %s: pointing residual after one move from a level pose, median / max (px):\n"
              "         LUT centring_move %.2f / %.2f | LUT lookup %.2f / %.2f | single gain %.2f / %.2f\n",
              cam.name.c_str(), comp_med, comp_max, lut_med, lut_max, gain_med, gain_max);
  cam.lut = lut;
  // The calibration blob stood straight ahead of the camera (bearing 0 from its pan axis).
  cam.bearing_offset_rad = 0.0 - result->reference.pan_rad;
  std::printf("  %s: bearing offset %.3f deg (blob placed at bearing 0)\n", cam.name.c_str(),
              cam.bearing_offset_rad / kDeg);
  if (!opt.out_dir.empty()) {
    const std::string path = opt.out_dir + "/lut_" + cam.name + ".yaml";
    const auto s = pfollow::opencv::save_lut_yaml(path, lut, cam.name);
    std::printf("  %s: LUT saved to %s (%s)\n", cam.name.c_str(), path.c_str(), pfollow::opencv::to_string(s));
  }
  return true;
}

/// One tracking step of one camera: segment, LUT lookup, bearing, saccade. Returns the bearing.
struct CameraTrack {
  std::optional<pfollow::ClutTrackerd> tracker;
  pfollow::PanTiltd last_read{};
  double last_u = 0, last_v = 0;
  bool have_last = false;
};

std::optional<double> track_step(Camera& cam, CameraTrack& ct, const pfollow::sim::Scene& scene) {
  cam.ptu.tick(kFrameDtS);
  const pfollow::PanTiltd read = cam.ptu.read();
  // The PTU moved since the last frame: predict where the target went (the LUT's reverse query).
  if (ct.have_last) {
    const auto moved = read - ct.last_read;
    const auto pred = cam.lut->predict_pixel(ct.last_u, ct.last_v, moved);
    if (pred.ok()) (void)ct.tracker->set_search_centre(pred.u, pred.v);
  }
  ct.last_read = read;
  const cv::Mat img = cam.render(scene, ct.tracker->search_window());
  const auto tr = ct.tracker->update(view_of(img));
  if (!tr.ok()) {
    ct.have_last = false;
    return std::nullopt;
  }
  const auto q = cam.lut->centring_move(tr.u, tr.v, read);
  if (!q.ok()) {
    ct.have_last = false;
    return std::nullopt;
  }
  // Saccade: the LUT's move brings the target to the image centre (paper 1, Sec. III-IV).
  cam.ptu.command(read + q.delta);
  ct.last_u = tr.u, ct.last_v = tr.v, ct.have_last = true;
  // Bearing of the target from this camera's pan axis (robot frame, REP-103).
  return read.pan_rad + q.delta.pan_rad + cam.bearing_offset_rad;
}

pfollow::sim::Scene hallway() { return pfollow::sim::Scene{}; }

/// Section 2: paper 1's Table I.
void distance_table(Camera& left, Camera& right, std::FILE* csv) {
  const double paper_mean[] = {1.0228, 1.4935, 2.0250, 2.5037, 2.9771, 3.4754, 3.9493};
  const double paper_sd[] = {0.0067, 0.0125, 0.0216, 0.0302, 0.0334, 0.0643, 0.1052};
  pfollow::TriangulationConfigd tri;
  tri.baseline_m = kBaselineM;
  std::printf("\n  true (m) | mean (m)  sd (m)   sd %% | paper: mean (m)  sd (m)\n");
  std::printf("  ---------+-------------------------+-----------------------\n");
  for (int k = 0; k < 7; ++k) {
    const double d = 1.0 + 0.5 * k;
    pfollow::sim::Scene scene = hallway();
    pfollow::sim::Sheet sheet{{d, 0.0, kCameraHeightM}, 0.30, 0.30, 0.0, {200, 60, 20}};
    scene.sheets.push_back(sheet);
    std::vector<double> est;
    CameraTrack tl, tr;
    bool ok = true;
    for (auto* pair : {&left, &right}) {
      Camera& cam = *pair;
      CameraTrack& ct = (pair == &left) ? tl : tr;
      // Point the camera at the sheet's predicted bearing, then learn its colour there.
      const auto b = pfollow::predict_bearings(tri, d, 0.0);
      cam.ptu.command({pair == &left ? b.left_rad : b.right_rad, 0.0});
      cam.ptu.tick(1.0);
      ct.tracker = pfollow::ClutTrackerd::create({});
      const auto lw = learning_window(cam, sheet_corners(sheet), 0.6);
      const cv::Mat img = cam.renderer.render(scene, cam.ptu.read().pan_rad, cam.ptu.read().tilt_rad);
      ok = ok && lw && ct.tracker->learn(view_of(img), *lw).ok();
    }
    if (!ok) {
      std::printf("  %8.1f | learning failed\n", d);
      continue;
    }
    for (int frame = 0; frame < 60; ++frame) {
      const auto bl = track_step(left, tl, scene);
      const auto br = track_step(right, tr, scene);
      if (frame < 10 || !bl || !br) continue;  // the first frames centre the cameras
      const auto r = pfollow::triangulate(tri, *bl, *br);
      if (r.ok()) est.push_back(r.distance_m);
    }
    double mean = 0, var = 0;
    for (double x : est) mean += x;
    mean /= static_cast<double>(std::max<std::size_t>(1, est.size()));
    for (double x : est) var += (x - mean) * (x - mean);
    const double sd = est.size() > 1 ? std::sqrt(var / static_cast<double>(est.size() - 1)) : 0.0;
    std::printf("  %8.1f | %8.4f  %6.4f  %5.2f | %15.4f  %6.4f   (%zu frames)\n", d, mean, sd, 100 * sd / d,
                paper_mean[k], paper_sd[k], est.size());
    if (csv) std::fprintf(csv, "%.2f,%.6f,%.6f,%zu,%.4f,%.4f\n", d, mean, sd, est.size(), paper_mean[k], paper_sd[k]);
  }
}

/// Section 3: a person walks towards and across; both cameras follow the shirt.
void walking_person(Camera& left, Camera& right, int frames, std::FILE* csv, const Options& opt) {
  pfollow::TriangulationConfigd tri;
  tri.baseline_m = kBaselineM;
  auto person_at = [](double t, pfollow::sim::Scene& scene) {
    const double x = 4.0 - 0.3 * t;           // walks towards the robot, 0.3 m/s
    const double y = 0.6 * std::sin(0.8 * t);  // and weaves across the hallway
    scene.cylinders = {{x, y, 0.16, 0.0, 0.85, {60, 50, 40}}, {x, y, 0.21, 0.85, 1.5, {40, 40, 200}}};
    scene.spheres = {{{x, y, 1.65}, 0.11, {120, 150, 200}}};
    return Eigen::Vector2d(x, y);
  };
  pfollow::sim::Scene scene = hallway();
  const Eigen::Vector2d p0 = person_at(0.0, scene);
  CameraTrack tl, tr;
  for (auto* cam : {&left, &right}) {
    CameraTrack& ct = cam == &left ? tl : tr;
    const auto b = pfollow::predict_bearings(tri, p0.x(), p0.y());
    cam->ptu.command({cam == &left ? b.left_rad : b.right_rad, 0.0});
    cam->ptu.tick(1.0);
    ct.tracker = pfollow::ClutTrackerd::create({});
    // The operator's learning window on the torso (paper 1, Sec. V).
    std::vector<Eigen::Vector3d> torso;
    for (double dz : {0.9, 1.45})
      for (double dy : {-0.17, 0.17}) torso.emplace_back(p0.x() - 0.2, p0.y() + dy, dz);
    const auto lw = learning_window(*cam, torso, 0.85);
    const cv::Mat img = cam->renderer.render(scene, cam->ptu.read().pan_rad, cam->ptu.read().tilt_rad);
    if (!lw || !ct.tracker->learn(view_of(img), *lw).ok()) {
      std::printf("  %s: could not learn the shirt colour\n", cam->name.c_str());
      return;
    }
    if (!opt.out_dir.empty()) {
      cv::Mat annotated = img.clone();
      cv::rectangle(annotated, pfollow::opencv::to_cv(*lw), cv::Scalar(0, 255, 255), 2);
      cv::rectangle(annotated, pfollow::opencv::to_cv(ct.tracker->search_window()), cv::Scalar(255, 255, 0), 1);
      cv::imwrite(opt.out_dir + "/learning_" + cam->name + ".jpg", annotated, {cv::IMWRITE_JPEG_QUALITY, 85});
    }
  }
  std::vector<double> err_d, err_b;
  int tracked = 0;
  std::printf("\n   t (s) | true d (m) est d (m) | true bearing est (deg)\n");
  for (int frame = 0; frame < frames; ++frame) {
    const double t = frame * kFrameDtS;
    const Eigen::Vector2d p = person_at(t, scene);
    const auto bl = track_step(left, tl, scene);
    const auto br = track_step(right, tr, scene);
    const double true_d = p.norm(), true_b = std::atan2(p.y(), p.x());
    std::optional<pfollow::TriangulationResultd> r;
    if (bl && br) {
      const auto res = pfollow::triangulate(tri, *bl, *br);
      if (res.ok()) r = res;
    }
    if (r && frame >= 5) {
      ++tracked;
      err_d.push_back(r->distance_m - true_d);
      err_b.push_back(r->bearing_rad - true_b);
    }
    if (frame % 30 == 0)
      std::printf("  %6.2f | %9.3f  %9.3f | %8.2f  %8.2f\n", t, true_d, r ? r->distance_m : NAN, true_b / kDeg,
                  r ? r->bearing_rad / kDeg : NAN);
    if (csv)
      std::fprintf(csv, "%.4f,%.4f,%.4f,%.5f,%.5f,%d\n", t, true_d, r ? r->distance_m : NAN, true_b,
                   r ? r->bearing_rad : NAN, r ? 1 : 0);
  }
  auto rms = [](const std::vector<double>& e) {
    double s = 0;
    for (double x : e) s += x * x;
    return e.empty() ? 0.0 : std::sqrt(s / static_cast<double>(e.size()));
  };
  std::printf("  tracked in %d of %d frames; distance error RMS %.3f m (true = the torso axis),"
              " bearing error RMS %.2f deg\n",
              tracked, std::max(0, frames - 5), rms(err_d), rms(err_b) / kDeg);
}

}  // namespace

int main(int argc, char** argv) {
  const auto opt = parse(argc, argv);
  if (!opt) return 2;
  if (!opt->out_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(opt->out_dir, ec);
    if (ec) {
      std::fprintf(stderr, "cannot create %s: %s\n", opt->out_dir.c_str(), ec.message().c_str());
      return 1;
    }
  }
  // Two different cameras: the LUT makes no assumption that they are identical (paper 1, Sec. III).
  pfollow::sim::PtuCameraModel lm, rm;
  lm.p_base_axes = {0.0, kBaselineM / 2, kCameraHeightM};
  rm.p_base_axes = {0.0, -kBaselineM / 2, kCameraHeightM};
  rm.fx = rm.fy = 680;
  rm.cx = 312, rm.cy = 247, rm.k1 = -0.25;
  Camera left("left", lm, opt->seed * 2 + 1), right("right", rm, opt->seed * 2 + 2);

  std::printf("pfollow stereo_demo: paper 1 (two uncalibrated pan/tilt cameras) on generated images\n");
  std::printf("\n1. PTU look-up tables (grid %d px): calibration on a green 25 cm sheet 2.5 m ahead\n",
              opt->grid_step_px);
  for (Camera* cam : {&left, &right}) {
    pfollow::sim::Scene scene = hallway();
    pfollow::sim::Sheet blob{{2.5, cam->model.p_base_axes.y(), kCameraHeightM}, 0.25, 0.25, 0.0, {40, 180, 40}};
    scene.sheets.push_back(blob);
    if (!calibrate(*cam, *opt, scene, blob)) return 1;
  }

  auto open_csv = [&](const char* name, const char* header) -> std::FILE* {
    if (opt->out_dir.empty()) return nullptr;
    std::FILE* f = std::fopen((opt->out_dir + "/" + name).c_str(), "w");
    if (f) std::fprintf(f, "%s\n", header);
    return f;
  };
  std::printf("\n2. Distance to a 30 x 30 cm blue sheet (paper 1, Table I), baseline %.2f m, 50 frames each\n",
              kBaselineM);
  std::FILE* table_csv = open_csv("distance_table.csv", "true_m,mean_m,sd_m,frames,paper_mean_m,paper_sd_m");
  distance_table(left, right, table_csv);
  if (table_csv) std::fclose(table_csv);

  std::printf("\n3. A walking person (red shirt), both cameras following by LUT saccades\n");
  std::FILE* walk_csv = open_csv("walk.csv", "t_s,true_distance_m,est_distance_m,true_bearing_rad,est_bearing_rad,ok");
  walking_person(left, right, opt->walk_frames, walk_csv, *opt);
  if (walk_csv) std::fclose(walk_csv);
  if (!opt->out_dir.empty()) std::printf("\nwrote %s/\n", opt->out_dir.c_str());
  return 0;
}
