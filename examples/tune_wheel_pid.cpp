// tune_wheel_pid: wheel-speed PID gains from a logged motor test, without MATLAB (Kinect paper,
// Sec. 4.2: the motor's transfer function identified from 200 velocity samples, then PID gains
// from a simulation of the loop; settling about 2.3 s simulated, 2 s on the robot).
//
// Reads a CSV motor log (examples/common/csv_log.hpp: header t_s,u,y; t_s in s, u the motor
// command held until the next sample, y the wheel speed in m/s), identifies an FOPDT model and an
// ARX model, prints each tuning rule's gains and its predicted step metrics, and writes a PNG of
// measured vs model vs closed-loop responses. --make-sample writes the simulated motor's log that
// ships as examples/data/wheel_motor_log.csv.
//
// The closed loop is predicted in deviation variables: a setpoint step from 0 with the plant at
// rest (the model's output offset is a constant disturbance that the integral removes), the PID
// running at the log's sample time with output limits +-u_limit, back-calculation anti-windup
// (automatic tracking time) and, for the PID rules, a derivative filter Tf = Td / 10.
// Exit codes: 0 done, 2 bad options or unusable input (missing file, garbled CSV, data the
// identification rejects), 1 the plot cannot be written.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/csv_log.hpp"
#include "pfollow/fopdt_model.hpp"
#include "pfollow/motor_identification.hpp"
#include "pfollow/pid.hpp"
#include "pfollow/pid_tuning.hpp"

namespace {

namespace fs = std::filesystem;
using pfollow::examples::CsvLog;

// The simulated motor of the shipped sample (see make_sample()).
constexpr double kSampleGain = 0.85;        // (m/s) per unit of command
constexpr double kSampleTimeConstS = 0.6;   // s
constexpr double kSampleDelayS = 0.2;       // s
constexpr double kSampleOffsetMps = -0.03;  // m/s at u = 0 (friction)
constexpr double kSampleTsS = 0.05;         // 20 Hz speed samples
constexpr double kSampleNoiseMps = 0.01;    // speed noise sd
constexpr std::size_t kSampleN = 200;       // the paper's 200 samples

struct Options {
  std::string log_path;
  std::string out_dir = ".";
  double tau_c_s = std::nan("");  // NaN: the identified delay (SIMC's tight tuning)
  double setpoint_mps = 0.5;
  double u_limit = 1.0;
  int na = 2, nb = 2, nk = -1;  // nk < 0: 1 + floor(θ / Ts) from the FOPDT fit
  std::string make_sample;
  std::uint64_t seed = 1;
};

#ifndef PFOLLOW_EXAMPLE_DATA_REL
#define PFOLLOW_EXAMPLE_DATA_REL "../share/pfollow"
#endif

// The shipped sample, found relative to this executable: data/ beside it (the build tree), else
// PFOLLOW_EXAMPLE_DATA_REL from it (installed: <prefix>/bin -> <prefix>/share/pfollow). Empty if
// neither exists.
std::string default_log(const char* argv0) {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) exe = fs::absolute(argv0, ec);
  const fs::path dir = exe.parent_path();
  for (const fs::path& p : {dir / "data" / "wheel_motor_log.csv",
                            dir / PFOLLOW_EXAMPLE_DATA_REL / "wheel_motor_log.csv"}) {
    if (fs::is_regular_file(p, ec)) return p.lexically_normal().string();
  }
  return {};
}

