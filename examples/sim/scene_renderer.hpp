/// @file
/// A tiny ray-cast renderer for examples and tests: a hallway (floor tiles, two textured walls, ceiling
/// lights) with vertical cylinders (persons' legs and torsos), spheres (heads) and upright sheets,
/// seen through a PtuCameraModel. Deterministic: noise comes from a seeded cv::RNG.
#pragma once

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

/// Upright cylinder: axis along z through (x, y), from z0 to z1.
struct Cylinder {
  double x = 0, y = 0, radius = 0.2, z0 = 0, z1 = 1;
  Bgr colour;
};
struct Sphere {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 0.1;
  Bgr colour;
};
/// Upright rectangle centred at `centre`, facing along its normal `yaw_rad` (0 = facing -x, towards a
/// robot at the origin), `width` x `height` metres.
struct Sheet {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double width = 0.3, height = 0.3, yaw_rad = 0;
  Bgr colour;
};

struct Scene {
  double hallway_half_width_m = 1.6;
  double ceiling_m = 2.6;
  double end_wall_x_m = 25.0;
  std::vector<Cylinder> cylinders;
  std::vector<Sphere> spheres;
  std::vector<Sheet> sheets;
};

/// Renders scenes for one camera model; the per-pixel rays (head frame) are computed once.
class SceneRenderer {
 public:
  explicit SceneRenderer(const PtuCameraModel& cam, std::uint64_t seed = 1) : cam_(cam), rng_(seed) {
    rays_.resize(static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height));
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Eigen::Vector3d p = cam.unproject(u, v, 1.0, 0.0, 0.0);  // head = base at zero angles
        rays_[index(u, v)] = (p - cam.p_base_axes - cam.p_head_optical).normalized();
      }
  }

  /// BGR image of `scene` with the head at (pan, tilt). `noise_sigma` is per-channel gaussian noise.
  /// Only pixels inside `roi` (default: the whole image) are rendered, the rest is black: a tracker
  /// that reads only its search window then costs the simulation only that window.
  [[nodiscard]] cv::Mat render(const Scene& scene, double pan_rad, double tilt_rad, double noise_sigma = 3.0,
                               cv::Rect roi = cv::Rect(0, 0, 1 << 30, 1 << 30)) {
    cv::Mat img(cam_.height, cam_.width, CV_8UC3, cv::Scalar::all(0));
    roi &= cv::Rect(0, 0, cam_.width, cam_.height);
    if (roi.empty()) return img;
    const Eigen::Matrix3d R = PtuCameraModel::R_base_head(pan_rad, tilt_rad);
    const Eigen::Vector3d o = cam_.p_base_axes + R * cam_.p_head_optical;
    cv::Mat noise(roi.height, roi.width, CV_32FC3);
    rng_.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    for (int v = roi.y; v < roi.y + roi.height; ++v) {
      auto* row = img.ptr<cv::Vec3b>(v);
      const auto* nrow = noise.ptr<cv::Vec3f>(v - roi.y);
      for (int u = roi.x; u < roi.x + roi.width; ++u) {
        const Eigen::Vector3d d = R * rays_[index(u, v)];
        const cv::Vec3f c = shade(scene, o, d);
        const cv::Vec3f& n = nrow[u - roi.x];
        for (int k = 0; k < 3; ++k) row[u][k] = cv::saturate_cast<std::uint8_t>(c[k] + n[k]);
      }
    }
    return img;
  }

  [[nodiscard]] const PtuCameraModel& camera() const noexcept { return cam_; }

 private:
  std::size_t index(int u, int v) const noexcept {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(cam_.width) + static_cast<std::size_t>(u);
  }

  static cv::Vec3f col(const Bgr& c, double k = 1.0) {
    return {static_cast<float>(c.b * k), static_cast<float>(c.g * k), static_cast<float>(c.r * k)};
  }

  cv::Vec3f shade(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    double best = std::numeric_limits<double>::infinity();
    cv::Vec3f colour(0, 0, 0);
    // Objects first.
    for (const Cylinder& c : s.cylinders) {
      const double ox = o.x() - c.x, oy = o.y() - c.y;
      const double a = d.x() * d.x() + d.y() * d.y();
      if (a < 1e-12) continue;
      const double b = 2 * (ox * d.x() + oy * d.y());
      const double cc = ox * ox + oy * oy - c.radius * c.radius;
      const double disc = b * b - 4 * a * cc;
      if (disc < 0) continue;
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      if (t <= 0 || t >= best) continue;
      const double z = o.z() + t * d.z();
      if (z < c.z0 || z > c.z1) continue;
      best = t;
      // Lambert-ish shading towards the viewer keeps the colour's chromaticity.
      const double nx = (ox + t * d.x()) / c.radius, ny = (oy + t * d.y()) / c.radius;
      const double lam = 0.75 + 0.25 * std::abs(nx * d.x() + ny * d.y()) / std::sqrt(a);
      colour = col(c.colour, lam);
    }
    for (const Sphere& sp : s.spheres) {
      const Eigen::Vector3d oc = o - sp.centre;
      const double b = oc.dot(d);
      const double disc = b * b - (oc.squaredNorm() - sp.radius * sp.radius);
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t <= 0 || t >= best) continue;
      best = t;
      colour = col(sp.colour, 0.85);
    }
    for (const Sheet& sh : s.sheets) {
      const Eigen::Vector3d n(-std::cos(sh.yaw_rad), -std::sin(sh.yaw_rad), 0.0);
      const double den = n.dot(d);
      if (std::abs(den) < 1e-9) continue;
      const double t = n.dot(sh.centre - o) / den;
      if (t <= 0 || t >= best) continue;
      const Eigen::Vector3d p = o + t * d - sh.centre;
      const Eigen::Vector3d side(-n.y(), n.x(), 0.0);
      if (std::abs(p.dot(side)) > sh.width / 2 || std::abs(p.z()) > sh.height / 2) continue;
      best = t;
      colour = col(sh.colour);
    }
    if (best < std::numeric_limits<double>::infinity()) return colour;
    return background(s, o, d);
  }

  static cv::Vec3f background(const Scene& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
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
    if (surface < 0) return {40, 40, 40};
    const Eigen::Vector3d p = o + best * d;
    const double fade = 1.0 / (1.0 + 0.02 * best);
    switch (surface) {
      case 0: {  // 22.86 cm tiles, as in the paper's hallway
        const double tile = 0.2286;
        const bool dark = (static_cast<long>(std::floor(p.x() / tile)) + static_cast<long>(std::floor(p.y() / tile))) % 2 == 0;
        const float g = static_cast<float>((dark ? 120 : 150) * fade + 30);
        return {g, g + 4, g + 8};
      }
      case 1: {  // ceiling with lights every 3 m
        const bool light = std::fmod(std::abs(p.x()), 3.0) < 0.6 && std::abs(p.y()) < 0.4;
        return light ? cv::Vec3f(250, 250, 245) : cv::Vec3f(200, 205, 205);
      }
      case 2:
      case 3: {  // beige walls with a darker baseboard and door frames every 4 m
        if (p.z() < 0.12) return {60, 70, 80};
        const bool door = std::fmod(std::abs(p.x()) + (surface == 2 ? 0.0 : 2.0), 4.0) < 0.9 && p.z() < 2.1;
        const double stripe = 0.5 + 0.5 * std::sin(p.x() * 9.0 + p.z() * 3.0);
        if (door) return {static_cast<float>(70 + 10 * stripe), static_cast<float>(95 + 10 * stripe), 130};
        return {static_cast<float>(150 + 12 * stripe), static_cast<float>(175 + 12 * stripe), static_cast<float>(190 + 10 * stripe)};
      }
      default:
        return {170, 170, 160};
    }
  }

  PtuCameraModel cam_;
  cv::RNG rng_;
  std::vector<Eigen::Vector3d> rays_;
};

}  // namespace pfollow::sim
