// rgbd_follower: paper 2 (A Real-Time Tracking Algorithm for Human Following Mobile Robot using 3D
// Sensor) on driver interfaces. "Get Sample" learns the person in front (clothing HS histograms and
// skeleton lengths), "Follow me" identifies and re-identifies that person among others and drives
// the base with the thirds / distance-band / obstacle rule (H<pos># commands) and a wheel speed
// PID.
//
// The commands are the paper's voice commands: typed on stdin (--stdin: lines sample, follow, stop,
// quit), given as arguments (`rgbd_follower sample follow`), or --auto (sample, then follow; the
// default). `scenario follow-rgbd` runs the scenario with ground truth and prints its
// table. Everything algorithmic comes from include/pfollow (via
// examples/scenarios/rgbd_pipeline.hpp).

#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/plot.hpp"
#include "drivers/recorded_rgbd.hpp"
#include "scenarios/rgbd_scenarios.hpp"

namespace {

namespace ex = pfollow::examples;
namespace sim = pfollow::sim;
using pfollow::drivers::DeviceStatus;

std::atomic<bool> g_stop{false};
extern "C" void on_sigint(int) {
  g_stop = true;
}

struct Options {
  std::string scenario;               // non-empty: `scenario NAME`
  std::vector<std::string> commands;  // sample / follow / stop, in order
  bool use_stdin = false;
  std::string source = "sim";
  std::string record_dir;
  std::string out_dir = "rgbd_follower_out";
  std::uint64_t seed = 1;
  double duration_s = 0;  // 0 = the scene's / recording's length
  int width_px = 640, height_px = 480;
  bool short_form = false;
  std::string fail_device;  // sensor | base
  double fail_at_s = 0;
};

void usage() {
  std::printf(
      "usage: rgbd_follower [options] [sample] [follow]\n"
      "       rgbd_follower scenario follow-rgbd [options]\n"
      "Paper 2's person follower on an RGB-D sensor: Get Sample, then Follow me (identification,\n"
      "re-identification, the thirds and obstacle rule, H<pos># commands, wheel speed PID).\n"
      "\n"
      "commands (the paper's voice commands):\n"
      "  sample                 \"Get Sample\": learn the person in front (N frames)\n"
      "  follow                 \"Follow me\": identify the person and follow them\n"
      "  (none)                 --auto: sample, then follow\n"
      "  scenario follow-rgbd   the issue-5 scenario with distractors and the target leaving and\n"
      "                         returning; prints identification accuracy beside the paper's 92 "
      "%%\n"
      "\n"
      "options:\n"
      "  --source SRC           sim (default: the simulated hallway) or recorded:DIR (a folder "
      "written\n"
      "                         by --record); real drivers (Kinect) come in a later version\n"
      "  --auto                 sample, then follow (the default)\n"
      "  --stdin                read the commands from stdin, one per line: sample, follow, stop, "
      "quit\n"
      "  --record DIR           record the sensor's frames to DIR (replay with --source "
      "recorded:DIR)\n"
      "  --out DIR              CSV log and PNG plots (default rgbd_follower_out)\n"
      "  --seed N               simulation seed (default 1)\n"
      "  --duration-s S         stop after S s of sensor time (default: the scene's / recording's "
      "end)\n"
      "  --resolution WxH       sensor resolution: 640x480 (default), 320x240 or 160x120\n"
      "  --short                scenario: the short form of the tests (160x120, 25 s)\n"
      "  --sim-fail DEV@T       simulation: DEV (sensor or base) disconnects at T s\n"
      "  --help                 this text\n"
      "exit codes: 0 ok, 1 run failed, 2 bad option, 3 device failure, 130 Ctrl-C\n");
}

bool parse_number(const std::string& s, double& out) {
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && errno == 0 && end == s.c_str() + s.size() && std::isfinite(out);
}

/// Parses argv; prints one line naming the option and why on error.
std::optional<Options> parse(int argc, char** argv, bool& help) {
  Options o;
  const auto bad = [](const std::string& msg) -> std::optional<Options> {
    std::fprintf(stderr, "rgbd_follower: %s (see --help)\n", msg.c_str());
    return std::nullopt;
  };
  bool auto_flag = false;
  pfollow::examples::cli::ArgScanner args(argc, argv);
  std::string a;
  while (args.next_option(a)) {
    const bool takes_value = a == "--source" || a == "--record" || a == "--out" || a == "--seed" ||
                             a == "--duration-s" || a == "--resolution" || a == "--sim-fail";
    if (a == "--auto") {
      auto_flag = true;
      continue;
    }
    if (a == "--stdin") {
      o.use_stdin = true;
      continue;
    }
    if (a == "--short") {
      o.short_form = true;
      continue;
    }
    if (!takes_value) return bad("unknown option " + a);
    std::string v;
    if (!args.take_value(v)) return bad(a + " needs a value");
    double x = 0;
    if (a == "--source") {
      o.source = v;
    } else if (a == "--record") {
      if (v.empty()) return bad("--record needs a folder");
      o.record_dir = v;
    } else if (a == "--out") {
      if (v.empty()) return bad("--out needs a folder");
      o.out_dir = v;
    } else if (a == "--seed") {
      if (!parse_number(v, x) || x < 0 || x != std::floor(x) || x > 1e15)
        return bad("--seed: not a non-negative integer: " + v);
      o.seed = static_cast<std::uint64_t>(x);
    } else if (a == "--duration-s") {
      if (!parse_number(v, x) || !(x > 0) || x > 36000)
        return bad("--duration-s: not a duration in (0, 36000] s: " + v);
      o.duration_s = x;
    } else if (a == "--resolution") {
      if (v == "640x480")
        o.width_px = 640, o.height_px = 480;
      else if (v == "320x240")
        o.width_px = 320, o.height_px = 240;
      else if (v == "160x120")
        o.width_px = 160, o.height_px = 120;
      else
        return bad("--resolution: " + v + " is not 640x480, 320x240 or 160x120");
    } else if (a == "--sim-fail") {
      const auto at = v.find('@');
      if (at == std::string::npos || !parse_number(v.substr(at + 1), x) || x < 0)
        return bad("--sim-fail: expected DEV@T (DEV sensor or base, T seconds), got " + v);
      o.fail_device = v.substr(0, at);
      o.fail_at_s = x;
      if (o.fail_device != "sensor" && o.fail_device != "base")
        return bad("--sim-fail: unknown device " + o.fail_device + " (sensor or base)");
    }
  }
  if (args.help()) {
    help = true;
    return o;
  }
  const std::vector<std::string>& positional = args.positional();
  if (!positional.empty() && positional[0] == "scenario") {
    if (positional.size() != 2) return bad("scenario needs one name: follow-rgbd");
    if (positional[1] != "follow-rgbd")
      return bad("unknown scenario " + positional[1] + " (follow-rgbd)");
    o.scenario = positional[1];
    if (o.source != "sim") return bad("--source: the scenario runs on the simulator only");
  } else {
    for (const std::string& c : positional) {
      if (c != "sample" && c != "follow" && c != "stop")
        return bad("unknown command " + c + " (sample, follow, stop)");
      o.commands.push_back(c);
    }
  }
  if (o.source != "sim" && o.source.rfind("recorded:", 0) != 0)
    return bad("--source " + o.source +
               ": real drivers are not built in this version (sim or recorded:DIR)");
  if (o.source == "recorded:") return bad("--source recorded: needs a folder (recorded:DIR)");
  if (!o.fail_device.empty() && o.source != "sim") return bad("--sim-fail needs --source sim");
  if (o.use_stdin && (auto_flag || !o.commands.empty()))
    return bad("--stdin excludes --auto and command arguments");
  if (!o.use_stdin && o.commands.empty()) o.commands = {"sample", "follow"};  // --auto, the default
  return o;
}

bool make_out_dir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    std::fprintf(stderr, "rgbd_follower: --out %s: cannot create the folder: %s\n", dir.c_str(),
                 ec.message().c_str());
  return !ec;
}

