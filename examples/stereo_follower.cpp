/// @file
/// stereo_follower: paper 1's person follower (two uncalibrated pan/tilt cameras) on driver
/// interfaces.
///
///   stereo_follower calibrate            build both cameras' PTU look-up tables, save them as YAML
///   stereo_follower follow               load the LUTs, learn the shirt colour, follow at 1.5 m
///   stereo_follower scenario NAME        lut | distance-table | follow-stereo | all
///
/// The binary parses options, binds the drivers (the simulator today), runs the scenario functions
/// of examples/scenarios/stereo_scenarios.hpp, prints tables and writes CSV logs and PNG plots. It
/// holds no algorithm. Exit codes: 0 ok, 1 the run failed (calibration, learning, LUT file), 2 bad
/// options, 3 a device failed (the base is stopped first), 130 stopped by Ctrl-C (the base is
/// stopped first).

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/cli.hpp"
#include "common/plot.hpp"
#include "pfollow/opencv/ptu_lut_io.hpp"
#include "scenarios/stereo_scenarios.hpp"

namespace {

namespace ex = pfollow::examples;
namespace sim = pfollow::sim;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_sigint(int) {
  g_stop = 1;
}

enum Exit : int { kOk = 0, kFailed = 1, kBadOption = 2, kDevice = 3, kStopped = 130 };

struct Options {
  std::string command;   // calibrate | follow | scenario
  std::string scenario;  // lut | distance-table | follow-stereo | all
  std::string source = "sim";
  std::string out_dir = "stereo_follower_out";
  std::string lut_dir;  // default: out_dir
  std::uint64_t seed = 1;
  int grid_step_px = 10;
  int frames = -1;          // Table I frames per distance, or follow frames
  double duration_s = -1;   // follow duration
  std::string fail_device;  // simulation: left | right | base
  double fail_at_s = -1;
};

void usage(std::FILE* f) {
  std::fprintf(
      f,
      "usage: stereo_follower <command> [options]\n"
      "Paper 1's person follower: two uncalibrated pan/tilt cameras, PTU look-up tables, CLUT\n"
      "colour tracking, law-of-sines distance, a base holding 1.5 m.\n"
      "\n"
      "commands:\n"
      "  calibrate              build both cameras' LUTs with the calibration state machine and\n"
      "                         save them (LUT-DIR/lut_left.yaml, LUT-DIR/lut_right.yaml)\n"
      "  follow                 load the LUTs, learn the person's shirt colour, follow at 1.5 m\n"
      "  scenario NAME          lut | distance-table | follow-stereo | all (tables, CSV, plots)\n"
      "\n"
      "options:\n"
      "  --source sim           the driver set (default sim, the simulated hallway; real drivers\n"
      "                         come in a later version)\n"
      "  --out DIR              output folder for CSV logs, plots and LUTs (default %s)\n"
      "  --lut-dir DIR          where calibrate writes and follow reads the LUTs (default: --out)\n"
      "  --seed N               simulation seed (default 1)\n"
      "  --grid-step PX         LUT data-collection grid step, 2..200 (default 10, the paper's)\n"
      "  --frames N             frames per Table I distance (default 50), or follow length\n"
      "  --duration-s S         follow length in seconds (default: the walk's length)\n"
      "  --sim-fail DEV@T       simulation: DEV (left, right or base) disconnects at T s "
      "(following)\n"
      "  --help                 this text\n"
      "exit codes: 0 ok, 1 run failed, 2 bad option, 3 device failure, 130 Ctrl-C\n",
      "stereo_follower_out");
}

/// Parses argv; prints one line naming the option and why on error.
std::optional<Options> parse(int argc, char** argv, bool& help) {
  Options o;
  auto bad = [](const std::string& msg) {
    std::fprintf(stderr, "stereo_follower: %s (see --help)\n", msg.c_str());
    return std::nullopt;
  };
  pfollow::examples::cli::ArgScanner args(argc, argv);
  std::string a;
  while (args.next_option(a)) {
    std::string v;
    if (!args.take_value(v)) return bad(a + " needs a value");
    auto to_int = [&](long long lo, long long hi, long long& out) {
      char* end = nullptr;
      errno = 0;
      const long long n = std::strtoll(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || errno != 0 || n < lo || n > hi) return false;
      out = n;
      return true;
    };
    auto to_double = [&](double lo, double& out) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !std::isfinite(x) || x < lo) return false;
      out = x;
      return true;
    };
    long long n = 0;
    if (a == "--source") {
      o.source = v;
    } else if (a == "--out") {
      o.out_dir = v;
    } else if (a == "--lut-dir") {
      o.lut_dir = v;
    } else if (a == "--seed") {
      if (!to_int(0, std::numeric_limits<long long>::max(), n))
        return bad("--seed: not a non-negative integer: " + v);
      o.seed = static_cast<std::uint64_t>(n);
    } else if (a == "--grid-step") {
      if (!to_int(2, 200, n)) return bad("--grid-step: must be an integer in [2, 200]: " + v);
      o.grid_step_px = static_cast<int>(n);
    } else if (a == "--frames") {
      if (!to_int(1, 10000000, n)) return bad("--frames: must be a positive integer: " + v);
      o.frames = static_cast<int>(n);
    } else if (a == "--duration-s") {
      if (!to_double(0, o.duration_s) || !(o.duration_s > 0))
        return bad("--duration-s: must be a positive number: " + v);
    } else if (a == "--sim-fail") {
      const auto at = v.find('@');
      double t = 0;
      const std::string dev = v.substr(0, at);
      if (at == std::string::npos || (dev != "left" && dev != "right" && dev != "base"))
        return bad("--sim-fail: expected left@T, right@T or base@T: " + v);
      char* end = nullptr;
      t = std::strtod(v.c_str() + at + 1, &end);
      if (*end != '\0' || !(t >= 0))
        return bad("--sim-fail: T must be a time >= 0 in seconds: " + v);
      o.fail_device = dev;
      o.fail_at_s = t;
    } else {
      return bad("unknown option " + a);
    }
  }
  if (args.help()) {
    help = true;
    return o;
  }
  const std::vector<std::string>& positional = args.positional();
  if (positional.empty()) return bad("missing command (calibrate, follow or scenario)");
  o.command = positional[0];
  if (o.command == "scenario") {
    if (positional.size() < 2)
      return bad("scenario: missing name (lut, distance-table, follow-stereo or all)");
    o.scenario = positional[1];
    if (o.scenario != "lut" && o.scenario != "distance-table" && o.scenario != "follow-stereo" &&
        o.scenario != "all")
      return bad("scenario: unknown name '" + o.scenario +
                 "' (lut, distance-table, follow-stereo or all)");
    if (positional.size() > 2) return bad("unexpected argument '" + positional[2] + "'");
  } else if (o.command == "calibrate" || o.command == "follow") {
    if (positional.size() > 1) return bad("unexpected argument '" + positional[1] + "'");
  } else {
    return bad("unknown command '" + o.command + "' (calibrate, follow or scenario)");
  }
  if (o.source != "sim")
    return bad("--source " + o.source +
               ": not built in this version (only 'sim'; real drivers come later)");
  if (o.lut_dir.empty()) o.lut_dir = o.out_dir;
  return o;
}

