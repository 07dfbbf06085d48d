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
/// `expect`: each camera's name and image size (default: the simulated cameras').
inline std::optional<StereoLuts> load_stereo_luts(
    const std::string& dir, const char* program,
    std::optional<std::array<opencv::LutExpectation, 2>> expect_all = std::nullopt) {
  std::array<std::optional<pfollow::PtuLutd>, 2> lut;
  const sim::StereoRigSpec rig;
  const auto specs = sim::stereo_camera_specs(rig);
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string path = dir + "/" + kStereoLutFile[i];
    const opencv::LutExpectation expect =
        expect_all
            ? (*expect_all)[i]
            : opencv::LutExpectation{specs[i].name, specs[i].model.width, specs[i].model.height};
    auto f = opencv::load_lut_yaml<double>(path, expect);
    if (!f.ok()) {
      const bool absent = f.status == opencv::LutFileStatus::CannotOpen;
      const std::string hint =
          absent ? " (run '" + std::string(program) + " calibrate --out " + dir + "' first)" : "";
      std::fprintf(stderr, "%s: cannot load the %s's LUT: %s: %s%s\n", program,
                   expect.camera_name.c_str(), opencv::to_string(f.status), f.message.c_str(),
                   hint.c_str());
      return std::nullopt;
    }
    lut[i] = *f.lut;
  }
  return StereoLuts(*lut[0], *lut[1]);
}

}  // namespace pfollow::examples