// Progress goes to stderr: rewritten in place every 15 frames on a terminal, a line every 300
// frames (10 s at 30 fps) in a log file.
bool progress_due(std::size_t frame) {
  static const bool tty = isatty(fileno(stderr)) != 0;
  return frame % (tty ? 15u : 300u) == 0;
}
const char* progress_start() {
  static const bool tty = isatty(fileno(stderr)) != 0;
  return tty ? "\r" : "";
}
const char* progress_end() {
  static const bool tty = isatty(fileno(stderr)) != 0;
  return tty ? "" : "\n";
}

void progress_line(const char* phase, std::size_t done, std::size_t total) {
  static const char* last_phase = nullptr;
  static std::size_t last_done = 0;
  if (!progress_due(done) && done != total) return;
  if (phase == last_phase && done == last_done) return;  // called again for the same frame
  last_phase = phase;
  last_done = done;
  std::fprintf(stderr, "%s  %-6s frame %5zu / %zu   %s", progress_start(), phase, done, total,
               progress_end());
  std::fflush(stderr);
}

// --- scenario follow-rgbd
// ---------------------------------------------------------------------------

int run_scenario(const Options& o) {
  ex::FollowRgbdConfig cfg =
      o.short_form ? ex::FollowRgbdConfig::short_form() : ex::FollowRgbdConfig{};
  cfg.seed = o.seed;
  if (!o.short_form) {
    cfg.sensor.width_px = o.width_px;
    cfg.sensor.height_px = o.height_px;
  }
  if (o.duration_s > 0) cfg.scene.duration_s = o.duration_s;
  if (!make_out_dir(o.out_dir)) return 2;
  std::printf(
      "follow-rgbd: seed %llu, %dx%d at %.0f fps, walk of %.0f s (leaves and returns), two "
      "distractors\n",
      static_cast<unsigned long long>(cfg.seed), cfg.sensor.width_px, cfg.sensor.height_px,
      cfg.sensor.frame_rate_hz, cfg.scene.duration_s);
  const ex::FollowRgbdResult r =
      ex::run_follow_rgbd(cfg, progress_line, [] { return g_stop.load(); });
  std::fprintf(stderr, "\n");
  if (!r.sampled) {
    std::fprintf(stderr, "rgbd_follower: %s\n", r.message.c_str());
    return r.end == ex::StepStatus::SensorFailure || r.end == ex::StepStatus::BaseFailure ? 3 : 1;
  }
  std::printf("  Get Sample: %zu frames (%zu with the shirt, %zu with the trousers)\n",
              r.sampling.frames, r.sampling.shirt_samples, r.sampling.trousers_samples);
  std::printf("                                        pfollow    paper\n");
  std::printf(
      "  identification accuracy              %6.1f %%    %.0f %%   (%zu of %zu frames with the "
      "target's skeleton)\n",
      100 * r.identification_accuracy, 100 * ex::kPaperIdentificationAccuracy, r.correct_frames,
      r.visible_frames);
  std::printf(
      "  following the target                 %6.1f %%            of %zu Follow-me frames\n",
      100 * r.following_right_share, r.follow_frames);
  std::printf("  frames following a distractor        %6zu\n", r.distractor_frames);
  std::printf("  target out of view / re-identified   %3zu / %zu", r.absences, r.reidentified);
  for (std::size_t d : r.reid_delay_frames) std::printf("  (after %zu frames)", d);
  std::printf(
      "\n  following distance (true, body axis)  %.2f +- %.2f m   (steering band 1.2-1.4 m to the "
      "body's front)\n",
      r.mean_distance_m, r.sd_distance_m);
  std::printf("  runtime %.1f s for %.1f s simulated\n", r.runtime_s, r.sim_time_s);
  // CSV and plots.
  const std::string csv = o.out_dir + "/follow_rgbd.csv";
  std::ofstream f(csv);
  f << "t_s,command,serial,reason,state,chosen_id,chosen_person,target_visible,candidates,target_p,"
       "target_pc,"
       "target_pb,best_other_p,true_distance_m,measured_distance_m,left_setpoint_mps,right_"
       "setpoint_mps,"
       "left_mps,right_mps,robot_x_m,robot_y_m\n";
  ex::Series dist{"true distance (body axis)", {}, {}, {200, 80, 30}};
  ex::Series meas{"measured (median depth)", {}, {}, {40, 160, 40}};
  ex::Series pt{"P of the target", {}, {}, {200, 80, 30}};
  ex::Series po{"best P of the others", {}, {}, {40, 40, 220}};
  for (const auto& fr : r.trace) {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%.4f,%s,%s,%d,%s,%llu,%d,%d,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.3f,%.3f,%.4f,%."
                  "4f,%.4f,%.4f\n",
                  fr.t_s, pfollow::to_string(fr.command),
                  std::string(pfollow::encode_serial(fr.command).view()).c_str(),
                  static_cast<int>(fr.reason), pfollow::to_string(fr.state),
                  static_cast<unsigned long long>(fr.chosen_id), fr.chosen_person,
                  fr.target_visible ? 1 : 0, fr.candidates, fr.target_p, fr.target_pc, fr.target_pb,
                  fr.best_other_p, fr.true_distance_m, fr.measured_distance_m, fr.left_mps,
                  fr.right_mps, fr.left_meas_mps, fr.right_meas_mps, fr.robot_x_m, fr.robot_y_m);
    f << buf;
    dist.x.push_back(fr.t_s);
    dist.y.push_back(fr.true_distance_m);
    meas.x.push_back(fr.t_s);
    meas.y.push_back(fr.measured_distance_m);
    pt.x.push_back(fr.t_s);
    pt.y.push_back(fr.target_p);
    po.x.push_back(fr.t_s);
    po.y.push_back(fr.best_other_p);
  }
  po.points = true;
  ex::Plot pd{"follow-rgbd: following distance",
              "time (s)",
              "distance (m)",
              {dist, meas},
              {{1.2, "hold band 1.2-1.4 m"}, {1.4, ""}}};
  ex::Plot pp{"follow-rgbd: confidence P (Eq. 5) of the target and of the distractors",
              "time (s)",
              "P",
              {pt, po},
              {{0.75, "accept 0.75"}}};
  pp.y_min = 0;
  pp.y_max = 1.05;
  const bool plots = ex::write_png(pd, o.out_dir + "/follow_rgbd_distance.png") &&
                     ex::write_png(pp, o.out_dir + "/follow_rgbd_confidence.png");
  std::printf("  wrote %s, %s/follow_rgbd_distance.png, %s/follow_rgbd_confidence.png%s\n",
              csv.c_str(), o.out_dir.c_str(), o.out_dir.c_str(), plots ? "" : " (plots FAILED)");
  if (g_stop) {
    std::printf("  interrupted (Ctrl-C): base stopped\n");
    return 130;
  }
  if (r.end == ex::StepStatus::SensorFailure || r.end == ex::StepStatus::BaseFailure) {
    std::fprintf(stderr, "rgbd_follower: device failure: %s\n", r.message.c_str());
    return 3;
  }
  return f && plots ? 0 : 1;
}

