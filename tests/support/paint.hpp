// Test fixture: an owned interleaved 8-bit image to paint rectangles on, and its views. Core only.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "pfollow/image_view.hpp"

namespace pfollow::test {

struct Canvas {
  int width = 0, height = 0;
  PixelFormat format = PixelFormat::Rgb8;
  std::vector<std::uint8_t> pixels;

  Canvas(int w, int h, std::array<std::uint8_t, 3> rgb, PixelFormat f = PixelFormat::Rgb8)
      : width(w),
        height(h),
        format(f),
        pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3) {
    fill({0, 0, w, h}, rgb);
  }
  /// Paints r (clipped) in the colour rgb.
  void fill(const Rect& r, std::array<std::uint8_t, 3> rgb) {
    const Rect c = clip(r, width, height);
    const ChannelOffsets o = channel_offsets(format);
    for (int v = c.y; v < c.bottom(); ++v)
      for (int u = c.x; u < c.right(); ++u) {
        std::uint8_t* p = &pixels[(static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
                                   static_cast<std::size_t>(u)) *
                                  3];
        p[o.r] = rgb[0], p[o.g] = rgb[1], p[o.b] = rgb[2];
      }
  }
  [[nodiscard]] ImageView view() const {
    return ImageView::packed(pixels.data(), width, height, format);
  }
};

}  // namespace pfollow::test
