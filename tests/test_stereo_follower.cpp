// Tests for pfollow/stereo_follower.hpp: the pair step against closed-form geometry (bearings of a
// known point from the two pan axes), the flat / round choice against the triangulation functions
// themselves, the time-skew check, and the whole head on painted frames with linear LUTs.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "pfollow/stereo_follower.hpp"
#include "support/alloc_counter.hpp"
#include "support/linear_lut.hpp"
#include "support/paint.hpp"

namespace {

using pfollow::PtuTrackResultd;
using pfollow::PtuTrackStatus;
using pfollow::StereoStatus;
using pfollow::TargetShape;

constexpr double kBaseline = 0.30;

PtuTrackResultd tracking(double bearing_rad, double stamp_s, double spread_rad = 0.004) {
  PtuTrackResultd r;
  r.status = PtuTrackStatus::Tracking;
  r.bearing_rad = bearing_rad;
  r.spread_rad = spread_rad;
  r.stamp_s = stamp_s;
  return r;
}

pfollow::StereoConfigd rig(TargetShape shape = TargetShape::Round) {
  pfollow::StereoConfigd c;
  c.rig.baseline_m = kBaseline;
  c.shape = shape;
  return c;
}

}  // namespace

TEST_CASE("triangulate_pair: the distance and bearing of a known point (closed form)",
          "[stereo_follower]") {
  for (double x : {0.8, 1.5, 2.5, 4.0})
    for (double y : {-0.6, 0.0, 0.35}) {
      const double bl = std::atan2(y - kBaseline / 2, x), br = std::atan2(y + kBaseline / 2, x);
      const auto t = pfollow::triangulate_pair(rig(), tracking(bl, 1.0), tracking(br, 1.01));
      INFO("x " << x << " y " << y);
      REQUIRE(t.ok());
      CHECK(t.target.distance_m == Approx(std::hypot(x, y)).epsilon(1e-12));
      CHECK(t.target.bearing_rad == Approx(std::atan2(y, x)).margin(1e-12));
      CHECK(t.skew_s == Approx(0.01));
      CHECK(t.stamp_s == Approx(1.005));
      CHECK(t.left_tracking);
      CHECK(t.right_tracking);
    }
}

TEST_CASE("triangulate_pair: Round is triangulate(), Flat is triangulate_planar_target()",
          "[stereo_follower]") {
  const double bl = 0.02, br = 0.31;
  const auto round = pfollow::triangulate_pair(rig(TargetShape::Round), tracking(bl, 0, 0.01),
                                               tracking(br, 0, 0.012));
  const auto flat = pfollow::triangulate_pair(rig(TargetShape::Flat), tracking(bl, 0, 0.01),
                                              tracking(br, 0, 0.012));
  REQUIRE(round.ok());
  REQUIRE(flat.ok());
  const auto plain = pfollow::triangulate(rig().rig, bl, br);
  const auto planar = pfollow::triangulate_planar_target(rig().rig, bl, br, 0.01, 0.012);
  CHECK(round.target.distance_m == plain.distance_m);
  CHECK(round.uncorrected.distance_m == plain.distance_m);
  CHECK(flat.target.distance_m == planar.distance_m);
  CHECK(flat.uncorrected.distance_m == plain.distance_m);
  CHECK(flat.target.distance_m < plain.distance_m);  // the correction shortens a flat target
}

TEST_CASE("triangulate_pair: frames too far apart, a camera not tracking, rays that do not meet",
          "[stereo_follower]") {
  const double bl = -0.05, br = 0.05;
  auto c = rig();
  c.max_skew_s = 0.02;
  auto t = pfollow::triangulate_pair(c, tracking(bl, 1.0), tracking(br, 1.03));
  CHECK(t.status == StereoStatus::FramesTooFarApart);
  CHECK(t.skew_s == Approx(0.03));
  CHECK_FALSE(t.target.ok());
  t = pfollow::triangulate_pair(c, tracking(bl, std::nan("")), tracking(br, 1.0));
  CHECK(t.status == StereoStatus::FramesTooFarApart);
  c.max_skew_s = std::numeric_limits<double>::infinity();
  CHECK(pfollow::triangulate_pair(c, tracking(bl, 0), tracking(br, 5)).ok());

  PtuTrackResultd lost;
  lost.status = PtuTrackStatus::Lost;
  t = pfollow::triangulate_pair(rig(), lost, tracking(br, 0));
  CHECK(t.status == StereoStatus::NotTracking);
  CHECK_FALSE(t.left_tracking);
  CHECK(t.right_tracking);
  // Parallel or diverging rays.
  t = pfollow::triangulate_pair(rig(), tracking(0.1, 0), tracking(0.1, 0));
  CHECK(t.status == StereoStatus::TriangulationFailed);
  CHECK(t.target.status == pfollow::TriangulationStatus::RaysDoNotMeet);

  auto bad = rig();
  bad.max_skew_s = -1;
  CHECK(bad.validate() == pfollow::StereoConfigError::InvalidMaxSkew);
  bad = rig();
  bad.rig.baseline_m = 0;
  CHECK(bad.validate() == pfollow::StereoConfigError::InvalidRig);
}

