// Tests for pfollow/diff_drive.hpp: inverse and forward kinematics invert each other, the closed
// form of a turn on the spot and an arc, and the common scaling that keeps the path's curvature.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "pfollow/diff_drive.hpp"

TEST_CASE("diff drive: wheel set points and the body twist invert each other (closed form)",
          "[diff_drive]") {
  const pfollow::DiffDriveConfigd cfg{0.40};
  REQUIRE(cfg.valid());
  // Turn on the spot at 1 rad/s: the wheels at -+ w/2.
  auto w = pfollow::wheel_setpoints(cfg, 0.0, 1.0);
  CHECK(w.left_mps == Approx(-0.2));
  CHECK(w.right_mps == Approx(0.2));
  // An arc of radius R = v / omega: the wheels on radii R -+ w/2.
  const double v = 0.6, omega = 0.5, R = v / omega;
  w = pfollow::wheel_setpoints(cfg, v, omega);
  CHECK(w.left_mps == Approx(omega * (R - 0.2)));
  CHECK(w.right_mps == Approx(omega * (R + 0.2)));
  const auto t = pfollow::body_twist(cfg, w);
  CHECK(t.v_mps == Approx(v));
  CHECK(t.omega_rad_s == Approx(omega));
}

TEST_CASE("diff drive: set points beyond the wheel limit are scaled together", "[diff_drive]") {
  const pfollow::DiffDriveConfigd cfg{0.40, 1.0};
  const auto w = pfollow::wheel_setpoints(cfg, 1.2, 2.0);  // right wheel would be 1.6 m/s
  CHECK(std::max(std::abs(w.left_mps), std::abs(w.right_mps)) == Approx(1.0));
  const auto t = pfollow::body_twist(cfg, w);
  CHECK(t.omega_rad_s / t.v_mps == Approx(2.0 / 1.2));  // same curvature
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto z = pfollow::wheel_setpoints(cfg, nan, 0.0);
  CHECK(z.left_mps == 0.0);
  CHECK(z.right_mps == 0.0);
  const auto h = pfollow::wheel_setpoints(cfg, 1e308, 1e308);
  CHECK(std::isfinite(h.left_mps));
  CHECK(std::isfinite(h.right_mps));
  CHECK_FALSE(pfollow::DiffDriveConfigd{0.0}.valid());
  CHECK_FALSE(pfollow::DiffDriveConfigd{std::numeric_limits<double>::infinity()}.valid());
  CHECK_FALSE((pfollow::DiffDriveConfigd{0.4, 0.0}.valid()));
}
