// Tests for pfollow/follow_controller.hpp in a kinematic simulation (a unicycle robot, a point
// target, a camera with a limited field of view): the set distance is held for a standing and a
// walking target, the watchdog stops the robot within the braking bound, an obstacle holds the
// forward speed, active search finds a target that left the view to one side and gives up after
// its bound, and the command never leaves its limits for randomised inputs (NaN and inf included).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <random>

#include "pfollow/follow_controller.hpp"
#include "support/alloc_counter.hpp"

namespace {

using pfollow::FollowState;
using pfollow::FollowTargetd;

constexpr double kDt = 1.0 / 30.0;
constexpr double kPi = 3.14159265358979323846;

/// Unicycle robot and a point target in the plane; observations only inside the field of view.
struct World {
  double x = 0, y = 0, yaw = 0;     // robot
  double tx = 2.0, ty = 0.0;        // target
  double fov_rad = 60 * kPi / 180;  // full width
  bool target_exists = true;
  double travelled_m = 0;

  [[nodiscard]] double distance() const { return std::hypot(tx - x, ty - y); }
  [[nodiscard]] double bearing() const {
    return std::remainder(std::atan2(ty - y, tx - x) - yaw, 2 * kPi);
  }
  [[nodiscard]] std::optional<FollowTargetd> observe(double t) const {
    if (!target_exists || std::abs(bearing()) > fov_rad / 2) return std::nullopt;
    return FollowTargetd{distance(), bearing(), t};
  }
  void move(const pfollow::FollowCommandd& c, double dt) {
    x += c.v_mps * std::cos(yaw) * dt;
    y += c.v_mps * std::sin(yaw) * dt;
    yaw += c.omega_rad_s * dt;
    travelled_m += std::abs(c.v_mps) * dt;
  }
};

pfollow::FollowControllerd make(pfollow::FollowControllerConfigd c = {}) {
  auto ctl = pfollow::FollowControllerd::create(c);
  REQUIRE(ctl);
  return *ctl;
}

}  // namespace

TEST_CASE("FollowController: holds the set distance behind a standing and a walking target",
          "[follow_controller]") {
  const pfollow::FollowControllerConfigd cfg;
  for (const double speed : {0.0, 0.6}) {
    auto ctl = make(cfg);
    World w;
    w.tx = 2.5;
    std::vector<double> late;
    for (int k = 0; k < 40 * 30; ++k) {
      const double t = k * kDt;
      w.tx += speed * kDt;
      const auto c = ctl.update(t, w.observe(t));
      w.move(c, kDt);
      if (t > 25) late.push_back(w.distance());
    }
    double mean = 0;
    for (double d : late) mean += d / static_cast<double>(late.size());
    INFO("target speed " << speed << " m/s: mean distance " << mean);
    CHECK(mean == Approx(cfg.distance_m).margin(0.02));  // the PI's integral carries the speed
  }
}

TEST_CASE("FollowController: turns towards the target and centres it", "[follow_controller]") {
  auto ctl = make();
  World w;
  w.tx = 2.0, w.ty = 0.5;  // 14 deg to the left
  const auto first = ctl.update(0, w.observe(0));
  CHECK(first.state == FollowState::Following);
  double omega_sum = 0;
  for (int k = 1; k < 300; ++k) {
    const auto c = ctl.update(k * kDt, w.observe(k * kDt));
    if (k < 10) omega_sum += c.omega_rad_s;
    w.move(c, kDt);
  }
  CHECK(omega_sum > 0);  // left is positive (REP-103)
  CHECK(std::abs(w.bearing()) < 0.01);
  CHECK(w.distance() == Approx(1.5).margin(0.02));
}

TEST_CASE("FollowController: the watchdog stops the robot within the braking bound",
          "[follow_controller][safety]") {
  pfollow::FollowControllerConfigd cfg;
  cfg.max_decel_mps2 = 2.0;
  auto ctl = make(cfg);
  World w;
  w.tx = 2.0;
  int k = 0;
  for (; k < 20 * 30; ++k) {  // following a target walking away at 0.8 m/s
    w.tx += 0.8 * kDt;
    const auto c = ctl.update(k * kDt, w.observe(k * kDt));
    w.move(c, kDt);
  }
  const double v0 = ctl.v_mps();
  REQUIRE(v0 > 0.5);
  // The sensor goes silent: the target is still there, but nothing is observed.
  const double x_silent = w.x;
  const double t_silent = k * kDt;
  bool stopped = false;
  double t_stopped = 0;
  for (int j = 0; j < 10 * 30; ++j, ++k) {
    const double t = k * kDt;
    const auto c = ctl.update(t, std::nullopt);
    w.move(c, kDt);
    if (t - t_silent > cfg.target_timeout_s + kDt) CHECK(c.state == FollowState::Stopping);
    if (!stopped && c.stopped) stopped = true, t_stopped = t;
  }
  REQUIRE(stopped);
  // Travel after the watchdog fired: at most v0^2 / (2 a) + v0 dt (one step before braking).
  const double coast = v0 * (cfg.target_timeout_s + kDt);
  const double bound = v0 * v0 / (2 * cfg.max_decel_mps2) + v0 * kDt;
  INFO("v0 " << v0 << " m/s, travelled " << w.x - x_silent << " m, coast " << coast
             << " m, braking bound " << bound << " m, stopped after " << t_stopped - t_silent
             << " s");
  CHECK(w.x - x_silent <= coast + bound + 1e-9);
  CHECK(t_stopped - t_silent <= cfg.target_timeout_s + v0 / cfg.max_decel_mps2 + 2 * kDt);
  CHECK(ctl.v_mps() == 0.0);
  CHECK(ctl.omega_rad_s() == 0.0);
}

