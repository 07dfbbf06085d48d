// tune_wheel_pid: wheel-speed PID gains from a logged motor test, without MATLAB ([P2],
// Sec. 4.2: the motor identified from 200 velocity samples, PID gains from a simulated loop).
// Reads a CSV motor log (common/csv_log.hpp), identifies FOPDT and ARX models, prints each tuning
// rule's gains and predicted step metrics (common/motor_tuning.hpp: the loop as predicted) and
// writes a PNG of measured vs model vs closed-loop responses. --make-sample writes the simulated
// motor's log that ships as examples/data/wheel_motor_log.csv.
// Decided: an FOPDT fit below --min-fit (default 50 %: the model's error is more than half the
// output's spread) gives no gains (exit 3); below 80 % the gains come with a warning. A negative
// plant gain (the speed falls as the command rises) is reverse action: the gains are magnitudes
// and the controller needs PidAction::Reverse (PidConfig::set_gains copies it from the rule).
// Exit codes: 0 done, 1 the plot cannot be written, 2 bad options or unusable log, 3 poor fit.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "common/csv_log.hpp"
#include "common/motor_tuning.hpp"
#include "common/options.hpp"
#include "common/plot.hpp"
#include "pfollow/motor_identification.hpp"

#ifndef PFOLLOW_EXAMPLE_DATA_REL  // the installed data relative to the installed binary
#define PFOLLOW_EXAMPLE_DATA_REL "../share/pfollow"
#endif

namespace {

namespace fs = std::filesystem;
namespace ex = pfollow::examples;
using M = ex::SampleMotor;
constexpr double kWarnFitPercent = 80;

struct Options {
  std::string log_path, out_dir = ".", make_sample;
  double tau_c_s = std::nan(""), setpoint_mps = 0.5, u_limit = 1.0, min_fit = 50;
  int na = 2, nb = 2, nk = -1;  // nk < 0: 1 + floor(θ / Ts) from the FOPDT fit
  std::uint64_t seed = 1;
};

const ex::cli::OptionParser& parser() {
  static const std::string data_note =
      std::string(
          "CSV motor log: header t_s,u,y; t_s [s] regular, u the command held until the\n"
          "next sample, y the wheel speed [m/s] (default: the shipped sample\n"
          "wheel_motor_log.csv beside this binary, data/ or ") +
      PFOLLOW_EXAMPLE_DATA_REL + "/)";
  static const ex::cli::OptionParser p(
      "tune_wheel_pid",
      "Identifies a wheel motor (FOPDT and ARX) from a logged response and tunes its speed PID\n"
      "(SIMC, improved SIMC, IMC), with the predicted closed loops. A negative gain K (reverse\n"
      "action) gives gain magnitudes for PidAction::Reverse. Exit codes here: 0 done, 1 cannot\n"
      "write the plot, 2 bad options or unusable log, 3 poor fit (no gains).",
      {},
      {{"log", "FILE", data_note},
       {"tau-c", "S", "closed-loop time constant of the rules [s] (default: the delay)"},
       {"setpoint", "MPS", "speed step of the predicted closed loop [m/s] (default 0.5)"},
       {"u-limit", "U", "command limits +-U of the predicted loop (default 1: duty)"},
       {"out", "DIR", "where tune_wheel_pid.png goes (default .)"},
       {"na", "N", "ARX output order (default 2)"},
       {"nb", "N", "ARX input order (default 2)"},
       {"nk", "N", "ARX input delay in samples (default 1 + floor(delay / Ts))"},
       {"min-fit", "PCT",
        "no gains if the FOPDT fit is below PCT % (default 50; a warning below 80 %)"},
       {"make-sample", "FILE", "write the simulated motor's log to FILE and exit"},
       {"seed", "N", "noise seed of --make-sample (default 1)"}});
  return p;
}

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

[[noreturn]] void die(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "tune_wheel_pid: %s\n", msg.c_str());
  std::exit(code);
}

