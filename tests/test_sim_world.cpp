// Tests for the simulated world: examples/sim/world.hpp (motors, kinematics, persons,
// scenes), body_pose.hpp (joints vs. pfollow::measure_body_lengths), scene_renderer.hpp (labels,
// depth, the base frame) and sim_base.hpp (drivers::RobotBase, failures), against closed forms.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "pfollow/body_model.hpp"
#include "pfollow/skeleton.hpp"
#include "sim/body_pose.hpp"
#include "sim/scene_renderer.hpp"
#include "sim/sim_base.hpp"
#include "sim/world.hpp"

using pfollow::Joint;
using pfollow::drivers::DeviceStatus;
using pfollow::sim::BodyDims;
using pfollow::sim::PersonSpec;
using pfollow::sim::Pose2;
using pfollow::sim::SimWorld;
using pfollow::sim::WorldSpec;

namespace {

constexpr double kPi = 3.14159265358979323846;

WorldSpec quiet_world() {
  WorldSpec w;
  w.robot.left.noise_mps = 0;
  w.robot.right.noise_mps = 0;
  return w;
}

// Closed form of a FOPDT step of size K u at t = 0: speed and distance travelled.
double step_speed(const pfollow::sim::MotorSpec& m, double u, double t) {
  if (t <= m.delay_s) return 0.0;
  return m.gain_mps_per_duty * u * (1.0 - std::exp(-(t - m.delay_s) / m.time_constant_s));
}
double step_distance(const pfollow::sim::MotorSpec& m, double u, double t) {
  if (t <= m.delay_s) return 0.0;
  const double s = t - m.delay_s;
  return m.gain_mps_per_duty * u *
         (s - m.time_constant_s * (1.0 - std::exp(-s / m.time_constant_s)));
}

pfollow::Skeletond skeleton_of(const pfollow::sim::JointPositions& j) {
  pfollow::Skeletond s;
  for (std::size_t i = 0; i < pfollow::kJointCount; ++i)
    s.set(static_cast<Joint>(i), j[i], Eigen::Vector2d::Zero(), pfollow::TrackingState::Tracked);
  return s;
}

// A pinhole camera (no distortion, no pan-axis offset) at height h on the base, looking along +x;
// 320 x 240 keeps the sanitizer build fast.
pfollow::sim::PtuCameraModel pinhole(double h) {
  pfollow::sim::PtuCameraModel c;
  c.width = 320;
  c.height = 240;
  c.k1 = 0;
  c.fx = c.fy = 262.5;
  c.cx = 159.5;
  c.cy = 119.5;
  c.p_base_axes = {0, 0, h};
  c.p_head_optical = Eigen::Vector3d::Zero();
  return c;
}

}  // namespace

TEST_CASE("motor step follows K (1 - exp(-(t - theta) / T)) within 1 %", "[sim][motor]") {
  WorldSpec spec = quiet_world();
  spec.robot.left = {1.2, 0.25, 0.04, 0.0};
  spec.robot.right = {0.9, 0.10, 0.015, 0.0};
  SimWorld w(spec, 7);
  const double ul = 0.5, ur = -0.8;
  w.set_motor_duty(ul, ur);
  double max_err = 0;
  for (int k = 1; k <= 300; ++k) {
    const double t = 0.005 * k;
    w.sleep_until(t);
    double l = 0, r = 0;
    w.wheel_speeds(l, r, false);
    const double el = step_speed(spec.robot.left, ul, t), er = step_speed(spec.robot.right, ur, t);
    INFO("t " << t << " left " << l << " vs " << el << ", right " << r << " vs " << er);
    // 1 % of the final value (the error is the round-off of the exact discretisation).
    CHECK(std::abs(l - el) <= 0.01 * 1.2 * ul);
    CHECK(std::abs(r - er) <= 0.01 * 0.9 * std::abs(ur));
    max_err = std::max(max_err, std::abs(l - el));
    if (t < 0.04 - 1e-9) CHECK(l == 0.0);  // dead time: nothing moves before theta
  }
  CHECK(max_err < 1e-9);  // the exact ZOH discretisation hits the closed form at the steps
  // Noise off: the measured speed is the true one.
  double ln = 0, rn = 0, lt = 0, rt = 0;
  w.wheel_speeds(ln, rn, true);
  w.wheel_speeds(lt, rt, false);
  CHECK(ln == lt);
  CHECK(rn == rt);
}