TEST_CASE("FollowController: an obstacle nearer than the stop distance holds the forward speed",
          "[follow_controller][safety]") {
  auto ctl = make();
  World w;
  w.tx = 4.0;
  for (int k = 0; k < 60; ++k) w.move(ctl.update(k * kDt, w.observe(k * kDt)), kDt);
  REQUIRE(ctl.v_mps() > 0.5);
  pfollow::FollowCommandd c;
  for (int k = 60; k < 120; ++k) {
    c = ctl.update(k * kDt, w.observe(k * kDt), 0.3);
    w.move(c, kDt);
  }
  CHECK(c.state == FollowState::ObstacleStop);
  CHECK(c.v_mps == 0.0);
  // Cleared: following resumes.
  for (int k = 120; k < 180; ++k) c = ctl.update(k * kDt, w.observe(k * kDt), 5.0);
  CHECK(c.state == FollowState::Following);
  CHECK(c.v_mps > 0.2);
}

TEST_CASE("FollowController: active search finds a target that left the view to one side",
          "[follow_controller][search]") {
  for (const auto policy : {pfollow::LostTargetPolicy::Search, pfollow::LostTargetPolicy::Stop}) {
    pfollow::FollowControllerConfigd cfg;
    cfg.lost_policy = policy;
    cfg.search_turn_rad_s = 0.6;
    cfg.search_max_s = 6.0;
    auto ctl = make(cfg);
    World w;
    w.tx = 1.6, w.ty = 0.0;
    int k = 0;
    for (; k < 90; ++k) w.move(ctl.update(k * kDt, w.observe(k * kDt)), kDt);
    // The target steps to the left out of the 60 deg view between two frames and stands there.
    const double heading = w.yaw;
    w.tx = w.x + 1.2 * std::cos(heading + 1.0);
    w.ty = w.y + 1.2 * std::sin(heading + 1.0);
    REQUIRE_FALSE(w.observe(k * kDt));
    bool searched = false, found = false;
    for (int j = 0; j < 12 * 30; ++j, ++k) {
      const auto c = ctl.update(k * kDt, w.observe(k * kDt));
      if (c.state == FollowState::Searching) {
        searched = true;
        CHECK(c.omega_rad_s >= 0);  // towards the side where it was last seen
        CHECK(c.omega_rad_s <= cfg.search_turn_rad_s + 1e-12);
        CHECK(c.v_mps <= ctl.config().max_forward_mps);
      }
      if (searched && c.state == FollowState::Following) found = true;
      w.move(c, kDt);
    }
    INFO(pfollow::to_string(policy));
    if (policy == pfollow::LostTargetPolicy::Search) {
      CHECK(searched);
      CHECK(found);
      CHECK(std::abs(w.bearing()) < 0.05);
    } else {
      CHECK_FALSE(searched);
      CHECK_FALSE(found);
      CHECK(ctl.v_mps() == 0.0);
      CHECK(ctl.omega_rad_s() == 0.0);
    }
  }
}

TEST_CASE("FollowController: the search gives up after its bound and stops",
          "[follow_controller][search]") {
  pfollow::FollowControllerConfigd cfg;
  cfg.lost_policy = pfollow::LostTargetPolicy::Search;
  cfg.search_max_s = 3.0;
  auto ctl = make(cfg);
  World w;
  w.ty = -0.3;  // last seen on the right
  int k = 0;
  for (; k < 60; ++k) w.move(ctl.update(k * kDt, w.observe(k * kDt)), kDt);
  w.target_exists = false;  // gone for good
  const double t_gone = k * kDt;
  double turned = 0;
  pfollow::FollowCommandd c;
  for (int j = 0; j < 8 * 30; ++j, ++k) {
    c = ctl.update(k * kDt, std::nullopt);
    turned += c.omega_rad_s * kDt;
    const double lost_for = k * kDt - t_gone;
    if (lost_for > cfg.target_timeout_s + 0.3 && lost_for < cfg.target_timeout_s + 2.9)
      CHECK(c.state == FollowState::Searching);
    if (lost_for > cfg.target_timeout_s + cfg.search_max_s + 0.1)
      CHECK(c.state == FollowState::Stopping);
  }
  CHECK(turned < 0);  // to the right
  // Bounded: at most search_turn * search_max (plus the ramps).
  CHECK(std::abs(turned) <= cfg.search_turn_rad_s * (cfg.search_max_s + 0.5));
  CHECK(c.stopped);
}