void usage() {
  std::printf(
      "usage: tune_wheel_pid [--log FILE] [--tau-c S] [--setpoint MPS] [--u-limit U] [--out DIR]\n"
      "                      [--na N] [--nb N] [--nk N]\n"
      "       tune_wheel_pid --make-sample FILE [--seed N]\n"
      "  --log FILE        CSV motor log: header t_s,u,y; t_s [s] regular, u the command held\n"
      "                    until the next sample, y the wheel speed [m/s]\n"
      "                    (default: the shipped examples/data/wheel_motor_log.csv)\n"
      "  --tau-c S         closed-loop time constant of the tuning rules [s] (default: the\n"
      "                    identified delay, SIMC's tight tuning)\n"
      "  --setpoint MPS    speed step of the predicted closed loop [m/s] (default 0.5)\n"
      "  --u-limit U       command limits +-U of the predicted loop (default 1: duty)\n"
      "  --out DIR         where tune_wheel_pid.png goes (default .)\n"
      "  --na/--nb/--nk N  ARX orders (default 2, 2 and nk = 1 + floor(delay / Ts))\n"
      "  --make-sample FILE  write the simulated motor's log (K %.2f (m/s)/u, T %.2f s,\n"
      "                    delay %.2f s, offset %.2f m/s, Ts %.2f s, noise sd %.2f m/s) and exit\n"
      "  --seed N          noise seed of --make-sample (default 1)\n"
      "exit codes: 0 done, 2 bad options or unusable log, 1 cannot write the plot\n",
      kSampleGain, kSampleTimeConstS, kSampleDelayS, kSampleOffsetMps, kSampleTsS, kSampleNoiseMps);
}

[[noreturn]] void die(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "tune_wheel_pid: %s\n", msg.c_str());
  std::exit(code);
}

double parse_number(const std::string& name, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v)) {
    die(name + " needs a number, got '" + text + "'");
  }
  return v;
}

int parse_int(const std::string& name, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < -1000000 || v > 1000000) {
    die(name + " needs an integer, got '" + text + "'");
  }
  return static_cast<int>(v);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage();
      std::exit(0);
    }
    static const char* const known[] = {"--log",      "--out",     "--make-sample", "--tau-c",
                                        "--setpoint", "--u-limit", "--na",          "--nb",
                                        "--nk",       "--seed"};
    if (std::find(std::begin(known), std::end(known), a) == std::end(known)) {
      die("unknown option '" + a + "' (see --help)");
    }
    if (i + 1 >= argc) die(a + " needs a value (see --help)");
    const char* v = argv[++i];
    if (a == "--log") {
      o.log_path = v;
    } else if (a == "--out") {
      o.out_dir = v;
    } else if (a == "--make-sample") {
      o.make_sample = v;
    } else if (a == "--tau-c") {
      o.tau_c_s = parse_number(a, v);
      if (!(o.tau_c_s > 0)) die("--tau-c must be > 0");
    } else if (a == "--setpoint") {
      o.setpoint_mps = parse_number(a, v);
      if (o.setpoint_mps == 0) die("--setpoint must not be 0");
    } else if (a == "--u-limit") {
      o.u_limit = parse_number(a, v);
      if (!(o.u_limit > 0)) die("--u-limit must be > 0");
    } else if (a == "--na") {
      o.na = parse_int(a, v);
    } else if (a == "--nb") {
      o.nb = parse_int(a, v);
    } else if (a == "--nk") {
      o.nk = parse_int(a, v);
      if (o.nk < 0) die("--nk must be >= 0");
    } else if (a == "--seed") {
      const int s = parse_int(a, v);
      if (s < 0) die("--seed must be >= 0");
      o.seed = static_cast<std::uint64_t>(s);
    } else {
      die("unknown option '" + a + "' (see --help)");
    }
  }
  if (!pfollow::ArxOrder{o.na, o.nb, std::max(o.nk, 0)}.valid()) {
    die("ARX orders need 0 <= na <= 16, 1 <= nb <= 16, 0 <= nk <= 10000");
  }
  if (o.log_path.empty() && o.make_sample.empty()) {
    o.log_path = default_log(argv[0]);
    if (o.log_path.empty())
      die("the shipped sample log wheel_motor_log.csv is not beside this binary; pass --log FILE");
  }
  return o;
}

// ---------------------------------------------------------------------------------------------
// The simulated motor: the exact FOPDT response to the held command, plus Gaussian speed noise
// (Box-Muller on std::mt19937_64, so a seed gives the same file with any standard library).