TEST_CASE("duties are clamped to max_duty; NaN gives zero", "[sim][motor]") {
  WorldSpec spec = quiet_world();
  spec.robot.max_duty = 0.6;
  SimWorld w(spec, 1);
  w.set_motor_duty(2.0, -5.0);
  CHECK(w.motor_duty_left() == 0.6);
  CHECK(w.motor_duty_right() == -0.6);
  w.set_motor_duty(std::nan(""), 0.1);
  CHECK(w.motor_duty_left() == 0.0);
  CHECK(w.motor_duty_right() == 0.1);
}

TEST_CASE("equal duties drive straight at the predicted speed", "[sim][kinematics]") {
  for (double yaw : {0.0, 0.7, -2.5}) {
    INFO("start yaw " << yaw);
    WorldSpec spec = quiet_world();
    spec.robot.start = {1.0, -0.5, yaw};
    SimWorld w(spec, 3);
    const double u = 0.4;
    w.set_motor_duty(u, u);
    w.sleep_until(2.0);
    const Pose2 p = w.robot_pose();
    const double d = step_distance(spec.robot.left, u, 2.0);
    CHECK(p.yaw_rad == Approx(yaw).margin(1e-12));
    CHECK(p.x_m == Approx(1.0 + d * std::cos(yaw)).margin(1e-4));
    CHECK(p.y_m == Approx(-0.5 + d * std::sin(yaw)).margin(1e-4));
    // Steady state: K u per second.
    w.sleep_until(3.0);
    const Pose2 p1 = w.robot_pose();
    w.sleep_until(4.0);
    const Pose2 p2 = w.robot_pose();
    CHECK(std::hypot(p2.x_m - p1.x_m, p2.y_m - p1.y_m) == Approx(1.2 * u).epsilon(1e-3));
  }
}

TEST_CASE("opposite duties spin in place at (vr - vl) / track", "[sim][kinematics]") {
  WorldSpec spec = quiet_world();
  spec.robot.start = {2.0, 0.3, 0.1};
  SimWorld w(spec, 3);
  const double u = 0.25;
  w.set_motor_duty(-u, u);
  w.sleep_until(1.5);
  const Pose2 p0 = w.robot_pose();
  CHECK(p0.x_m == Approx(2.0).margin(1e-9));
  CHECK(p0.y_m == Approx(0.3).margin(1e-9));
  const double expected = 2 * step_distance(spec.robot.left, u, 1.5) / spec.robot.track_width_m;
  CHECK(std::remainder(p0.yaw_rad - 0.1 - expected, 2 * kPi) == Approx(0.0).margin(1e-6));
  double l = 0, r = 0;
  w.wheel_speeds(l, r, false);
  const double omega = (r - l) / spec.robot.track_width_m;
  w.sleep_until(1.7);
  const double turned = std::remainder(w.robot_pose().yaw_rad - p0.yaw_rad, 2 * kPi);
  CHECK(turned == Approx(omega * 0.2).epsilon(1e-2));  // ~steady: the speed still rises by <0.1 %
}

