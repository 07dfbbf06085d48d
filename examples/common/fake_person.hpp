/// @file
/// A stand-in RGB-D sensor for examples/minimal_follower.cpp: one person 2.5 m ahead (red shirt,
/// blue trousers) drifting to the left, in a 160 x 120 RGB image, a packed Kinect v1 depth image
/// (player 1) and the 20 joints in the Kinect frame (metres; x to the sensor's left) and in the
/// image (px, not mirrored).
#pragma once

#include <cstdint>
#include <vector>

#include "pfollow/depth_frame.hpp"

namespace pfollow::examples {

inline void fake_person_frame(double t_s, int w, int h, std::vector<std::uint8_t>& rgb,
                              std::vector<std::uint16_t>& depth, float xyz[20][3],
                              float uv[20][2]) {
  const float hy[20] = {.95f, 1.15f, 1.44f, 1.62f, 1.42f, 1.13f, .88f, .8f, 1.42f, 1.13f,
                        .88f, .8f,   .92f,  .5f,   .08f,  .03f,  .92f, .5f, .08f,  .03f};
  const float hx[20] = {0,     0,     0,   0,   .19f, .22f, .23f, .23f, -.19f, -.22f,
                        -.23f, -.23f, .1f, .1f, .1f,  .1f,  -.1f, -.1f, -.1f,  -.1f};
  const double f_px = (w / 2.0) / 0.56003, cu = (w - 1) / 2.0, cv = (h - 1) / 2.0;  // 58.5 deg
  const double z = 2.5, sensor_height = 1.0, lateral = -0.3 - 0.05 * t_s;
  rgb.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3, 140);
  depth.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h),
               pack_kinect_depth(3900, 0));
  for (int j = 0; j < 20; ++j) {
    const double x = lateral + hx[j], y = hy[j] - sensor_height;
    xyz[j][0] = static_cast<float>(-x), xyz[j][1] = static_cast<float>(y),
    xyz[j][2] = static_cast<float>(z);
    uv[j][0] = static_cast<float>(cu + x * f_px / z),
    uv[j][1] = static_cast<float>(cv - y * f_px / z);
  }
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double x = (u - cu) * z / f_px - lateral, y = sensor_height - (v - cv) * z / f_px;
      if (x < -0.25 || x > 0.25 || y < 0 || y > 1.75) continue;
      const auto k =
          static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      const bool shirt = y > 0.93 && y < 1.47, trousers = y <= 0.93;
      rgb[3 * k] = shirt ? 200 : 40, rgb[3 * k + 1] = 40, rgb[3 * k + 2] = trousers ? 160 : 40;
      depth[k] = pack_kinect_depth(static_cast<int>(z * 1000), 1);
    }
}

}  // namespace pfollow::examples