/// Progress on one line: rewritten in place on a terminal, one line per call otherwise (throttled).
struct Progress {
  bool tty = isatty(fileno(stdout)) != 0;
  std::chrono::steady_clock::time_point last{};
  bool open = false;
  void operator()(const std::string& line) {
    const auto now = std::chrono::steady_clock::now();
    const double gap = tty ? 0.1 : 10.0;
    if (open && std::chrono::duration<double>(now - last).count() < gap) return;
    last = now;
    if (tty) {
      std::printf("\r  %-76s", line.c_str());
      open = true;
    } else {
      std::printf("  %s\n", line.c_str());
      open = true;
    }
    std::fflush(stdout);
  }
  void done() {
    if (tty && open) std::printf("\r%80s\r", "");
    open = false;
    std::fflush(stdout);
  }
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::FILE* open_csv(const Options& o, const std::string& name, const char* header) {
  std::FILE* f = std::fopen((o.out_dir + "/" + name).c_str(), "w");
  if (f) std::fprintf(f, "%s\n", header);
  return f;
}

/// Writes the pointing-residual picture of one camera: three maps over the image, 0 .. 10+ px.
void write_residual_png(const ex::CameraLutReport& rep, int cell_px, const std::string& path) {
  ex::HeatMaps h;
  h.title = rep.name + ": pointing residual after one move from a level pose";
  h.x_label = "u (px)";
  h.y_label = "v (px)";
  h.value_label = "residual (px)";
  h.maps = {{"LUT centring_move", rep.map_centring},
            {"LUT lookup (paper)", rep.map_lookup},
            {"single gain", rep.map_gain}};
  h.x_extent = rep.map_centring.cols * cell_px, h.y_extent = rep.map_centring.rows * cell_px;
  h.v_min = 0, h.v_max = 10;
  (void)ex::write_png(h, path);
}

const char* kLutFile[2] = {"lut_left.yaml", "lut_right.yaml"};

using Luts = ex::StereoLuts;

/// Scenario `lut` / command `calibrate`. Returns an exit code; fills `luts` on success.
int run_lut(const Options& o, ex::SimStereoRig& rig, sim::ManualClock& clock,
            std::optional<Luts>& luts, bool save_to_lut_dir) {
  std::printf(
      "\n1. PTU look-up tables (paper 1, Sec. III; grid %d px): calibration on a green 25 cm sheet "
      "2.5 m "
      "ahead of each camera\n",
      o.grid_step_px);
  ex::LutScenarioConfig cfg;
  cfg.grid_step_px = o.grid_step_px;
  cfg.seed = o.seed;
  Progress progress;
  const auto r =
      ex::run_lut_scenario(rig, clock, cfg, std::ref(progress), [] { return g_stop != 0; });
  progress.done();
  if (g_stop) return kStopped;
  if (!r.ok) {
    std::fprintf(stderr, "stereo_follower: calibration failed: %s\n", r.error.c_str());
    return r.device ? kDevice : kFailed;
  }
  Luts out = r.luts();
  std::FILE* csv = open_csv(o, "lut_residuals.csv",
                            "camera,method,median_px,max_px,cells,measured_nodes,frames,theta_ref_"
                            "pan_deg,theta_ref_tilt_deg");
  std::printf(
      "  camera        | nodes measured / skipped / lost / timed out | frames | theta_ref (deg) | "
      "wall (s)\n");
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& rep = r.cameras[i];
    const auto& c = rep.calibration.counts;
    std::printf(
        "  %-13s | %6d / %4d / %4d / %4d                 | %6lld | (%6.3f, %6.3f) | %6.1f\n",
        rep.name.c_str(), c.measured, c.skipped + c.outside_limits, c.blob_lost, c.timed_out,
        static_cast<long long>(rep.calibration.frames),
        rep.calibration.reference.pan_rad / ex::kDeg, rep.calibration.reference.tilt_rad / ex::kDeg,
        rep.wall_s);
  }
  std::printf(
      "\n  pointing residual after one move from a level pose, median / max over the image "
      "(px):\n");
  std::printf(
      "  camera        | LUT centring_move | LUT lookup (paper) | single proportional gain\n");
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& rep = r.cameras[i];
    std::printf("  %-13s | %6.2f / %6.2f   | %6.2f / %6.2f    | %6.2f / %6.2f\n", rep.name.c_str(),
                rep.lut_centring.median_px, rep.lut_centring.max_px, rep.lut_lookup.median_px,
                rep.lut_lookup.max_px, rep.single_gain.median_px, rep.single_gain.max_px);
    const std::pair<const char*, const ex::ResidualStats*> rows[] = {
        {"lut_centring_move", &rep.lut_centring},
        {"lut_lookup", &rep.lut_lookup},
        {"single_gain", &rep.single_gain}};
    for (const auto& [m, s] : rows)
      if (csv)
        std::fprintf(csv, "%s,%s,%.4f,%.4f,%zu,%d,%lld,%.5f,%.5f\n", i == 0 ? "left" : "right", m,
                     s->median_px, s->max_px, s->n, rep.calibration.counts.measured,
                     static_cast<long long>(rep.calibration.frames),
                     rep.calibration.reference.pan_rad / ex::kDeg,
                     rep.calibration.reference.tilt_rad / ex::kDeg);
    write_residual_png(rep, cfg.residual_cell_px,
                       o.out_dir + "/pointing_residual_" + (i == 0 ? "left" : "right") + ".png");
  }
  if (csv) std::fclose(csv);
  const std::string dir = save_to_lut_dir ? o.lut_dir : o.out_dir;
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string path = dir + "/" + kLutFile[i];
    const auto s =
        pfollow::opencv::save_lut_yaml(path, out.lut(static_cast<int>(i)), r.cameras[i].name);
    if (s != pfollow::opencv::LutFileStatus::Ok) {
      std::fprintf(stderr, "stereo_follower: cannot write %s: %s\n", path.c_str(),
                   pfollow::opencv::to_string(s));
      return kFailed;
    }
    std::printf("  %s: LUT saved to %s\n", r.cameras[i].name.c_str(), path.c_str());
  }
  luts = out;
  return kOk;
}