TEST_CASE("measured wheel speeds carry noise of the given sigma", "[sim][motor]") {
  WorldSpec spec;
  spec.robot.left.noise_mps = 0.02;
  SimWorld w(spec, 11);
  INFO("seed 11");
  w.set_motor_duty(0.5, 0.5);
  w.sleep_until(3.0);
  double sum = 0, sum2 = 0;
  const int n = 2000;
  for (int k = 1; k <= n; ++k) {
    w.sleep_until(3.0 + 0.002 * k);
    double l = 0, r = 0, lt = 0, rt = 0;
    w.wheel_speeds(l, r, true);
    w.wheel_speeds(lt, rt, false);
    sum += l - lt;
    sum2 += (l - lt) * (l - lt);
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  CHECK(std::abs(mean) < 4 * 0.02 / std::sqrt(n));
  CHECK(sd == Approx(0.02).epsilon(0.08));
}

TEST_CASE("a person on a timed path is where linear interpolation says", "[sim][person]") {
  PersonSpec p;
  p.path = {{1.0, 2.0, 0.0}, {5.0, 4.0, 1.0}, {7.0, 4.0, 1.0}, {9.0, 4.0, 2.5}};
  const double hw = 1.6;
  const double len0 = std::hypot(2.0, 1.0);
  {
    const auto s = pfollow::sim::person_state_at(p, 3.0, hw);
    CHECK(s.present);
    CHECK(s.x_m == Approx(3.0));
    CHECK(s.y_m == Approx(0.5));
    CHECK(s.heading_rad == Approx(std::atan2(1.0, 2.0)));
    CHECK(s.speed_mps == Approx(len0 / 4.0));
    CHECK(s.distance_walked_m == Approx(len0 / 2));
    CHECK(s.gait_phase_rad == Approx(2 * kPi * (len0 / 2) / p.body.stride_length_m()));
    CHECK(s.gait_amplitude == Approx(len0 / 4.0));
  }
  {  // standing: speed 0, heading of the last segment walked, no gait
    const auto s = pfollow::sim::person_state_at(p, 6.0, hw);
    CHECK(s.present);
    CHECK(s.x_m == Approx(4.0));
    CHECK(s.speed_mps == 0.0);
    CHECK(s.gait_amplitude == 0.0);
    CHECK(s.heading_rad == Approx(std::atan2(1.0, 2.0)));
  }
  {  // walking left through a side door: gone once |y| > half width
    CHECK(pfollow::sim::person_state_at(p, 7.5, hw).present);
    const auto s = pfollow::sim::person_state_at(p, 8.8, hw);
    CHECK(s.y_m == Approx(1.0 + 1.5 * 0.9));
    CHECK(s.heading_rad == Approx(kPi / 2));
    CHECK_FALSE(s.present);
  }
  CHECK_FALSE(pfollow::sim::person_state_at(p, 0.99, hw).present);
  CHECK_FALSE(pfollow::sim::person_state_at(p, 9.01, 10.0).present);
  CHECK(pfollow::sim::person_state_at(p, 1.0, hw).present);

  // The world reports the same at its time.
  WorldSpec spec;
  spec.persons.push_back(p);
  SimWorld w(spec, 1);
  w.sleep_until(4.2);
  const auto s = w.person(0);
  CHECK(s.x_m == Approx(2.0 + 2.0 * 3.2 / 4.0));
  CHECK(s.y_m == Approx(3.2 / 4.0));
  const auto j = w.person_joints_world(0);
  CHECK(j[pfollow::joint_index(Joint::HipCenter)].x() == Approx(s.x_m));
  CHECK(j[pfollow::joint_index(Joint::HipCenter)].y() == Approx(s.y_m));
}

TEST_CASE("body_pose joints measure as BodyDims (measure_body_lengths)", "[sim][body]") {
  const BodyDims dims[] = {BodyDims{}, BodyDims{1.62, 0.36, 0.55, 0.84},
                           BodyDims{}.scaled_to_height(1.65)};
  for (const BodyDims& d : dims) {
    INFO("height " << d.height_m);
    for (double amp : {0.0, 0.5, 1.0})
      for (double phase : {0.0, 1.0, 2.5, 4.0, 5.5}) {
        INFO("amplitude " << amp << " phase " << phase);
        const auto j = pfollow::sim::walking_joints_world(d, 3.0, -0.4, 0.8, phase, amp);
        const pfollow::Skeletond s = skeleton_of(j);
        const auto l = pfollow::measure_body_lengths(s);
        REQUIRE(l.available_count() == 3);
        CHECK(l[pfollow::BodyLength::Height].length_m == Approx(d.kinect_height_m()).margin(0.01));
        CHECK(l[pfollow::BodyLength::Arm].length_m == Approx(d.kinect_arm_m()).margin(0.01));
        CHECK(l[pfollow::BodyLength::ShoulderWidth].length_m ==
              Approx(d.shoulder_width_m).margin(0.01));
        pfollow::BodyLengthConfig c;
        c.arm_chain = pfollow::ArmChain::ShoulderElbowWristHand;
        CHECK(pfollow::measure_body_lengths(s, c)[pfollow::BodyLength::Arm].length_m ==
              Approx(d.arm_length_m).margin(0.01));
      }
    // Standing: the sizes a tape measure gives.
    const auto j = pfollow::sim::body_joints_world(d, 0, 0, 0);
    auto at = [&](Joint k) { return j[pfollow::joint_index(k)]; };
    CHECK(at(Joint::Head).z() + d.head_radius_m() == Approx(d.height_m));
    CHECK(at(Joint::HipLeft).z() == Approx(d.hip_height_m));
    CHECK(at(Joint::AnkleRight).z() == Approx(d.ankle_height_m()));
    // Closed form of the Kinect height proxy: head joint to ankle, standing straight.
    CHECK(d.kinect_height_m() == Approx(d.height_m - d.head_radius_m() - d.ankle_height_m()));
    CHECK(at(Joint::ShoulderLeft).y() == Approx(d.shoulder_width_m / 2));  // left = +y (REP-103)
  }
}

TEST_CASE("body_pose: heading and gait move the joints as stated", "[sim][body]") {
  const BodyDims d;
  const auto j = pfollow::sim::body_joints_world(d, 1.0, 2.0, kPi / 2);  // facing +y
  CHECK(j[pfollow::joint_index(Joint::ShoulderLeft)].x() == Approx(1.0 - d.shoulder_width_m / 2));
  CHECK(j[pfollow::joint_index(Joint::FootLeft)].y() > 2.0);  // feet point forward
  const auto g = pfollow::sim::walking_joints_world(d, 0, 0, 0, kPi / 2, 1.0);  // left leg forward
  CHECK(g[pfollow::joint_index(Joint::AnkleLeft)].x() > 0.1);
  CHECK(g[pfollow::joint_index(Joint::AnkleRight)].x() < -0.1);
  CHECK(g[pfollow::joint_index(Joint::WristLeft)].x() <
        g[pfollow::joint_index(Joint::WristRight)].x());
  const double thigh = 22.0 * kPi / 180.0;
  CHECK(g[pfollow::joint_index(Joint::KneeLeft)].x() == Approx(d.thigh_m() * std::sin(thigh)));
}

TEST_CASE("a rendered sheet: labels where it projects, depth = its distance", "[sim][render]") {
  const auto cam = pinhole(1.2);
  pfollow::sim::SceneRenderer r(cam, 5);
  pfollow::sim::Scene sc;
  const double dist = 2.0;
  sc.sheets.push_back({Eigen::Vector3d(dist, 0.1, 1.25), 0.30, 0.40, 0.0, {200, 60, 20}, 7});
  cv::Mat depth, labels;
  const cv::Mat img = r.render_with_depth(sc, 0, 0, depth, labels, 0.0);
  // Oracle: the pinhole projection of the sheet's edges.
  const double u0 = cam.cx - cam.fx * (0.1 + 0.15) / dist,
               u1 = cam.cx - cam.fx * (0.1 - 0.15) / dist;
  const double v0 = cam.cy - cam.fy * (1.25 + 0.20 - 1.2) / dist,
               v1 = cam.cy - cam.fy * (1.25 - 0.20 - 1.2) / dist;
  int wrong = 0, inside = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const bool in = u > u0 + 0.5 && u < u1 - 0.5 && v > v0 + 0.5 && v < v1 - 0.5;
      const bool out = u < u0 - 0.5 || u > u1 + 0.5 || v < v0 - 0.5 || v > v1 + 0.5;
      const int l = labels.at<std::uint8_t>(v, u);
      if (in) ++inside;
      if ((in && l != 7) || (out && l != 0)) ++wrong;
      if (in)
        CHECK(depth.at<float>(v, u) == Approx(dist).margin(1e-5));  // a plane facing the camera
    }
  CHECK(wrong == 0);
  CHECK(inside > 1200);
  // The sheet's colour (no noise, light gain 1) at its centre pixel.
  const int uc = static_cast<int>(std::lround((u0 + u1) / 2)),
            vc = static_cast<int>(std::lround((v0 + v1) / 2));
  CHECK(img.at<cv::Vec3b>(vc, uc) == cv::Vec3b(200, 60, 20));
  // Beside it, the ray of pixel (225, 120) meets the right wall (y = -1.6): depth = x there.
  CHECK(depth.at<float>(120, 225) == Approx(1.6 / ((225 - cam.cx) / cam.fx)).epsilon(1e-4));
  CHECK(labels.at<std::uint8_t>(120, 225) == 0);
}

