// Tests of the libfreenect Kinect v1 driver (examples/drivers/freenect_rgbd.hpp) on fakenect,
// libfreenect's replay library: this executable's run path names the fakenect folder, so the loader
// takes fakenect's libfreenect.so.0.5 instead of the real one. Folders are written from the
// simulator's RGB-D frames (tests/support/fakenect_writer.hpp). fakenect keeps its replay in
// globals and exit()s on some faults, so every replay runs in a child process (fork) that reports
// back through a pipe. Without fakenect every case prints why and passes without checking.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <csignal>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "drivers/freenect_rgbd.hpp"
#include "scenarios/rgbd_scenarios.hpp"
#include "sim/sim_rgbd.hpp"
#include "support/alloc_counter.hpp"
#include "support/fakenect_writer.hpp"

namespace drv = pfollow::drivers;
namespace sim = pfollow::sim;
using pfollow::test::FakenectWriter;
using pfollow::test::mm_to_raw11;

namespace {

struct ChildResult {
  bool exited = false;
  int exit_code = -1;
  int signal = 0;
  std::string output;  ///< what the child (and fakenect) printed to stdout
};

/// Runs `body` in a child with FAKENECT_PATH = `folder` (unset if empty); the child prints to
/// stdout, which is returned. The child ends with _exit(0) after body.
ChildResult in_child(const std::string& folder, const std::function<void()>& body) {
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  std::fflush(stdout);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(fds[0]);
    ::dup2(fds[1], 1);
    ::close(fds[1]);
    std::setvbuf(stdout, nullptr, _IONBF, 0);  // fakenect's messages survive its exit()
    if (folder.empty())
      ::unsetenv("FAKENECT_PATH");
    else
      ::setenv("FAKENECT_PATH", folder.c_str(), 1);
    body();
    std::fflush(stdout);
    ::_exit(0);
  }
  ::close(fds[1]);
  ChildResult r;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof buf)) > 0)
    r.output.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.exited = WIFEXITED(status);
  r.exit_code = r.exited ? WEXITSTATUS(status) : -1;
  r.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return r;
}

/// "key=value" lines of a child's output.
std::map<std::string, std::string> fields(const std::string& out) {
  std::map<std::string, std::string> m;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line))
    if (const auto eq = line.find('='); eq != std::string::npos)
      m[line.substr(0, eq)] = line.substr(eq + 1);
  return m;
}

bool have_fakenect() {
  if (drv::freenect_is_fakenect()) return true;
  WARN("fakenect not loaded (libfreenect comes from '"
       << pfollow::drivers::freenect_detail::library_path()
       << "'): the replay tests are skipped; install libfreenect-dev, whose fakenect folder the "
          "test's run path names");
  return false;
}

std::string tmp_dir(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("pfollow_fakenect_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

constexpr double kPeriodS = 1.0 / 30.0;

/// The simulator's frames (640 x 480, a person in view) and what it wrote to the folder.
struct SimRecording {
  std::vector<cv::Mat> depth_mm;  ///< CV_16UC1, the simulator's depth in mm (0 = none)
  std::vector<cv::Mat> bgr;
  std::vector<cv::Mat> raw;        ///< what went into the folder
  std::vector<cv::Mat> raw_exact;  ///< CV_64FC1, unrounded raw value (NaN where no reading)
};

SimRecording record_sim(FakenectWriter& w, int frames, std::int16_t ax, std::int16_t ay,
                        std::int16_t az) {
  pfollow::examples::FollowRgbdConfig cfg;
  sim::SimWorld world(sim::follow_walk_scene(cfg.scene), 7);
  sim::RgbdSensorSpec spec;  // 640 x 480, the Kinect's size
  sim::SimRgbdSensor sensor(world, spec, 8);
  SimRecording rec;
  const double t0 = 100.0;
  w.accel(ax, ay, az, 0, t0, 1);
  for (int k = 0; k < frames; ++k) {
    drv::RgbdFrame f;
    REQUIRE(sensor.grab(f) == drv::DeviceStatus::Ok);
    cv::Mat mm(480, 640, CV_16UC1), raw(480, 640, CV_16UC1), exact(480, 640, CV_64FC1);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const int d = f.depth_packed.at<std::uint16_t>(v, u) >> 3;
        double e = std::nan("");
        mm.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(d);
        raw.at<std::uint16_t>(v, u) =
            mm_to_raw11(d, drv::kRawToInvDepthA, drv::kRawToInvDepthB, &e);
        exact.at<double>(v, u) = d > 0 ? e : std::nan("");
      }
    const double t = t0 + (k + 1) * kPeriodS;
    const auto ts = static_cast<std::uint32_t>(1000 + k);
    w.depth_raw(raw, t, ts);
    w.colour_bgr(f.bgr, t, ts);
    rec.depth_mm.push_back(mm), rec.bgr.push_back(f.bgr.clone()), rec.raw.push_back(raw),
        rec.raw_exact.push_back(exact);
  }
  return rec;
}

/// The depth (mm) the model gives for a raw value r (not rounded).
double model_mm(double r) {
  return 1000.0 / (drv::kRawToInvDepthA * r + drv::kRawToInvDepthB);
}

drv::FreenectConfig quick_config() {
  drv::FreenectConfig c;
  c.start_timeout_s = 2.0;
  c.frame_timeout_s = 0.5;
  c.accel_period_s = 0.01;
  return c;
}

}  // namespace

