/// @file
/// [P2]'s loop on drivers: per RGB-D frame pfollow::RgbdFollower (segmentation, clothing,
/// identity, steering, H<pos>#, wheel set points), between frames pfollow::WheelSpeedLoop on the
/// measured wheel speeds. Works on any drivers::RgbdSource / RobotBase / Clock (simulator,
/// recording, real). Only the binding lives here: every decision is the library's.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <string>

#include "common/timing.hpp"
#include "drivers/interfaces.hpp"
#include "pfollow/depth_frame.hpp"
#include "pfollow/depth_people.hpp"
#include "pfollow/diff_drive.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "pfollow/rgbd_follower.hpp"
#include "pfollow/wheel_speed_loop.hpp"

namespace pfollow::examples {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The library's view of a driver frame (valid while `f` lives).
[[nodiscard]] inline RgbdFrameViewd frame_view(const drivers::RgbdFrame& f) {
  RgbdFrameViewd v;
  if (const auto c = opencv::to_view(f.bgr, PixelFormat::Bgr8)) v.colour = *c;
  if (f.depth_packed.type() == CV_16UC1 && !f.depth_packed.empty())
    v.depth_packed =
        DepthView{reinterpret_cast<const std::uint16_t*>(f.depth_packed.data), f.depth_packed.cols,
                  f.depth_packed.rows, static_cast<std::ptrdiff_t>(f.depth_packed.step)};
  v.skeletons = f.skeletons.data();
  v.skeleton_count = std::clamp(f.skeleton_count, 0, drivers::kMaxBodies);
  v.player_index = f.has_player_index ? f.player_index.data() : nullptr;
  v.stamp_s = f.stamp_s;
  return v;
}

/// Outcome of one RgbdSession::step().
enum class StepStatus : std::uint8_t {
  Ok,
  EndOfStream,
  SensorFailure,
  BaseFailure,
  RecorderFailure
};

struct StepResult {
  StepStatus status = StepStatus::Ok;
  drivers::DeviceStatus device = drivers::DeviceStatus::Ok;
  std::string message;  ///< which device, which call, why (non-Ok only)
  RgbdStepResultd report;
  WheelPaird setpoints{};
  drivers::WheelSpeeds wheels{};
  WheelDutyd duty{};
  double stamp_s = 0;
  double step_us = 0;      ///< wall time of the library's frame step (us)
  double step_cpu_us = 0;  ///< its thread CPU time (us)
};

/// One sensor frame, then the wheel loop every wheel_dt_s until the next frame time. Stops the base
/// on any failure.
class RgbdSession {
 public:
  RgbdSession(drivers::RgbdSource& source, drivers::RobotBase& base, drivers::Clock& clock,
              RgbdFollowerd& follower, WheelSpeedLoopd& wheels, double wheel_dt_s,
              double frame_period_s)
      : source_(source),
        base_(base),
        clock_(clock),
        follower_(follower),
        wheels_(wheels),
        wheel_dt_s_(wheel_dt_s),
        period_s_(frame_period_s) {}

  /// Frames are passed to `recorder(frame)` (returning false on a write failure) before processing.
  template <typename Recorder>
  [[nodiscard]] StepResult step(Recorder&& recorder) {
    StepResult out;
    const drivers::DeviceStatus gs = source_.grab(frame_);
    if (gs != drivers::DeviceStatus::Ok) {
      (void)base_.stop();
      out.device = gs;
      out.status = gs == drivers::DeviceStatus::EndOfStream ? StepStatus::EndOfStream
                                                            : StepStatus::SensorFailure;
      out.message = describe(source_, "grab", gs);
      return out;
    }
    out.stamp_s = frame_.stamp_s;
    if (!recorder(frame_)) {
      (void)base_.stop();
      out.status = StepStatus::RecorderFailure;
      return out;
    }
    const StepTimer timer;
    RgbdFrameViewd view = frame_view(frame_);
    if (people_ != nullptr) {  // people from the depth alone: their labels as the player index
      const DepthPeople& found = people_->update(view.depth_packed);
      view.depth_packed = people_->packed();
      view.skeleton_count = 0;
      view.player_index = nullptr;
      view.people = found.people.data();
      view.people_count = found.ok() ? found.count : 0;
    }
    out.report = follower_.update(view);
    out.step_us = timer.wall_us();
    out.step_cpu_us = timer.cpu_us();
    out.setpoints = out.report.wheel_setpoints;
    if (steering_) {  // a base with its own loop: one H<pos># per frame; the next grab paces
      const drivers::DeviceStatus bs = base_.send_steering(out.report.decision.command);
      if (bs != drivers::DeviceStatus::Ok) {
        (void)base_.stop();
        out.status = StepStatus::BaseFailure;
        out.device = bs;
        out.message = describe(base_, "send_steering", bs);
      }
      return out;
    }
    const double t_end = frame_.stamp_s + period_s_;
    for (double t = std::max(clock_.now_s(), frame_.stamp_s); t < t_end - 1e-9;) {
      drivers::DeviceStatus bs = base_.wheel_speeds(out.wheels);
      const char* call = "wheel_speeds";
      if (bs == drivers::DeviceStatus::Ok) {
        out.duty =
            wheels_.update(out.setpoints, {out.wheels.left_mps, out.wheels.right_mps}, wheel_dt_s_);
        bs = base_.drive_duty(out.duty.left, out.duty.right);
        call = "drive_duty";
      }
      if (bs != drivers::DeviceStatus::Ok) {
        (void)base_.stop();
        out.status = StepStatus::BaseFailure;
        out.device = bs;
        out.message = describe(base_, call, bs);
        return out;
      }
      t = std::min(t + wheel_dt_s_, t_end);
      clock_.sleep_until(t);
    }
    return out;
  }
  [[nodiscard]] StepResult step() {
    return step([](const drivers::RgbdFrame&) { return true; });
  }
  [[nodiscard]] const drivers::RgbdFrame& frame() const noexcept { return frame_; }
  /// Drive a base that runs its own wheel loop (drivers::SteeringBase): each frame sends the
  /// decision's H<pos># (send_steering) instead of running the wheel speed loop.
  void drive_by_steering_commands(bool on) noexcept { steering_ = on; }
  /// Candidates from the people of the depth image (`people`, its detector reading packed depth)
  /// instead of the driver's skeletons; null: skeletons.
  void use_depth_people(DepthPeopleTracker* people) noexcept { people_ = people; }
  [[nodiscard]] const DepthPeopleTracker* depth_people() const noexcept { return people_; }

 private:
  static std::string describe(const drivers::Device& d, const char* call, drivers::DeviceStatus s) {
    return d.name() + ": " + call + ": " + drivers::to_string(s) +
           (d.last_error().empty() ? "" : " (" + d.last_error() + ")");
  }
  drivers::RgbdSource& source_;
  drivers::RobotBase& base_;
  drivers::Clock& clock_;
  RgbdFollowerd& follower_;
  WheelSpeedLoopd& wheels_;
  double wheel_dt_s_;
  double period_s_;
  bool steering_ = false;
  drivers::RgbdFrame frame_;
  DepthPeopleTracker* people_ = nullptr;
};

}  // namespace pfollow::examples
