// pfollow::FollowController with pfollow::WheelSpeedLoop on the simulated robot (examples/sim/: the
// differential drive with first-order motors, delay and encoder noise): a sensor with a 57 deg
// field of view sees the person only inside it. The person steps out of view to the left: the
// Search policy turns the robot towards that side and finds them again; Stop does not. A person who
// is gone for good is searched for search_max_s, then the robot stops. The watchdog stops the
// moving robot.
#include <catch2/catch.hpp>

#include <cmath>
#include <optional>

#include "pfollow/diff_drive.hpp"
#include "pfollow/follow_controller.hpp"
#include "pfollow/wheel_speed_loop.hpp"
#include "sim/sim_base.hpp"
#include "sim/world.hpp"

namespace {

namespace sim = pfollow::sim;
using pfollow::FollowState;

constexpr double kPi = 3.14159265358979323846;
constexpr double kHalfFovRad = 28.5 * kPi / 180;
constexpr double kFrameS = 1.0 / 30, kWheelS = 1.0 / 180;

struct Run {
  bool searched = false, found_after_search = false;
  double final_bearing_rad = NAN, final_distance_m = NAN;
  double final_wheel_mps = NAN;  // mean |measured wheel speed| over the last second
  double yaw_change_rad = 0;     // unwrapped, over the whole run
  double search_turn_rad = 0;    // unwrapped, while Searching or after it
  FollowState final_state = FollowState::Idle;
};

/// The person's path; `policy`; `seconds` of the loop at 30 Hz, the wheel loop at 180 Hz.
Run run(const std::vector<sim::Waypoint>& path, pfollow::LostTargetPolicy policy, double seconds,
        std::uint64_t seed) {
  sim::WorldSpec spec;
  sim::PersonSpec person;
  person.name = "target";
  person.path = path;
  spec.persons.push_back(person);
  spec.light_flicker = 0;
  sim::SimWorld world(spec, seed);
  sim::SimRobotBase base(world);
  pfollow::FollowControllerConfigd cfg;
  cfg.lost_policy = policy;
  cfg.search_turn_rad_s = 0.6;
  cfg.search_max_s = 6.0;
  auto ctl = pfollow::FollowControllerd::create(cfg);
  auto wheels = pfollow::WheelSpeedLoopd::create({});
  REQUIRE(ctl);
  REQUIRE(wheels);
  const pfollow::DiffDriveConfigd drive{base.track_width_m(), 1.2};
  Run out;
  double yaw_prev = world.robot_pose().yaw_rad;
  double wheel_sum = 0;
  int wheel_n = 0;
  for (int k = 0; k * kFrameS < seconds; ++k) {
    const double t = world.now_s();
    const sim::PersonState p = world.person(0);
    const Eigen::Vector3d b = world.robot_pose().to_base({p.x_m, p.y_m, 0.0});
    const double bearing = std::atan2(b.y(), b.x()), distance = std::hypot(b.x(), b.y());
    std::optional<pfollow::FollowTargetd> obs;
    if (p.present && std::abs(bearing) < kHalfFovRad && distance > 0.5 && distance < 4.5)
      obs = pfollow::FollowTargetd{distance, bearing, t};
    const auto cmd = ctl->update(t, obs);
    if (cmd.state == FollowState::Searching) out.searched = true;
    if (out.searched && cmd.state == FollowState::Following) out.found_after_search = true;
    out.final_state = cmd.state;
    out.final_bearing_rad = bearing, out.final_distance_m = distance;
    const pfollow::WheelPaird set = pfollow::wheel_setpoints(drive, cmd.v_mps, cmd.omega_rad_s);
    for (int j = 0; j < 6; ++j) {
      pfollow::drivers::WheelSpeeds ws;
      REQUIRE(base.wheel_speeds(ws) == pfollow::drivers::DeviceStatus::Ok);
      const auto duty = wheels->update(set, {ws.left_mps, ws.right_mps}, kWheelS);
      REQUIRE(base.drive_duty(duty.left, duty.right) == pfollow::drivers::DeviceStatus::Ok);
      world.sleep_until(t + (j + 1) * kWheelS);
      if ((k + 1) * kFrameS > seconds - 1.0)
        wheel_sum += std::abs(ws.left_mps) + std::abs(ws.right_mps), wheel_n += 2;
    }
    const double yaw = world.robot_pose().yaw_rad;
    const double turn = std::remainder(yaw - yaw_prev, 2 * kPi);
    yaw_prev = yaw;
    out.yaw_change_rad += turn;
    if (out.searched && !out.found_after_search) out.search_turn_rad += turn;
  }
  out.final_wheel_mps = wheel_sum / wheel_n;
  return out;
}

// The person stands 2 m ahead, then dashes to the robot's left side within 0.3 s (out of the view,
// beyond where the turn the robot still makes could bring them back) and stays there.
const std::vector<sim::Waypoint> kSideStep{
    {0, 2.0, 0}, {3.0, 2.0, 0}, {3.3, 0.6, 1.45}, {60, 0.6, 1.45}};

}  // namespace

TEST_CASE(
    "follow controller on the simulated robot: Search finds a person who left the view to "
    "the left, Stop does not",
    "[follow_controller][sim]") {
  const Run search = run(kSideStep, pfollow::LostTargetPolicy::Search, 16.0, 3);
  INFO("search: final bearing " << search.final_bearing_rad << " rad, distance "
                                << search.final_distance_m << " m, yaw change "
                                << search.yaw_change_rad << " rad");
  CHECK(search.searched);
  CHECK(search.found_after_search);
  CHECK(search.final_state == FollowState::Following);
  CHECK(std::abs(search.final_bearing_rad) < 0.1);
  CHECK(search.final_distance_m == Approx(1.5).margin(0.15));
  CHECK(search.yaw_change_rad > 0.5);  // it turned left

  const Run stop = run(kSideStep, pfollow::LostTargetPolicy::Stop, 16.0, 3);
  INFO("stop: final bearing " << stop.final_bearing_rad);
  CHECK_FALSE(stop.searched);
  CHECK(stop.final_state == FollowState::Stopping);
  CHECK(std::abs(stop.final_bearing_rad) > kHalfFovRad);  // still out of view
  CHECK(stop.final_wheel_mps < 0.02);                     // standing
}

TEST_CASE(
    "follow controller on the simulated robot: a person gone for good is searched for a "
    "bounded time, then the robot stops",
    "[follow_controller][sim]") {
  // The person walks to the robot's right; the path ends at 4 s: they vanish.
  const Run r = run({{0, 2.0, 0.0}, {4.0, 2.0, -1.0}}, pfollow::LostTargetPolicy::Search, 14.0, 5);
  INFO("search turn " << r.search_turn_rad << " rad, final wheels " << r.final_wheel_mps << " m/s");
  CHECK(r.searched);
  CHECK_FALSE(r.found_after_search);
  CHECK(r.final_state == FollowState::Stopping);
  CHECK(r.search_turn_rad < -2.0);  // turned right, where the person was going
  // Bounded by rate x time, plus the motors coasting down (time constant 0.25 s: 0.15 rad).
  CHECK(std::abs(r.search_turn_rad) <= 0.6 * 6.0 + 0.3);
  CHECK(r.final_wheel_mps < 0.02);
}