TEST_CASE("raw11_to_mm: the disparity model, its range and its rounding", "[freenect]") {
  CHECK(drv::raw11_to_mm(2047) == 0);
  CHECK(drv::raw11_to_mm(1085) == 0);  // A 1085 + B < 0: beyond the model
  for (int mm : {500, 800, 1000, 2000, 3000, 4000, 6000}) {
    double exact = 0;
    const std::uint16_t r = mm_to_raw11(mm, drv::kRawToInvDepthA, drv::kRawToInvDepthB, &exact);
    const double step_mm = std::abs(model_mm(exact + 0.5) - model_mm(exact - 0.5));
    INFO("mm " << mm << " raw " << r << " step " << step_mm);
    CHECK(std::abs(drv::raw11_to_mm(r) - mm) <= 0.5 * step_mm + 0.5 + 1e-6);
    // One raw step = |A| z^2 (closed form, z in m).
    CHECK(step_mm == Approx(-drv::kRawToInvDepthA * mm * mm / 1000.0).epsilon(0.01));
  }
}

TEST_CASE("accelerometer: pitch and roll from the counts in closed form", "[freenect]") {
  const drv::FreenectAccel level = drv::accel_from_raw(0, 819, 0);
  CHECK(level.valid);
  CHECK(level.pitch_rad == 0.0);
  CHECK(level.y_mps2 == Approx(9.80665));
  const drv::FreenectAccel down = drv::accel_from_raw(-60, 790, 210);
  CHECK(down.valid);
  CHECK(down.pitch_rad == Approx(std::atan2(210.0, 790.0)).margin(1e-12));
  CHECK(down.roll_rad == Approx(std::atan2(-60.0, 790.0)).margin(1e-12));
  CHECK_FALSE(drv::accel_from_raw(0, 0, 0).valid);
  CHECK(std::isnan(drv::accel_from_raw(0, 0, 0).pitch_rad));
  CHECK_FALSE(drv::accel_from_raw(0, 2000, 0).valid);
}