TEST_CASE("the hallway stays in the world: walls seen from a moved base", "[sim][render]") {
  const auto cam = pinhole(1.0);
  pfollow::sim::SceneRenderer r(cam, 5);
  cv::Mat depth, labels;
  pfollow::sim::Scene sc;
  sc.T_world_base = {3.0, 0.5, 0.0};
  (void)r.render_with_depth(sc, kPi / 2, 0, depth, labels,
                            0.0);  // camera turned left: the left wall
  const double c =
      depth.at<float>(120, 160);  // a plane normal to the axis: the same depth everywhere
  CHECK(c == Approx(1.6 - 0.5).epsilon(1e-3));
  sc.T_world_base = {3.0, -0.7, kPi / 2};  // base turned left, camera straight ahead: the same wall
  (void)r.render_with_depth(sc, 0, 0, depth, labels, 0.0);
  CHECK(depth.at<float>(120, 160) == Approx(1.6 + 0.7).epsilon(1e-3));
  // The floor, seen by a camera tilted down 25 deg at height 1 m: 1 / sin(25 deg) along the axis.
  sc.T_world_base = {-2.0, 0.3, 3.0};
  (void)r.render_with_depth(sc, 0, 25 * kPi / 180, depth, labels, 0.0);
  // Pixel (160, 120) is 0.5 px below the axis: ray (1, -0.5 / f, -0.5 / f) in the head frame.
  const double tilt = 25 * kPi / 180;
  CHECK(depth.at<float>(120, 160) ==
        Approx(1.0 / (std::sin(tilt) + 0.5 / cam.fy * std::cos(tilt))).epsilon(1e-5));
}