int run_table(const Options& o, ex::SimStereoRig& rig, sim::ManualClock& clock, const Luts& luts) {
  ex::DistanceTableConfig cfg;
  if (o.frames > 0) cfg.frames = o.frames;
  cfg.seed = o.seed;
  std::printf(
      "\n2. Distance to a 30 x 30 cm blue sheet (paper 1, Table I), baseline %.2f m, %d frames "
      "each\n",
      rig.spec.baseline_m, cfg.frames);
  Progress progress;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r =
      ex::run_distance_table(rig, clock, luts, cfg, std::ref(progress), [] { return g_stop != 0; });
  progress.done();
  if (g_stop) return kStopped;
  if (r.device) {
    std::fprintf(stderr, "stereo_follower: device failure: %s\n", r.device->describe().c_str());
    return kDevice;
  }
  std::FILE* csv = open_csv(o, "distance_table.csv",
                            "true_m,mean_m,sd_m,frames,failed_frames,uncorrected_mean_m,"
                            "uncorrected_sd_m,paper_mean_m,paper_sd_m");
  std::printf(
      "  the flat sheet's centroid eccentricity corrected (triangulate_planar_target); "
      "'uncorrected' is\n  plain triangulate(), paper 1's method\n");
  std::printf(
      "  true (m) | mean (m)  error (m)  sd (m)   sd %% | uncorrected error (m) | paper: mean (m)  "
      "error (m)  sd (m)   sd %%\n");
  std::printf(
      "  "
      "---------+------------------------------------+-----------------------+--------------------"
      "------------------\n");
  pfollow::examples::Series ours{"pfollow (simulated)", {}, {}, {200, 80, 30}, true, 2};
  pfollow::examples::Series raw{"pfollow, uncorrected", {}, {}, {60, 160, 60}, true, 2};
  pfollow::examples::Series paper{"paper 1, Table I", {}, {}, {40, 40, 200}, true, 2};
  for (const auto& row : r.rows) {
    if (!row.error.empty()) {
      std::printf("  %8.1f | %s\n", row.true_m, row.error.c_str());
      continue;
    }
    const auto& e = row.estimate;
    std::printf("  %8.1f | %8.4f  %+8.4f  %6.4f  %5.2f |            %+8.4f   |", row.true_m, e.mean,
                e.mean - row.true_m, e.sd, 100 * e.sd / row.true_m,
                row.uncorrected.mean - row.true_m);
    if (row.paper)
      std::printf(" %15.4f  %+8.4f  %6.4f  %5.2f\n", row.paper->mean_m,
                  row.paper->mean_m - row.true_m, row.paper->sd_m,
                  100 * row.paper->sd_m / row.true_m);
    else
      std::printf("\n");
    if (csv)
      std::fprintf(csv, "%.2f,%.6f,%.6f,%zu,%d,%.6f,%.6f,%.4f,%.4f\n", row.true_m, e.mean, e.sd,
                   e.n, row.frames_failed, row.uncorrected.mean, row.uncorrected.sd,
                   row.paper ? row.paper->mean_m : std::nan(""),
                   row.paper ? row.paper->sd_m : std::nan(""));
    ours.x.push_back(row.true_m);
    ours.y.push_back(e.mean - row.true_m);
    if (std::isfinite(row.uncorrected.mean))
      raw.x.push_back(row.true_m), raw.y.push_back(row.uncorrected.mean - row.true_m);
    if (row.paper) paper.x.push_back(row.true_m), paper.y.push_back(row.paper->mean_m - row.true_m);
  }
  if (csv) std::fclose(csv);
  pfollow::examples::Plot plot;
  plot.title = "Table I: mean distance error vs distance";
  plot.x_label = "true distance (m)";
  plot.y_label = "mean error (m)";
  plot.series = {ours, raw, paper};
  plot.hlines = {{0.0, "", {120, 120, 120}}};
  pfollow::examples::write_png(plot, o.out_dir + "/distance_table.png");
  std::printf("  (%.1f s)\n", seconds_since(t0));
  if (!r.ok) {
    std::fprintf(stderr, "stereo_follower: distance table incomplete: %s\n", r.error.c_str());
    return kFailed;
  }
  return kOk;
}

