// Test fixture: paints persons into a colour image and a packed Kinect v1 depth image (a pinhole
// sensor at height sensor_height_m looking level) and builds their skeletons, joints placed by
// body proportions. Core only (pfollow::pfollow).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "pfollow/depth_frame.hpp"
#include "pfollow/skeleton.hpp"
#include "support/paint.hpp"

namespace pfollow::test {

struct PaintedPerson {
  double lateral_m = 0;  ///< to the sensor's right (+) of its axis
  double depth_m = 2.5;  ///< along the axis
  double height_m = 1.75;
  std::array<std::uint8_t, 3> shirt{200, 40, 40}, trousers{40, 40, 160};
  int player = 1;  ///< 1..6
  std::uint64_t id = 1;
};

class RgbdScene {
 public:
  RgbdScene(int w, int h, double fov_rad, double sensor_height_m = 1.0, double wall_m = 3.9)
      : w_(w),
        h_(h),
        f_((w / 2.0) / std::tan(fov_rad / 2)),
        cam_h_(sensor_height_m),
        wall_mm_(static_cast<int>(std::lround(wall_m * 1000))),
        colour_(w, h, {150, 150, 140}),
        depth_(static_cast<std::size_t>(w) * static_cast<std::size_t>(h),
               pack_kinect_depth(wall_mm_, 0)) {}

  [[nodiscard]] double focal_px() const { return f_; }
  [[nodiscard]] double cu() const { return (w_ - 1) / 2.0; }
  /// Image column and row of a point (lateral X right, height Y above the floor, depth Z).
  [[nodiscard]] double u_of(double x, double z) const { return cu() + x * f_ / z; }
  [[nodiscard]] double v_of(double y, double z) const {
    return (h_ - 1) / 2.0 - (y - cam_h_) * f_ / z;
  }
  /// The silhouette rectangle of a person in pixels (columns [x0, x1), rows [y0, y1)).
  [[nodiscard]] Rect silhouette(const PaintedPerson& p) const {
    const double s = p.height_m / 1.75;
    const int x0 = static_cast<int>(std::lround(u_of(p.lateral_m - 0.25 * s, p.depth_m)));
    const int x1 = static_cast<int>(std::lround(u_of(p.lateral_m + 0.25 * s, p.depth_m)));
    const int y0 = static_cast<int>(std::lround(v_of(p.height_m, p.depth_m)));
    const int y1 = static_cast<int>(std::lround(v_of(0.0, p.depth_m)));
    return clip(Rect{x0, y0, x1 - x0, y1 - y0}, w_, h_);
  }

  /// Paints `p` over what is there (paint far persons first) and returns its skeleton.
  Skeletond add(const PaintedPerson& p) {
    const double s = p.height_m / 1.75, z = p.depth_m;
    const Rect sil = silhouette(p);
    const auto row = [&](double y) { return static_cast<int>(std::lround(v_of(y * s, z))); };
    const auto col = [&](double x) {
      return static_cast<int>(std::lround(u_of(p.lateral_m + x * s, z)));
    };
    colour_.fill(sil, {210, 170, 140});  // skin / hair
    colour_.fill({col(-0.25), row(1.47), col(0.25) - col(-0.25), row(0.93) - row(1.47)}, p.shirt);
    colour_.fill({col(-0.18), row(0.93), col(0.18) - col(-0.18), sil.bottom() - row(0.93)},
                 p.trousers);
    const std::uint16_t d = pack_kinect_depth(static_cast<int>(std::lround(z * 1000)), p.player);
    for (int v = sil.y; v < sil.bottom(); ++v)
      for (int u = sil.x; u < sil.right(); ++u)
        depth_[static_cast<std::size_t>(v) * static_cast<std::size_t>(w_) +
               static_cast<std::size_t>(u)] = d;
    Skeletond sk;
    sk.tracking_id = p.id;
    const auto put = [&](Joint j, double x, double y) {
      const double X = p.lateral_m + x * s, Y = y * s;
      // Kinect frame: x to the sensor's left (the image is not mirrored: u grows to the right).
      sk.set(j, {-X, Y - cam_h_, z}, {u_of(X, z), v_of(Y, z)}, TrackingState::Tracked);
    };
    put(Joint::HipCenter, 0, 0.95), put(Joint::Spine, 0, 1.15), put(Joint::ShoulderCenter, 0, 1.44);
    put(Joint::Head, 0, 1.62);
    for (double side : {-1.0, 1.0}) {
      const bool left = side > 0;  // facing the sensor: the person's left is on the image's right
      put(left ? Joint::ShoulderLeft : Joint::ShoulderRight, side * 0.19, 1.42);
      put(left ? Joint::ElbowLeft : Joint::ElbowRight, side * 0.22, 1.13);
      put(left ? Joint::WristLeft : Joint::WristRight, side * 0.23, 0.88);
      put(left ? Joint::HandLeft : Joint::HandRight, side * 0.23, 0.80);
      put(left ? Joint::HipLeft : Joint::HipRight, side * 0.10, 0.92);
      put(left ? Joint::KneeLeft : Joint::KneeRight, side * 0.10, 0.50);
      put(left ? Joint::AnkleLeft : Joint::AnkleRight, side * 0.10, 0.08);
      put(left ? Joint::FootLeft : Joint::FootRight, side * 0.10, 0.03);
    }
    return sk;
  }

  [[nodiscard]] ImageView colour() const { return colour_.view(); }
  [[nodiscard]] DepthView depth() const {
    return DepthView{depth_.data(), w_, h_, static_cast<std::ptrdiff_t>(w_) * 2};
  }

 private:
  int w_, h_;
  double f_, cam_h_;
  int wall_mm_;
  Canvas colour_;
  std::vector<std::uint16_t> depth_;
};

}  // namespace pfollow::test
