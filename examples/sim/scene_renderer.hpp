/// @file
/// A tiny ray-cast renderer for examples and tests: a hallway (floor tiles, two textured walls,
/// ceiling lights) with vertical cylinders (persons' legs, torsos and arms), spheres (heads, hands)
/// and upright sheets, seen through a PtuCameraModel. Deterministic: noise comes from a seeded
/// cv::RNG.
///
/// Frames: the shapes of a Scene are in the camera's base frame (REP-103; the robot base when the
/// cameras ride on a robot); the hallway (floor z = 0, walls y = +-hallway_half_width_m, end walls
/// at x = start_wall_x_m and end_wall_x_m) is in the world frame, the base sitting at
/// Scene::T_world_base (default identity: base = world, the stand-alone use of the demos).
/// render_with_depth() also gives the depth along the optical axis and the label of the shape seen
/// by each pixel.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <opencv2/core.hpp>

#include "sim/ptu_camera_model.hpp"

namespace pfollow::sim {

/// Colour as 8-bit B, G, R (OpenCV order).
struct Bgr {
  std::uint8_t b = 0, g = 0, r = 0;
};

/// A planar rigid transform T_world_base: the base's origin at (x_m, y_m) of the world, its x axis
/// at yaw_rad (CCW) from the world's x axis. Maps base-frame points to the world: p_w = R(yaw) p_b
/// + t.
struct Pose2 {
  double x_m = 0, y_m = 0, yaw_rad = 0;