TEST_CASE("scene_in_base_frame: world points at T_world_base^-1 p as the robot moves",
          "[sim][frames]") {
  WorldSpec spec = quiet_world();
  spec.robot.start = {0.5, -0.2, 0.3};
  const Eigen::Vector3d sheet_w(4.0, 0.6, 1.1);
  spec.sheets.push_back({sheet_w, 0.3, 0.3, 0.2, {200, 60, 20}, 9});
  PersonSpec p;
  p.path = {{0.0, 3.0, -0.5}, {100.0, 3.0, -0.5}};
  spec.persons.push_back(p);
  SimWorld w(spec, 2);
  w.set_motor_duty(0.4, 0.45);  // an arc
  const auto cam = pinhole(1.1);
  pfollow::sim::SceneRenderer r(cam, 1);
  for (double t : {0.0, 1.0, 2.5}) {
    w.sleep_until(t);
    const Pose2 T = w.robot_pose();
    INFO("t " << t << " pose " << T.x_m << " " << T.y_m << " " << T.yaw_rad);
    const Eigen::Isometry3d T_wb = Eigen::Translation3d(T.x_m, T.y_m, 0) *
                                   Eigen::AngleAxisd(T.yaw_rad, Eigen::Vector3d::UnitZ());
    const pfollow::sim::Scene sc = w.scene_in_base_frame();
    REQUIRE(sc.sheets.size() == 1);
    const Eigen::Vector3d expect = T_wb.inverse() * sheet_w;
    CHECK((sc.sheets[0].centre - expect).norm() < 1e-12);
    CHECK(std::remainder(sc.sheets[0].yaw_rad - (0.2 - T.yaw_rad), 2 * kPi) ==
          Approx(0).margin(1e-12));
    CHECK(sc.T_world_base.x_m == T.x_m);
    // The person's torso (first cylinder, about HipCenter), label 1.
    REQUIRE(!sc.cylinders.empty());
    const Eigen::Vector3d hip = T_wb.inverse() * Eigen::Vector3d(3.0, -0.5, 0.0);
    CHECK(sc.cylinders[0].x == Approx(hip.x()).margin(1e-12));
    CHECK(sc.cylinders[0].y == Approx(hip.y()).margin(1e-12));
    CHECK(sc.cylinders[0].label == 1);
    // Rendered: the sheet centre's pixel (pinhole projection of the base-frame point) shows label 9
    // at the closed-form depth (the point's x in the camera frame).
    cv::Mat depth, labels;
    (void)r.render_with_depth(sc, 0, 0, depth, labels, 0.0);
    const double u = cam.cx - cam.fx * expect.y() / expect.x(),
                 v = cam.cy - cam.fy * (expect.z() - 1.1) / expect.x();
    const int ui = static_cast<int>(std::lround(u)), vi = static_cast<int>(std::lround(v));
    REQUIRE(ui >= 0);
    REQUIRE(ui < cam.width);
    CHECK(labels.at<std::uint8_t>(vi, ui) == 9);
    // Depth along the axis at that pixel: the sheet's plane, through the ray of (ui, vi).
    const Eigen::Vector3d ray(1.0, -(ui - cam.cx) / cam.fx, -(vi - cam.cy) / cam.fy);
    const Eigen::Vector3d n(-std::cos(sc.sheets[0].yaw_rad), -std::sin(sc.sheets[0].yaw_rad), 0.0);
    const Eigen::Vector3d o(0, 0, 1.1);
    const double s = n.dot(expect - o) / n.dot(ray);  // ray x = 1: s is the depth
    CHECK(depth.at<float>(vi, ui) == Approx(s).epsilon(1e-5));
  }
}

