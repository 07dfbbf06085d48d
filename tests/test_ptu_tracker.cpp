// Tests for pfollow/ptu_tracker.hpp (and PtuLut::angle_per_pixel / bearing_offset_rad): one
// camera's tracking step on painted frames with a linear LUT, against the closed-form bearing
// pan - k (u - cu) + offset, the LUT's own centring move, the reverse query after a saccade, the
// pan sweep of a lost target, bad inputs and allocations.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "pfollow/ptu_tracker.hpp"
#include "support/alloc_counter.hpp"
#include "support/linear_lut.hpp"
#include "support/paint.hpp"

namespace {

using pfollow::PanTiltd;
using pfollow::PtuSearchPhase;
using pfollow::PtuTrackStatus;
using pfollow::Rect;
using pfollow::test::Canvas;

constexpr int kW = 320, kH = 241;  // odd: the centre row is a whole pixel
constexpr double kK = 0.002;       // rad per px
constexpr double kCu = (kW - 1) / 2.0, kCv = (kH - 1) / 2.0;
constexpr std::array<std::uint8_t, 3> kGrey{120, 125, 130}, kRed{200, 40, 30};

// A frame with a kBlobW x kBlobH red rectangle whose centre column is cu (integer + 0.5 steps).
constexpr int kBlobW = 31, kBlobH = 41;
Canvas frame_with_blob(int x0, int y0) {
  Canvas c(kW, kH, kGrey);
  c.fill({x0, y0, kBlobW, kBlobH}, kRed);
  return c;
}
double centre_of(int x0) {
  return x0 + (kBlobW - 1) / 2.0;
}

pfollow::PtuTrackerd make_tracker(pfollow::PtuTrackerConfigd cfg = {}) {
  auto t = pfollow::PtuTrackerd::create(cfg, pfollow::test::linear_lut(kW, kH, kK, 10));
  REQUIRE(t);
  return std::move(*t);
}

}  // namespace

TEST_CASE("PtuLut helpers: angle per pixel and the bearing offset, closed form on a linear LUT",
          "[ptu_tracker][ptu_lut]") {
  const auto lut = pfollow::test::linear_lut(kW, kH, kK, 10, {0.1, -0.05});
  for (double u : {0.0, 17.3, kCu, 318.0, 319.0})
    for (double v : {0.0, 100.5, 239.0}) {
      const auto q = lut.angle_per_pixel(u, v);
      REQUIRE(q.ok());
      CHECK(q.delta.pan_rad == Approx(kK).epsilon(1e-12));
      CHECK(q.delta.tilt_rad == Approx(kK).epsilon(1e-12));
    }
  CHECK(lut.angle_per_pixel(-1, 0).status == pfollow::LutStatus::OutsideGrid);
  CHECK(lut.angle_per_pixel(std::nan(""), 0).status == pfollow::LutStatus::NonFinite);
  // The LUT is 0 at the centre: the offset is -reference.pan.
  CHECK(lut.bearing_offset_rad() == Approx(-0.1).margin(1e-15));
}

TEST_CASE("PtuTracker: bearing, spread and command of a tracked blob", "[ptu_tracker]") {
  pfollow::PtuTrackerConfigd cfg;
  cfg.bearing_offset_rad = 0.03;
  cfg.predict_next_window = true;
  auto t = make_tracker(cfg);
  const int x0 = 60, y0 = static_cast<int>(kCv) - (kBlobH - 1) / 2;  // centred in v: tilt move 0
  const Canvas f = frame_with_blob(x0, y0);
  const PanTiltd read{0.2, 0.0};
  REQUIRE(t.learn(f.view(), {x0 + 5, y0 + 5, kBlobW - 10, kBlobH - 10}, read).ok());
  const auto r = t.update(f.view(), read, 1.0);
  REQUIRE(r.status == PtuTrackStatus::Tracking);
  const double u = centre_of(x0);
  CHECK(r.blob.u == Approx(u));
  // Closed form: bearing = pan - k (u - cu) + offset.
  CHECK(r.bearing_rad == Approx(read.pan_rad - kK * (u - kCu) + 0.03).epsilon(1e-12));
  // Spread: sigma_u of a uniform 31-px run, times k.
  CHECK(r.spread_rad == Approx(std::sqrt((kBlobW * kBlobW - 1) / 12.0) * kK).epsilon(1e-9));
  // Command: the LUT's centring move from the read-back pose.
  const auto q = t.lut().centring_move(r.blob.u, r.blob.v, read);
  REQUIRE(r.has_command);
  CHECK(r.command.pan_rad == Approx(read.pan_rad + q.delta.pan_rad).epsilon(1e-12));
  CHECK(q.delta.pan_rad == Approx(-kK * (u - kCu)).epsilon(1e-12));  // level: exact
  CHECK(r.command.tilt_rad == Approx(read.tilt_rad + q.delta.tilt_rad).margin(1e-12));
  CHECK(r.stamp_s == 1.0);
  CHECK(r.lost_s == 0.0);
  CHECK(r.search == PtuSearchPhase::None);
  // The next window holds the present window and the blob's expected place after the move.
  CHECK(r.next_window.contains(t.clut().search_window()));
  CHECK(r.next_window.contains(static_cast<int>(kCu), static_cast<int>(kCv)));
}

