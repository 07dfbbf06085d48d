/// @file
/// DrivenPtuCamera: a simulated camera whose head is a real pan/tilt unit (hardware in the loop).
/// Each frame is rendered by a SimPtuCamera with the head where the unit reports it: the follower
/// commands and reads the real unit (a ViscaPtu on a serial line or UDP), the simulator supplies
/// only the images. Each frame's image and its read-back are one reading: the follower reads the
/// unit through head(), whose position() right after a grab is the reading the frame was rendered
/// at (an exposure at the instant of the read-back; two reads would pair an image with a later
/// pose). The unit's failures are the unit's: a frame is still rendered at the last pose the unit
/// reported, and head() reports the failure under the unit's name (a camera's video does not stop
/// when its pan/tilt cable is pulled).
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
  /// The unit as the follower drives it: moves, limits and is_moving() are the unit's; position()
  /// after a grab is that frame's reading (once), otherwise a fresh read of the unit.
  [[nodiscard]] drivers::PanTiltUnit& head() noexcept { return head_; }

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
    frame_read_ = ptu_.position(p);
    if (frame_read_ == drivers::DeviceStatus::Ok && !p.finite())
      frame_read_ = drivers::DeviceStatus::BadReply;
    if (frame_read_ == drivers::DeviceStatus::Ok) {
      pose_ = p;
      ++reads_ok_;
    }
    have_frame_read_ = true;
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
  class Head final : public drivers::PanTiltUnit {
   public:
    explicit Head(DrivenPtuCamera& c) : c_(c) {}
    [[nodiscard]] std::string name() const override { return c_.ptu_.name(); }
    [[nodiscard]] std::string last_error() const override { return c_.ptu_.last_error(); }
    [[nodiscard]] drivers::PanTiltLimits limits() const override { return c_.ptu_.limits(); }
    [[nodiscard]] drivers::DeviceStatus move_absolute(const PanTiltd& t, double f) override {
      return c_.ptu_.move_absolute(t, f);
    }
    [[nodiscard]] drivers::DeviceStatus move_relative(const PanTiltd& d, double f) override {
      return c_.ptu_.move_relative(d, f);
    }
    [[nodiscard]] drivers::DeviceStatus position(PanTiltd& out) override {
      if (!c_.have_frame_read_) return c_.ptu_.position(out);
      c_.have_frame_read_ = false;
      if (c_.frame_read_ == drivers::DeviceStatus::Ok) out = c_.pose_;
      return c_.frame_read_;
    }
    [[nodiscard]] drivers::DeviceStatus is_moving(bool& out) override {
      return c_.ptu_.is_moving(out);
    }

   private:
    DrivenPtuCamera& c_;
  };

  SimPtuCamera& renderer_;
  drivers::PanTiltUnit& ptu_;
  PanTiltd pose_{};
  Head head_{*this};
  drivers::DeviceStatus frame_read_ = drivers::DeviceStatus::Ok;
  bool have_frame_read_ = false;
  long reads_ok_ = 0, paced_ = 0;
  std::chrono::steady_clock::time_point last_frame_{};
};

}  // namespace pfollow::sim
