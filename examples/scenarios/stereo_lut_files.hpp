/// @file
/// The stereo rig's LUT files (lut_left.yaml, lut_right.yaml in one folder), loaded with the checks
/// a swapped or foreign file fails: the camera name stored in the file and the image size.
#pragma once

#include <array>
#include <cstdio>
#include <optional>
#include <string>

#include "pfollow/opencv/ptu_lut_io.hpp"
#include "scenarios/stereo_scenarios.hpp"

namespace pfollow::examples {

inline const char* const kStereoLutFile[2] = {"lut_left.yaml", "lut_right.yaml"};

/// Loads both LUT files of `dir`, checking that each is the named camera's and fits its image;
/// prints the reason (prefixed by `program`) and returns nullopt otherwise.
inline std::optional<StereoLuts> load_stereo_luts(const std::string& dir, const char* program) {
  std::array<std::optional<pfollow::PtuLutd>, 2> lut;
  const sim::StereoRigSpec rig;
  const auto specs = sim::stereo_camera_specs(rig);
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string path = dir + "/" + kStereoLutFile[i];
    const char* side = i == 0 ? "left" : "right";
    auto f = pfollow::opencv::load_lut_yaml<double>(path);
    if (!f.ok()) {
      std::fprintf(stderr,
                   "%s: cannot load the %s camera's LUT: %s: %s (run '%s calibrate --out %s' "
                   "first)\n",
                   program, side, pfollow::opencv::to_string(f.status), f.message.c_str(), program,
                   dir.c_str());
      return std::nullopt;
    }
    const std::string& expected = specs[i].name;
    if (!f.camera_name.empty() && f.camera_name != expected) {
      std::fprintf(stderr, "%s: %s: the LUT of '%s', not of the %s (files swapped?)\n", program,
                   path.c_str(), f.camera_name.c_str(), expected.c_str());
      return std::nullopt;
    }
    const int w = specs[i].model.width, h = specs[i].model.height;
    if (f.lut->grid().image_width != w || f.lut->grid().image_height != h) {
      std::fprintf(stderr, "%s: %s: LUT is for %dx%d images, the camera gives %dx%d\n", program,
                   path.c_str(), f.lut->grid().image_width, f.lut->grid().image_height, w, h);
      return std::nullopt;
    }
    lut[i] = *f.lut;
  }
  return StereoLuts(*lut[0], *lut[1]);
}

}  // namespace pfollow::examples