/// Writes the follow trace (CSV) and the paper's Fig. 9 / Fig. 10 plots; prints the summary.
void report_follow(const Options& o, const ex::FollowStereoResult& r, const std::string& prefix) {
  if (std::FILE* csv =
          open_csv(o, prefix + "_trace.csv",
                   "t_s,true_distance_m,est_distance_m,true_bearing_rad,est_bearing_rad,robot_x_m,"
                   "robot_y_m,robot_yaw_rad,person_x_m,person_y_m,v_mps,omega_rad_s,left_set_mps,"
                   "right_set_mps,left_mps,right_mps,tracked_left,tracked_right")) {
    for (const auto& q : r.trace)
      std::fprintf(
          csv,
          "%.4f,%.5f,%.5f,%.6f,%.6f,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d\n",
          q.t_s, q.true_distance_m, q.est_distance_m, q.true_bearing_rad, q.est_bearing_rad,
          q.robot_x_m, q.robot_y_m, q.robot_yaw_rad, q.person_x_m, q.person_y_m, q.v_mps,
          q.omega_rad_s, q.left_set_mps, q.right_set_mps, q.left_mps, q.right_mps,
          q.tracked_left ? 1 : 0, q.tracked_right ? 1 : 0);
    std::fclose(csv);
  }
  ex::Series truth{"true distance", {}, {}, {30, 30, 200}, false, 2};
  ex::Series est{"estimated (law of sines)", {}, {}, {200, 120, 30}, false, 1};
  ex::Series robot{"robot", {}, {}, {200, 80, 30}, false, 2};
  ex::Series person{"person", {}, {}, {30, 30, 200}, false, 2};
  for (const auto& q : r.trace) {
    truth.x.push_back(q.t_s), truth.y.push_back(100 * q.true_distance_m);
    est.x.push_back(q.t_s), est.y.push_back(100 * q.est_distance_m);
    robot.x.push_back(q.robot_x_m), robot.y.push_back(q.robot_y_m);
    person.x.push_back(q.person_x_m), person.y.push_back(q.person_y_m);
  }
  ex::Plot fig10;
  fig10.title = "Distance to the person while following (paper 1, Fig. 10)";
  fig10.x_label = "time (s)";
  fig10.y_label = "distance (cm)";
  fig10.series = {truth, est};
  fig10.hlines = {
      {150.0, "set point 150 cm", {60, 160, 60}},
      {100 * ex::FollowStereoResult::kPaperMeanM, "paper 1: mean 166.7 cm", {120, 120, 120}}};
  ex::write_png(fig10, o.out_dir + "/" + prefix + "_distance.png");
  ex::Plot fig9;
  fig9.title = "Paths of the person and the robot in the hallway (paper 1, Fig. 9)";
  fig9.x_label = "x along the hallway (m)";
  fig9.y_label = "y (m)";
  fig9.series = {person, robot};
  fig9.y_min = -1.6, fig9.y_max = 1.6;
  fig9.hlines = {{1.6, "wall", {90, 90, 90}}, {-1.6, "wall", {90, 90, 90}}};
  ex::write_png(fig9, o.out_dir + "/" + prefix + "_paths.png");

  std::printf(
      "  run %s after %d frames (%.1f s simulated); triangulated estimate in %.1f %% of the "
      "frames\n",
      ex::to_string(r.run.end), r.run.frames, r.trace.empty() ? 0.0 : r.trace.back().t_s,
      100 * r.tracked_fraction);
  std::printf("  robot travelled %.1f m\n", r.travelled_m);
  std::printf("  following distance (true, from the world), t = %.0f .. %.0f s:\n", r.stats_from_s,
              r.stats_to_s);
  std::printf("                 | mean (cm)  sd (cm) | set point (cm)\n");
  std::printf("  pfollow (sim)  | %9.1f  %7.1f | %6.1f\n", 100 * r.true_distance.mean,
              100 * r.true_distance.sd, 150.0);
  std::printf("  paper 1        | %9.1f  %7.1f | %6.1f\n",
              100 * ex::FollowStereoResult::kPaperMeanM, 100 * ex::FollowStereoResult::kPaperSdM,
              150.0);
  std::printf("  estimated - true distance: mean %+.1f cm, sd %.1f cm\n",
              100 * r.estimate_error.mean, 100 * r.estimate_error.sd);
  std::printf("  plots: %s/%s_distance.png, %s/%s_paths.png\n", o.out_dir.c_str(), prefix.c_str(),
              o.out_dir.c_str(), prefix.c_str());
}

