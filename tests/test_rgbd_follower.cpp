// Tests for pfollow/rgbd_follower.hpp on painted RGB-D frames (tests/support/rgbd_person.hpp):
// "Get Sample" on one person, then "Follow me" with a second one in other clothes; the target's
// column, depth and bearing against the painted geometry (closed form), the decision against the
// steering rule applied to those numbers, the serial form and the wheel speeds of the decision, the
// player index given or voted, bad frames, and no allocation per frame.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstdint>

#include "pfollow/rgbd_follower.hpp"
#include "support/alloc_counter.hpp"
#include "support/rgbd_person.hpp"

namespace {

using pfollow::RgbdFollowerMode;
using pfollow::RgbdStepStatus;
using pfollow::test::PaintedPerson;
using pfollow::test::RgbdScene;

constexpr int kW = 160, kH = 120;

pfollow::RgbdFollowerConfigd config() {
  pfollow::RgbdFollowerConfigd c;
  c.identifier.sample_frames = 20;
  c.identifier.min_clothing_samples = 10;
  c.identifier.body.min_samples = 10;
  return c;
}

struct Frame {
  RgbdScene scene{kW, kH, config().horizontal_fov_rad};
  std::array<pfollow::Skeletond, 2> skeletons{};
  std::array<std::uint8_t, 2> players{};
  int count = 0;
  void add(const PaintedPerson& p) {
    skeletons[static_cast<std::size_t>(count)] = scene.add(p);
    players[static_cast<std::size_t>(count)] = static_cast<std::uint8_t>(p.player);
    ++count;
  }
  [[nodiscard]] pfollow::RgbdFrameViewd view(bool with_players, double t) const {
    pfollow::RgbdFrameViewd v;
    v.colour = scene.colour();
    v.depth_packed = scene.depth();
    v.skeletons = skeletons.data();
    v.skeleton_count = count;
    v.player_index = with_players ? players.data() : nullptr;
    v.stamp_s = t;
    return v;
  }
};

const PaintedPerson kTarget{-0.5, 2.6, 1.78, {200, 40, 40}, {40, 40, 160}, 2, 11};
const PaintedPerson kOther{0.6, 3.2, 1.62, {40, 170, 60}, {200, 200, 60}, 5, 22};

}  // namespace

TEST_CASE("RgbdFollower: sample one person, then follow them beside another (closed form)",
          "[rgbd_follower]") {
  auto f = pfollow::RgbdFollowerd::create(config(), kW, kH);
  REQUIRE(f);
  Frame alone;
  alone.add(kTarget);
  f->begin_sampling();
  CHECK(f->mode() == RgbdFollowerMode::Sampling);
  for (int k = 0; k < 20; ++k) {
    const auto r = f->update(alone.view(true, k / 30.0));
    REQUIRE(r.status == RgbdStepStatus::Ok);
    CHECK(r.player_of_skeleton[0] == kTarget.player);
    CHECK(r.wheel_setpoints.left_mps == 0.0);
  }
  REQUIRE(f->finish_sampling().ok());
  REQUIRE(f->follow());

  for (const bool with_players : {true, false}) {
    Frame two;
    two.add(kOther);   // slot 0: the other person
    two.add(kTarget);  // slot 1: the target
    pfollow::RgbdStepResultd r;
    for (int k = 0; k < 15; ++k) r = f->update(two.view(with_players, 1 + k / 30.0));
    INFO("player index " << (with_players ? "given" : "voted"));
    REQUIRE(r.status == RgbdStepStatus::Ok);
    CHECK(r.mode == RgbdFollowerMode::Following);
    CHECK(r.player_of_skeleton[0] == kOther.player);
    CHECK(r.player_of_skeleton[1] == kTarget.player);
    REQUIRE(r.has_target());
    CHECK(r.target_skeleton == 1);
    CHECK(r.target_player == kTarget.player);
    // Column: the centroid of the painted silhouette; depth: its painted depth.
    const pfollow::Rect sil = two.scene.silhouette(kTarget);
    CHECK(r.target_u_px == Approx(sil.x + (sil.width - 1) / 2.0).margin(1e-9));
    CHECK(r.target_distance_m == Approx(kTarget.depth_m).margin(1e-3));
    // Bearing of that column, REP-103 (left positive): the target is on the left.
    const double bearing = std::atan((two.scene.cu() - r.target_u_px) / two.scene.focal_px());
    CHECK(r.target_bearing_rad == Approx(bearing).margin(1e-12));
    CHECK(r.target_bearing_rad > 0);
    // Nothing but the wall in the obstacle window (the other person is on the far side).
    CHECK(r.obstacle_depth_m == Approx(3.9).margin(1e-3));
    // The decision is the thirds rule on these numbers; its serial form and wheel speeds.
    pfollow::SteeringInputd in;
    in.image_width_px = kW;
    in.target_u_px = r.target_u_px;
    in.target_distance_m = r.target_distance_m;
    in.obstacle_depth_m = r.obstacle_depth_m;
    const auto expect = pfollow::steer(config().steering, in, {r.decision.third, r.decision.band});
    CHECK(r.decision.command == expect.command);
    CHECK(r.serial.view() == pfollow::encode_serial(r.decision.command).view());
    const auto w = pfollow::steering_wheel_speeds(r.decision, config().speeds);
    CHECK(r.wheel_setpoints.left_mps == w.left_mps);
    CHECK(r.wheel_setpoints.right_mps == w.right_mps);
  }
  f->stop();
  Frame two;
  two.add(kOther);
  two.add(kTarget);
  const auto idle = f->update(two.view(true, 3.0));
  CHECK(idle.mode == RgbdFollowerMode::Idle);
  CHECK(idle.wheel_setpoints.left_mps == 0.0);
  CHECK(idle.decision.command == pfollow::SteeringCommand::Stop);
}