TEST_CASE("StereoFollower::create names what is invalid: the rig, or which camera",
          "[stereo_follower]") {
  using pfollow::StereoConfigError;
  const auto lut = pfollow::test::linear_lut(320, 241, 0.0025);
  pfollow::PtuTrackerConfigd good, bad;
  bad.min_move_rad = -1;
  REQUIRE(bad.validate() != pfollow::PtuTrackerConfigError::Ok);
  auto broken_rig = rig();
  broken_rig.rig.baseline_m = 0;
  CHECK(pfollow::StereoFollowerd::create(broken_rig, good, lut, good, lut).error() ==
        StereoConfigError::InvalidRig);
  CHECK(pfollow::StereoFollowerd::create(rig(), bad, lut, good, lut).error() ==
        StereoConfigError::InvalidLeftCamera);
  CHECK(pfollow::StereoFollowerd::create(rig(), good, lut, bad, lut).error() ==
        StereoConfigError::InvalidRightCamera);
  const auto ok = pfollow::StereoFollowerd::create(rig(), good, lut, good, lut);
  CHECK(ok.has_value());
  CHECK(ok.error() == StereoConfigError::Ok);
}

TEST_CASE("StereoFollower: painted frames of both cameras give the target's distance",
          "[stereo_follower]") {
  constexpr int kW = 320, kH = 241, kBlobW = 21, kBlobH = 31;  // odd: integer centre row
  constexpr double kK = 0.0025, kCu = (kW - 1) / 2.0, kCv = (kH - 1) / 2.0;
  const double x = 2.0, y = 0.25;
  const double beta[2] = {std::atan2(y - kBaseline / 2, x), std::atan2(y + kBaseline / 2, x)};
  // Each blob sits at a whole pixel column u_i; the pose that puts it there: pan = beta + k (u -
  // cu).
  const int col[2] = {130, 190};
  pfollow::PanTiltd pose[2];
  pfollow::test::Canvas frames[2] = {{kW, kH, {90, 90, 90}}, {kW, kH, {90, 90, 90}}};
  const int y0 = static_cast<int>(kCv) - (kBlobH - 1) / 2;
  for (int i = 0; i < 2; ++i) {
    pose[i] = {beta[i] + kK * (col[i] - kCu), 0.0};
    frames[i].fill({col[i] - (kBlobW - 1) / 2, y0, kBlobW, kBlobH}, {30, 60, 210});
  }
  pfollow::PtuTrackerConfigd tc;
  auto head = pfollow::StereoFollowerd::create(rig(), tc, pfollow::test::linear_lut(kW, kH, kK), tc,
                                               pfollow::test::linear_lut(kW, kH, kK));
  REQUIRE(head);
  for (int i = 0; i < 2; ++i)
    REQUIRE(head->camera(i)
                .learn(frames[i].view(), {col[i] - 6, y0 + 5, 13, kBlobH - 10}, pose[i])
                .ok());
  pfollow::test::AllocationCounter count;
  const auto s = head->update(frames[0].view(), pose[0], 3.0, frames[1].view(), pose[1], 3.0);
  CHECK(count.allocations() == 0);
  REQUIRE(s.left.ok());
  REQUIRE(s.right.ok());
  CHECK(s.left.bearing_rad == Approx(beta[0]).epsilon(1e-12));
  CHECK(s.right.bearing_rad == Approx(beta[1]).epsilon(1e-12));
  REQUIRE(s.target.ok());
  CHECK(s.target.target.distance_m == Approx(std::hypot(x, y)).epsilon(1e-9));
  // Out of step: the right frame 0.1 s later is not triangulated.
  const auto late = head->update(frames[0].view(), pose[0], 4.0, frames[1].view(), pose[1], 4.1);
  CHECK(late.target.status == StereoStatus::FramesTooFarApart);
  CHECK(std::string(pfollow::to_string(late.target.status)) == "FramesTooFarApart");
}