TEST_CASE("fakenect replay of the simulator: depth in mm frame by frame, colour, accelerometer",
          "[freenect]") {
  if (!have_fakenect()) return;
  FakenectWriter w(tmp_dir("sim"));
  constexpr int kFrames = 4;
  const SimRecording rec = record_sim(w, kFrames, -60, 790, 210);
  const ChildResult r = in_child(w.dir(), [&] {
    drv::DeviceStatus st{};
    std::string msg;
    auto src = drv::FreenectRgbdSource::open(quick_config(), st, msg);
    if (!src) return (void)std::printf("open=%s\n", msg.c_str());
    std::printf("open=ok\nreplay=%d\nmode=%d\n", src->is_replay() ? 1 : 0,
                static_cast<int>(src->depth_mode()));
    double last_stamp = 0;
    int bad_order = 0, got = 0;
    std::uint32_t last_ts = 0;
    // Grab everything first (a fast consumer), check afterwards.
    std::vector<std::pair<int, drv::RgbdFrame>> grabbed;
    drv::RgbdFrame frame;  // reused: a grab after the first allocates nothing
    std::int64_t allocations = 0;
    for (int i = 0;; ++i) {
      pfollow::test::AllocationCounter counter;
      const drv::DeviceStatus g = src->grab(frame);
      if (i > 0) allocations += counter.allocations();
      if (g != drv::DeviceStatus::Ok) {
        std::printf("end=%s\nend_error=%s\n", drv::to_string(g), src->last_error().c_str());
        break;
      }
      const int k = static_cast<int>(src->depth_timestamp()) - 1000;
      if (k < 0 || k >= kFrames || src->colour_timestamp() != src->depth_timestamp()) {
        std::printf("bad_timestamp=%u/%u\n", src->depth_timestamp(), src->colour_timestamp());
        continue;
      }
      if (got > 0 && (frame.stamp_s <= last_stamp || src->depth_timestamp() <= last_ts))
        ++bad_order;
      last_stamp = frame.stamp_s, last_ts = src->depth_timestamp();
      ++got;
      drv::RgbdFrame copy = frame;
      copy.bgr = frame.bgr.clone(), copy.depth_packed = frame.depth_packed.clone();
      grabbed.emplace_back(k, copy);
    }
    std::printf("allocations=%lld\n", static_cast<long long>(allocations));
    for (const auto& [k, f] : grabbed) {
      // Depth: within half a raw step of the simulator's (the format's quantisation) + 0.5 mm.
      int worst_excess = 0, low_bits = 0, zero_mismatch = 0;
      double worst_err_mm = 0;
      for (int v = 0; v < 480; ++v)
        for (int u = 0; u < 640; ++u) {
          const std::uint16_t p = f.depth_packed.at<std::uint16_t>(v, u);
          low_bits += (p & 7) != 0;
          const int got_mm = p >> 3,
                    want = rec.depth_mm[static_cast<std::size_t>(k)].at<std::uint16_t>(v, u);
          if (want == 0) {
            zero_mismatch += got_mm != 0;
            continue;
          }
          const double e = rec.raw_exact[static_cast<std::size_t>(k)].at<double>(v, u);
          const double bound =
              std::max(std::abs(model_mm(e + 0.5) - want), std::abs(model_mm(e - 0.5) - want)) +
              0.5 + 1e-6;
          const double err = std::abs(got_mm - want);
          worst_err_mm = std::max(worst_err_mm, err);
          worst_excess += err > bound;
        }
      const double colour_diff =
          cv::norm(f.bgr, rec.bgr[static_cast<std::size_t>(k)], cv::NORM_INF);
      std::printf("frame%d=%d,%d,%d,%.3f,%.0f,%d\n", k, worst_excess, low_bits, zero_mismatch,
                  worst_err_mm, colour_diff, f.skeleton_count);
    }
    drv::FreenectAccel a;
    const drv::DeviceStatus as = src->accelerometer(a);
    std::printf("accel=%s\npitch=%.17g\nroll=%.17g\nraw=%d,%d,%d\n", drv::to_string(as),
                a.pitch_rad, a.roll_rad, a.raw[0], a.raw[1], a.raw[2]);
    std::printf("got=%d\nbad_order=%d\n", got, bad_order);
  });
  INFO(r.output);
  REQUIRE(r.exited);
  REQUIRE(r.exit_code == 0);
  const auto m = fields(r.output);
  REQUIRE(m.at("open") == "ok");
  CHECK(m.at("replay") == "1");
  CHECK(m.at("mode") == std::to_string(static_cast<int>(drv::FreenectDepthMode::Raw11Bit)));
  CHECK(m.at("end") == "end of stream");
  CHECK(m.count("bad_timestamp") == 0);
  CHECK(m.at("bad_order") == "0");
  CHECK(m.at("allocations") == "0");
  // A consumer this fast sees every frame of a 30 fps replay; a loaded machine may drop one.
  const int got = std::stoi(m.at("got"));
  CHECK(got >= kFrames - 1);
  int checked = 0;
  for (int k = 0; k < kFrames; ++k) {
    const auto it = m.find("frame" + std::to_string(k));
    if (it == m.end()) continue;
    ++checked;
    INFO("frame " << k
                  << ": excess,low_bits,zero_mismatch,worst_mm,colour,skeletons = " << it->second);
    std::vector<std::string> c;
    std::istringstream in(it->second);
    for (std::string x; std::getline(in, x, ',');) c.push_back(x);
    REQUIRE(c.size() == 6);
    CHECK(c[0] == "0");          // no pixel beyond the quantisation bound
    CHECK(c[1] == "0");          // player bits 0
    CHECK(c[2] == "0");          // no reading stays no reading
    CHECK(std::stod(c[3]) > 0);  // (the bound is not vacuous: the depth went through raw values)
    CHECK(c[4] == "0");          // colour exact
    CHECK(c[5] == "0");          // no skeletons from libfreenect
  }
  CHECK(checked == got);
  CHECK(m.at("accel") == "ok");
  CHECK(std::stod(m.at("pitch")) == Approx(std::atan2(210.0, 790.0)).margin(1e-12));
  CHECK(std::stod(m.at("roll")) == Approx(std::atan2(-60.0, 790.0)).margin(1e-12));
  CHECK(m.at("raw") == "-60,790,210");
  std::filesystem::remove_all(w.dir());
}

