/// @file
/// The rig file of a real robot (cv::FileStorage YAML; examples/config/rig.yaml): where the RGB-D
/// sensor sits on the base and which devices the binary opens. Every field is required; an error
/// names the file and the field.
///
///   sensor:
///     device: "freenect:0"      # freenect[:N] (libfreenect device N)
///     mount_height_m: 1.20      # optical centre above the floor
///     pitch_deg: 0.0            # positive looks down (the repository's tilt convention)
///     x_m: 0.10                 # sensor to base offset, base frame (REP-103: x forward, y left)
///     y_m: 0.0
///     tilt_motor_deg: "none"    # a number commands the Kinect's tilt motor at start; none leaves
///     it
///   base:
///     device: "/dev/ttyACM0"    # the H<pos># steering base (examples/drivers/steering_base.hpp)
///     baud: 9600
///     track_width_m: 0.40
///     watchdog_ms: 500          # the base firmware's command watchdog
///
/// Degrees in the file (a person writes it), radians in Rig.
#pragma once

#include <cmath>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace pfollow::examples {

/// A robot's rig (see the file comment). Angles in radians.
struct Rig {
  std::string file;
  std::string sensor_device;
  double mount_height_m = 0;
  double pitch_rad = 0;
  double sensor_x_m = 0, sensor_y_m = 0;
  double tilt_motor_rad = std::nan("");  ///< NaN: leave the motor alone
  std::string base_device;
  int base_baud = 9600;
  double track_width_m = 0;
  int watchdog_ms = 0;
};

/// Reads and checks a rig file; nullopt with `error` ("rig file F: field: why") on failure.
[[nodiscard]] inline std::optional<Rig> load_rig(const std::string& path, std::string& error) {
  Rig rig;
  rig.file = path;
  const std::string where = "rig file " + path + ": ";
  try {
    cv::FileStorage fs;
    if (!fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML) || !fs.isOpened()) {
      error = where + "cannot open (see examples/config/rig.yaml)";
      return std::nullopt;
    }
    bool ok = true;
    const auto node = [&](const char* section, const char* key) -> cv::FileNode {
      if (!ok) return {};
      const cv::FileNode s = fs[section];
      const cv::FileNode n = s.isMap() ? s[key] : cv::FileNode();
      if (n.empty() || n.isNone()) {
        error = where + "missing field " + section + "." + key;
        ok = false;
      }
      return n;
    };
    const auto number = [&](const char* section, const char* key, double lo, double hi,
                            const char* unit) {
      const cv::FileNode n = node(section, key);
      if (!ok) return 0.0;
      const double x = n.isReal() || n.isInt() ? static_cast<double>(n) : std::nan("");
      if (!(x >= lo && x <= hi)) {
        error = where + section + "." + key + " must be a number in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "] " + unit;
        ok = false;
      }
      return x;
    };
    const auto text = [&](const char* section, const char* key) {
      const cv::FileNode n = node(section, key);
      if (!ok) return std::string();
      const std::string s = n.isString() ? static_cast<std::string>(n) : std::string();
      if (s.empty()) {
        error = where + section + "." + key + " must be a non-empty string";
        ok = false;
      }
      return s;
    };
    constexpr double kDeg = M_PI / 180.0;
    rig.sensor_device = text("sensor", "device");
    rig.mount_height_m = number("sensor", "mount_height_m", 0.05, 3.0, "m");
    rig.pitch_rad = number("sensor", "pitch_deg", -90, 90, "deg") * kDeg;
    rig.sensor_x_m = number("sensor", "x_m", -2, 2, "m");
    rig.sensor_y_m = number("sensor", "y_m", -2, 2, "m");
    if (ok) {
      const cv::FileNode t = node("sensor", "tilt_motor_deg");
      if (ok && t.isString() && static_cast<std::string>(t) == "none") {
        rig.tilt_motor_rad = std::nan("");
      } else if (ok) {
        rig.tilt_motor_rad = number("sensor", "tilt_motor_deg", -27, 27, "deg (or none)") * kDeg;
      }
    }
    rig.base_device = text("base", "device");
    rig.base_baud = static_cast<int>(number("base", "baud", 1200, 115200, "baud"));
    rig.track_width_m = number("base", "track_width_m", 0.05, 5, "m");
    rig.watchdog_ms = static_cast<int>(number("base", "watchdog_ms", 20, 60000, "ms"));
    if (!ok) return std::nullopt;
  } catch (const cv::Exception& e) {
    error = where + "not a YAML rig file: " + e.what();
    return std::nullopt;
  }
  return rig;
}

}  // namespace pfollow::examples
