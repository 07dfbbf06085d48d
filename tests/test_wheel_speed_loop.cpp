// Tests for pfollow/wheel_speed_loop.hpp against first-order motors (time constant tau, gain K,
// integrated exactly over each step): both wheels reach their set points, the feed-forward alone
// gives the steady state of a perfect model, rest means zero duty, bad samples are rejected.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "pfollow/wheel_speed_loop.hpp"
#include "support/alloc_counter.hpp"

namespace {
/// y' = (K u - y) / tau, exact over dt for a constant u.
struct Motor {
  double gain = 1.2, tau_s = 0.25, speed = 0;
  void step(double duty, double dt) {
    const double a = std::exp(-dt / tau_s);
    speed = a * speed + (1 - a) * gain * duty;
  }
};
}  // namespace

TEST_CASE("WheelSpeedLoop: both wheels reach their set points on first-order motors",
          "[wheel_speed_loop]") {
  auto loop = pfollow::WheelSpeedLoopd::create({});
  REQUIRE(loop);
  Motor left{1.0}, right{1.4};  // unequal motors: the integral takes up the difference
  const pfollow::WheelPaird set{0.5, 0.3};
  constexpr double dt = 0.005;
  for (int k = 0; k < 3 / dt; ++k) {
    const auto d = loop->update(set, {left.speed, right.speed}, dt);
    REQUIRE(d.ok());
    CHECK(std::abs(d.left) <= 1.0);
    left.step(d.left, dt);
    right.step(d.right, dt);
  }
  CHECK(left.speed == Approx(0.5).margin(1e-3));
  CHECK(right.speed == Approx(0.3).margin(1e-3));
}

TEST_CASE("WheelSpeedLoop: feed-forward only on a perfect model gives the set point",
          "[wheel_speed_loop]") {
  pfollow::WheelSpeedLoopConfigd c;
  c.pid.kp = 0, c.pid.ki = 0;
  c.feed_forward_duty_per_mps = 1 / 1.2;
  auto loop = pfollow::WheelSpeedLoopd::create(c);
  REQUIRE(loop);
  Motor m;
  for (int k = 0; k < 2000; ++k)
    m.step(loop->update({0.6, 0.6}, {m.speed, m.speed}, 0.005).left, 0.005);
  CHECK(m.speed == Approx(0.6).epsilon(1e-9));
}

TEST_CASE("WheelSpeedLoop: rest, bad samples and allocations", "[wheel_speed_loop]") {
  auto loop = pfollow::WheelSpeedLoopd::create({});
  REQUIRE(loop);
  (void)loop->update({0.5, 0.5}, {0.0, 0.0}, 0.01);
  const auto rest = loop->update({0.0, 0.0}, {0.02, -0.01}, 0.01);
  CHECK(rest.ok());
  CHECK(rest.left == 0.0);
  CHECK(rest.right == 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(loop->update({0.5, nan}, {0, 0}, 0.01).status == pfollow::WheelLoopStatus::Rejected);
  CHECK(loop->update({0.5, 0.5}, {0, 0}, 0.0).status == pfollow::WheelLoopStatus::Rejected);
  CHECK(loop->update({0.5, 0.5}, {0, 0}, 4.9e-324).left <= 1.0);
  pfollow::WheelSpeedLoopConfigd bad;
  bad.feed_forward_duty_per_mps = -1;
  CHECK(bad.validate() == pfollow::WheelLoopConfigError::InvalidFeedForward);
  CHECK_FALSE(pfollow::WheelSpeedLoopd::create(bad));
  CHECK(pfollow::WheelSpeedLoopd::create(bad).error() ==
        pfollow::WheelLoopConfigError::InvalidFeedForward);
  bad = {};
  bad.pid.kp = -1;
  CHECK(pfollow::WheelSpeedLoopd::create(bad).error() == pfollow::WheelLoopConfigError::InvalidPid);
  CHECK(pfollow::WheelSpeedLoopConfigd{}.validate() == pfollow::WheelLoopConfigError::Ok);
  pfollow::test::AllocationCounter count;
  for (int k = 0; k < 100; ++k) (void)loop->update({0.3, 0.2}, {0.1, 0.1}, 0.005);
  CHECK(count.allocations() == 0);
}