int make_sample(const Options& o) {
  CsvLog log;
  for (std::size_t k = 0; k < kSampleN; ++k) {
    const double t = kSampleTsS * static_cast<double>(k);
    log.t_s.push_back(t);
    log.u.push_back(t < 1.0 - 1e-9 ? 0.1 : (t < 6.0 - 1e-9 ? 0.6 : 0.3));
  }
  log.y.resize(kSampleN);
  pfollow::simulate_zoh(pfollow::FopdtModeld{kSampleGain, kSampleTimeConstS, kSampleDelayS},
                        kSampleTsS, log.u.data(), kSampleN, log.y.data(), kSampleOffsetMps);
  std::mt19937_64 rng(o.seed);
  const auto uniform = [&rng] {
    return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);  // (0, 1)
  };
  for (std::size_t k = 0; k < kSampleN; k += 2) {
    const double r = std::sqrt(-2.0 * std::log(uniform())),
                 phi = 2.0 * 3.14159265358979323846 * uniform();
    log.y[k] += kSampleNoiseMps * r * std::cos(phi);
    if (k + 1 < kSampleN) log.y[k + 1] += kSampleNoiseMps * r * std::sin(phi);
  }
  char line[256];
  std::snprintf(line, sizeof line,
                "simulated wheel motor: K %.2f (m/s)/u, T %.2f s, delay %.2f s, offset %.2f m/s, "
                "noise sd %.3f m/s, seed %llu",
                kSampleGain, kSampleTimeConstS, kSampleDelayS, kSampleOffsetMps, kSampleNoiseMps,
                static_cast<unsigned long long>(o.seed));
  std::ofstream out(o.make_sample);
  if (!out) die("cannot write '" + o.make_sample + "'");
  const std::vector<std::string> comments{
      "wheel motor step test for tune_wheel_pid (pfollow), made by tune_wheel_pid --make-sample",
      line,
      "t_s: time [s]; u: motor command (duty) held until the next sample; y: wheel speed [m/s]"};
  if (!pfollow::examples::write_csv_log(out, log, comments))
    die("cannot write '" + o.make_sample + "'");
  std::printf("wrote %s: %zu samples, Ts %.3f s\n", o.make_sample.c_str(), kSampleN, kSampleTsS);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Plotting with OpenCV: panels with axes, ticks and a legend.

struct Series {
  std::string name;
  cv::Scalar color;
  std::vector<double> x, y;
  bool dots = false;
  bool dashed = false;
};

double nice_step(double range, int target_ticks) {
  const double raw = range / target_ticks;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * mag >= raw) return m * mag;
  }
  return 10 * mag;
}

