// rgbd_follower on the real-robot drivers without the robot: `--source freenect` on fakenect
// (LD_LIBRARY_PATH names fakenect's folder, FAKENECT_PATH a folder written here) and `--base` on
// the H<pos># base emulator's pseudo-terminal (tests/support/base_emulator.hpp). Runs the binary
// (PFOLLOW_RGBD_FOLLOWER) as a child: `check`, a short follow, the base unplugged, the sensor
// silent, Ctrl-C, --record. Skips with the reason when fakenect is absent.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "drivers/recorded_rgbd.hpp"
#include "support/base_emulator.hpp"
#include "support/fakenect_writer.hpp"

using pfollow::SteeringCommand;
using pfollow::test::BaseEmulator;
using pfollow::test::FakenectWriter;

namespace {

struct Run {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr
};

bool have_fakenect() {
  if (std::filesystem::exists(std::string(PFOLLOW_FAKENECT_DIR) + "/libfreenect.so")) return true;
  WARN("fakenect not found in '" << PFOLLOW_FAKENECT_DIR
                                 << "': the rgbd_follower --source freenect runs are skipped");
  return false;
}

std::string tmp_dir(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("pfollow_rf_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

/// Runs rgbd_follower with `args` on the fakenect folder `folder`; `during(pid)` runs meanwhile.
template <typename During>
Run run_follower(const std::string& folder, std::vector<std::string> args, During&& during) {
  const std::string log = folder + ".log";
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    for (int i = 3; i < 1024; ++i) ::close(i);  // (the emulator's pty master must close for real)
    ::setenv("LD_LIBRARY_PATH", PFOLLOW_FAKENECT_DIR, 1);
    ::setenv("FAKENECT_PATH", folder.c_str(), 1);
    std::vector<char*> argv;
    std::string prog = PFOLLOW_RGBD_FOLLOWER;
    argv.push_back(prog.data());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(prog.c_str(), argv.data());
    ::_exit(127);
  }
  during(pid);
  int status = 0;
  ::waitpid(pid, &status, 0);
  Run r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  std::ifstream in(log);
  r.output.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return r;
}
Run run_follower(const std::string& folder, std::vector<std::string> args) {
  return run_follower(folder, std::move(args), [](pid_t) {});
}

/// A fakenect folder of `frames` frames at 30 fps (one image pair, hard-linked), accelerometer
/// counts (0, 790, 210) first.
std::string write_folder(const std::string& name, int frames) {
  FakenectWriter w(tmp_dir(name));
  w.accel(0, 790, 210, 0, 10.0, 1);
  cv::Mat raw(480, 640, CV_16UC1,
              cv::Scalar(pfollow::test::mm_to_raw11(2000, -0.0030711016, 3.3309495161)));
  w.depth_raw(raw, 10.0 + 1 / 30.0, 100);
  w.colour_bgr(cv::Mat(480, 640, CV_8UC3, cv::Scalar(30, 60, 90)), 10.0 + 1 / 30.0, 100);
  for (int k = 1; k < frames; ++k)
    w.repeat_frame(10.0 + (k + 1) / 30.0, static_cast<std::uint32_t>(100 + k));
  return w.dir();
}

BaseEmulator::Config steering_emu() {
  BaseEmulator::Config c;
  c.protocol = BaseEmulator::Protocol::Steering;
  c.watchdog_ms = 500;
  return c;
}

std::vector<std::string> common(const BaseEmulator& emu, const std::string& out) {
  return {"--source", "freenect:0",      "--rig", PFOLLOW_SOURCE_DIR "/examples/config/rig.yaml",
          "--base",   emu.device_path(), "--out", out};
}

/// Waits (up to 5 s) until the base has had `n` commands: the follower's loop is running.
void wait_for_commands(const BaseEmulator& emu, int n) {
  for (int i = 0; i < 500 && emu.commands() < n; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

int count(const std::vector<SteeringCommand>& v, SteeringCommand c) {
  return static_cast<int>(std::count(v.begin(), v.end(), c));
}

}  // namespace

TEST_CASE("check: frame sizes, accelerometer pitch beside the rig's, the base's stop", "[cli]") {
  if (!have_fakenect()) return;
  const std::string dir = write_folder("check", 5);
  BaseEmulator emu(steering_emu());
  std::vector<std::string> args = {"check"};
  for (auto& a : common(emu, dir + "_out")) args.push_back(a);
  const Run r = run_follower(dir, args);
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK(r.output.find("sensor fakenect replay (libfreenect device 0): colour 640x480, depth "
                      "640x480, 100.0 % of the pixels with a depth") != std::string::npos);
  CHECK(r.output.find("depth: raw 11-bit, converted to mm by the driver") != std::string::npos);
  // atan2(210, 790) = 14.9 deg; the rig says 0: the check warns.
  CHECK(r.output.find("accelerometer: raw 0 790 210 (819 per g), pitch +14.9 deg (rig +0.0 deg), "
                      "roll +0.0 deg") != std::string::npos);
  CHECK(
      r.output.find("warning: the accelerometer's pitch differs from the rig file's by 14.9 deg") !=
      std::string::npos);
  CHECK(r.output.find("base steering base " + emu.device_path() + ": port open, sent HS#") !=
        std::string::npos);
  CHECK(count(emu.steering_commands(), SteeringCommand::Stop) == 2);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir + "_out");
}

TEST_CASE("follow on fakenect: one H<pos># per frame, the base stopped at the end; --record",
          "[cli]") {
  if (!have_fakenect()) return;
  const std::string dir = write_folder("follow", 10);
  BaseEmulator emu(steering_emu());
  std::vector<std::string> args = {"follow", "--record", dir + "_rec"};
  for (auto& a : common(emu, dir + "_out")) args.push_back(a);
  const Run r = run_follower(dir, args);
  INFO(r.output);
  // No skeletons from libfreenect: Get Sample cannot finish; the replay's end ends the run.
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("the recording ended during Get Sample") != std::string::npos);
  // One H<pos># per frame the loop ran (all Stop: never Following), then the final stop.
  const auto at = r.output.find("summary: ");
  REQUIRE(at != std::string::npos);
  const int frames = std::atoi(r.output.c_str() + at + 9);
  CHECK(frames >= 5);  // of 10 (a loaded machine may drop some)
  const auto cmds = emu.steering_commands();
  CHECK(count(cmds, SteeringCommand::Stop) >= frames + 1);
  CHECK(count(cmds, SteeringCommand::Stop) == static_cast<int>(cmds.size()));
  CHECK(r.output.find("recorded") != std::string::npos);
  pfollow::drivers::RecordingError err{};
  std::string msg;
  const auto rec = pfollow::drivers::RecordedRgbdSource::open(dir + "_rec", err, msg);
  INFO(msg);
  REQUIRE(rec);
  CHECK(static_cast<int>(rec->frame_count()) == frames);
  pfollow::drivers::RgbdFrame f;
  REQUIRE(rec->grab(f) == pfollow::drivers::DeviceStatus::Ok);
  CHECK(f.depth_packed.cols == 640);
  const int mm = f.depth_packed.at<std::uint16_t>(240, 320) >> 3;
  CHECK(std::abs(mm - 2000) <= 7);  // half a raw step at 2 m (6.1 mm) + rounding
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir + "_out");
  std::filesystem::remove_all(dir + "_rec");
}