TEST_CASE("RgbdFollower: bad frames give InvalidFrame and Stop; configs say why",
          "[rgbd_follower]") {
  auto f = pfollow::RgbdFollowerd::create(config(), kW, kH);
  REQUIRE(f);
  Frame one;
  one.add(kTarget);
  auto v = one.view(true, 0);
  v.colour.width = kW - 1;
  CHECK(f->update(v).status == RgbdStepStatus::InvalidFrame);
  v = one.view(true, 0);
  v.colour.format = pfollow::PixelFormat::Gray8;
  CHECK(f->update(v).status == RgbdStepStatus::InvalidFrame);
  v = one.view(true, 0);
  v.skeletons = nullptr;
  CHECK(f->update(v).status == RgbdStepStatus::InvalidFrame);
  v = one.view(true, 0);
  v.depth_packed = {};
  const auto r = f->update(v);
  CHECK(r.status == RgbdStepStatus::InvalidFrame);
  CHECK(r.decision.command == pfollow::SteeringCommand::Stop);
  // A player index outside 1..6 falls back to the vote.
  std::array<std::uint8_t, 2> wrong{9, 0};
  v = one.view(true, 0);
  v.player_index = wrong.data();
  CHECK(f->update(v).player_of_skeleton[0] == kTarget.player);
  CHECK_FALSE(f->follow());  // not sampled

  auto c = config();
  c.horizontal_fov_rad = 0;
  CHECK(c.validate() == pfollow::RgbdFollowerConfigError::InvalidFieldOfView);
  c = config();
  c.obstacle_rows_fraction = -1;
  CHECK(c.validate() == pfollow::RgbdFollowerConfigError::InvalidObstacleWindow);
  CHECK(pfollow::RgbdFollowerd::create(config(), 5000, 10).error() ==
        pfollow::RgbdFollowerConfigError::InvalidImageSize);
  CHECK(pfollow::RgbdFollowerd::create(config(), 0, 10).error() ==
        pfollow::RgbdFollowerConfigError::InvalidImageSize);
  c = config();
  c.horizontal_fov_rad = 0;
  CHECK(pfollow::RgbdFollowerd::create(c, 640, 480).error() ==
        pfollow::RgbdFollowerConfigError::InvalidFieldOfView);
  CHECK(pfollow::RgbdFollowerd::create(config(), 640, 480).error() ==
        pfollow::RgbdFollowerConfigError::Ok);
}

TEST_CASE("RgbdFollower: update() does not allocate", "[rgbd_follower][alloc]") {
  auto f = pfollow::RgbdFollowerd::create(config(), kW, kH);
  REQUIRE(f);
  Frame one;
  one.add(kTarget);
  Frame two;
  two.add(kOther);
  two.add(kTarget);
  f->begin_sampling();
  for (int k = 0; k < 20; ++k) (void)f->update(one.view(true, k / 30.0));
  REQUIRE(f->finish_sampling().ok());
  REQUIRE(f->follow());
  pfollow::test::AllocationCounter count;
  for (int k = 0; k < 30; ++k) (void)f->update(two.view(k % 2 == 0, 1 + k / 30.0));
  CHECK(count.allocations() == 0);
  const auto fv = one.view(true, 0);
  pfollow::RgbdFollowerd& ref = *f;
  static_assert(noexcept(ref.update(fv)));
}