TEST_CASE("PtuTracker: commands are clamped to the unit's range; small moves are not sent",
          "[ptu_tracker]") {
  pfollow::PtuTrackerConfigd cfg;
  cfg.range = {-0.1, 0.1, -0.2, 0.2};
  auto t = make_tracker(cfg);
  const int y0 = static_cast<int>(kCv) - (kBlobH - 1) / 2;
  const Canvas f = frame_with_blob(20, y0);  // far left: wants a large positive pan
  REQUIRE(t.learn(f.view(), {25, y0 + 5, kBlobW - 10, kBlobH - 10}, {0.05, 0}).ok());
  const auto r = t.update(f.view(), {0.05, 0}, 0);
  REQUIRE(r.ok());
  CHECK(r.command.pan_rad == 0.1);

  pfollow::PtuTrackerConfigd quiet;
  quiet.min_move_rad = 0.01;
  auto q = make_tracker(quiet);
  const int xc = static_cast<int>(kCu) - (kBlobW - 1) / 2;  // centred: the move is ~0
  const Canvas g = frame_with_blob(xc, y0);
  REQUIRE(q.learn(g.view(), {xc + 5, y0 + 5, kBlobW - 10, kBlobH - 10}, {}).ok());
  const auto s = q.update(g.view(), {}, 0);
  REQUIRE(s.ok());
  CHECK_FALSE(s.has_command);
}

TEST_CASE("PtuTracker: the search window follows the unit's own motion (reverse query)",
          "[ptu_tracker]") {
  auto t = make_tracker();
  const int y0 = static_cast<int>(kCv) - (kBlobH - 1) / 2;
  const int x0 = 10;  // far from the centre: the 2x window around it does not reach the centre
  const Canvas f1 = frame_with_blob(x0, y0);
  REQUIRE(t.learn(f1.view(), {x0 + 5, y0 + 5, kBlobW - 10, kBlobH - 10}, {}).ok());
  const auto r1 = t.update(f1.view(), {}, 0);
  REQUIRE(r1.ok());
  REQUIRE(r1.has_command);
  // The unit executed the saccade: the blob is now at the image centre (linear LUT).
  const int xc = static_cast<int>(std::lround(kCu - (kBlobW - 1) / 2.0));
  const Canvas f2 = frame_with_blob(xc, y0);
  const Rect before = t.clut().search_window();
  CHECK_FALSE(before.contains(static_cast<int>(kCu), static_cast<int>(kCv)));
  const auto r2 = t.update(f2.view(), r1.command, 1.0 / 30);
  REQUIRE(r2.status == PtuTrackStatus::Tracking);
  CHECK(r2.blob.u == Approx(centre_of(xc)));
  // Without the prediction the same frame is lost (the window stayed at the old place).
  auto u = make_tracker();
  REQUIRE(u.learn(f1.view(), {x0 + 5, y0 + 5, kBlobW - 10, kBlobH - 10}, {}).ok());
  REQUIRE(u.update(f1.view(), {}, 0).ok());
  u.forget_position();
  CHECK(u.update(f2.view(), r1.command, 1.0 / 30).status == PtuTrackStatus::Lost);
}