TEST_CASE("follow on fakenect: the base unplugged is exit 3 naming the base", "[cli]") {
  if (!have_fakenect()) return;
  const std::string dir = write_folder("unplug", 30);
  BaseEmulator emu(steering_emu());
  std::vector<std::string> args = {"follow"};
  for (auto& a : common(emu, dir + "_out")) args.push_back(a);
  const Run r = run_follower(dir, args, [&](pid_t) {
    wait_for_commands(emu, 3);
    emu.close_now();
  });
  INFO(r.output);
  CHECK(r.exit_code == 3);
  CHECK(r.output.find("device failure, base stopped: steering base " + emu.device_path() +
                      ": send_steering: device disconnected") != std::string::npos);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir + "_out");
}

TEST_CASE("follow on fakenect: a silent sensor is exit 3 naming it, the base stopped", "[cli]") {
  if (!have_fakenect()) return;
  FakenectWriter w(tmp_dir("silent"));
  w.accel(0, 819, 0, 0, 10.0, 1);
  w.depth_raw(cv::Mat(480, 640, CV_16UC1, cv::Scalar(900)), 10.03, 100);
  w.colour_bgr(cv::Mat(480, 640, CV_8UC3, cv::Scalar(30, 60, 90)), 10.03, 100);
  for (int i = 1; i <= 30; ++i) w.accel(0, 819, 0, 0, 10.03 + 0.05 * i, 1);  // 1.5 s, no frame
  BaseEmulator emu(steering_emu());
  std::vector<std::string> args = {"follow"};
  for (auto& a : common(emu, w.dir() + "_out")) args.push_back(a);
  const Run r = run_follower(w.dir(), args);
  INFO(r.output);
  CHECK(r.exit_code == 3);
  CHECK(r.output.find("device failure, base stopped: fakenect replay (libfreenect device 0): grab: "
                      "timeout") != std::string::npos);
  const auto cmds = emu.steering_commands();
  REQUIRE_FALSE(cmds.empty());
  CHECK(cmds.back() == SteeringCommand::Stop);
  std::filesystem::remove_all(w.dir());
  std::filesystem::remove_all(w.dir() + "_out");
}

TEST_CASE("follow on fakenect: Ctrl-C stops the base, exit 130", "[cli]") {
  if (!have_fakenect()) return;
  const std::string dir = write_folder("sigint", 30);
  BaseEmulator emu(steering_emu());
  std::vector<std::string> args = {"follow"};
  for (auto& a : common(emu, dir + "_out")) args.push_back(a);
  const Run r = run_follower(dir, args, [&](pid_t pid) {
    wait_for_commands(emu, 3);
    ::kill(pid, SIGINT);
  });
  INFO(r.output);
  CHECK(r.exit_code == 130);
  CHECK(r.output.find("interrupted (Ctrl-C or SIGTERM): base stopped") != std::string::npos);
  const auto cmds = emu.steering_commands();
  REQUIRE_FALSE(cmds.empty());
  CHECK(cmds.back() == SteeringCommand::Stop);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir + "_out");
}
