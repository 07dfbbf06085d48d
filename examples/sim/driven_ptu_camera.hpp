/// @file
/// DrivenPtuCamera: a simulated camera whose head is a real pan/tilt unit (hardware in the loop).
/// Each frame is rendered by a SimPtuCamera with the head where the unit reports it: the follower
/// commands and reads the real unit (a ViscaPtu on a serial line or UDP), the simulator supplies
/// only the images. The unit's failures are the unit's: a frame is still rendered at the last pose
/// the unit reported, and the follower's own read of the unit reports the failure by the unit's
/// name (a camera's video does not stop when its pan/tilt cable is pulled).
///
/// Time: the unit moves on real time, the simulation on its own Clock. While the unit reports a
/// move in progress, frames are at least the camera's frame period apart in real time (a 30 fps
/// camera watching a head at 300 deg/s); while it is still, nothing real changes and the simulation
/// runs ahead of real time (so a test is not paced by the standing parts).
#pragma once

#include <chrono>
#include <string>
#include <thread>

#include "drivers/interfaces.hpp"
#include "sim/sim_stereo.hpp"

namespace pfollow::sim {

class DrivenPtuCamera final : public drivers::FrameSource {
 public:
  /// Both must outlive this camera.
  DrivenPtuCamera(SimPtuCamera& renderer, drivers::PanTiltUnit& ptu)
      : renderer_(renderer), ptu_(ptu) {}

  [[nodiscard]] std::string name() const override { return renderer_.name(); }
  [[nodiscard]] std::string last_error() const override { return renderer_.last_error(); }
  [[nodiscard]] int width_px() const override { return renderer_.width_px(); }
  [[nodiscard]] int height_px() const override { return renderer_.height_px(); }

  /// Reads the unit's position, puts the simulated head there and renders the next frame.
  [[nodiscard]] drivers::DeviceStatus grab(drivers::ColourFrame& out) override {
    using Clock = std::chrono::steady_clock;
    bool moving = false;
    if (ptu_.is_moving(moving) == drivers::DeviceStatus::Ok && moving) {
      const auto due =
          last_frame_ + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(renderer_.spec().frame_period_s));
      std::this_thread::sleep_until(due);
      ++paced_;
    }
    last_frame_ = Clock::now();
    PanTiltd p;
    if (ptu_.position(p) == drivers::DeviceStatus::Ok && p.finite()) {
      pose_ = p;
      ++reads_ok_;
    }
    renderer_.teleport(pose_);
    return renderer_.grab(out);
  }

  /// The pose of the last frame (rad).
  [[nodiscard]] const PanTiltd& pose() const noexcept { return pose_; }
  /// Frames rendered at a pose freshly read from the unit.
  [[nodiscard]] long reads_ok() const noexcept { return reads_ok_; }
  /// Frames paced to real time (the unit moving).
  [[nodiscard]] long paced_frames() const noexcept { return paced_; }

 private:
  SimPtuCamera& renderer_;
  drivers::PanTiltUnit& ptu_;
  PanTiltd pose_{};
  long reads_ok_ = 0, paced_ = 0;
  std::chrono::steady_clock::time_point last_frame_{};
};

}  // namespace pfollow::sim