std::string tick_label(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof buf, "%.*f", std::min(decimals, 4),
                std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

void draw_panel(cv::Mat& img, const cv::Rect& area, const std::string& title,
                const std::string& y_label, const std::vector<Series>& series, bool legend_bottom) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const Series& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad;
  y1 += pad;
  const cv::Rect plot(area.x + 70, area.y + 50, area.width - 90, area.height - 95);
  const auto px = [&](double x) {
    return static_cast<int>(std::lround(plot.x + (x - x0) / (x1 - x0) * plot.width));
  };
  const auto py = [&](double y) {
    return static_cast<int>(std::lround(plot.y + plot.height - (y - y0) / (y1 - y0) * plot.height));
  };
  const cv::Scalar black(0, 0, 0), grid(225, 225, 225);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  // Ticks and grid.
  const double xs = nice_step(x1 - x0, 10), ys = nice_step(y1 - y0, 6);
  for (double x = std::ceil(x0 / xs) * xs; x <= x1 + 1e-9 * xs; x += xs) {
    cv::line(img, {px(x), plot.y}, {px(x), plot.y + plot.height}, grid, 1);
    cv::line(img, {px(x), plot.y + plot.height}, {px(x), plot.y + plot.height + 5}, black, 1);
    const std::string l = tick_label(x, xs);
    cv::putText(img, l, {px(x) - 4 * static_cast<int>(l.size()), plot.y + plot.height + 20}, font,
                0.42, black, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(y0 / ys) * ys; y <= y1 + 1e-9 * ys; y += ys) {
    cv::line(img, {plot.x, py(y)}, {plot.x + plot.width, py(y)}, grid, 1);
    cv::line(img, {plot.x - 5, py(y)}, {plot.x, py(y)}, black, 1);
    const std::string l = tick_label(y, ys);
    cv::putText(img, l, {plot.x - 10 - 8 * static_cast<int>(l.size()), py(y) + 4}, font, 0.42,
                black, 1, cv::LINE_AA);
  }
  cv::rectangle(img, plot, black, 1);
  cv::putText(img, title, {plot.x, area.y + 22}, font, 0.6, black, 1, cv::LINE_AA);
  cv::putText(img, "t (s)", {plot.x + plot.width / 2 - 15, plot.y + plot.height + 40}, font, 0.45,
              black, 1, cv::LINE_AA);
  cv::putText(img, y_label, {area.x + 4, plot.y - 8}, font, 0.45, black, 1, cv::LINE_AA);
  // Data, clipped to the plot.
  cv::Mat roi = img(plot);
  const cv::Point off(plot.x, plot.y);
  for (const Series& s : series) {
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      const cv::Point p(px(s.x[i]), py(s.y[i]));
      if (s.dots) {
        cv::circle(roi, p - off, 2, s.color, cv::FILLED, cv::LINE_AA);
      } else if (i > 0 && std::isfinite(s.y[i - 1]) && (!s.dashed || (i / 4) % 2 == 0)) {
        cv::line(roi, cv::Point(px(s.x[i - 1]), py(s.y[i - 1])) - off, p - off, s.color, 2,
                 cv::LINE_AA);
      }
    }
  }
  // Legend, top or bottom right.
  int width = 0;
  for (const Series& s : series) width = std::max(width, 8 * static_cast<int>(s.name.size()));
  const int box_h = 18 * static_cast<int>(series.size()) + 8;
  const cv::Rect box(plot.x + plot.width - width - 50,
                     legend_bottom ? plot.y + plot.height - box_h - 8 : plot.y + 8, width + 42,
                     box_h);
  cv::rectangle(img, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(img, box, black, 1);
  for (std::size_t i = 0; i < series.size(); ++i) {
    const int yy = box.y + 14 + 18 * static_cast<int>(i);
    if (series[i].dots) {
      cv::circle(img, {box.x + 15, yy - 4}, 3, series[i].color, cv::FILLED, cv::LINE_AA);
    } else {
      const int gap = series[i].dashed ? 8 : 0;
      cv::line(img, {box.x + 5, yy - 4}, {box.x + 16 - gap / 2, yy - 4}, series[i].color, 2,
               cv::LINE_AA);
      cv::line(img, {box.x + 16 + gap / 2, yy - 4}, {box.x + 27, yy - 4}, series[i].color, 2,
               cv::LINE_AA);
    }
    cv::putText(img, series[i].name, {box.x + 34, yy}, font, 0.42, black, 1, cv::LINE_AA);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  if (!o.make_sample.empty()) return make_sample(o);

  const auto csv = pfollow::examples::read_csv_log(o.log_path);
  if (!csv.ok()) die(csv.error);
  const CsvLog& log = csv.log;
  const pfollow::MotorLogView<double> view{log.t_s.data(), log.u.data(), log.y.data(),
                                           log.t_s.size()};

  const auto fit = pfollow::identify_fopdt(view);
  if (!fit.ok()) {
    using S = pfollow::IdentificationStatus;
    const bool names_sample = fit.status == S::NonFiniteTime || fit.status == S::NonFiniteInput ||
                              fit.status == S::NonFiniteOutput ||
                              fit.status == S::TimeNotIncreasing ||
                              fit.status == S::IrregularSampling;
    die(o.log_path + ": identification failed: " + pfollow::to_string(fit.status) +
        (names_sample ? " at sample " + std::to_string(fit.bad_sample) + " (line " +
                            std::to_string(log.line[fit.bad_sample]) + ")"
                      : std::string()));
  }
  const double ts = fit.sample_time_s;
  const pfollow::FopdtModeld& model = fit.model;
  std::printf("tune_wheel_pid: %s, %zu samples, Ts %.4f s\n", o.log_path.c_str(), view.size, ts);
  std::printf(
      "FOPDT  K %.4f (m/s)/u  T %.4f s  delay %.4f s  offset %.4f m/s  fit %.1f %%  (rms %.4f m/s, "
      "%d LM iterations)\n",
      model.gain, model.time_constant_s, model.delay_s, fit.output_offset, fit.fit_percent,
      fit.rms_error, fit.iterations);

  pfollow::ArxOrder order{o.na, o.nb, o.nk};
  if (order.nk < 0) order.nk = 1 + static_cast<int>(std::floor(model.delay_s / ts));
  if (!order.valid()) die("ARX orders need 0 <= na <= 16, 1 <= nb <= 16, 0 <= nk <= 10000");
  const auto arx = pfollow::identify_arx(view, order);
  std::vector<double> arx_sim(view.size, std::nan(""));
  if (arx.ok()) {
    std::printf("ARX(%d,%d,%d)  a =", order.na, order.nb, order.nk);
    for (double v : arx.a) std::printf(" %.4f", v);
    std::printf("  b =");
    for (double v : arx.b) std::printf(" %.4f", v);
    std::printf("  offset %.4f  fit %.1f %% (one step ahead %.1f %%), %s\n", arx.offset,
                arx.fit_percent, arx.prediction_fit_percent, arx.stable ? "stable" : "UNSTABLE");
    pfollow::simulate_arx(arx, view, arx_sim.data());
  } else {
    std::printf("ARX(%d,%d,%d)  not identified: %s\n", order.na, order.nb, order.nk,
                pfollow::to_string(arx.status));
  }

  // Tuning rules and their predicted closed loops.
  const double tau_c = std::isnan(o.tau_c_s) ? std::max(model.delay_s, ts) : o.tau_c_s;
  pfollow::ClosedLoopSpecd spec;
  spec.setpoint = o.setpoint_mps;
  spec.initial_output = 0;
  spec.dt_s = ts;
  spec.duration_s = std::max(5.0, 10 * (model.time_constant_s + model.delay_s));
  std::printf(
      "closed loop: speed step 0 -> %.2f m/s, |u| <= %.2f, PID every %.3f s, tau_c %.3f s\n",
      o.setpoint_mps, o.u_limit, ts, tau_c);
  std::printf("%-8s %8s %8s %8s %9s %12s %10s %9s\n", "rule", "kp", "ki", "kd", "rise(s)",
              "settle2%(s)", "overshoot", "peak|u|");
  struct Closed {
    std::string name;
    pfollow::PidGainsd gains;
    std::vector<pfollow::ClosedLoopSample<double>> trace;
    bool duplicate = false;  // same gains as an earlier rule: drawn dashed on top of it
  };
  std::vector<Closed> loops;
  for (const auto rule : {pfollow::TuningRule::SimcPi, pfollow::TuningRule::SimcPid,
                          pfollow::TuningRule::ImcPi, pfollow::TuningRule::ImcPid}) {
    const auto gains = pfollow::tune_pid(model, rule, tau_c);
    if (!gains) {
      std::printf("%-8s no gains\n", pfollow::to_string(rule));
      continue;
    }
    pfollow::PidConfigd cfg;
    cfg.set_gains(*gains);
    cfg.output_min = -o.u_limit;
    cfg.output_max = o.u_limit;
    cfg.anti_windup = pfollow::AntiWindup::BackCalculation;
    if (gains->kd > 0 && gains->kp > 0) cfg.derivative_filter_s = gains->kd / gains->kp / 10;
    Closed c{pfollow::to_string(rule), *gains, {}};
    for (const Closed& earlier : loops) {
      if (earlier.gains.kp == gains->kp && earlier.gains.ki == gains->ki &&
          earlier.gains.kd == gains->kd && !earlier.duplicate) {
        c.name += " (= " + earlier.name + ")";
        c.duplicate = true;
      }
    }
    c.trace.reserve(static_cast<std::size_t>(std::llround(spec.duration_s / spec.dt_s)) + 1);
    const auto res = pfollow::simulate_closed_loop(model, cfg, spec, &c.trace);
    if (!res.ok()) {
      std::printf("%-8s %8.3f %8.3f %8.3f  simulation: %s\n", pfollow::to_string(rule), gains->kp,
                  gains->ki, gains->kd, pfollow::to_string(res.status));
      continue;
    }
    const auto& m = res.metrics;
    std::printf("%-8s %8.3f %8.3f %8.3f %9.3f %12.3f %9.1f%% %9.3f%s%s\n", pfollow::to_string(rule),
                gains->kp, gains->ki, gains->kd, m.rise_time_s, m.settling_time_s,
                100 * m.overshoot_fraction, m.peak_effort, m.settled ? "" : "  (not settled)",
                c.duplicate ? "  (same gains as SimcPi: tau_I = T)" : "");
    loops.push_back(std::move(c));
  }

  // Plot: measured vs models (top), predicted closed loops (bottom).
  std::vector<double> t_rel(view.size), fopdt_sim(view.size);
  for (std::size_t k = 0; k < view.size; ++k) t_rel[k] = log.t_s[k] - log.t_s[0];
  pfollow::simulate_zoh(model, ts, log.u.data(), view.size, fopdt_sim.data(), fit.output_offset);
  cv::Mat img(900, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  char title[160];
  std::snprintf(title, sizeof title,
                "Motor log and identified models (FOPDT fit %.1f %%, ARX fit %.1f %%)",
                fit.fit_percent, arx.ok() ? arx.fit_percent : std::nan(""));
  std::vector<Series> top{{"measured y", cv::Scalar(120, 120, 120), t_rel, log.y, true, false},
                          {"FOPDT model", cv::Scalar(200, 90, 0), t_rel, fopdt_sim, false, false},
                          {"command u", cv::Scalar(0, 0, 0), t_rel, log.u, false, true}};
  if (arx.ok())
    top.insert(top.begin() + 2,
               {"ARX model", cv::Scalar(40, 160, 40), t_rel, arx_sim, false, false});
  draw_panel(img, cv::Rect(0, 0, 1000, 450), title, "speed (m/s), command", top, false);
  const cv::Scalar colors[4] = {cv::Scalar(200, 90, 0), cv::Scalar(0, 0, 200),
                                cv::Scalar(40, 160, 40), cv::Scalar(160, 0, 160)};
  std::vector<Series> bottom;
  for (std::size_t i = 0; i < loops.size(); ++i) {
    Series s{loops[i].name, colors[i % 4], {}, {}, false, loops[i].duplicate};
    for (const auto& p : loops[i].trace) {
      s.x.push_back(p.t_s);
      s.y.push_back(p.y);
    }
    bottom.push_back(std::move(s));
  }
  if (!loops.empty()) {
    Series sp{"setpoint", cv::Scalar(0, 0, 0), {}, {}, false, true};
    for (const auto& p : loops[0].trace) {
      sp.x.push_back(p.t_s);
      sp.y.push_back(p.setpoint);
    }
    bottom.push_back(std::move(sp));
  }
  std::snprintf(title, sizeof title,
                "Predicted closed loop on the FOPDT model (tau_c %.2f s, |u| <= %.2f)", tau_c,
                o.u_limit);
  draw_panel(img, cv::Rect(0, 450, 1000, 450), title, "speed (m/s)", bottom, true);
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  const std::string png = (fs::path(o.out_dir) / "tune_wheel_pid.png").string();
  bool written = false;
  try {
    written = cv::imwrite(png, img);
  } catch (const cv::Exception&) {
    written = false;
  }
  if (!written) die("cannot write '" + png + "'", 1);
  std::printf("plot: %s\n", png.c_str());
  return 0;
}