TEST_CASE("persons render with their labels; bounds do not change the image", "[sim][render]") {
  pfollow::sim::FollowSceneOptions o;
  o.distractors = true;
  WorldSpec spec = pfollow::sim::follow_walk_scene(o);
  spec.persons[1].path = {{0, 3.5, 0.8}, {100, 3.5, 0.8}};
  spec.persons[2].path = {{0, 4.5, -0.7}, {100, 4.5, -0.7}};
  SimWorld w(spec, 4);
  w.sleep_until(5.0);
  const pfollow::sim::Scene sc = w.scene_in_base_frame();
  REQUIRE(sc.groups.size() == 9);
  pfollow::sim::Scene flat = sc;
  flat.groups.clear();
  const auto cam = pinhole(1.2);
  pfollow::sim::SceneRenderer r1(cam, 8), r2(cam, 8);
  cv::Mat d1, l1, d2, l2;
  const cv::Mat a = r1.render_with_depth(sc, 0, 0, d1, l1);
  const cv::Mat b = r2.render_with_depth(flat, 0, 0, d2, l2);
  CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
  CHECK(cv::norm(l1, l2, cv::NORM_INF) == 0);
  CHECK(cv::norm(d1, d2, cv::NORM_INF) == 0);
  {  // Also through a distorting lens, panned and tilted (the bounds' pixel boxes bend with it).
    pfollow::sim::PtuCameraModel dc;
    dc.p_base_axes = {0, 0.15, 1.2};
    dc.width = 320;
    dc.height = 240;
    dc.cx = 166;
    dc.cy = 116;
    dc.k1 = -0.3;
    dc.fx = dc.fy = 200;  // the image corners lie beyond the lens' fold
    pfollow::sim::SceneRenderer r3(dc, 8), r4(dc, 8);
    cv::Mat d3, l3, d4, l4;
    for (const auto& [pan, tilt] :
         {std::pair{0.2, 0.1}, std::pair{-0.4, -0.2}, std::pair{1.2, 0.0}}) {
      INFO("pan " << pan << " tilt " << tilt);
      const cv::Mat c3 = r3.render_with_depth(sc, pan, tilt, d3, l3);
      const cv::Mat c4 = r4.render_with_depth(flat, pan, tilt, d4, l4);
      CHECK(cv::norm(c3, c4, cv::NORM_INF) == 0);
      CHECK(cv::norm(l3, l4, cv::NORM_INF) == 0);
    }
  }
  for (int label = 1; label <= 3; ++label) {
    INFO("label " << label);
    CHECK(cv::countNonZero(l1 == label) > 120);
  }
  // Head pixel of the target: its label, at about its distance.
  const auto j = w.person_joints_world(0);
  const Eigen::Vector3d head = w.robot_pose().to_base(j[pfollow::joint_index(Joint::Head)]);
  const int u = static_cast<int>(std::lround(cam.cx - cam.fx * head.y() / head.x()));
  const int v = static_cast<int>(std::lround(cam.cy - cam.fy * (head.z() - 1.2) / head.x()));
  CHECK(l1.at<std::uint8_t>(v, u) == 1);
  CHECK(d1.at<float>(v, u) == Approx(head.x() - spec.persons[0].body.head_radius_m()).margin(0.01));
  // Shirt above the hips, trousers below (target: red shirt, navy trousers).
  const Eigen::Vector3d chest = w.robot_pose().to_base(j[pfollow::joint_index(Joint::Spine)]);
  const Eigen::Vector3d thigh = w.robot_pose().to_base(j[pfollow::joint_index(Joint::HipCenter)]) -
                                Eigen::Vector3d(0, 0, 0.25);
  auto pixel_of = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>(std::lround(cam.cx - cam.fx * p.y() / p.x())),
                     static_cast<int>(std::lround(cam.cy - cam.fy * (p.z() - 1.2) / p.x())));
  };
  const cv::Vec3b shirt = a.at<cv::Vec3b>(pixel_of(chest));
  CHECK(shirt[2] > 2 * shirt[0]);  // red
  const cv::Point tp = pixel_of(thigh) + cv::Point(static_cast<int>(cam.fx * 0.09 / thigh.x()), 0);
  const cv::Vec3b trousers = a.at<cv::Vec3b>(tp);
  CHECK(trousers[0] > 2 * trousers[2]);  // navy
  CHECK(l1.at<std::uint8_t>(tp) == 1);
}

TEST_CASE("ROI rendering: the same pixels inside, black outside", "[sim][render]") {
  WorldSpec spec = pfollow::sim::follow_walk_scene({});
  SimWorld w(spec, 4);
  w.sleep_until(6.0);
  const pfollow::sim::Scene sc = w.scene_in_base_frame();
  pfollow::sim::PtuCameraModel cam;
  cam.width = 320;
  cam.height = 240;
  cam.fx = cam.fy = 350;
  cam.cx = 165;
  cam.cy = 116;
  cam.p_base_axes = {0, 0.15, 1.2};
  pfollow::sim::SceneRenderer r1(cam, 3), r2(cam, 3);
  const cv::Rect roi(100, 50, 60, 80);
  const cv::Mat full = r1.render(sc, 0.05, 0.02, 0.0);
  const cv::Mat part = r2.render(sc, 0.05, 0.02, 0.0, roi);
  CHECK(cv::norm(full(roi), part(roi), cv::NORM_INF) == 0);
  cv::Mat outside = part.clone();
  outside(roi).setTo(cv::Scalar::all(0));
  CHECK(cv::countNonZero(outside.reshape(1)) == 0);
}