Options parse(int argc, char** argv) {
  std::string error;
  const auto p = parser().parse(argc, argv, error);
  if (!p) die(error + " (see --help)");
  if (p->help) std::fputs(parser().help(p->command).c_str(), stdout), std::exit(0);
  ex::cli::Values v(*p);
  Options o;
  o.make_sample = v.text("make-sample", "");
  for (const auto& [name, value] : p->values) {  // --make-sample only writes the sample log
    if (!o.make_sample.empty() && name != "make-sample" && name != "seed")
      die("--" + name + " does not apply to --make-sample (it only writes the sample log)");
    if (o.make_sample.empty() && name == "seed")
      die("--seed applies only to --make-sample (the sample's noise)");
  }
  o.log_path = v.text("log", "");
  o.out_dir = v.text("out", ".");
  o.tau_c_s = v.number("tau-c", 1e-6, 1e6, std::nan(""), "needs a number in [1e-06, 1e+06]");
  o.setpoint_mps = v.number("setpoint", -1e6, 1e6, 0.5, "needs a non-zero number in [-1e6, 1e6]");
  o.u_limit = v.number("u-limit", 1e-9, 1e9, 1.0, "needs a number in [1e-09, 1e+09]");
  o.min_fit = v.number("min-fit", -1e9, 100, 50, "needs a number up to 100");
  o.na = static_cast<int>(v.integer("na", 0, 16, 2, "needs a number in [0, 16]"));
  o.nb = static_cast<int>(v.integer("nb", 1, 16, 2, "needs a number in [1, 16]"));
  o.nk = static_cast<int>(v.integer("nk", 0, 10000, -1, "needs a number in [0, 10000]"));
  o.seed =
      static_cast<std::uint64_t>(v.integer("seed", 0, 2000000000, 1, "needs a number in [0, 2e9]"));
  if (v.ok() && o.setpoint_mps == 0) v.fail("setpoint", "must not be 0", "0");
  if (!v.ok()) die(v.error());
  if (o.make_sample.empty() && o.log_path.empty()) {
    o.log_path = ex::find_data_file(argv[0], "wheel_motor_log.csv", PFOLLOW_EXAMPLE_DATA_REL);
    if (o.log_path.empty())
      die("no --log FILE given and the shipped sample is not beside this binary");
  }
  return o;
}

// The ARX model (nk from the FOPDT delay unless given), printed; arx_sim its simulated response.
pfollow::ArxFitd arx_fit(const pfollow::MotorLogView<double>& view, const Options& o,
                         const pfollow::FopdtModeld& model, double ts,
                         std::vector<double>& arx_sim) {
  pfollow::ArxOrder order{o.na, o.nb,
                          o.nk < 0 ? 1 + static_cast<int>(std::floor(model.delay_s / ts)) : o.nk};
  if (!order.valid()) die("ARX orders need 0 <= na <= 16, 1 <= nb <= 16, 0 <= nk <= 10000");
  const auto arx = pfollow::identify_arx(view, order);
  arx_sim.assign(view.size, std::nan(""));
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
  return arx;
}

// " (= SimcPi)" if an earlier rule has the same gains.
std::string same_as(const std::vector<ex::RuleLoop>& loops, const ex::RuleLoop& l) {
  if (l.same_as < 0) return {};
  return std::string(" (= ") + pfollow::to_string(loops[static_cast<std::size_t>(l.same_as)].rule) +
         ")";
}

// Prints each rule's gains and predicted step metrics.
void print_rules(const std::vector<ex::RuleLoop>& loops, double ts, double tau_c,
                 const Options& o) {
  std::printf(
      "closed loop: speed step 0 -> %.2f m/s, |u| <= %.2f, PID every %.3f s, tau_c %.3f s\n",
      o.setpoint_mps, o.u_limit, ts, tau_c);
  std::printf("%-8s %8s %8s %8s %9s %12s %10s %9s\n", "rule", "kp", "ki", "kd", "rise(s)",
              "settle2%(s)", "overshoot", "peak|u|");
  for (const ex::RuleLoop& l : loops) {
    const auto& g = l.gains;
    const auto& m = l.result.metrics;
    if (!l.tuned) {
      std::printf("%-8s no gains\n", pfollow::to_string(l.rule));
    } else if (!l.result.ok()) {
      std::printf("%-8s %8.3f %8.3f %8.3f  simulation: %s\n", pfollow::to_string(l.rule), g.kp,
                  g.ki, g.kd, pfollow::to_string(l.result.status));
    } else {
      std::printf("%-8s %8.3f %8.3f %8.3f %9.3f %12.3f %9.1f%% %9.3f%s%s\n",
                  pfollow::to_string(l.rule), g.kp, g.ki, g.kd, m.rise_time_s, m.settling_time_s,
                  100 * m.overshoot_fraction, m.peak_effort, m.settled ? "" : "  (not settled)",
                  same_as(loops, l).c_str());
    }
  }
}

