/// @file
/// A pan/tilt camera for simulation and tests: pinhole with radial distortion, an off-centre
/// principal point and the optical centre offset from the pan/tilt axes, on a PTU with the Sony
/// EVI-D100's quantisation and limits. Not part of the library: the library never sees a focal
/// length.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Core>
#include <Eigen/Dense>

namespace pfollow::sim {

/// Sony EVI-D100 PTU facts (../shared/reference/visca-evi-d100.md): 14.4 counts per degree.
struct PtuSpec {
  double step_rad = (1.0 / 14.4) * M_PI / 180.0;  ///< one count, 0.0694 deg
  double pan_min_rad = -100.0 * M_PI / 180.0;
  double pan_max_rad = 100.0 * M_PI / 180.0;
  double tilt_min_rad = -25.0 * M_PI / 180.0;
  double tilt_max_rad = 25.0 * M_PI / 180.0;
  double max_pan_speed_rad_s = 300.0 * M_PI / 180.0;
  double max_tilt_speed_rad_s = 125.0 * M_PI / 180.0;

  /// Nearest count to `rad`, clamped to [min, max]; returned in radians.
  [[nodiscard]] double quantize(double rad, double min_rad, double max_rad) const noexcept {
    const double c = std::round(std::clamp(rad, min_rad, max_rad) / step_rad);
    return std::clamp(c * step_rad, min_rad, max_rad);
  }
  [[nodiscard]] double quantize_pan(double rad) const noexcept {
    return quantize(rad, pan_min_rad, pan_max_rad);
  }
  [[nodiscard]] double quantize_tilt(double rad) const noexcept {
    return quantize(rad, tilt_min_rad, tilt_max_rad);
  }
};

/// Camera on a pan/tilt head. Frames: the head frame H is the base frame (REP-103: x forward, y
/// left, z up) rotated by R_z(pan) * R_y(tilt) about the axes' intersection `p_base_axes`; positive
/// pan turns left, positive tilt looks down. The optical centre sits at `p_head_optical` in H (the
/// pan-axis offset); the optical frame has z along H's x, x along -y (image right), y along -z
/// (image down).
struct PtuCameraModel {
  int width = 640;
  int height = 480;
  double fx = 700.0;
  double fy = 700.0;
  double cx = 331.0;  ///< off-centre principal point
  double cy = 232.0;
  double k1 = -0.3;  ///< radial distortion: x_d = x (1 + k1 r^2 + k2 r^4)
  double k2 = 0.0;
  Eigen::Vector3d p_base_axes = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_head_optical = Eigen::Vector3d(0.02, 0.0, 0.015);
  /// Mounting roll of the sensor about the optical axis (rad; positive: the sensor's x axis turned
  /// towards image-down, i.e. clockwise as seen from behind the camera, so the image content turns
  /// counter-clockwise): no camera sits exactly level on its head, and a level one would see
  /// vertical edges exactly along pixel columns, freezing their quantisation into every centroid.
  double roll_rad = 0.0;

  /// Undistorted normalised image coordinates (x right, y down) in the head frame's terms, from the
  /// sensor's (undoes roll_rad).
  [[nodiscard]] Eigen::Vector2d sensor_to_head(double x, double y) const {
    const double c = std::cos(roll_rad), s = std::sin(roll_rad);
    return {c * x - s * y, s * x + c * y};
  }
  /// Unit ray in the head frame through undistorted normalised sensor coordinates (x, y).
  [[nodiscard]] Eigen::Vector3d head_ray(double x, double y) const {
    const Eigen::Vector2d h = sensor_to_head(x, y);
    return Eigen::Vector3d(1.0, -h.x(), -h.y()).normalized();
  }

  [[nodiscard]] static Eigen::Matrix3d R_base_head(double pan_rad, double tilt_rad) {
    return (Eigen::AngleAxisd(pan_rad, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitY()))
        .toRotationMatrix();
  }

  /// Pixel of a point given in the base frame, or nullopt when it is behind the camera or beyond
  /// the distortion model's fold (where the model stops being one-to-one). The pixel may lie
  /// outside the image.
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_base,
                                                       double pan_rad, double tilt_rad) const {
    const Eigen::Matrix3d R = R_base_head(pan_rad, tilt_rad);
    const Eigen::Vector3d p_head = R.transpose() * (p_base - p_base_axes) - p_head_optical;
    const double z = p_head.x();
    if (z <= 1e-6) return std::nullopt;
    const double xh = -p_head.y() / z;
    const double yh = -p_head.z() / z;
    const double c = std::cos(roll_rad), sn = std::sin(roll_rad);
    const double x = c * xh + sn * yh;  // inverse of sensor_to_head
    const double y = -sn * xh + c * yh;
    const double r2 = x * x + y * y;
    // d(r (1 + k1 r^2 + k2 r^4))/dr > 0 keeps the mapping monotonic.
    if (1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2 <= 0.05) return std::nullopt;
    const double s = 1.0 + k1 * r2 + k2 * r2 * r2;
    return Eigen::Vector2d(fx * x * s + cx, fy * y * s + cy);
  }

  /// Point in the base frame at `range_m` along the ray of pixel (u, v) for the given head angles
  /// (undistorts by fixed-point iteration). Used to place targets at a chosen pixel.
  [[nodiscard]] Eigen::Vector3d unproject(double u, double v, double range_m, double pan_rad,
                                          double tilt_rad) const {
    const double xd = (u - cx) / fx;
    const double yd = (v - cy) / fy;
    double x = xd;
    double y = yd;
    for (int i = 0; i < 100; ++i) {
      const double r2 = x * x + y * y;
      const double s = 1.0 + k1 * r2 + k2 * r2 * r2;
      x = xd / s;
      y = yd / s;
    }
    const Eigen::Vector3d dir_head = head_ray(x, y);
    return p_base_axes + R_base_head(pan_rad, tilt_rad) * (p_head_optical + range_m * dir_head);
  }

  /// Head angles that put `p_base` at pixel (u, v) (Newton with a numeric Jacobian from `guess`).
  /// nullopt when it does not converge to 1e-9 px.
  [[nodiscard]] std::optional<Eigen::Vector2d> angles_for_pixel(const Eigen::Vector3d& p_base,
                                                                double u, double v,
                                                                Eigen::Vector2d guess) const {
    Eigen::Vector2d a = guess;
    for (int it = 0; it < 50; ++it) {
      const auto p = project(p_base, a.x(), a.y());
      if (!p) return std::nullopt;
      const Eigen::Vector2d r = *p - Eigen::Vector2d(u, v);
      if (r.norm() < 1e-9) return a;
      Eigen::Matrix2d J;
      const double h = 1e-7;
      for (int k = 0; k < 2; ++k) {
        Eigen::Vector2d b = a;
        b[k] += h;
        const auto q = project(p_base, b.x(), b.y());
        if (!q) return std::nullopt;
        J.col(k) = (*q - *p) / h;
      }
      a -= J.fullPivLu().solve(r);
    }
    return std::nullopt;
  }

  /// Image centre in the library's convention ((W - 1) / 2, (H - 1) / 2).
  [[nodiscard]] Eigen::Vector2d image_centre() const {
    return {(width - 1) * 0.5, (height - 1) * 0.5};
  }
};

}  // namespace pfollow::sim