int run_follow(const Options& o, const Luts& luts, const char* heading, const std::string& prefix) {
  ex::FollowStereoConfig cfg;
  cfg.seed = o.seed;
  if (o.duration_s > 0) cfg.duration_s = o.duration_s;
  if (o.frames > 0) cfg.duration_s = o.frames / 30.0;
  if (o.fail_device == "left") cfg.fail_left_at_s = o.fail_at_s;
  if (o.fail_device == "right") cfg.fail_right_at_s = o.fail_at_s;
  if (o.fail_device == "base") cfg.fail_base_at_s = o.fail_at_s;
  std::printf("\n%s\n", heading);
  std::printf(
      "  the person stands %.0f s 1.5 m ahead (colour learning), then walks down the hallway (%s) "
      "at "
      "%.1f m/s\n",
      cfg.scene.stand_s, sim::to_string(cfg.scene.path), cfg.scene.speed_mps);
  Progress progress;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = ex::run_follow_stereo(luts, cfg, std::ref(progress), [] { return g_stop != 0; });
  progress.done();
  if (r.run.end == ex::FollowEnd::SetupFailed) {
    std::fprintf(stderr, "stereo_follower: follow: %s\n", r.error.c_str());
    return kFailed;
  }
  report_follow(o, r, prefix);
  std::printf("  (%.1f s)\n", seconds_since(t0));
  if (r.run.end == ex::FollowEnd::DeviceFailed) {
    std::fprintf(stderr, "stereo_follower: base stopped: device failure: %s\n", r.error.c_str());
    return kDevice;
  }
  if (r.run.end == ex::FollowEnd::Stopped) return kStopped;
  return kOk;
}