TEST_CASE(
    "SimRobotBase: drives the motors; after fail_at every call is Disconnected, stop() still stops",
    "[sim][base]") {
  WorldSpec spec = quiet_world();
  SimWorld w(spec, 1);
  pfollow::sim::SimRobotBase base(w);
  CHECK(base.track_width_m() == spec.robot.track_width_m);
  CHECK(base.drive_duty(0.5, 0.5) == DeviceStatus::Ok);
  CHECK(w.motor_duty_left() == 0.5);
  CHECK(base.drive_duty(std::nan(""), 0.1) == DeviceStatus::InvalidArgument);
  CHECK(base.drive_duty(1.5, 0.1) == DeviceStatus::OutOfRange);
  CHECK(w.motor_duty_left() == 0.5);  // rejected commands are not sent
  base.fail_at(1.0);
  w.sleep_until(0.99);
  pfollow::drivers::WheelSpeeds ws;
  REQUIRE(base.wheel_speeds(ws) == DeviceStatus::Ok);
  CHECK(ws.left_mps == Approx(step_speed(spec.robot.left, 0.5, 0.99)));
  CHECK(ws.stamp_s == 0.99);
  w.sleep_until(1.0);
  CHECK(base.drive_duty(0.2, 0.2) == DeviceStatus::Disconnected);
  CHECK(base.wheel_speeds(ws) == DeviceStatus::Disconnected);
  CHECK(w.motor_duty_left() == 0.5);
  CHECK_FALSE(base.last_error().empty());
  CHECK(base.stop() == DeviceStatus::Disconnected);
  CHECK(w.motor_duty_left() == 0.0);
  CHECK(w.motor_duty_right() == 0.0);
  w.sleep_until(4.0);
  double l = 0, r = 0;
  w.wheel_speeds(l, r, false);
  CHECK(std::abs(l) < 1e-4);
  CHECK(base.send_steering(pfollow::SteeringCommand{}) == DeviceStatus::NotSupported);
}

TEST_CASE("determinism by seed: same seed same frames and speeds, other seed other noise",
          "[sim][seed]") {
  pfollow::sim::FollowSceneOptions o;
  o.distractors = true;
  const WorldSpec spec = pfollow::sim::follow_walk_scene(o);
  auto run = [&](std::uint64_t seed, std::vector<double>& speeds) {
    SimWorld w(spec, seed);
    pfollow::sim::SceneRenderer r(pinhole(1.2), seed);
    w.set_motor_duty(0.3, 0.35);
    cv::Mat last;
    for (int k = 1; k <= 3; ++k) {
      w.sleep_until(k / 30.0 + 4.0);
      double l = 0, rr = 0;
      w.wheel_speeds(l, rr, true);
      speeds.push_back(l);
      speeds.push_back(rr);
      cv::Mat d, lab;
      last = r.render_with_depth(w.scene_in_base_frame(), 0, 0, d, lab);
    }
    return last;
  };
  std::vector<double> s1, s2, s3;
  const cv::Mat a = run(21, s1), b = run(21, s2), c = run(22, s3);
  INFO("seeds 21, 21, 22");
  CHECK(cv::norm(a, b, cv::NORM_INF) == 0);
  CHECK(s1 == s2);
  CHECK(cv::norm(a, c, cv::NORM_INF) > 0);
  CHECK(s1 != s3);
}

TEST_CASE("hashed_normal is about N(0, 1)", "[sim][seed]") {
  double sum = 0, sum2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double x = SimWorld::hashed_normal(5, static_cast<std::uint64_t>(k));
    sum += x;
    sum2 += x * x;
  }
  CHECK(std::abs(sum / n) < 0.03);
  CHECK(sum2 / n == Approx(1.0).epsilon(0.04));
  CHECK(SimWorld::hashed_normal(5, 17) == SimWorld::hashed_normal(5, 17));
  CHECK(SimWorld::hashed_normal(5, 17) != SimWorld::hashed_normal(6, 17));
}

