// Test fixture: a linear pan/tilt LUT, delta pan = -k (u - cu), delta tilt = k (v - cv), so that
// from a level pose the bearing of pixel u is pan - k (u - cu) (PtuLut::centring_move is exact for
// tilt 0). Core only (pfollow::pfollow).
#pragma once

#include <stdexcept>
#include <utility>

#include "pfollow/ptu_lut.hpp"

namespace pfollow::test {

inline PtuLutd linear_lut(int width_px, int height_px, double rad_per_px, int step_px = 10,
                          PanTiltd reference = {}) {
  PtuLutData<double> d;
  d.grid = LutGrid{width_px, height_px, step_px};
  const auto n = static_cast<std::size_t>(d.grid.node_count());
  d.delta_pan_rad.resize(n);
  d.delta_tilt_rad.resize(n);
  d.measured.assign(n, 1);
  d.reference = reference;
  for (int j = 0; j < d.grid.nodes_v(); ++j)
    for (int i = 0; i < d.grid.nodes_u(); ++i) {
      const auto k = static_cast<std::size_t>(d.grid.index(i, j));
      d.delta_pan_rad[k] = -rad_per_px * (d.grid.node_u(i) - d.grid.centre_u());
      d.delta_tilt_rad[k] = rad_per_px * (d.grid.node_v(j) - d.grid.centre_v());
    }
  auto lut = PtuLutd::create(std::move(d));
  if (!lut) throw std::logic_error("linear_lut: invalid LUT");
  return *lut;
}

}  // namespace pfollow::test