  /// p_w of a base-frame point (z unchanged).
  [[nodiscard]] Eigen::Vector3d to_world(const Eigen::Vector3d& p_base) const noexcept {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    return {x_m + c * p_base.x() - s * p_base.y(), y_m + s * p_base.x() + c * p_base.y(),
            p_base.z()};
  }
  /// p_b = T_world_base^-1 p_w (z unchanged).
  [[nodiscard]] Eigen::Vector3d to_base(const Eigen::Vector3d& p_world) const noexcept {
    const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
    const double dx = p_world.x() - x_m, dy = p_world.y() - y_m;
    return {c * dx + s * dy, -s * dx + c * dy, p_world.z()};
  }
};

/// Upright cylinder: axis along z through (x, y), from z0 to z1.
struct Cylinder {
  double x = 0, y = 0, radius = 0.2, z0 = 0, z1 = 1;
  Bgr colour;
  int label = 0;  ///< written to the label image (0 = background); e.g. person index + 1
};
struct Sphere {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0.1;
  Bgr colour;
  int label = 0;
};
/// Upright rectangle centred at `centre`, facing along its normal `yaw_rad` (0 = facing -x, towards
/// a robot at the origin), `width` x `height` metres.
struct Sheet {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double width = 0.3, height = 0.3, yaw_rad = 0;
  Bgr colour;
  int label = 0;
};

/// A bounding volume (an upright cylinder) around the shapes cylinders[cylinder_begin,
/// cylinder_end) and spheres[sphere_begin, sphere_end) of a Scene, e.g. one person: rays that miss
/// it skip them. Every shape of the ranges must lie inside the bound.
struct ShapeGroup {
  double x = 0, y = 0, radius = 0, z0 = 0, z1 = 0;
  std::size_t cylinder_begin = 0, cylinder_end = 0;
  std::size_t sphere_begin = 0, sphere_end = 0;
};

struct Scene {
  double hallway_half_width_m = 1.6;
  double ceiling_m = 2.6;
  double end_wall_x_m = 25.0;
  double start_wall_x_m = -10.0;
  Pose2 T_world_base{};             ///< where the cameras' base is in the hallway
  double light_gain = 1.0;          ///< global brightness factor of this frame (lights' flicker)
  std::vector<Cylinder> cylinders;  ///< base frame (as spheres and sheets)
  std::vector<Sphere> spheres;
  std::vector<Sheet> sheets;
  std::vector<ShapeGroup> groups;  ///< optional bounds (speed only: the image is the same without)
};

/// Renders scenes for one camera model; the per-pixel rays (head frame) are computed once.
class SceneRenderer {
 public:
  explicit SceneRenderer(const PtuCameraModel& cam, std::uint64_t seed = 1)
      : cam_(cam), rng_(seed) {
    noise_table_.resize(65536);
    for (float& x : noise_table_) x = static_cast<float>(rng_.gaussian(1.0));
    rays_.resize(static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height));
    boxed_.resize(rays_.size());
    // The ray of PtuCameraModel::unproject at zero angles (head = base), its fixed-point
    // undistortion stopped once converged.
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const double xd = (u - cam.cx) / cam.fx, yd = (v - cam.cy) / cam.fy;
        double x = xd, y = yd;
        for (int i = 0; i < 100; ++i) {
          const double r2 = x * x + y * y;
          const double sc = 1.0 + cam.k1 * r2 + cam.k2 * r2 * r2;
          const double xn = xd / sc, yn = yd / sc;
          const bool done = std::abs(xn - x) < 1e-15 && std::abs(yn - y) < 1e-15;
          x = xn, y = yn;
          if (done) break;
        }
        rays_[index(u, v)] = cam.head_ray(x, y);
        // Pixel boxes from PtuCameraModel::project are valid only where it inverts this ray.
        const auto back =
            cam.project(cam.p_base_axes + cam.p_head_optical + rays_[index(u, v)], 0, 0);
        boxed_[index(u, v)] = back && (*back - Eigen::Vector2d(u, v)).norm() < 0.5;
      }
  }

  /// BGR image of `scene` with the head at (pan, tilt). `noise_sigma` is per-channel gaussian
  /// noise. Only pixels inside `roi` (default: the whole image) are rendered, the rest is black: a
  /// tracker that reads only its search window then costs the simulation only that window.
  [[nodiscard]] cv::Mat render(const Scene& scene, double pan_rad, double tilt_rad,
                               double noise_sigma = 3.0,
                               cv::Rect roi = cv::Rect(0, 0, 1 << 30, 1 << 30)) {
    cv::Mat img(cam_.height, cam_.width, CV_8UC3, cv::Scalar::all(0));
    render_into(scene, pan_rad, tilt_rad, noise_sigma, roi, img, nullptr, nullptr);
    return img;
  }

  /// As render(), and also the depth image `depth_m` (CV_32FC1, metres along the optical axis to
  /// the surface seen; 0 where the ray hits nothing) and the label image `labels` (CV_8UC1: the
  /// `label` of the shape seen, 0 for the hallway; labels are clamped to [0, 255]). Outside `roi`
  /// both are 0.
  [[nodiscard]] cv::Mat render_with_depth(const Scene& scene, double pan_rad, double tilt_rad,
                                          cv::Mat& depth_m, cv::Mat& labels,
                                          double noise_sigma = 3.0,
                                          cv::Rect roi = cv::Rect(0, 0, 1 << 30, 1 << 30)) {
    cv::Mat img(cam_.height, cam_.width, CV_8UC3, cv::Scalar::all(0));
    depth_m.create(cam_.height, cam_.width, CV_32FC1);
    depth_m.setTo(cv::Scalar::all(0));
    labels.create(cam_.height, cam_.width, CV_8UC1);
    labels.setTo(cv::Scalar::all(0));
    render_into(scene, pan_rad, tilt_rad, noise_sigma, roi, img, &depth_m, &labels);
    return img;
  }

  [[nodiscard]] const PtuCameraModel& camera() const noexcept { return cam_; }

 private:
  struct Hit {
    cv::Vec3f colour{0, 0, 0};
    double t = std::numeric_limits<double>::infinity();  ///< ray parameter (unit direction: metres)
    int label = 0;
  };

  std::size_t index(int u, int v) const noexcept {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(cam_.width) +
           static_cast<std::size_t>(u);
  }

  void render_into(const Scene& scene, double pan_rad, double tilt_rad, double noise_sigma,
                   cv::Rect roi, cv::Mat& img, cv::Mat* depth, cv::Mat* labels) {
    roi &= cv::Rect(0, 0, cam_.width, cam_.height);
    if (roi.empty()) return;
    const Eigen::Matrix3d R = PtuCameraModel::R_base_head(pan_rad, tilt_rad);
    const Eigen::Vector3d o = cam_.p_base_axes + R * cam_.p_head_optical;
    const Eigen::Vector3d axis = R.col(0);  // optical axis in the base frame
    // Ray in the world frame for the hallway.
    const double cy = std::cos(scene.T_world_base.yaw_rad),
                 sy = std::sin(scene.T_world_base.yaw_rad);
    const Eigen::Vector3d o_w = scene.T_world_base.to_world(o);
    const float gain = static_cast<float>(scene.light_gain);
    // Shapes outside every group are tested for every pixel.
    loose_cylinders_.clear();
    loose_spheres_.clear();
    for (std::size_t i = 0; i < scene.cylinders.size(); ++i)
      if (!in_group(scene, i, true)) loose_cylinders_.push_back(i);
    for (std::size_t i = 0; i < scene.spheres.size(); ++i)
      if (!in_group(scene, i, false)) loose_spheres_.push_back(i);
    group_boxes(scene, pan_rad, tilt_rad);
    // Noise: N(0, 1) deviates drawn from the renderer's table by a xorshift seeded from its RNG
    // (deterministic, and much cheaper than cv::RNG::NORMAL per pixel).
    std::uint64_t state =
        (static_cast<std::uint64_t>(rng_.next()) << 32) ^ rng_.next() ^ 0x9E3779B97F4A7C15ULL;
    const float sigma = static_cast<float>(noise_sigma);
    for (int v = roi.y; v < roi.y + roi.height; ++v) {
      auto* row = img.ptr<cv::Vec3b>(v);
      float* drow = depth ? depth->ptr<float>(v) : nullptr;
      std::uint8_t* lrow = labels ? labels->ptr<std::uint8_t>(v) : nullptr;
      row_groups_.clear();
      for (std::size_t k = 0; k < boxes_.size(); ++k)
        if (v >= boxes_[k].y && v < boxes_[k].y + boxes_[k].height) row_groups_.push_back(k);
      for (int u = roi.x; u < roi.x + roi.width; ++u) {
        const Eigen::Vector3d d = R * rays_[index(u, v)];
        Hit h = shade_objects(scene, o, d, boxed_[index(u, v)] != 0 ? u : -1);
        if (!(h.t < std::numeric_limits<double>::infinity())) {
          const Eigen::Vector3d d_w(cy * d.x() - sy * d.y(), sy * d.x() + cy * d.y(), d.z());
          h = background(scene, o_w, d_w);
        }
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        for (int k = 0; k < 3; ++k)
          row[u][k] = cv::saturate_cast<std::uint8_t>(
              h.colour[k] * gain + sigma * noise_table_[(state >> (16 * k)) & 0xFFFF]);
        if (drow)
          drow[u] = h.t < std::numeric_limits<double>::infinity()
                        ? static_cast<float>(h.t * d.dot(axis))
                        : 0.0f;
        if (lrow) lrow[u] = static_cast<std::uint8_t>(std::clamp(h.label, 0, 255));
      }
    }
  }

  static bool in_group(const Scene& s, std::size_t i, bool cylinder) noexcept {
    for (const ShapeGroup& g : s.groups)
      if (cylinder ? (i >= g.cylinder_begin && i < g.cylinder_end)
                   : (i >= g.sphere_begin && i < g.sphere_end))
        return true;
    return false;
  }

  /// Whether the ray may hit something inside the group's upright bounding cylinder before `t_max`.
  static bool may_hit(const ShapeGroup& g, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                      double a, double t_max) noexcept {
    const double ox = o.x() - g.x, oy = o.y() - g.y;
    const double c = ox * ox + oy * oy - g.radius * g.radius;
    double t0 = 0, t1 = std::numeric_limits<double>::infinity();
    if (a >= 1e-12) {
      const double b = ox * d.x() + oy * d.y();
      const double disc = b * b - a * c;
      if (disc < 0) return false;
      const double r = std::sqrt(disc);
      t0 = (-b - r) / a, t1 = (-b + r) / a;
    } else if (c > 0) {
      return false;
    }
    t0 = std::max(t0, 0.0);
    t1 = std::min(t1, t_max);
    if (t0 > t1) return false;
    const double za = o.z() + t0 * d.z(), zb = o.z() + t1 * d.z();
    return std::max(za, zb) >= g.z0 && std::min(za, zb) <= g.z1;
  }

  static cv::Vec3f col(const Bgr& c, double k = 1.0) {
    return {static_cast<float>(c.b * k), static_cast<float>(c.g * k), static_cast<float>(c.r * k)};
  }

  /// Conservative pixel boxes of the groups (boxes_[k] for scene.groups[k]): the bound's corners
  /// and points along its edges projected (the distortion bends edges), plus 2 px; the whole image
  /// when a point does not project (behind the camera, beyond the distortion's fold).
  void group_boxes(const Scene& s, double pan_rad, double tilt_rad) {
    boxes_.clear();
    const cv::Rect all(0, 0, cam_.width, cam_.height);
    for (const ShapeGroup& g : s.groups) {
      double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
      bool ok = true;
      const double xs[2] = {g.x - g.radius, g.x + g.radius},
                   ys[2] = {g.y - g.radius, g.y + g.radius};
      const double zs[2] = {g.z0, g.z1};
      constexpr int kSteps = 8;
      // Each of the 12 edges: vary one coordinate, the other two at a corner.
      for (int axis = 0; axis < 3 && ok; ++axis)
        for (int c = 0; c < 4 && ok; ++c)
          for (int k = 0; k <= kSteps && ok; ++k) {
            const double f = static_cast<double>(k) / kSteps;
            const int i1 = c & 1, i2 = (c >> 1) & 1;
            Eigen::Vector3d p;
            if (axis == 0) p = {xs[0] + f * (xs[1] - xs[0]), ys[i1], zs[i2]};
            if (axis == 1) p = {xs[i1], ys[0] + f * (ys[1] - ys[0]), zs[i2]};
            if (axis == 2) p = {xs[i1], ys[i2], zs[0] + f * (zs[1] - zs[0])};
            const auto q = cam_.project(p, pan_rad, tilt_rad);
            if (!q) {
              ok = false;
              break;
            }
            u0 = std::min(u0, q->x()), u1 = std::max(u1, q->x());
            v0 = std::min(v0, q->y()), v1 = std::max(v1, q->y());
          }
      if (!ok) {
        boxes_.push_back(all);
        continue;
      }
      const double m = 2.0;
      const double lo_u = std::max(u0 - m, -1.0),
                   hi_u = std::min(u1 + m, static_cast<double>(cam_.width));
      const double lo_v = std::max(v0 - m, -1.0),
                   hi_v = std::min(v1 + m, static_cast<double>(cam_.height));
      if (!(lo_u < hi_u && lo_v < hi_v)) {
        boxes_.emplace_back(0, 0, 0, 0);
        continue;
      }
      const int bu = static_cast<int>(std::floor(lo_u)), bv = static_cast<int>(std::floor(lo_v));
      boxes_.push_back(cv::Rect(bu, bv, static_cast<int>(std::ceil(hi_u)) - bu + 1,
                                static_cast<int>(std::ceil(hi_v)) - bv + 1) &
                       all);
    }
  }

  Hit shade_objects(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    int u) const {
    Hit h;
    const double a = d.x() * d.x() + d.y() * d.y();
    const double inv_a = a >= 1e-12 ? 1.0 / a : 0.0;
    auto cylinder = [&](const Cylinder& c) {
      if (a < 1e-12) return;
      const double ox = o.x() - c.x, oy = o.y() - c.y;
      const double b_half = ox * d.x() + oy * d.y();
      const double cc = ox * ox + oy * oy - c.radius * c.radius;
      const double disc = b_half * b_half - a * cc;
      if (disc < 0) return;
      const double t = (-b_half - std::sqrt(disc)) * inv_a;
      if (t <= 0 || t >= h.t) return;
      const double z = o.z() + t * d.z();
      if (z < c.z0 || z > c.z1) return;
      h.t = t;
      h.label = c.label;
      // Lambert-ish shading towards the viewer keeps the colour's chromaticity.
      const double nx = (ox + t * d.x()) / c.radius, ny = (oy + t * d.y()) / c.radius;
      const double lam = 0.75 + 0.25 * std::abs(nx * d.x() + ny * d.y()) / std::sqrt(a);
      h.colour = col(c.colour, lam);
    };
    auto sphere = [&](const Sphere& sp) {
      const Eigen::Vector3d oc = o - sp.centre;
      const double b = oc.dot(d);
      const double disc = b * b - (oc.squaredNorm() - sp.radius * sp.radius);
      if (disc < 0) return;
      const double t = -b - std::sqrt(disc);
      if (t <= 0 || t >= h.t) return;
      h.t = t;
      h.label = sp.label;
      h.colour = col(sp.colour, 0.85);
    };
    // u < 0: a pixel outside the lens' fold, where the boxes do not apply: every group.
    const std::size_t n_groups = u < 0 ? s.groups.size() : row_groups_.size();
    for (std::size_t j = 0; j < n_groups; ++j) {
      const std::size_t k = u < 0 ? j : row_groups_[j];
      const cv::Rect& box = boxes_[k];
      if (u >= 0 && (u < box.x || u >= box.x + box.width)) continue;
      const ShapeGroup& g = s.groups[k];
      if (!may_hit(g, o, d, a, h.t)) continue;
      for (std::size_t i = g.cylinder_begin; i < g.cylinder_end && i < s.cylinders.size(); ++i)
        cylinder(s.cylinders[i]);
      for (std::size_t i = g.sphere_begin; i < g.sphere_end && i < s.spheres.size(); ++i)
        sphere(s.spheres[i]);
    }
    for (std::size_t i : loose_cylinders_) cylinder(s.cylinders[i]);
    for (std::size_t i : loose_spheres_) sphere(s.spheres[i]);
    for (const Sheet& sh : s.sheets) {
      const Eigen::Vector3d n(-std::cos(sh.yaw_rad), -std::sin(sh.yaw_rad), 0.0);
      const double den = n.dot(d);
      if (std::abs(den) < 1e-9) continue;
      const double t = n.dot(sh.centre - o) / den;
      if (t <= 0 || t >= h.t) continue;
      const Eigen::Vector3d p = o + t * d - sh.centre;
      const Eigen::Vector3d side(-n.y(), n.x(), 0.0);
      if (std::abs(p.dot(side)) > sh.width / 2 || std::abs(p.z()) > sh.height / 2) continue;
      h.t = t;
      h.label = sh.label;
      h.colour = col(sh.colour);
    }
    return h;
  }

  /// x mod period for x >= 0 (std::fmod without the library call).
  static double wrap(double x, double period) noexcept {
    return x - std::floor(x / period) * period;
  }

  /// sin(x) within 1e-3 (a parabola with one refinement; the wall texture needs no more).
  static double fast_sin(double x) noexcept {
    constexpr double kTwoPi = 6.283185307179586;
    double y = x / kTwoPi;
    y = 2.0 * (y - std::floor(y + 0.5));  // in [-1, 1): x / pi wrapped
    const double p = 4.0 * y * (1.0 - std::abs(y));
    return p + 0.225 * (p * std::abs(p) - p);
  }

  /// The hallway; `o`, `d` in the world frame.
  static Hit background(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    double best = std::numeric_limits<double>::infinity();
    int surface = -1;
    auto consider = [&](double t, int id) {
      if (t > 0 && t < best) best = t, surface = id;
    };
    if (d.z() < -1e-9) consider(-o.z() / d.z(), 0);                           // floor
    if (d.z() > 1e-9) consider((s.ceiling_m - o.z()) / d.z(), 1);             // ceiling
    if (d.y() > 1e-9) consider((s.hallway_half_width_m - o.y()) / d.y(), 2);  // left wall
    if (d.y() < -1e-9) consider((-s.hallway_half_width_m - o.y()) / d.y(), 3);
    if (d.x() > 1e-9) consider((s.end_wall_x_m - o.x()) / d.x(), 4);
    if (d.x() < -1e-9) consider((s.start_wall_x_m - o.x()) / d.x(), 4);
    Hit h;
    if (surface < 0) {
      h.colour = {40, 40, 40};
      return h;
    }
    h.t = best;
    const Eigen::Vector3d p = o + best * d;
    const double fade = 1.0 / (1.0 + 0.02 * best);
    switch (surface) {
      case 0: {  // 22.86 cm tiles, as in the paper's hallway
        const double tile = 0.2286;
        const bool dark = (static_cast<long>(std::floor(p.x() / tile)) +
                           static_cast<long>(std::floor(p.y() / tile))) %
                              2 ==
                          0;
        const float g = static_cast<float>((dark ? 120 : 150) * fade + 30);
        h.colour = {g, g + 4, g + 8};
        break;
      }
      case 1: {  // ceiling with lights every 3 m
        const bool light = wrap(std::abs(p.x()), 3.0) < 0.6 && std::abs(p.y()) < 0.4;
        h.colour = light ? cv::Vec3f(250, 250, 245) : cv::Vec3f(200, 205, 205);
        break;
      }
      case 2:
      case 3: {  // beige walls with a darker baseboard and door frames every 4 m
        if (p.z() < 0.12) {
          h.colour = {60, 70, 80};
          break;
        }
        const bool door =
            wrap(std::abs(p.x()) + (surface == 2 ? 0.0 : 2.0), 4.0) < 0.9 && p.z() < 2.1;
        const double stripe = 0.5 + 0.5 * fast_sin(p.x() * 9.0 + p.z() * 3.0);
        if (door)
          h.colour = {static_cast<float>(70 + 10 * stripe), static_cast<float>(95 + 10 * stripe),
                      130};
        else
          h.colour = {static_cast<float>(150 + 12 * stripe), static_cast<float>(175 + 12 * stripe),
                      static_cast<float>(190 + 10 * stripe)};
        break;
      }
      default:
        h.colour = {170, 170, 160};
    }
    return h;
  }

  PtuCameraModel cam_;
  cv::RNG rng_;
  std::vector<Eigen::Vector3d> rays_;
  std::vector<std::size_t> loose_cylinders_, loose_spheres_;  ///< per render: shapes in no group
  std::vector<std::uint8_t> boxed_;  ///< per pixel: the group boxes apply (inside the lens' fold)
  std::vector<float> noise_table_;   ///< 2^16 N(0, 1) deviates drawn from the seed
  std::vector<cv::Rect> boxes_;      ///< per render: pixel box of each group
  std::vector<std::size_t> row_groups_;  ///< per row: groups whose box spans it
};

}  // namespace pfollow::sim