namespace {

/// A folder of one frame (depth at a constant 1500 mm, grey colour) after an accelerometer state.
void one_frame(FakenectWriter& w, double t) {
  cv::Mat raw(480, 640, CV_16UC1,
              cv::Scalar(mm_to_raw11(1500, drv::kRawToInvDepthA, drv::kRawToInvDepthB)));
  w.accel(0, 819, 0, 0, t, 1);
  w.depth_raw(raw, t, 2);
  w.colour_bgr(cv::Mat(480, 640, CV_8UC3, cv::Scalar(40, 80, 120)), t, 2);
}

/// open() in a child; its message (or "ok").
ChildResult open_in_child(const std::string& folder, drv::FreenectConfig c = quick_config()) {
  return in_child(folder, [c] {
    drv::DeviceStatus st{};
    std::string msg;
    auto src = drv::FreenectRgbdSource::open(c, st, msg);
    std::printf("status=%s\nmessage=%s\n", drv::to_string(st), src ? "ok" : msg.c_str());
  });
}

void truncate_file(const std::string& path, std::uintmax_t size) {
  std::filesystem::resize_file(path, size);
}

}  // namespace

TEST_CASE("fakenect: a faulty folder is refused with the file and the reason", "[freenect]") {
  if (!have_fakenect()) return;
  SECTION("FAKENECT_PATH not set") {
    const ChildResult r = open_in_child("");
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find("FAKENECT_PATH is not set") != std::string::npos);
  }
  SECTION("no INDEX.txt") {
    const std::string dir = tmp_dir("noindex");
    std::filesystem::create_directories(dir);
    const ChildResult r = open_in_child(dir);
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find("cannot open " + dir + "/INDEX.txt") !=
          std::string::npos);
    std::filesystem::remove_all(dir);
  }
  SECTION("a missing dump file") {
    FakenectWriter w(tmp_dir("missing"));
    one_frame(w, 1.0);
    w.index_line("a-1.100000-3-missing.dump");
    const ChildResult r = open_in_child(w.dir());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const auto m = fields(r.output);
    CHECK(m.at("status") == "invalid argument");
    CHECK(m.at("message").find("INDEX.txt:4: cannot open " + w.dir() +
                               "/a-1.100000-3-missing.dump") != std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
  SECTION("a truncated accelerometer dump") {
    FakenectWriter w(tmp_dir("shortaccel"));
    one_frame(w, 1.0);
    w.accel(0, 819, 0, 0, 1.05, 3);
    truncate_file(w.last_path(), 7);
    const ChildResult r = open_in_child(w.dir());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find(
              w.last_path() + ": accelerometer dump of 7 bytes, expected 12") != std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
  SECTION("a truncated depth frame") {
    FakenectWriter w(tmp_dir("shortdepth"));
    one_frame(w, 1.0);
    w.depth_raw(cv::Mat(480, 640, CV_16UC1, cv::Scalar(800)), 1.05, 3);
    truncate_file(w.last_path(), 1000);
    const ChildResult r = open_in_child(w.dir());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find(w.last_path() +
                                              ": 983 bytes after the header, expected 614400") !=
          std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
  SECTION("a colour frame without its header line") {
    FakenectWriter w(tmp_dir("noheader"));
    one_frame(w, 1.0);
    std::filesystem::resize_file(w.last_path(), 0);
    const ChildResult r = open_in_child(w.dir());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find(w.last_path() + ": no header line") !=
          std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
  SECTION("a recorded gap longer than the frame timeout") {
    FakenectWriter w(tmp_dir("gap"));
    one_frame(w, 1.0);
    one_frame(w, 5.0);
    const ChildResult r = open_in_child(w.dir());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(fields(r.output).at("message").find("INDEX.txt:4: recorded gap of 4.0") !=
          std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
  SECTION("device 1 of the one fakenect offers") {
    FakenectWriter w(tmp_dir("dev1"));
    one_frame(w, 1.0);
    drv::FreenectConfig c = quick_config();
    c.device_index = 1;
    const ChildResult r = open_in_child(w.dir(), c);
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    const auto m = fields(r.output);
    CHECK(m.at("status") == "device disconnected");
    CHECK(m.at("message").find("no such device: 1 Kinect found (devices 0 to 0)") !=
          std::string::npos);
    std::filesystem::remove_all(w.dir());
  }
}

TEST_CASE("fakenect: no frame within the timeout is Timeout, on time; the end is EndOfStream",
          "[freenect]") {
  if (!have_fakenect()) return;
  FakenectWriter w(tmp_dir("timeout"));
  one_frame(w, 1.0);
  // Then 0.8 s of accelerometer states only (every 0.05 s): no frame.
  for (int i = 1; i <= 16; ++i) w.accel(0, 819, 0, 0, 1.0 + 0.05 * i, 3);
  const ChildResult r = in_child(w.dir(), [] {
    drv::DeviceStatus st{};
    std::string msg;
    auto src = drv::FreenectRgbdSource::open(quick_config(), st, msg);
    if (!src) return (void)std::printf("open=%s\n", msg.c_str());
    drv::RgbdFrame f;
    std::printf("first=%s\n", drv::to_string(src->grab(f)));
    const auto t0 = std::chrono::steady_clock::now();
    const drv::DeviceStatus g = src->grab(f);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("second=%s\nwaited=%.3f\nerror=%s\n", drv::to_string(g), dt,
                src->last_error().c_str());
    std::printf("third=%s\n", drv::to_string(src->grab(f)));
  });
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto m = fields(r.output);
  CHECK(m.at("first") == "ok");
  CHECK(m.at("second") == "timeout");
  const double waited = std::stod(m.at("waited"));
  CHECK(waited >= 0.5 - 0.01);
  CHECK(waited < 0.5 + 0.3);
  CHECK(m.at("error").find("no complete frame within 0.5") != std::string::npos);
  CHECK(m.at("third") == "end of stream");  // the replay ends 0.8 s after the frame
  std::filesystem::remove_all(w.dir());
}

TEST_CASE("fakenect: a file removed after open() ends the process through fakenect's exit(1)",
          "[freenect]") {
  if (!have_fakenect()) return;
  FakenectWriter w(tmp_dir("removed"));
  one_frame(w, 1.0);
  one_frame(w, 1.03);
  const std::string gone = w.last_path();
  const ChildResult r = in_child(w.dir(), [&] {
    drv::DeviceStatus st{};
    std::string msg;
    auto src = drv::FreenectRgbdSource::open(quick_config(), st, msg);
    if (!src) return (void)std::printf("open=%s\n", msg.c_str());
    std::filesystem::remove(gone);
    drv::RgbdFrame f;
    for (int i = 0; i < 3; ++i) std::printf("grab=%s\n", drv::to_string(src->grab(f)));
  });
  INFO(r.output);
  // Documented limit: fakenect prints its error and exits 1 (an ASan build's leak check may
  // change the code); never a signal.
  CHECK(((r.exited && r.exit_code != 0) || r.signal == SIGABRT));
  CHECK(r.output.find("Error: Cannot open file [" + gone + "]") != std::string::npos);
  std::filesystem::remove_all(w.dir());
}

TEST_CASE("fakenect: tilt commands within the motor's range", "[freenect]") {
  if (!have_fakenect()) return;
  FakenectWriter w(tmp_dir("tilt"));
  one_frame(w, 1.0);
  const ChildResult r = in_child(w.dir(), [] {
    drv::DeviceStatus st{};
    std::string msg;
    auto src = drv::FreenectRgbdSource::open(quick_config(), st, msg);
    if (!src) return (void)std::printf("open=%s\n", msg.c_str());
    std::printf("in=%s\n", drv::to_string(src->set_tilt(10 * M_PI / 180)));
    std::printf("out=%s\n", drv::to_string(src->set_tilt(28 * M_PI / 180)));
    std::printf("nan=%s\n", drv::to_string(src->set_tilt(std::nan(""))));
  });
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto m = fields(r.output);
  CHECK(m.at("in") == "ok");
  CHECK(m.at("out") == "out of range");
  CHECK(m.at("nan") == "invalid argument");
  std::filesystem::remove_all(w.dir());
}