TEST_CASE("follow scenes: target paths and distractors as documented", "[sim][scenes]") {
  using pfollow::sim::TargetPath;
  const double hw = 1.6;
  for (TargetPath kind : {TargetPath::Straight, TargetPath::SCurve, TargetPath::StopAndGo,
                          TargetPath::LeaveAndReturn}) {
    INFO(pfollow::sim::to_string(kind));
    pfollow::sim::FollowSceneOptions o;
    o.path = kind;
    const WorldSpec w = pfollow::sim::follow_walk_scene(o);
    REQUIRE(w.persons.size() == 1);
    const PersonSpec& t = w.persons[0];
    CHECK(t.path.front().t_s == 0.0);
    CHECK(t.path.back().t_s == Approx(o.duration_s));
    const auto s0 = pfollow::sim::person_state_at(t, 1.0, hw);
    CHECK(s0.x_m == Approx(o.start_distance_m));
    CHECK(s0.speed_mps == 0.0);
    int absent = 0, standing = 0, moving = 0;
    double max_y = 0, max_speed = 0;
    for (double s = o.stand_s + 0.05; s < o.duration_s; s += 0.1) {
      const auto st = pfollow::sim::person_state_at(t, s, hw);
      absent += st.present ? 0 : 1;
      standing += st.speed_mps == 0.0 ? 1 : 0;
      moving += st.speed_mps > 0 ? 1 : 0;
      if (st.present) max_y = std::max(max_y, std::abs(st.y_m));
      max_speed = std::max(max_speed, st.speed_mps);
    }
    CHECK(max_speed == Approx(o.speed_mps).epsilon(0.02));
    CHECK(w.end_wall_x_m > t.path.back().x_m);
    switch (kind) {
      case TargetPath::Straight:
        CHECK(absent == 0);
        CHECK(standing == 0);
        CHECK(max_y == 0.0);
        break;
      case TargetPath::SCurve:
        CHECK(absent == 0);
        CHECK(max_y == Approx(o.s_amplitude_m).epsilon(0.02));
        break;
      case TargetPath::StopAndGo:
        CHECK(absent == 0);
        CHECK(standing > 50);
        CHECK(moving > 50);
        break;
      case TargetPath::LeaveAndReturn:
        // Gone for away_s plus the walk from the wall to 0.6 m beyond it and back.
        CHECK(absent * 0.1 == Approx(o.away_s + 2 * 0.6 / o.speed_mps).margin(0.25));
        break;
    }
  }
  pfollow::sim::FollowSceneOptions o;
  o.distractors = true;
  const WorldSpec w = pfollow::sim::follow_walk_scene(o);
  REQUIRE(w.persons.size() == 3);
  CHECK(w.persons[1].body.height_m == Approx(w.persons[0].body.height_m - 0.10));
  CHECK(w.persons[1].outfit.shirt.r == w.persons[0].outfit.shirt.r);
  CHECK(w.persons[2].body.height_m == w.persons[0].body.height_m);
  CHECK(w.persons[2].outfit.shirt.g != w.persons[0].outfit.shirt.g);
  const double times[] = {o.first_crossing_s, o.first_crossing_s + o.crossing_gap_s};
  for (int k = 0; k < 2; ++k) {
    const auto d =
        pfollow::sim::person_state_at(w.persons[static_cast<std::size_t>(k + 1)], times[k], hw);
    const auto tg = pfollow::sim::person_state_at(w.persons[0], times[k], hw);
    CHECK(d.present);
    CHECK(d.y_m == Approx(0.0).margin(1e-9));
    CHECK(d.x_m == Approx(tg.x_m + o.crossing_offset_m));
    CHECK(std::abs(d.heading_rad) == Approx(kPi / 2));
    CHECK_FALSE(pfollow::sim::person_state_at(w.persons[static_cast<std::size_t>(k + 1)],
                                              times[k] - 2.0, hw)
                    .present);
  }
}

TEST_CASE("FollowSceneOptions::validate names the bad field", "[sim][scenes]") {
  using pfollow::sim::FollowSceneError;
  pfollow::sim::FollowSceneOptions o;
  CHECK(o.validate() == FollowSceneError::Ok);
  auto with = [&](auto edit) {
    pfollow::sim::FollowSceneOptions c;
    edit(c);
    return c.validate();
  };
  CHECK(with([](auto& c) { c.speed_mps = 0; }) == FollowSceneError::BadSpeed);
  CHECK(with([](auto& c) { c.crossing_speed_mps = -1; }) == FollowSceneError::BadSpeed);
  CHECK(with([](auto& c) { c.duration_s = std::nan(""); }) == FollowSceneError::NonFinite);
  CHECK(with([](auto& c) { c.duration_s = 1.0; }) == FollowSceneError::BadTiming);
  CHECK(with([](auto& c) { c.go_s = 0; }) == FollowSceneError::BadTiming);
  CHECK(with([](auto& c) { c.s_wavelength_m = 0; }) == FollowSceneError::BadCurve);
  CHECK(with([](auto& c) { c.distractor_height_delta_m = -2.0; }) == FollowSceneError::BadBody);
  CHECK(std::string(pfollow::sim::to_string(FollowSceneError::BadTiming)) == "BadTiming");
}