// Measured vs models (top), predicted closed loops (bottom; when there are gains).
bool plot(const Options& o, const ex::CsvLog& log, const pfollow::FopdtFitd& fit,
          const pfollow::ArxFitd& arx, const std::vector<double>& arx_sim,
          const std::vector<ex::RuleLoop>& loops, double tau_c) {
  const std::size_t n = log.t_s.size();
  std::vector<double> t(n), fopdt(n);
  for (std::size_t k = 0; k < n; ++k) t[k] = log.t_s[k] - log.t_s[0];
  pfollow::simulate_zoh(fit.model, fit.sample_time_s, log.u.data(), n, fopdt.data(),
                        fit.output_offset);
  char title[160];
  std::snprintf(title, sizeof title,
                "Motor log and identified models (FOPDT fit %.1f %%, ARX fit %.1f %%)",
                fit.fit_percent, arx.ok() ? arx.fit_percent : std::nan(""));
  ex::Plot top{title, "t (s)", "speed (m/s), command", {}, {}};
  top.width_px = 1000, top.height_px = 450;
  top.series = {{"measured y", t, log.y, {120, 120, 120}, true, 0},
                {"FOPDT model", t, fopdt, {200, 90, 0}, false, 2}};
  if (arx.ok()) top.series.push_back({"ARX model", t, arx_sim, {40, 160, 40}, false, 2});
  top.series.push_back({"command u", t, log.u, {0, 0, 0}, false, 1, true});
  std::vector<ex::Plot> plots;
  plots.push_back(std::move(top));
  if (!loops.empty()) {
    std::snprintf(title, sizeof title,
                  "Predicted closed loop on the FOPDT model (tau_c %.2f s, |u| <= %.2f)", tau_c,
                  o.u_limit);
    ex::Plot bottom{title, "t (s)", "speed (m/s)", {}, {{o.setpoint_mps, "setpoint", {0, 0, 0}}}};
    bottom.width_px = 1000, bottom.height_px = 450;
    const cv::Scalar colours[4] = {{200, 90, 0}, {0, 0, 200}, {40, 160, 40}, {160, 0, 160}};
    for (std::size_t i = 0; i < loops.size(); ++i) {
      const ex::RuleLoop& l = loops[i];
      if (!l.tuned || !l.result.ok()) continue;
      ex::Series s{pfollow::to_string(l.rule) + same_as(loops, l), {}, {}, colours[i % 4]};
      s.dashed = l.same_as >= 0;
      for (const auto& p : l.trace) s.x.push_back(p.t_s), s.y.push_back(p.y);
      bottom.series.push_back(std::move(s));
    }
    plots.push_back(std::move(bottom));
  }
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  const std::string png = (fs::path(o.out_dir) / "tune_wheel_pid.png").string();
  if (!ex::write_png(plots, png)) return false;
  std::printf("plot: %s\n", png.c_str());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  if (!o.make_sample.empty()) {
    if (!ex::write_sample_log(o.make_sample, o.seed)) die("cannot write '" + o.make_sample + "'");
    std::printf("wrote %s: %zu samples, Ts %.3f s\n", o.make_sample.c_str(), M::kSamples, M::kTsS);
    return 0;
  }
  const auto csv = ex::read_csv_log(o.log_path);
  if (!csv.ok()) die(csv.error);
  const ex::CsvLog& log = csv.log;
  const pfollow::MotorLogView<double> view{log.t_s.data(), log.u.data(), log.y.data(),
                                           log.t_s.size()};
  const auto fit = pfollow::identify_fopdt(view);
  if (!fit.ok()) {
    const bool sample = ex::names_sample(fit.status);
    die(o.log_path + ": identification failed: " + pfollow::to_string(fit.status) +
        (sample ? " at sample " + std::to_string(fit.bad_sample) + " (line " +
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
  if (model.gain < 0)
    std::printf(
        "reverse action: K < 0, the speed falls as the command rises. The gains below are\n"
        "  magnitudes: use PidAction::Reverse (PidConfig::set_gains copies it from tune_pid)\n"
        "  or flip the command's sign in the driver.\n");
  std::vector<double> arx_sim;
  const auto arx = arx_fit(view, o, model, ts, arx_sim);
  const double tau_c = std::isnan(o.tau_c_s) ? std::max(model.delay_s, ts) : o.tau_c_s;
  const bool poor = !(fit.fit_percent >= o.min_fit);
  std::vector<ex::RuleLoop> loops;
  if (!poor) loops = ex::predict_rules(model, tau_c, ts, o.setpoint_mps, o.u_limit);
  if (!poor) print_rules(loops, ts, tau_c, o);
  const bool plotted = plot(o, log, fit, arx, arx_sim, loops, tau_c);
  if (poor)
    die("FOPDT fit " + g(fit.fit_percent) + " % is below --min-fit " + g(o.min_fit) +
            " %: the model does not describe this log, no gains (check the log: a step the motor "
            "follows, no saturation, the right columns)",
        3);
  if (fit.fit_percent < kWarnFitPercent)
    std::fprintf(
        stderr,
        "tune_wheel_pid: WARNING: FOPDT fit %.1f %% < %.0f %%: noisy or not first-order; check "
        "the predicted loop on the robot before trusting these gains\n",
        fit.fit_percent, kWarnFitPercent);
  if (!plotted) die("cannot write the plot in '" + o.out_dir + "'", 1);
  return 0;
}