TEST_CASE("FollowController: never leaves its limits, whatever the inputs (randomised, NaN, inf)",
          "[follow_controller][safety]") {
  constexpr std::uint32_t kSeed = 20261216;
  std::printf("FollowController limits: seed %u\n", kSeed);
  std::mt19937 rng(kSeed);
  std::uniform_real_distribution<double> u01(0, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto wild = [&](double lo, double hi) {
    const double r = u01(rng);
    if (r < 0.05) return nan;
    if (r < 0.08) return inf;
    if (r < 0.11) return -inf;
    if (r < 0.14) return 1e308;
    if (r < 0.16) return 4.9e-324;
    return lo + (hi - lo) * u01(rng);
  };
  for (const auto policy : {pfollow::LostTargetPolicy::Stop, pfollow::LostTargetPolicy::Search}) {
    pfollow::FollowControllerConfigd cfg;
    cfg.lost_policy = policy;
    auto ctl = make(cfg);
    double t = 0, v = 0, w = 0;
    for (int k = 0; k < 20000; ++k) {
      const double step = u01(rng) < 0.05 ? -0.05 : 0.1 * u01(rng);  // also backwards
      t += step;
      std::optional<FollowTargetd> obs;
      if (u01(rng) < 0.7) obs = FollowTargetd{wild(0, 10), wild(-4, 4), t - wild(0, 1)};
      const double now = u01(rng) < 0.01 ? nan : t;
      const auto c = ctl.update(now, obs, wild(0, 3));
      REQUIRE(std::isfinite(c.v_mps));
      REQUIRE(std::isfinite(c.omega_rad_s));
      REQUIRE(std::isfinite(c.target_age_s));
      REQUIRE(c.v_mps <= cfg.max_forward_mps);
      REQUIRE(c.v_mps >= -cfg.max_backward_mps);
      REQUIRE(std::abs(c.omega_rad_s) <= cfg.max_turn_rad_s);
      if (c.state == FollowState::InvalidTime) {
        REQUIRE(c.v_mps == 0.0);
        REQUIRE(c.omega_rad_s == 0.0);
      } else {
        // Rate limits: at most the larger acceleration times the largest step (0.25 s).
        REQUIRE(std::abs(c.v_mps - v) <=
                std::max(cfg.max_accel_mps2, cfg.max_decel_mps2) * 0.25 + 1e-12);
        REQUIRE(std::abs(c.omega_rad_s - w) <= cfg.max_turn_accel_rad_s2 * 0.25 + 1e-12);
      }
      v = c.v_mps, w = c.omega_rad_s;
    }
  }
}

TEST_CASE("FollowController: bad time, bad observations, config validation, no allocation",
          "[follow_controller]") {
  auto ctl = make();
  World w;
  w.tx = 3.0;
  for (int k = 0; k < 30; ++k) (void)ctl.update(k * kDt, w.observe(k * kDt));
  REQUIRE(ctl.v_mps() > 0);
  const auto e = ctl.update(std::nan(""), w.observe(1.0));
  CHECK(e.state == FollowState::InvalidTime);
  CHECK(e.stopped);
  const auto r = ctl.update(1.1, FollowTargetd{-1.0, 0.0, 1.1});
  CHECK(r.observation_rejected);
  CHECK_FALSE(r.observation_used);
  const auto q = ctl.update(1.2, FollowTargetd{2.0, std::nan(""), 1.2});
  CHECK(q.observation_rejected);

  pfollow::FollowControllerConfigd bad;
  bad.distance_m = 0;
  CHECK(bad.validate() == pfollow::FollowConfigError::InvalidDistance);
  bad = {};
  bad.max_accel_mps2 = 0;
  CHECK(bad.validate() == pfollow::FollowConfigError::InvalidAccelLimits);
  bad = {};
  bad.target_timeout_s = std::numeric_limits<double>::infinity();
  CHECK(bad.validate() == pfollow::FollowConfigError::InvalidTimeout);
  bad = {};
  bad.distance_ki = -1;
  CHECK(bad.validate() == pfollow::FollowConfigError::InvalidGains);
  CHECK_FALSE(pfollow::FollowControllerd::create(bad));
  CHECK(pfollow::FollowControllerd::create(bad).error() ==
        pfollow::FollowConfigError::InvalidGains);

  pfollow::test::AllocationCounter count;
  for (int k = 0; k < 100; ++k) (void)ctl.update(2 + k * kDt, w.observe(2 + k * kDt), 1.0);
  CHECK(count.allocations() == 0);
  static_assert(noexcept(ctl.update(0.0, std::nullopt, 0.0)));

  auto f = pfollow::FollowControllerf::create({});
  REQUIRE(f);
  const auto fc = f->update(0.0f, pfollow::FollowTargetf{2.0f, 0.1f, 0.0f});
  CHECK(fc.state == FollowState::Following);
}