/// Loads both LUT files of `dir`; prints a clear error and returns nullopt when one is missing or
/// bad.
std::optional<Luts> load_luts(const std::string& dir) {
  std::array<std::optional<pfollow::PtuLutd>, 2> lut;
  const pfollow::LutGrid grid{640, 480, 1};
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string path = dir + "/" + kLutFile[i];
    auto f = pfollow::opencv::load_lut_yaml<double>(path);
    if (!f.ok()) {
      std::fprintf(
          stderr,
          "stereo_follower: cannot load the %s camera's LUT: %s: %s (run 'stereo_follower calibrate"
          " --out %s' first)\n",
          i == 0 ? "left" : "right", pfollow::opencv::to_string(f.status), f.message.c_str(),
          dir.c_str());
      return std::nullopt;
    }
    if (f.lut->grid().image_width != grid.image_width ||
        f.lut->grid().image_height != grid.image_height) {
      std::fprintf(stderr,
                   "stereo_follower: %s: LUT is for %dx%d images, the camera gives 640x480\n",
                   path.c_str(), f.lut->grid().image_width, f.lut->grid().image_height);
      return std::nullopt;
    }
    lut[i] = *f.lut;
  }
  return Luts(*lut[0], *lut[1]);
}

}  // namespace

int main(int argc, char** argv) {
  bool help = false;
  const auto opt = parse(argc, argv, help);
  if (help) {
    usage(stdout);
    return kOk;
  }
  if (!opt) return kBadOption;
  std::error_code ec;
  std::filesystem::create_directories(opt->out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "stereo_follower: --out %s: cannot create the folder: %s\n",
                 opt->out_dir.c_str(), ec.message().c_str());
    return kBadOption;
  }
  std::signal(SIGINT, on_sigint);
  std::printf(
      "stereo_follower (paper 1: two uncalibrated pan/tilt cameras), source %s, seed %llu\n",
      opt->source.c_str(), static_cast<unsigned long long>(opt->seed));
  const auto t0 = std::chrono::steady_clock::now();
  int rc = kOk;
  std::optional<Luts> luts;
  const bool need_calibration = opt->command == "calibrate" || opt->command == "scenario";
  if (need_calibration) {
    sim::ManualClock clock;
    ex::SimStereoRig rig({}, clock, opt->seed);
    rc = run_lut(*opt, rig, clock, luts, opt->command == "calibrate");
    if (rc == kOk && (opt->scenario == "distance-table" || opt->scenario == "all"))
      rc = run_table(*opt, rig, clock, *luts);
  }
  if (rc == kOk && (opt->scenario == "follow-stereo" || opt->scenario == "all"))
    rc = run_follow(*opt, *luts,
                    "3. Following a person down the hallway at 1.5 m (paper 1, Sec. VI-B)",
                    "follow_stereo");
  if (opt->command == "follow") {
    luts = load_luts(opt->lut_dir);
    if (!luts) return kFailed;
    std::printf("LUTs loaded from %s/\n", opt->lut_dir.c_str());
    rc = run_follow(*opt, *luts, "Following the person (simulated hallway)", "follow");
  }
  if (rc == kStopped) std::printf("stopped by Ctrl-C (base stopped)\n");
  std::printf("\n%s in %.1f s; outputs in %s/\n", rc == kOk ? "done" : "ended", seconds_since(t0),
              opt->out_dir.c_str());
  return rc;
}