TEST_CASE("PtuTracker: a lost target starts a bounded pan sweep towards its side, then gives up",
          "[ptu_tracker]") {
  pfollow::PtuTrackerConfigd cfg;
  cfg.search.enabled = true;
  cfg.search.start_after_s = 0.5;
  cfg.search.pan_amplitude_rad = 0.4;
  cfg.search.period_s = 2.0;
  cfg.search.max_duration_s = 3.0;
  cfg.range = {-0.5, 0.5, -0.4, 0.4};
  auto t = make_tracker(cfg);
  const int y0 = static_cast<int>(kCv) - (kBlobH - 1) / 2;
  const Canvas f = frame_with_blob(40, y0);  // left half of the image
  const PanTiltd pose{0.3, 0.0};
  REQUIRE(t.learn(f.view(), {45, y0 + 5, kBlobW - 10, kBlobH - 10}, pose).ok());
  REQUIRE(t.update(f.view(), pose, 10.0).ok());
  const Canvas empty(kW, kH, kGrey);
  bool went_left_first = false, saw_sweep = false;
  double first_sign = 0;
  for (double dt = 0.1; dt < 5.0; dt += 0.1) {
    const auto r = t.update(empty.view(), pose, 10.0 + dt);
    REQUIRE(r.status == PtuTrackStatus::Lost);
    CHECK(r.lost_s == Approx(dt));
    if (dt < 0.5 - 1e-9) {
      CHECK(r.search == PtuSearchPhase::None);
      CHECK_FALSE(r.has_command);
    } else if (dt < 3.5 - 1e-9) {
      REQUIRE(r.search == PtuSearchPhase::Sweeping);
      REQUIRE(r.has_command);
      saw_sweep = true;
      // Within the amplitude about the last pose and within the unit's range.
      CHECK(std::abs(r.command.pan_rad - pose.pan_rad) <= 0.4 + 1e-12);
      CHECK(r.command.pan_rad <= 0.5);
      CHECK(r.command.tilt_rad == pose.tilt_rad);
      const double d = r.command.pan_rad - pose.pan_rad;
      if (first_sign == 0 && std::abs(d) > 1e-6) {
        first_sign = d;
        went_left_first = d > 0;  // blob was left of centre: positive pan first
      }
    } else {
      CHECK(r.search == PtuSearchPhase::GaveUp);
      REQUIRE(r.has_command);
      CHECK(r.command.pan_rad == pose.pan_rad);
    }
  }
  CHECK(saw_sweep);
  CHECK(went_left_first);
}

TEST_CASE("PtuTracker: bad inputs give a status and change nothing", "[ptu_tracker]") {
  auto t = make_tracker();
  const Canvas f = frame_with_blob(100, 100);
  CHECK(t.update(f.view(), {}, 0).status == PtuTrackStatus::NotLearned);
  REQUIRE(t.learn(f.view(), {105, 105, kBlobW - 10, kBlobH - 10}, {}).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Rect w0 = t.clut().search_window();
  CHECK(t.update(f.view(), {nan, 0}, 0).status == PtuTrackStatus::InvalidPose);
  CHECK(t.update(f.view(), {0, inf}, 0).status == PtuTrackStatus::InvalidPose);
  CHECK(t.update(f.view(), {0, 0}, nan).status == PtuTrackStatus::InvalidPose);
  CHECK(t.clut().search_window() == w0);
  const Canvas small(kW / 2, kH, kGrey);
  CHECK(t.update(small.view(), {}, 0).status == PtuTrackStatus::InvalidImage);
  CHECK(t.update(pfollow::ImageView{}, {}, 0).status == PtuTrackStatus::InvalidImage);
  // A Tracking result is finite everywhere.
  const auto r = t.update(f.view(), {0.1, 0.05}, 2.0);
  REQUIRE(r.ok());
  CHECK(std::isfinite(r.bearing_rad));
  CHECK(std::isfinite(r.spread_rad));
  CHECK(r.command.finite());
  // Config validation.
  pfollow::PtuTrackerConfigd bad;
  bad.bearing_offset_rad = nan;
  CHECK(bad.validate() == pfollow::PtuTrackerConfigError::InvalidBearingOffset);
  bad = {};
  bad.range.pan_min_rad = 1, bad.range.pan_max_rad = 0;
  CHECK(bad.validate() == pfollow::PtuTrackerConfigError::InvalidRange);
  bad = {};
  bad.search.period_s = 0;
  CHECK(bad.validate() == pfollow::PtuTrackerConfigError::InvalidSearch);
  bad = {};
  bad.tracker.search_scale = 0.5;
  CHECK(bad.validate() == pfollow::PtuTrackerConfigError::InvalidTracker);
  CHECK(pfollow::PtuTrackerd::create(bad, pfollow::test::linear_lut(kW, kH, kK)).error() ==
        pfollow::PtuTrackerConfigError::InvalidTracker);
  CHECK(std::string(pfollow::to_string(pfollow::PtuTrackStatus::OutsideLut)) == "OutsideLut");
}

TEST_CASE("PtuTracker: update() does not allocate", "[ptu_tracker][alloc]") {
  auto t = make_tracker();
  const Canvas f = frame_with_blob(100, 100);
  REQUIRE(t.learn(f.view(), {105, 105, kBlobW - 10, kBlobH - 10}, {}).ok());
  const Canvas empty(kW, kH, kGrey);
  pfollow::test::AllocationCounter count;
  PanTiltd pose{};
  for (int k = 0; k < 50; ++k) {
    const auto r = t.update(k % 7 == 6 ? empty.view() : f.view(), pose, k / 30.0);
    if (r.has_command) pose = r.command;
  }
  CHECK(count.allocations() == 0);
  const pfollow::ImageView img = f.view();
  static_assert(noexcept(t.update(img, pose, 0.0)));
}
