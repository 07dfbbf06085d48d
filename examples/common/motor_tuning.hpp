/// @file
/// Helpers of examples/tune_wheel_pid without I/O: the simulated wheel motor of the shipped sample
/// log, the four tuning rules' gains with their predicted closed loops, and finding a data file
/// relative to the running executable (build tree or installed).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "common/csv_log.hpp"
#include "pfollow/fopdt_model.hpp"
#include "pfollow/motor_identification.hpp"
#include "pfollow/pid_tuning.hpp"

namespace pfollow::examples {

/// The simulated wheel motor of examples/data/wheel_motor_log.csv: K (m/s)/u, T s, θ s, the speed
/// offset at u = 0 (friction), 20 Hz samples with Gaussian speed noise, the paper's 200 samples.
struct SampleMotor {
  static constexpr double kGain = 0.85, kTimeConstS = 0.6, kDelayS = 0.2;
  static constexpr double kOffsetMps = -0.03, kTsS = 0.05, kNoiseMps = 0.01;
  static constexpr std::size_t kSamples = 200;
};

/// The sample log: commands 0.1, 0.6 from t = 1 s, 0.3 from t = 6 s; the exact FOPDT response plus
/// noise (Box-Muller on std::mt19937_64: a seed gives the same log with any standard library).
[[nodiscard]] inline CsvLog make_sample_log(std::uint64_t seed) {
  using M = SampleMotor;
  CsvLog log;
  for (std::size_t k = 0; k < M::kSamples; ++k) {
    const double t = M::kTsS * static_cast<double>(k);
    log.t_s.push_back(t);
    log.u.push_back(t < 1.0 - 1e-9 ? 0.1 : (t < 6.0 - 1e-9 ? 0.6 : 0.3));
  }
  log.y.resize(M::kSamples);
  simulate_zoh(FopdtModeld{M::kGain, M::kTimeConstS, M::kDelayS}, M::kTsS, log.u.data(),
               M::kSamples, log.y.data(), M::kOffsetMps);
  std::mt19937_64 rng(seed);
  const auto uniform = [&rng] {
    return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);  // (0, 1)
  };
  for (std::size_t k = 0; k < M::kSamples; k += 2) {
    const double r = std::sqrt(-2.0 * std::log(uniform())),
                 phi = 2.0 * 3.14159265358979323846 * uniform();
    log.y[k] += M::kNoiseMps * r * std::cos(phi);
    if (k + 1 < M::kSamples) log.y[k + 1] += M::kNoiseMps * r * std::sin(phi);
  }
  return log;
}

/// Writes make_sample_log(seed) to `path` with comments naming the motor and the seed. False if
/// the file cannot be written.
[[nodiscard]] inline bool write_sample_log(const std::string& path, std::uint64_t seed) {
  using M = SampleMotor;
  char line[256];
  std::snprintf(line, sizeof line,
                "simulated wheel motor: K %.2f (m/s)/u, T %.2f s, delay %.2f s, offset %.2f m/s, "
                "noise sd %.3f m/s, seed %llu",
                M::kGain, M::kTimeConstS, M::kDelayS, M::kOffsetMps, M::kNoiseMps,
                static_cast<unsigned long long>(seed));
  std::ofstream out(path);
  const std::vector<std::string> comments{
      "wheel motor step test for tune_wheel_pid (pfollow), made by tune_wheel_pid --make-sample",
      line,
      "t_s: time [s]; u: motor command (duty) held until the next sample; y: wheel speed [m/s]"};
  return out && write_csv_log(out, make_sample_log(seed), comments);
}

/// True if an identification status names a sample (IdentificationStatus's data errors).
[[nodiscard]] inline bool names_sample(IdentificationStatus s) {
  using S = IdentificationStatus;
  return s == S::NonFiniteTime || s == S::NonFiniteInput || s == S::NonFiniteOutput ||
         s == S::TimeNotIncreasing || s == S::IrregularSampling;
}

/// One tuning rule's gains and its predicted closed loop on the model.
struct RuleLoop {
  TuningRule rule{};
  bool tuned = false;                 ///< tune_pid() gave gains
  PidGainsd gains{};                  ///< magnitudes and the action (Reverse for K < 0)
  ClosedLoopResult<double> result{};  ///< of the simulation (when tuned)
  std::vector<ClosedLoopSample<double>> trace;
  int same_as = -1;  ///< index of an earlier rule with the same gains, else -1
};

/// SimcPi, SimcPid, ImcPi, ImcPid for `model` with τc = tau_c_s, each simulated as the example
/// predicts it: a setpoint step 0 -> setpoint with the plant at rest, the PID every dt_s with
/// output limits +-u_limit, back-calculation anti-windup, for the PID rules a derivative filter Td
/// / 10, for max(5 s, 10 (T + θ)).
[[nodiscard]] inline std::vector<RuleLoop> predict_rules(const FopdtModeld& model, double tau_c_s,
                                                         double dt_s, double setpoint,
                                                         double u_limit) {
  ClosedLoopSpecd spec;
  spec.setpoint = setpoint;
  spec.dt_s = dt_s;
  spec.duration_s = std::max(5.0, 10 * (model.time_constant_s + model.delay_s));
  std::vector<RuleLoop> loops;
  for (const auto rule :
       {TuningRule::SimcPi, TuningRule::SimcPid, TuningRule::ImcPi, TuningRule::ImcPid}) {
    RuleLoop l;
    l.rule = rule;
    const auto g = tune_pid(model, rule, tau_c_s);
    if (g) {
      l.tuned = true;
      l.gains = *g;
      PidConfigd cfg;
      cfg.set_gains(*g);  // with the action
      cfg.output_min = -u_limit, cfg.output_max = u_limit;
      cfg.anti_windup = AntiWindup::BackCalculation;
      if (g->kd > 0 && g->kp > 0) cfg.derivative_filter_s = g->kd / g->kp / 10;
      l.trace.reserve(static_cast<std::size_t>(std::llround(spec.duration_s / dt_s)) + 1);
      l.result = simulate_closed_loop(model, cfg, spec, &l.trace);
      for (std::size_t i = 0; i < loops.size() && l.same_as < 0; ++i) {
        const PidGainsd& e = loops[i].gains;
        if (loops[i].tuned && e.kp == g->kp && e.ki == g->ki && e.kd == g->kd)
          l.same_as = static_cast<int>(i);
      }
    }
    loops.push_back(std::move(l));
  }
  return loops;
}

/// `name` in data/ beside the running executable (/proc/self/exe, else argv0), else in `rel` from
/// it (e.g. "../share/pfollow": installed beside <prefix>/bin). Empty if neither exists.
[[nodiscard]] inline std::string find_data_file(const char* argv0, const std::string& name,
                                                const std::string& rel) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) exe = fs::absolute(argv0, ec);
  for (const fs::path& p : {exe.parent_path() / "data" / name, exe.parent_path() / rel / name})
    if (fs::is_regular_file(p, ec)) return p.lexically_normal().string();
  return {};
}

}  // namespace pfollow::examples
