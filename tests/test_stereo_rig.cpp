// The rig of stereo_follower --source hw (examples/common/stereo_rig.hpp): rig files (every error
// names the file and the field), the devices opened and checked against emulators (two EVI-D100s,
// one on a pty and one over UDP, the duty base on a pty, cameras from image folders), and the built
// binary end to end: `check`, `follow` until the recorded frames end, a device that does not
// answer (exit 3 naming it and the call) and a bad rig file (exit 2 naming it and the field).
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/stereo_rig.hpp"
#include "pfollow/opencv/ptu_lut_io.hpp"
#include "scenarios/stereo_lut_files.hpp"
#include "scenarios/stereo_scenarios.hpp"
#include "support/base_emulator.hpp"
#include "support/visca_emulator.hpp"

namespace {

namespace ex = pfollow::examples;
namespace fs = std::filesystem;
using pfollow::drivers::DeviceStatus;
using pfollow::test::BaseEmulator;
using pfollow::test::ViscaEmulator;

fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("pfollow_rig_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

/// `n` 640 x 480 frames: a grey hallway with a blue shirt in the middle.
std::string write_frames(const fs::path& dir, int n) {
  fs::create_directories(dir);
  for (int k = 0; k < n; ++k) {
    cv::Mat m(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
    cv::rectangle(m, cv::Rect(260, 160, 120, 170), cv::Scalar(200, 60, 20), cv::FILLED);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%03d.png", k);
    cv::imwrite((dir / name).string(), m);
  }
  return "folder:" + dir.string();
}

const char* const kRig =
    "%YAML:1.0\n---\nbaseline_m: 0.30\nleft:\n  ptu_baud: 9600\nright:\n  ptu_framing: \"header\"\n"
    "base:\n  baud: 115200\n  track_width_m: 0.40\n";

/// The emulated rig: both PTUs, the base, folder cameras.
struct Bench {
  ViscaEmulator left{ViscaEmulator::Link::Pty};
  ViscaEmulator right{ViscaEmulator::Link::UdpHeader};
  BaseEmulator base{BaseEmulator::Config{}};
  fs::path dir;
  std::string rig_file, cameras[2];
  explicit Bench(const std::string& name, int frames = 4) : dir(scratch(name)) {
    rig_file = write(dir / "rig.yaml", kRig);
    cameras[0] = write_frames(dir / "left", frames);
    cameras[1] = write_frames(dir / "right", frames);
  }
  [[nodiscard]] std::string right_spec() const {
    return "udp:127.0.0.1:" + std::to_string(right.port());
  }
  ex::RigFile rig() const {
    std::string e;
    auto r = ex::load_rig_file(rig_file, e);
    REQUIRE(r);
    r->side[0].camera = cameras[0];
    r->side[1].camera = cameras[1];
    r->side[0].ptu = left.device_path();
    r->side[1].ptu = right_spec();
    r->base.device = base.device_path();
    return *r;
  }
  ~Bench() { fs::remove_all(dir); }
};

#ifdef PFOLLOW_STEREO_FOLLOWER
/// Both cameras' model LUTs (20 px grid) in `dir`, under the names stereo_follower loads.
std::string write_luts(const fs::path& dir) {
  const auto specs = pfollow::sim::stereo_camera_specs();
  fs::create_directories(dir);
  for (std::size_t i = 0; i < 2; ++i)
    REQUIRE(pfollow::opencv::save_lut_yaml((dir / ex::kStereoLutFile[i]).string(),
                                           *ex::model_lut(specs[i].model, 20),
                                           specs[i].name) == pfollow::opencv::LutFileStatus::Ok);
  return dir.string();
}

/// Runs the binary; returns its exit code, `out` its stdout + stderr.
int run_binary(const std::string& args, std::string& out) {
  const std::string cmd = std::string(PFOLLOW_STEREO_FOLLOWER) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 512> buf{};
  out.clear();
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}
#endif

}  // namespace

TEST_CASE("rig file: defaults, every field read, errors name the file and the field") {
  const fs::path dir = scratch("file");
  std::string e;
  const auto shipped = ex::load_rig_file(PFOLLOW_SOURCE_DIR "/examples/config/stereo_rig.yaml", e);
  INFO(e);
  REQUIRE(shipped);
  CHECK(shipped->baseline_m == 0.30);
  CHECK(shipped->side[0].camera == "/dev/video0");
  CHECK(shipped->side[1].ptu == "/dev/ttyUSB1");
  CHECK(shipped->side[0].ptu_baud == 9600);
  CHECK(shipped->base.device == "/dev/ttyUSB2");
  CHECK(shipped->base.watchdog_ms == 300);

  const std::string d30 = write(dir / "d30.yaml",
                                "%YAML:1.0\n---\nbaseline_m: 0.5\nright:\n  ptu_mode: \"d30\"\n  "
                                "ptu_framing: \"raw\"\n  width: 320\n");
  const auto r = ex::load_rig_file(d30, e);
  REQUIRE(r);
  CHECK(r->baseline_m == 0.5);
  CHECK(r->side[1].ptu_mode == pfollow::drivers::visca::PositionMode::D30Compatible);
  CHECK(r->side[1].ptu_framing == pfollow::drivers::visca::IpFraming::Raw);
  CHECK(r->side[1].width_px == 320);
  CHECK(r->side[0].width_px == 640);

  struct Bad {
    const char* text;
    const char* message;
  };
  const Bad bad[] = {
      {"%YAML:1.0\n---\nheight_m: 1.0\n", "baseline_m: missing"},
      {"%YAML:1.0\n---\nbaseline_m: \"wide\"\n", "baseline_m: not a number"},
      {"%YAML:1.0\n---\nbaseline_m: -1\n", "baseline_m: must be in [0.01, 10], got -1"},
      {"%YAML:1.0\n---\nbaseline_m: 0.3\nleft:\n  ptu_baud: 1234\n",
       "left.ptu_baud: must be one of"},
      {"%YAML:1.0\n---\nbaseline_m: 0.3\nright:\n  ptu_mode: \"d70\"\n",
       "right.ptu_mode: must be evi-d100 or d30, got 'd70'"},
      {"%YAML:1.0\n---\nbaseline_m: 0.3\nbase:\n  track_width_m: 0\n", "base.track_width_m"},
      {"%YAML:1.0\n---\nbaseline_m: 0.3\nleft: 3\n", "left: not a map"},
      {"baseline_m: [\n", "not a readable YAML rig file"},
  };
  int k = 0;
  for (const Bad& b : bad) {
    const std::string path = write(dir / ("bad" + std::to_string(k++) + ".yaml"), b.text);
    CAPTURE(b.text);
    CHECK_FALSE(ex::load_rig_file(path, e));
    CHECK(e.find(path) == 0);
    CHECK(e.find(b.message) != std::string::npos);
  }
  CHECK_FALSE(ex::load_rig_file((dir / "none.yaml").string(), e));
  CHECK(e.find("none.yaml: cannot open the rig file") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("rig: every device opened and checked against the emulators") {
  Bench bench("check");
  ex::HardwareRig rig;
  std::string lines;
  const auto print = [&lines](const std::string& l) { lines += l + "\n"; };
  const auto f = rig.open(bench.rig(), print);
  INFO(lines << (f ? f->describe() : ""));
  REQUIRE_FALSE(f);
  CHECK(lines.find("left camera: image folder") != std::string::npos);
  CHECK(lines.find("640 x 480") != std::string::npos);
  CHECK(lines.find("left ptu: VISCA on /dev/pts/") != std::string::npos);
  CHECK(lines.find("right ptu: VISCA on udp:127.0.0.1:") != std::string::npos);
  CHECK(lines.find("base: /dev/pts/") != std::string::npos);
  const auto c = ex::check_rig(rig, 2.0 * M_PI / 180.0, print);
  INFO(lines << (c ? c->describe() : ""));
  REQUIRE_FALSE(c);
  // Each unit moved 2 deg (28.8 counts) and back; the base got its stop.
  CHECK(bench.left.count("move") == 2);
  CHECK(bench.right.count("move") == 2);
  CHECK(bench.left.head_counts().first == Approx(0).margin(0.5));
  CHECK(lines.find("left ptu: moved pan +2.00 deg to 2.01 deg and back to 0.00 deg (ok)") !=
        std::string::npos);
  CHECK(bench.base.lines().back() == "S");
  // A unit gone: the check names it and the call.
  bench.right.stop();
  const auto gone = ex::check_rig(rig, 2.0 * M_PI / 180.0, print);
  REQUIRE(gone);
  CHECK(gone->device == "right ptu");
  CHECK(gone->status == DeviceStatus::Disconnected);
}

#ifdef PFOLLOW_STEREO_FOLLOWER
TEST_CASE("stereo_follower --source hw end to end against the emulators") {
  Bench bench("binary", 8);
  const std::string devices = " --source hw --rig " + bench.rig_file + " --left-camera " +
                              bench.cameras[0] + " --right-camera " + bench.cameras[1] +
                              " --left-ptu " + bench.left.device_path() + " --right-ptu " +
                              bench.right_spec() + " --base " + bench.base.device_path() +
                              " --out " + (bench.dir / "out").string();
  std::string out;

  SECTION("check: every device, each unit moved and back, exit 0") {
    const int rc = run_binary("check" + devices, out);
    INFO(out);
    CHECK(rc == 0);
    CHECK(out.find("right camera: image folder") != std::string::npos);
    CHECK(out.find("right ptu: moved pan +2.00 deg") != std::string::npos);
    CHECK(out.find("check passed") != std::string::npos);
    CHECK(bench.left.count("move") == 2);
    CHECK(bench.right.count("move") == 2);
  }

  SECTION("follow: LUTs loaded, colour learned, followed until the frames end, base stopped") {
    const std::string lut_dir = write_luts(bench.dir / "luts");
    const int rc = run_binary("follow" + devices + " --lut-dir " + lut_dir, out);
    INFO(out);
    CHECK(rc == 0);
    CHECK(out.find("following ended") != std::string::npos);
    CHECK(out.find("7 frames, 7 with a distance") != std::string::npos);
    CHECK(out.find("left camera: the recorded stream ended; base stopped") != std::string::npos);
    CHECK(bench.left.count("move") >= 1);  // the heads pointed at the person
    CHECK(bench.base.commands() > 7);      // duties every frame
    CHECK(bench.base.lines().back() == "S");
  }

  SECTION("a camera that fails mid-run (an unreadable frame): exit 3 naming it, base stopped") {
    const std::string lut_dir = write_luts(bench.dir / "luts");
    write(bench.dir / "right" / "frame_004.png", "not a PNG");  // as a camera unplugged mid-run
    const int rc = run_binary("follow" + devices + " --lut-dir " + lut_dir, out);
    INFO(out);
    CHECK(rc == 3);
    CHECK(out.find("right camera") != std::string::npos);
    CHECK(out.find("frame_004.png") != std::string::npos);
    CHECK(bench.base.lines().back() == "S");
  }

  SECTION("a unit that does not answer: exit 3 naming it and the call, base stopped") {
    bench.right.set_silent(true);
    const int rc = run_binary("check" + devices, out);
    INFO(out);
    CHECK(rc == 3);
    CHECK(out.find("device failure, base stopped: right ptu: timeout (start: IF_Clear: no reply") !=
          std::string::npos);
  }

  SECTION("a rig file that is not there, or a bad field: exit 2 naming the file and the field") {
    int rc = run_binary("check --source hw --rig /nonexistent/pfollow_rig.yaml", out);
    CHECK(rc == 2);
    CHECK(out.find("--rig /nonexistent/pfollow_rig.yaml: cannot open the rig file") !=
          std::string::npos);
    const std::string bad =
        write(bench.dir / "bad.yaml", "%YAML:1.0\n---\nbaseline_m: 0.3\nleft:\n  ptu_baud: 7\n");
    rc = run_binary("check --source hw --rig " + bad, out);
    CHECK(rc == 2);
    CHECK(out.find(bad + ": left.ptu_baud: must be one of") != std::string::npos);
    rc = run_binary("check --source hw --rig " + bench.rig_file, out);  // no devices named
    CHECK(rc == 2);
    CHECK(out.find("left.camera: missing (or --left-camera)") != std::string::npos);
  }
}
#else
TEST_CASE("stereo_follower --source hw end to end (the examples are not built: skipped)") {
  WARN("stereo_follower is not built in this configuration; its end-to-end test is skipped");
}
#endif