// --- the follower
// -------------------------------------------------------------------------------------

/// Non-blocking read of complete lines from stdin.
bool poll_stdin_line(std::string& line, bool& eof) {
  static std::string buffer;
  for (;;) {
    const auto nl = buffer.find('\n');
    if (nl != std::string::npos) {
      line = buffer.substr(0, nl);
      buffer.erase(0, nl + 1);
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      return true;
    }
    if (eof) return false;
    pollfd p{0, POLLIN, 0};
    if (poll(&p, 1, 0) <= 0 || (p.revents & (POLLIN | POLLHUP)) == 0) return false;
    char chunk[256];
    const ssize_t n = read(0, chunk, sizeof chunk);
    if (n <= 0) {
      eof = true;
      if (!buffer.empty()) buffer.push_back('\n');
      continue;
    }
    buffer.append(chunk, static_cast<std::size_t>(n));
  }
}

int run_follower(const Options& o) {
  ex::FollowRgbdConfig cfg;  // the same scene, sensor and pipeline as follow-rgbd
  cfg.seed = o.seed;
  cfg.sensor.width_px = o.width_px;
  cfg.sensor.height_px = o.height_px;
  if (o.duration_s > 0) cfg.scene.duration_s = std::max(cfg.scene.duration_s, o.duration_s);
  std::unique_ptr<sim::SimWorld> world;
  std::unique_ptr<sim::SimRgbdSensor> sim_sensor;
  std::unique_ptr<sim::SimRobotBase> sim_base;
  std::unique_ptr<pfollow::drivers::RecordedRgbdSource> recorded;
  pfollow::drivers::ReplayBase replay_base;
  pfollow::drivers::ReplayClock replay_clock;
  pfollow::drivers::RgbdSource* source = nullptr;
  pfollow::drivers::RobotBase* base = nullptr;
  pfollow::drivers::Clock* clock = nullptr;
  double end_s = o.duration_s > 0 ? o.duration_s : 1e300;
  if (o.source == "sim") {
    world = std::make_unique<sim::SimWorld>(sim::follow_walk_scene(cfg.scene), cfg.seed);
    sim_sensor = std::make_unique<sim::SimRgbdSensor>(*world, cfg.sensor, cfg.seed + 1);
    sim_base = std::make_unique<sim::SimRobotBase>(*world);
    if (o.fail_device == "sensor") sim_sensor->fail_at(o.fail_at_s);
    if (o.fail_device == "base") sim_base->fail_at(o.fail_at_s);
    source = sim_sensor.get();
    base = sim_base.get();
    clock = world.get();
    if (o.duration_s <= 0) end_s = cfg.scene.duration_s;
  } else {
    const std::string dir = o.source.substr(std::string("recorded:").size());
    pfollow::drivers::RecordingError err{};
    std::string msg;
    recorded = pfollow::drivers::RecordedRgbdSource::open(dir, err, msg);
    if (!recorded) {
      std::fprintf(stderr, "rgbd_follower: --source %s: %s: %s\n", o.source.c_str(),
                   pfollow::drivers::to_string(err), msg.c_str());
      return 2;
    }
    source = recorded.get();
    base = &replay_base;
    clock = &replay_clock;
  }
  std::unique_ptr<pfollow::drivers::RgbdRecorder> recorder;
  if (!o.record_dir.empty()) {
    pfollow::drivers::RecordingError err{};
    std::string msg;
    recorder = pfollow::drivers::RgbdRecorder::create(o.record_dir, source->width_px(),
                                                      source->height_px(), err, msg);
    if (!recorder) {
      std::fprintf(stderr, "rgbd_follower: --record %s: %s\n", o.record_dir.c_str(), msg.c_str());
      return 2;
    }
  }
  if (!make_out_dir(o.out_dir)) return 2;
  auto pipeline = pfollow::RgbdFollowerd::create(cfg.follower, source->width_px(), source->height_px());
  auto wheels = pfollow::WheelSpeedLoopd::create(cfg.wheels);
  if (!pipeline || !wheels) {
    std::fprintf(stderr, "rgbd_follower: invalid pipeline configuration\n");
    return 1;
  }
  ex::RgbdSession session(*source, *base, *clock, *pipeline, *wheels, cfg.wheel_dt_s,
                          1.0 / cfg.sensor.frame_rate_hz);
  std::printf("rgbd_follower: source %s (%dx%d), base %s, commands %s\n", source->name().c_str(),
              source->width_px(), source->height_px(), base->name().c_str(),
              o.use_stdin ? "from stdin (sample, follow, stop, quit)" : "sample, then follow");
  std::deque<std::string> queue(o.commands.begin(), o.commands.end());
  bool stdin_eof = false;
  const std::string csv_path = o.out_dir + "/rgbd_follower.csv";
  std::ofstream csv(csv_path);
  csv << "t_s,mode,serial,state,chosen_id,target_p,target_pc,target_pb,candidates,measured_"
         "distance_m,"
         "true_distance_m,left_setpoint_mps,right_setpoint_mps,left_mps,right_mps\n";
  ex::Series dist{"measured distance (median depth)", {}, {}, {40, 160, 40}};
  ex::Series truth{"true distance (body axis)", {}, {}, {200, 80, 30}};
  std::size_t frames = 0, following = 0, with_target = 0, reacquired = 0;
  int exit_code = 0;
  bool retargeted = false;
  std::string last_note;
  for (;;) {
    if (g_stop) {
      (void)base->stop();
      exit_code = 130;
      last_note = "interrupted (Ctrl-C): base stopped";
      break;
    }
    // Commands: stdin lines, or the scripted queue (each waits for the previous to complete).
    std::string line;
    while (o.use_stdin && poll_stdin_line(line, stdin_eof)) {
      if (line.empty()) continue;
      if (line == "sample" || line == "follow" || line == "stop" || line == "quit") {
        queue.push_back(line);
      } else {
        std::fprintf(stderr, "\nrgbd_follower: unknown command '%s' (sample, follow, stop, quit)\n",
                     line.c_str());
      }
    }
    if (!queue.empty() && pipeline->mode() != pfollow::RgbdFollowerMode::Sampling) {
      const std::string c = queue.front();
      queue.pop_front();
      if (c == "quit") {
        (void)base->stop();
        last_note = "quit";
        break;
      }
      if (c == "sample") {
        (void)base->stop();
        pipeline->begin_sampling();
        std::printf("\n  Get Sample: stand in front of the robot (%zu frames)\n",
                    cfg.follower.identifier.sample_frames);
      } else if (c == "follow") {
        if (pipeline->follow())
          std::printf("\n  Follow me\n");
        else
          std::fprintf(stderr, "\nrgbd_follower: follow: no sample yet (say sample first)\n");
      } else if (c == "stop") {
        pipeline->stop();
        (void)base->stop();
        std::printf("\n  stopped\n");
      }
    }
    if (clock->now_s() >= end_s) break;
    const ex::StepResult s = session.step(
        [&](const pfollow::drivers::RgbdFrame& f) { return !recorder || recorder->write(f); });
    if (s.status == ex::StepStatus::EndOfStream) {
      last_note = "end of the recording";
      break;
    }
    if (s.status == ex::StepStatus::RecorderFailure) {
      std::fprintf(stderr, "\nrgbd_follower: --record %s: %s (base stopped)\n",
                   o.record_dir.c_str(), recorder->last_error().c_str());
      exit_code = 1;
      break;
    }
    if (s.status != ex::StepStatus::Ok) {
      std::fprintf(stderr, "\nrgbd_follower: device failure, base stopped: %s\n",
                   s.message.c_str());
      exit_code = 3;
      break;
    }
    ++frames;
    const pfollow::RgbdStepResultd& r = s.report;
    if (r.mode == pfollow::RgbdFollowerMode::Sampling &&
        r.samples >= cfg.follower.identifier.sample_frames) {
      const auto sr = pipeline->finish_sampling();
      std::printf("\n  Get Sample %s: %zu frames (shirt %zu, trousers %zu)\n",
                  sr.ok() ? "done" : "FAILED", sr.frames, sr.shirt_samples, sr.trousers_samples);
      if (!sr.ok()) pipeline->begin_sampling();
    }
    double true_d = ex::kNaN;
    if (world) {
      const sim::PersonState tp = world->person(0);
      if (!tp.present && !retargeted && cfg.retarget_return)
        retargeted = ex::retarget_return(*world);
      if (tp.present) {
        const auto p = world->robot_pose().to_world(
            Eigen::Vector3d(cfg.sensor.mount_x_m, cfg.sensor.mount_y_m, 0));
        true_d = std::hypot(tp.x_m - p.x(), tp.y_m - p.y());
      }
    }
    double tp_p = ex::kNaN, tp_pc = ex::kNaN, tp_pb = ex::kNaN;
    if (r.identity.has_target()) {
      const auto& c = r.identity.candidates[static_cast<std::size_t>(r.identity.target_index)];
      tp_p = c.p;
      tp_pc = c.has_pc ? c.pc : ex::kNaN;
      tp_pb = c.has_pb ? c.pb : ex::kNaN;
    }
    if (r.mode == pfollow::RgbdFollowerMode::Following) {
      ++following;
      with_target += r.identity.has_target() ? 1U : 0U;
      reacquired += r.identity.state == pfollow::IdentityState::Reacquired ? 1U : 0U;
    }
    char buf[384];
    std::snprintf(
        buf, sizeof buf, "%.4f,%s,%s,%s,%llu,%.4f,%.4f,%.4f,%d,%.4f,%.4f,%.3f,%.3f,%.4f,%.4f\n",
        s.stamp_s, pfollow::to_string(r.mode), std::string(r.serial.view()).c_str(),
        pfollow::to_string(r.identity.state), static_cast<unsigned long long>(r.identity.target_id),
        tp_p, tp_pc, tp_pb, r.candidates, r.target_distance_m, true_d, s.setpoints.left_mps,
        s.setpoints.right_mps, s.wheels.left_mps, s.wheels.right_mps);
    csv << buf;
    dist.x.push_back(s.stamp_s);
    dist.y.push_back(r.target_distance_m);
    truth.x.push_back(s.stamp_s);
    truth.y.push_back(true_d);
    if (progress_due(frames)) {
      std::fprintf(stderr, "%s  t %6.1f s  %-9s %s  %-10s id %-4llu P %.2f  d %.2f m   %s",
                   progress_start(), s.stamp_s, pfollow::to_string(r.mode),
                   std::string(r.serial.view()).c_str(), pfollow::to_string(r.identity.state),
                   static_cast<unsigned long long>(r.identity.target_id), tp_p, r.target_distance_m,
                   progress_end());
      std::fflush(stderr);
    }
  }
  (void)base->stop();
  std::fprintf(stderr, "\n");
  std::vector<ex::Series> series{dist};
  if (world) series.push_back(truth);
  ex::Plot pd{"rgbd_follower: distance to the followed person",
              "time (s)",
              "distance (m)",
              series,
              {{1.2, "hold band 1.2-1.4 m"}, {1.4, ""}}};
  const bool plot_ok = ex::write_png(pd, o.out_dir + "/rgbd_follower_distance.png");
  std::printf(
      "summary: %zu frames, %zu following, the target identified in %zu of them, re-identified %zu "
      "times%s%s\n",
      frames, following, with_target, reacquired, last_note.empty() ? "" : "; ", last_note.c_str());
  if (recorder)
    std::printf("  recorded %zu frames to %s\n", recorder->frames(), o.record_dir.c_str());
  std::printf("  wrote %s and %s/rgbd_follower_distance.png%s\n", csv_path.c_str(),
              o.out_dir.c_str(), plot_ok ? "" : " (plot FAILED)");
  if (exit_code == 0 && (!csv || !plot_ok)) exit_code = 1;
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  bool help = false;
  const auto opt = parse(argc, argv, help);
  if (help) {
    usage();
    return 0;
  }
  if (!opt) return 2;
  std::signal(SIGINT, on_sigint);
  try {
    return opt->scenario.empty() ? run_follower(*opt) : run_scenario(*opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rgbd_follower: %s\n", e.what());
    return 1;
  }
}
