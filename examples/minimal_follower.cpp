/// @file
/// The loop a robot team writes: its own frame and body types, pfollow's RGB-D step ([P2]), the
/// follow controller and the wheel loop. The sensor is a stand-in (one painted person); the base
/// prints its commands.
#include <cstdio>
#include <vector>

#include "common/fake_person.hpp"
#include "pfollow/pfollow.hpp"

struct MyFrame {  // the robot's own types
  std::vector<unsigned char> rgb;
  std::vector<unsigned short> depth;
  float joint_xyz[20][3], joint_uv[20][2];
  int width = 160, height = 120;
};

int main() {
  pfollow::RgbdFollowerConfigd cfg;
  cfg.identifier.sample_frames = 20, cfg.identifier.min_clothing_samples = 10;
  cfg.identifier.body.min_samples = 10;
  auto follower = pfollow::RgbdFollowerd::create(cfg, 160, 120);
  auto controller = pfollow::FollowControllerd::create({});
  auto wheels = pfollow::WheelSpeedLoopd::create({});
  if (!follower || !controller || !wheels) return 1;
  const pfollow::DiffDriveConfigd base{0.40, 1.0};  // track width, wheel speed limit
  MyFrame f;
  pfollow::Skeletond body;
  const std::uint8_t player = 1;  // the body tracker's player index of the body
  follower->begin_sampling();     // "Get Sample"
  for (int k = 0; k < 90; ++k) {
    const double t = k / 30.0;
    pfollow::examples::fake_person_frame(t, f.width, f.height, f.rgb, f.depth, f.joint_xyz,
                                         f.joint_uv);
    for (int j = 0; j < 20; ++j)  // adapt the robot's own body type
      body.set(static_cast<pfollow::Joint>(j),
               {f.joint_xyz[j][0], f.joint_xyz[j][1], f.joint_xyz[j][2]},
               {f.joint_uv[j][0], f.joint_uv[j][1]}, pfollow::TrackingState::Tracked);
    pfollow::RgbdFrameViewd view;
    view.colour =
        pfollow::ImageView::packed(f.rgb.data(), f.width, f.height, pfollow::PixelFormat::Rgb8);
    view.depth_packed = pfollow::DepthView{f.depth.data(), f.width, f.height, f.width * 2};
    view.skeletons = &body, view.skeleton_count = 1, view.player_index = &player, view.stamp_s = t;
    const auto r = follower->update(view);
    if (r.mode == pfollow::RgbdFollowerMode::Sampling && r.samples >= cfg.identifier.sample_frames)
      (void)follower->finish_sampling(), (void)follower->follow();  // "Follow me"
    std::optional<pfollow::FollowTargetd> target;
    if (r.has_target())
      target = pfollow::FollowTargetd{r.target_distance_m, r.target_bearing_rad, t};
    const auto cmd = controller->update(t, target, r.obstacle_depth_m);
    const auto set = pfollow::wheel_setpoints(base, cmd.v_mps, cmd.omega_rad_s);
    const auto duty = wheels->update(set, {0.0, 0.0}, 1 / 30.0);  // measured: the encoders
    if (k % 15 == 14)
      std::printf("t %.2f s  %-9s %-9s v %.2f m/s  omega %+.2f rad/s  duty %.2f %.2f  serial %s\n",
                  t, pfollow::to_string(r.mode), pfollow::to_string(cmd.state), cmd.v_mps,
                  cmd.omega_rad_s, duty.left, duty.right, std::string(r.serial.view()).c_str());
  }
  return 0;
}
