// Tests for pfollow/motor_identification.hpp: FOPDT and ARX identification from a logged step or
// PRBS test ([P2] Sec. 4.2), the fit measure and every rejected-data outcome. The data
// come from the closed-form continuous FOPDT response to a ZOH input (a sum of delayed step
// responses), or from a discrete plant's own difference equation: never from the code under test.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pfollow/motor_identification.hpp"

using pfollow::ArxOrder;
using pfollow::IdentificationStatus;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A logged test in double, convertible to any Scalar.
struct Log {
  std::vector<double> t_s, u, y;
};

template <typename Scalar>
struct TypedLog {
  std::vector<Scalar> t_s, u, y;
  explicit TypedLog(const Log& log) {
    for (std::size_t k = 0; k < log.t_s.size(); ++k) {
      t_s.push_back(static_cast<Scalar>(log.t_s[k]));
      u.push_back(static_cast<Scalar>(log.u[k]));
      y.push_back(static_cast<Scalar>(log.y[k]));
    }
  }
  pfollow::MotorLogView<Scalar> view() const {
    return {t_s.data(), u.data(), y.data(), t_s.size()};
  }
};

struct Plant {
  double gain, time_constant_s, delay_s, offset;
};

/// Exact samples of y(t) = offset + K u_0 + sum_j K (u_j - u_(j-1)) (1 - exp(-(t - t_j - θ) / T))
/// over t > t_j + θ, where the input u_j is held from t_j = t0 + j Ts (the plant at rest at u_0).
Log continuous_fopdt(const Plant& p, double ts, const std::vector<double>& u, double t0 = 0.0) {
  Log log;
  log.u = u;
  const std::size_t n = u.size();
  for (std::size_t k = 0; k < n; ++k) {
    const double t = t0 + static_cast<double>(k) * ts;
    double y = p.offset + p.gain * u[0];
    for (std::size_t j = 1; j < n; ++j) {
      const double t_on = t0 + static_cast<double>(j) * ts + p.delay_s;
      if (u[j] != u[j - 1] && t > t_on) {
        y += p.gain * (u[j] - u[j - 1]) * (1.0 - std::exp(-(t - t_on) / p.time_constant_s));
      }
    }
    log.t_s.push_back(t);
    log.y.push_back(y);
  }
  return log;
}

std::vector<double> step_input(std::size_t n, std::size_t at, double before, double after) {
  std::vector<double> u(n, before);
  for (std::size_t k = at; k < n; ++k) u[k] = after;
  return u;
}

/// Random binary sequence: levels lo / hi, each level held for a random 5-24 samples.
std::vector<double> prbs_input(std::size_t n, double lo, double hi, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<double> u(n, lo);
  bool high = false;
  std::size_t k = 10;  // at rest for the first 10 samples
  while (k < n) {
    high = !high;
    const std::size_t hold = 5 + rng() % 20;
    for (std::size_t i = 0; i < hold && k < n; ++i, ++k) u[k] = high ? hi : lo;
  }
  return u;
}

void add_noise(Log& log, double sigma, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (double& y : log.y) y += noise(rng);
}

double output_range(const Log& log) {
  double lo = log.y[0], hi = log.y[0];
  for (double y : log.y) {
    lo = std::min(lo, y);
    hi = std::max(hi, y);
  }
  return hi - lo;
}

double rel_err(double got, double want) {
  return std::abs(got - want) / std::abs(want);
}

// The step test: K = 2, T = 0.4 s, θ = 0.41 s (20.5 samples), Ts = 0.02 s, 200 samples from
// t = 1.5 s, offset 0.3, the command stepping from 0.2 to 0.8 at sample 20. With noise of sd 5 % of
// the output range, the output-error estimate (maximum likelihood for white Gaussian noise: no
// estimator does better) of a single step's delay spreads by about +-Ts around θ; a delay much
// shorter than T would miss 10 % for some seeds through noise alone (measured: θ = 0.17 s with
// T = 0.5 s misses for 30 of 200 seeds, by up to 18 %; this plant misses for none of 200).
constexpr Plant kStepPlant{2.0, 0.4, 0.41, 0.3};
constexpr double kStepTs = 0.02;
Log step_log() {
  return continuous_fopdt(kStepPlant, kStepTs, step_input(200, 20, 0.2, 0.8), 1.5);
}

// The PRBS test: K = -1.2 (reverse acting), T = 0.3 s, θ = 0.175 s (3.5 samples), Ts = 0.05 s.
constexpr Plant kPrbsPlant{-1.2, 0.3, 0.175, 0.05};
constexpr double kPrbsTs = 0.05;
Log prbs_log(std::uint32_t seed) {
  return continuous_fopdt(kPrbsPlant, kPrbsTs, prbs_input(200, -0.5, 0.6, seed));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// FOPDT

TEMPLATE_TEST_CASE("FOPDT: a noiseless step test gives K, T, θ within 2 % (measured: to 1e-6)",
                   "[motor_identification]", float, double) {
  const TypedLog<TestType> log(step_log());
  const auto fit = pfollow::identify_fopdt(log.view());
  REQUIRE(fit.ok());
  CHECK(fit.sample_time_s == Approx(kStepTs).epsilon(1e-5));
  CHECK(rel_err(fit.model.gain, kStepPlant.gain) < 0.02);
  CHECK(rel_err(fit.model.time_constant_s, kStepPlant.time_constant_s) < 0.02);
  CHECK(rel_err(fit.model.delay_s, kStepPlant.delay_s) < 0.02);
  CHECK(std::abs(fit.output_offset - kStepPlant.offset) < 0.02);
  // The exact model simulates the data exactly: the fit is ~100 %.
  CHECK(fit.fit_percent > 99.9);
  if constexpr (std::is_same_v<TestType, double>) {
    CHECK(rel_err(fit.model.gain, kStepPlant.gain) < 1e-6);
    CHECK(rel_err(fit.model.time_constant_s, kStepPlant.time_constant_s) < 1e-6);
    CHECK(rel_err(fit.model.delay_s, kStepPlant.delay_s) < 1e-6);
  }
}

TEST_CASE("FOPDT: an integer delay, zero offset and u from 0 are recovered too",
          "[motor_identification]") {
  const Plant plant{0.9, 0.6, 0.15, 0.0};  // θ = 3 samples of 0.05 s
  const TypedLog<double> log(continuous_fopdt(plant, 0.05, step_input(200, 20, 0.0, 1.0)));
  const auto fit = pfollow::identify_fopdt(log.view());
  REQUIRE(fit.ok());
  CHECK(rel_err(fit.model.gain, 0.9) < 1e-6);
  CHECK(rel_err(fit.model.time_constant_s, 0.6) < 1e-6);
  CHECK(std::abs(fit.model.delay_s - 0.15) < 1e-6);
  CHECK(std::abs(fit.output_offset) < 1e-6);
  CHECK(fit.initial_delay_samples == 3);
}

TEST_CASE("FOPDT: a noisy step test (noise sd 5 % of the output range) gives K, T, θ within 10 %",
          "[motor_identification]") {
  const Log clean = step_log();
  const double sigma = 0.05 * output_range(clean);
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    INFO("seed " << seed);
    Log noisy = clean;
    add_noise(noisy, sigma, seed);
    const TypedLog<double> log(noisy);
    const auto fit = pfollow::identify_fopdt(log.view());
    REQUIRE(fit.ok());
    INFO("K " << fit.model.gain << " T " << fit.model.time_constant_s << " theta "
              << fit.model.delay_s << " fit " << fit.fit_percent);
    CHECK(rel_err(fit.model.gain, kStepPlant.gain) < 0.10);
    CHECK(rel_err(fit.model.time_constant_s, kStepPlant.time_constant_s) < 0.10);
    CHECK(rel_err(fit.model.delay_s, kStepPlant.delay_s) < 0.10);
    // Noise sd 5 % of the range bounds the attainable fit at about 100 (1 - 0.05 / 0.42) = 88 %.
    CHECK(fit.fit_percent > 80);
    CHECK(fit.fit_percent < 92);
  }
}

TEMPLATE_TEST_CASE("FOPDT: a PRBS test, noiseless and with 5 % noise", "[motor_identification]",
                   float, double) {
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    INFO("seed " << seed);
    const Log clean = prbs_log(seed);
    {
      const TypedLog<TestType> log(clean);
      const auto fit = pfollow::identify_fopdt(log.view());
      REQUIRE(fit.ok());
      CHECK(rel_err(fit.model.gain, kPrbsPlant.gain) < 0.02);
      CHECK(rel_err(fit.model.time_constant_s, kPrbsPlant.time_constant_s) < 0.02);
      CHECK(rel_err(fit.model.delay_s, kPrbsPlant.delay_s) < 0.02);
      CHECK(fit.fit_percent > 99.9);
    }
    Log noisy = clean;
    add_noise(noisy, 0.05 * output_range(clean), 100 + seed);
    const TypedLog<TestType> log(noisy);
    const auto fit = pfollow::identify_fopdt(log.view());
    REQUIRE(fit.ok());
    INFO("K " << fit.model.gain << " T " << fit.model.time_constant_s << " theta "
              << fit.model.delay_s);
    CHECK(rel_err(fit.model.gain, kPrbsPlant.gain) < 0.10);
    CHECK(rel_err(fit.model.time_constant_s, kPrbsPlant.time_constant_s) < 0.10);
    CHECK(rel_err(fit.model.delay_s, kPrbsPlant.delay_s) < 0.10);
  }
}

TEST_CASE("FOPDT: the reported fit is compare's NRMSE of the simulated model on the data",
          "[motor_identification]") {
  Log noisy = step_log();
  add_noise(noisy, 0.03, 7);
  const TypedLog<double> log(noisy);
  const auto fit = pfollow::identify_fopdt(log.view());
  REQUIRE(fit.ok());
  // Oracle: the closed-form response of the identified model, and the NRMSE written out.
  const Log model = continuous_fopdt(
      {fit.model.gain, fit.model.time_constant_s, fit.model.delay_s, fit.output_offset},
      fit.sample_time_s, noisy.u);
  double mean = 0;
  for (double y : noisy.y) mean += y;
  mean /= static_cast<double>(noisy.y.size());
  double err = 0, dev = 0;
  for (std::size_t k = 0; k < noisy.y.size(); ++k) {
    err += (noisy.y[k] - model.y[k]) * (noisy.y[k] - model.y[k]);
    dev += (noisy.y[k] - mean) * (noisy.y[k] - mean);
  }
  CHECK(fit.fit_percent == Approx(100 * (1 - std::sqrt(err / dev))).epsilon(1e-9));
  CHECK(fit.rms_error ==
        Approx(std::sqrt(err / static_cast<double>(noisy.y.size()))).epsilon(1e-9));
  // The output-error refinement beats the best integer-delay equation-error model.
  pfollow::IdentificationConfigd no_refine;
  no_refine.max_iterations = 0;
  const auto coarse = pfollow::identify_fopdt(log.view(), no_refine);
  REQUIRE(coarse.ok());
  CHECK(coarse.iterations == 0);
  CHECK(coarse.fit_percent < fit.fit_percent);
}

TEST_CASE("NRMSE fit: perfect, mean-only, worse than the mean, constant data",
          "[motor_identification]") {
  const std::vector<double> y{1, 2, 3, 4};
  const std::vector<double> mean(4, 2.5);
  const std::vector<double> off{1, 2, 3, 5};
  CHECK(pfollow::nrmse_fit_percent(y.data(), y.data(), 4) == 100.0);
  CHECK(pfollow::nrmse_fit_percent(y.data(), mean.data(), 4) == Approx(0.0).margin(1e-12));
  // ||e|| = 1, ||y - mean|| = sqrt(5): 100 (1 - 1 / sqrt 5).
  CHECK(pfollow::nrmse_fit_percent(y.data(), off.data(), 4) ==
        Approx(100 * (1 - 1 / std::sqrt(5.0))));
  const std::vector<double> far{10, 20, 30, 40};
  CHECK(pfollow::nrmse_fit_percent(y.data(), far.data(), 4) < 0);
  CHECK(std::isnan(pfollow::nrmse_fit_percent(mean.data(), y.data(), 4)));
  CHECK(std::isnan(pfollow::nrmse_fit_percent(y.data(), y.data(), 4, 4)));
  // Over samples [2, 4): y = 3, 4, mean 3.5.
  CHECK(pfollow::nrmse_fit_percent(y.data(), mean.data(), 4, 2) ==
        Approx(100 * (1 - std::sqrt(2.5 / 0.5))));
}

// ---------------------------------------------------------------------------------------------
// Rejected data: every documented outcome, for both identifications.

TEMPLATE_TEST_CASE("Bad logs are rejected with their reason and the sample",
                   "[motor_identification]", float, double) {
  using S = TestType;
  const Log good = step_log();
  const auto expect = [](const Log& bad, IdentificationStatus status, std::size_t sample,
                         pfollow::IdentificationConfig<S> cfg = {}) {
    const TypedLog<S> log(bad);
    const auto check = pfollow::check_log(log.view(), cfg);
    CHECK(check.status == status);
    CHECK(check.bad_sample == sample);
    CHECK(std::isnan(check.sample_time_s));
    const auto fopdt = pfollow::identify_fopdt(log.view(), cfg);
    CHECK(fopdt.status == status);
    CHECK(fopdt.bad_sample == sample);
    CHECK(std::isnan(fopdt.model.gain));
    CHECK(std::isnan(fopdt.fit_percent));
    const auto arx = pfollow::identify_arx(log.view(), ArxOrder{2, 2, 1}, cfg);
    CHECK(arx.status == status);
    CHECK(arx.bad_sample == sample);
    CHECK(arx.a.empty());
    CHECK(std::isnan(arx.fit_percent));
  };
  {
    const TypedLog<S> log(good);
    CHECK(pfollow::check_log(log.view()).ok());
  }
  SECTION("too short") {
    Log bad = good;
    bad.t_s.resize(19);
    bad.u.resize(19);
    bad.y.resize(19);
    expect(bad, IdentificationStatus::TooShort, 0);
    const TypedLog<S> empty(Log{});
    CHECK(pfollow::identify_fopdt(empty.view()).status == IdentificationStatus::TooShort);
  }
  SECTION("NaN or infinity in t, u, y") {
    Log bad = good;
    bad.t_s[57] = kNaN;
    expect(bad, IdentificationStatus::NonFiniteTime, 57);
    bad = good;
    bad.u[3] = kNaN;
    expect(bad, IdentificationStatus::NonFiniteInput, 3);
    bad = good;
    bad.y[199] = std::numeric_limits<double>::infinity();
    expect(bad, IdentificationStatus::NonFiniteOutput, 199);
    bad = good;
    bad.y[120] = kNaN;
    bad.u[121] = kNaN;  // the first bad sample is named
    expect(bad, IdentificationStatus::NonFiniteOutput, 120);
  }
  SECTION("time not increasing") {
    Log bad = good;
    bad.t_s[80] = bad.t_s[79];  // repeated
    expect(bad, IdentificationStatus::TimeNotIncreasing, 80);
    bad = good;
    std::swap(bad.t_s[10], bad.t_s[11]);  // out of order
    expect(bad, IdentificationStatus::TimeNotIncreasing, 11);
  }
  SECTION("irregular sampling beyond the tolerance") {
    Log bad = good;
    for (std::size_t k = 100; k < bad.t_s.size(); ++k) bad.t_s[k] += kStepTs;  // a dropped sample
    expect(bad, IdentificationStatus::IrregularSampling, 100);
    // 8 % jitter on one sample passes the default 10 %, fails a 5 % tolerance.
    bad = good;
    bad.t_s[50] += 0.08 * kStepTs;
    const TypedLog<S> jitter(bad);
    CHECK(pfollow::check_log(jitter.view()).ok());
    CHECK(pfollow::identify_fopdt(jitter.view()).ok());
    pfollow::IdentificationConfig<S> strict;
    strict.sampling_tolerance = S(0.05);
    expect(bad, IdentificationStatus::IrregularSampling, 50, strict);
  }
  SECTION("constant input, constant output") {
    Log bad = good;
    for (double& u : bad.u) u = 0.4;
    expect(bad, IdentificationStatus::ConstantInput, 0);
    bad = good;
    for (double& y : bad.y) y = -0.25;
    expect(bad, IdentificationStatus::ConstantOutput, 0);
  }
  SECTION("invalid config") {
    pfollow::IdentificationConfig<S> cfg;
    cfg.min_samples = 3;
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidMinSamples);
    expect(good, IdentificationStatus::InvalidConfig, 0, cfg);
    cfg = {};
    cfg.sampling_tolerance = S(-0.1);
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidSamplingTolerance);
    cfg = {};
    cfg.max_delay_s = S(-1);
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidMaxDelay);
    cfg.max_delay_s = std::numeric_limits<S>::infinity();
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidMaxDelay);
    cfg = {};
    cfg.max_iterations = -1;
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidIterations);
    cfg = {};
    cfg.rcond_min = S(0);
    CHECK(cfg.validate() == pfollow::IdentificationConfigError::InvalidRcond);
    CHECK(pfollow::IdentificationConfig<S>{}.validate() == pfollow::IdentificationConfigError::Ok);
  }
}

TEST_CASE("FOPDT: data that is not a stable first-order lag, or a step too late to see",
          "[motor_identification]") {
  SECTION("an integrator (ramp response) has a = 1: NoStableFit") {
    Log log;
    for (std::size_t k = 0; k < 200; ++k) {
      log.t_s.push_back(0.01 * static_cast<double>(k));
      log.u.push_back(k < 20 ? 0.0 : 1.0);
      log.y.push_back(k < 20 ? 0.0
                             : 0.05 * static_cast<double>(k - 20) +
                                   0.002 * std::sin(0.7 * static_cast<double>(k)));
    }
    const TypedLog<double> typed(log);
    CHECK(pfollow::identify_fopdt(typed.view()).status == IdentificationStatus::NoStableFit);
  }
  SECTION("an output that alternates sign every sample has a < 0: NoStableFit") {
    Log log;
    for (std::size_t k = 0; k < 200; ++k) {
      log.t_s.push_back(0.01 * static_cast<double>(k));
      log.u.push_back(k < 50 ? 0.0 : 1.0);
      log.y.push_back(k % 2 == 0 ? 1.0 : -1.0);
    }
    const TypedLog<double> typed(log);
    CHECK(pfollow::identify_fopdt(typed.view()).status == IdentificationStatus::NoStableFit);
  }
  SECTION("a step in the last sample only: IllConditioned") {
    // The lagged input is constant in every row for every candidate delay.
    const Log log = continuous_fopdt(kStepPlant, kStepTs, step_input(200, 199, 0.0, 1.0));
    Log noisy = log;
    add_noise(noisy, 0.01, 3);
    const TypedLog<double> typed(noisy);
    CHECK(pfollow::identify_fopdt(typed.view()).status == IdentificationStatus::IllConditioned);
  }
}

TEST_CASE("FOPDT: max_delay_s bounds the delay search", "[motor_identification]") {
  const TypedLog<double> log(step_log());  // θ = 0.41 s
  pfollow::IdentificationConfigd cfg;
  cfg.max_delay_s = 0.2;
  const auto fit = pfollow::identify_fopdt(log.view(), cfg);
  REQUIRE(fit.ok());
  CHECK(fit.model.delay_s <= 0.2 + 1e-12);
  CHECK(fit.initial_delay_samples <= 10);
  CHECK(fit.fit_percent < 99.9);  // the true delay is outside the search
}

namespace {

/// Brute-force reference of the integer-delay search: for every d = 0 .. max_d the 3 x 3 normal
/// equations of y_k = a y_(k-1) + b u_(k-1-d) + c (rows k = 1..N-1, u before t_0 held at u_0)
/// solved by Cramer's rule, the discrete ZOH recursion simulated from rest, the best simulated SSE
/// kept (first d on ties). O(N^2): the search identify_fopdt() replaces.
struct ExhaustiveDelay {
  std::size_t delay = 0;
  double gain = kNaN, time_constant_s = kNaN, sse = kNaN;
};
ExhaustiveDelay exhaustive_delay_search(const Log& log, std::size_t max_d) {
  const std::size_t n = log.y.size();
  const double ts = (log.t_s.back() - log.t_s.front()) / static_cast<double>(n - 1);
  ExhaustiveDelay best;
  double best_sse = std::numeric_limits<double>::infinity();
  for (std::size_t d = 0; d <= max_d; ++d) {
    const auto u_lag = [&](std::size_t k) { return k >= d + 1 ? log.u[k - d - 1] : log.u[0]; };
    double m[3][3] = {}, r[3] = {};
    for (std::size_t k = 1; k < n; ++k) {
      const double x[3] = {log.y[k - 1], u_lag(k), 1.0};
      for (int i = 0; i < 3; ++i) {
        r[i] += x[i] * log.y[k];
        for (int j = 0; j < 3; ++j) m[i][j] += x[i] * x[j];
      }
    }
    const auto det3 = [](const double(&a)[3][3]) {
      return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
             a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
             a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    };
    const double det = det3(m);
    if (!(std::abs(det) > 0)) continue;
    double theta[3];
    for (int c = 0; c < 3; ++c) {
      double mc[3][3];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) mc[i][j] = j == c ? r[i] : m[i][j];
      theta[c] = det3(mc) / det;
    }
    const double a = theta[0], b = theta[1], c = theta[2];
    if (!(a > 0 && a < 1) || b == 0) continue;
    const double gain = b / (1 - a), offset = c / (1 - a);
    double x = gain * log.u[0], sse = 0;
    for (std::size_t k = 0; k < n; ++k) {
      if (k > 0) x = a * x + b * u_lag(k);
      sse += (log.y[k] - x - offset) * (log.y[k] - x - offset);
    }
    if (sse < best_sse) {
      best_sse = sse;
      best = {d, gain, -ts / std::log(a), sse};
    }
  }
  return best;
}

/// A chirp-like smooth input: the equation-error residual is flat over many delays.
std::vector<double> chirp_input(std::size_t n) {
  std::vector<double> u(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double kk = static_cast<double>(k);
    u[k] = 0.4 + 0.3 * std::sin(0.02 * kk * (1 + kk * 0.002));
  }
  return u;
}

/// Integer-delay FOPDT data from the exact ZOH recursion (d samples of delay, at rest at u_0):
/// cheap for long logs.
Log discrete_fopdt(const Plant& p, double ts, const std::vector<double>& u, std::size_t d) {
  Log log;
  log.u = u;
  const double a = std::exp(-ts / p.time_constant_s);
  double x = p.gain * u[0];
  for (std::size_t k = 0; k < u.size(); ++k) {
    if (k > 0) x = a * x + p.gain * (1 - a) * (k >= d + 1 ? u[k - d - 1] : u[0]);
    log.t_s.push_back(ts * static_cast<double>(k));
    log.y.push_back(x + p.offset);
  }
  return log;
}

}  // namespace

TEST_CASE("FOPDT: the integer-delay search equals the exhaustive search over all delays",
          "[motor_identification]") {
  std::vector<std::pair<const char*, Log>> cases;
  Log step = step_log();
  add_noise(step, 0.03, 11);
  cases.emplace_back("noisy step", step);
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    Log prbs = prbs_log(seed);
    add_noise(prbs, 0.05 * output_range(prbs), 200 + seed);
    cases.emplace_back("noisy PRBS", prbs);
  }
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {  // smooth inputs, long logs, both signs
    Log chirp = discrete_fopdt({seed == 2 ? -1.8 : 0.9, 1.2, 0.0, 0.1}, 0.05, chirp_input(1200),
                               10 + 5 * seed);
    add_noise(chirp, 0.02, 300 + seed);
    cases.emplace_back("noisy chirp", chirp);
  }
  pfollow::IdentificationConfigd integer_only;
  integer_only.max_iterations = 0;
  for (const auto& [name, data] : cases) {
    INFO(name << ", " << data.y.size() << " samples (seeds printed above the case)");
    const TypedLog<double> log(data);
    const auto fit = pfollow::identify_fopdt(log.view(), integer_only);
    REQUIRE(fit.ok());
    INFO("integer delay " << fit.initial_delay_samples);
    const ExhaustiveDelay ref = exhaustive_delay_search(data, (data.y.size() - 1) / 2);
    CHECK(fit.initial_delay_samples == ref.delay);
    CHECK(rel_err(fit.model.gain, ref.gain) < 1e-6);
    CHECK(rel_err(fit.model.time_constant_s, ref.time_constant_s) < 1e-6);
    CHECK(fit.rms_error == Approx(std::sqrt(ref.sse / static_cast<double>(data.y.size()))));
  }
}

TEST_CASE("FOPDT: the cost grows as N log N, not N x delays (counted work)",
          "[motor_identification]") {
  // The same test at three lengths (the FFT size stays 2.048 N): a step every 500 samples, noise
  // sd 0.01 (seed 5), K 0.85, T 0.6 s, θ 0.2 s (4 samples of 0.05 s).
  struct Work {
    double search, refine_per_iteration;  // per sample
  };
  const auto work = [](std::size_t n) {
    std::vector<double> u(n);
    for (std::size_t k = 0; k < n; ++k) u[k] = (k / 500) % 2 == 0 ? 0.1 : 0.6;
    Log data = discrete_fopdt({0.85, 0.6, 0.0, -0.03}, 0.05, u, 4);
    add_noise(data, 0.01, 5);
    const TypedLog<double> log(data);
    pfollow::IdentificationConfigd integer_only;
    integer_only.max_iterations = 0;
    const auto coarse = pfollow::identify_fopdt(log.view(), integer_only);
    const auto fit = pfollow::identify_fopdt(log.view());
    REQUIRE(coarse.ok());
    REQUIRE(fit.ok());
    CHECK(std::abs(fit.model.delay_s - 0.2) < 0.01);
    CHECK(std::abs(fit.model.gain - 0.85) < 0.01);
    const double nd = static_cast<double>(n);
    return Work{static_cast<double>(coarse.work) / nd,
                static_cast<double>(fit.work - coarse.work) / nd / std::max(fit.iterations, 1)};
  };
  const Work w1 = work(1000), w4 = work(4000), w16 = work(16000);
  INFO("search work per sample: " << w1.search << " (N 1000), " << w4.search << " (4000), "
                                  << w16.search << " (16000)");
  INFO("refinement work per sample and iteration: " << w1.refine_per_iteration << ", "
                                                    << w4.refine_per_iteration << ", "
                                                    << w16.refine_per_iteration);
  CHECK(w1.search >= 1);
  // log2 of the FFT size grows from 11 to 15; a search over all N / 2 delays would multiply the
  // work per sample by 4 and 16.
  CHECK(w4.search < 1.2 * w1.search);
  CHECK(w16.search < 1.4 * w1.search);
  // Levenberg-Marquardt: a few model responses of N samples per iteration, whatever N.
  for (const Work& w : {w1, w4, w16}) CHECK(w.refine_per_iteration < 30);
}

// ---------------------------------------------------------------------------------------------
// ARX

namespace {

/// y_k = -a1 y_(k-1) - a2 y_(k-2) + b1 u_(k-nk) + b2 u_(k-nk-1) + c + e_k, zero before k = 0.
Log discrete_plant(const std::vector<double>& a, const std::vector<double>& b, std::size_t nk,
                   double c, const std::vector<double>& u, double sigma = 0.0,
                   std::uint32_t seed = 0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  Log log;
  log.u = u;
  for (std::size_t k = 0; k < u.size(); ++k) {
    double y = c + (sigma > 0 ? noise(rng) : 0.0);
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (k >= i + 1) y -= a[i] * log.y[k - 1 - i];
    }
    for (std::size_t j = 0; j < b.size(); ++j) {
      if (k >= nk + j) y += b[j] * u[k - nk - j];
    }
    log.t_s.push_back(0.02 * static_cast<double>(k));
    log.y.push_back(y);
  }
  return log;
}

}  // namespace

TEST_CASE("ARX: a known discrete plant's coefficients to 1e-9 from noiseless data",
          "[motor_identification]") {
  // Poles 0.75 +- 0.37i (|z| = 0.84), nk = 2, offset 0.1.
  const std::vector<double> a{-1.5, 0.7}, b{0.5, 0.25};
  const Log data = discrete_plant(a, b, 2, 0.1, prbs_input(200, -1.0, 1.0, 5));
  const TypedLog<double> log(data);
  const auto fit = pfollow::identify_arx(log.view(), ArxOrder{2, 2, 2});
  REQUIRE(fit.ok());
  REQUIRE(fit.a.size() == 2);
  REQUIRE(fit.b.size() == 2);
  CHECK(std::abs(fit.a[0] - a[0]) < 1e-9);
  CHECK(std::abs(fit.a[1] - a[1]) < 1e-9);
  CHECK(std::abs(fit.b[0] - b[0]) < 1e-9);
  CHECK(std::abs(fit.b[1] - b[1]) < 1e-9);
  CHECK(std::abs(fit.offset - 0.1) < 1e-9);
  CHECK(fit.stable);
  CHECK(fit.first_row() == 3);
  CHECK(fit.fit_percent > 99.999999);
  CHECK(fit.prediction_fit_percent > 99.999999);
  CHECK(fit.sample_time_s == Approx(0.02));
}

TEST_CASE("ARX: with equation noise the estimates stay close (consistent LS)",
          "[motor_identification]") {
  const std::vector<double> a{-1.5, 0.7}, b{0.5, 0.25};
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    INFO("seed " << seed);
    const Log data =
        discrete_plant(a, b, 1, 0.0, prbs_input(400, -1.0, 1.0, seed), 0.05, 1000 + seed);
    const TypedLog<double> log(data);
    const auto fit = pfollow::identify_arx(log.view(), ArxOrder{2, 2, 1});
    REQUIRE(fit.ok());
    CHECK(std::abs(fit.a[0] - a[0]) < 0.05);
    CHECK(std::abs(fit.a[1] - a[1]) < 0.05);
    CHECK(std::abs(fit.b[0] - b[0]) < 0.05);
    CHECK(std::abs(fit.b[1] - b[1]) < 0.05);
    CHECK(std::abs(fit.offset) < 0.05);
    CHECK(fit.stable);
    // One-step prediction is easier than simulation.
    CHECK(fit.prediction_fit_percent > fit.fit_percent);
  }
}

TEMPLATE_TEST_CASE("ARX on a sampled continuous FOPDT: the ZOH discretisation in closed form",
                   "[motor_identification]", float, double) {
  const double tol = std::is_same_v<TestType, double> ? 1e-9 : 2e-3;
  const double ts = 0.05, k_gain = 0.9, tc = 0.6;
  const double a = std::exp(-ts / tc);
  SECTION(
      "integer delay (3 samples): ARX(1, 1, 4) with a_1 = -e^(-Ts/T), b_1 = K (1 - e^(-Ts/T))") {
    const TypedLog<TestType> log(
        continuous_fopdt({k_gain, tc, 3 * ts, 0.0}, ts, prbs_input(200, 0.0, 1.0, 9)));
    const auto fit = pfollow::identify_arx(log.view(), ArxOrder{1, 1, 4});
    REQUIRE(fit.ok());
    CHECK(std::abs(fit.a[0] + a) < tol);
    CHECK(std::abs(fit.b[0] - k_gain * (1 - a)) < tol);
    CHECK(std::abs(fit.offset) < tol);
  }
  SECTION("fractional delay (2.4 samples): ARX(1, 2, 3), b = K (1 - g), K (g - a), g = a^0.6") {
    const TypedLog<TestType> log(
        continuous_fopdt({k_gain, tc, 2.4 * ts, 0.2}, ts, prbs_input(200, 0.0, 1.0, 9)));
    const auto fit = pfollow::identify_arx(log.view(), ArxOrder{1, 2, 3});
    REQUIRE(fit.ok());
    const double g = std::pow(a, 0.6);
    CHECK(std::abs(fit.a[0] + a) < tol);
    CHECK(std::abs(fit.b[0] - k_gain * (1 - g)) < tol);
    CHECK(std::abs(fit.b[1] - k_gain * (g - a)) < tol);
    CHECK(std::abs(fit.offset - 0.2 * (1 - a)) < tol);
  }
}

TEST_CASE("ARX: invalid orders, too few rows, over-parameterised and unstable models",
          "[motor_identification]") {
  const TypedLog<double> log(step_log());
  for (const ArxOrder bad : {ArxOrder{-1, 2, 1}, ArxOrder{17, 2, 1}, ArxOrder{2, 0, 1},
                             ArxOrder{2, 17, 1}, ArxOrder{2, 2, -1}, ArxOrder{2, 2, 10001}}) {
    INFO("na " << bad.na << " nb " << bad.nb << " nk " << bad.nk);
    CHECK_FALSE(bad.valid());
    const auto fit = pfollow::identify_arx(log.view(), bad);
    CHECK(fit.status == IdentificationStatus::InvalidOrder);
    CHECK(fit.a.empty());
  }
  CHECK(ArxOrder{0, 1, 0}.valid());  // a static gain with direct feedthrough
  // 200 samples of a noisy PRBS test: nk = 190 leaves 9 rows for 5 parameters (needs 2 x 5).
  Log prbs = prbs_log(3);
  add_noise(prbs, 0.01, 3);
  const TypedLog<double> noisy(prbs);
  CHECK(pfollow::identify_arx(noisy.view(), ArxOrder{2, 2, 190}).status ==
        IdentificationStatus::TooShort);
  CHECK(pfollow::identify_arx(noisy.view(), ArxOrder{2, 2, 180}).ok());
  CHECK(pfollow::identify_arx(noisy.view(), ArxOrder{2, 2, 5000}).status ==
        IdentificationStatus::TooShort);
  // Exact first-order data: ARX(2, 2, 1) has a one-parameter family of exact solutions.
  const TypedLog<double> first_order(
      continuous_fopdt({0.9, 0.6, 0.0, 0.0}, 0.05, prbs_input(200, 0.0, 1.0, 2)));
  const auto over = pfollow::identify_arx(first_order.view(), ArxOrder{2, 2, 1});
  CHECK(over.status == IdentificationStatus::IllConditioned);
  CHECK(over.rcond < 1e-9);
  CHECK(pfollow::identify_arx(first_order.view(), ArxOrder{1, 1, 1}).ok());
  // An unstable plant (pole 1.02) is identified exactly and flagged.
  const TypedLog<double> unstable(
      discrete_plant({-1.02}, {0.1}, 1, 0.0, prbs_input(100, -1.0, 1.0, 4)));
  const auto fit = pfollow::identify_arx(unstable.view(), ArxOrder{1, 1, 1});
  REQUIRE(fit.ok());
  CHECK(std::abs(fit.a[0] + 1.02) < 1e-9);
  CHECK_FALSE(fit.stable);
}

TEST_CASE("ARX: the simulated fit uses the model's own outputs, the measured ones only to start",
          "[motor_identification]") {
  Log data = discrete_plant({-0.8}, {0.4}, 1, 0.0, prbs_input(200, -1.0, 1.0, 6));
  add_noise(data, 0.05, 11);
  const TypedLog<double> log(data);
  const auto fit = pfollow::identify_arx(log.view(), ArxOrder{1, 1, 1});
  REQUIRE(fit.ok());
  // Oracle: the recursion on the fit's coefficients written out here.
  std::vector<double> sim(200);
  sim[0] = data.y[0];
  for (std::size_t k = 1; k < 200; ++k)
    sim[k] = -fit.a[0] * sim[k - 1] + fit.b[0] * data.u[k - 1] + fit.offset;
  std::vector<double> got(200);
  pfollow::simulate_arx(fit, log.view(), got.data());
  for (std::size_t k = 0; k < 200; ++k) CHECK(got[k] == Approx(sim[k]).margin(1e-12));
  CHECK(fit.fit_percent == Approx(pfollow::nrmse_fit_percent(data.y.data(), sim.data(), 200, 1)));
}

// ---------------------------------------------------------------------------------------------
// Extreme values: an Ok result is finite, nothing that passes check_log reaches UB

namespace {
template <typename S>
bool fopdt_finite(const pfollow::FopdtFit<S>& f) {
  return std::isfinite(f.model.gain) && std::isfinite(f.model.time_constant_s) &&
         std::isfinite(f.model.delay_s) && std::isfinite(f.output_offset) &&
         std::isfinite(f.sample_time_s) && std::isfinite(f.fit_percent) &&
         std::isfinite(f.rms_error);
}
template <typename S>
bool arx_finite(const pfollow::ArxFit<S>& f) {
  bool ok = std::isfinite(f.offset) && std::isfinite(f.sample_time_s) &&
            std::isfinite(f.fit_percent) && std::isfinite(f.prediction_fit_percent) &&
            std::isfinite(f.rcond);
  for (const S a : f.a) ok = ok && std::isfinite(a);
  for (const S b : f.b) ok = ok && std::isfinite(b);
  return ok;
}
}  // namespace

TEST_CASE("A log whose time span overflows is NonFiniteTime at the last sample",
          "[motor_identification]") {
  // Regular steps of max / 10, from -max to +max: each interval is finite, the span is not.
  const double max = std::numeric_limits<double>::max();
  Log log = prbs_log(1);
  log.t_s.resize(21);
  log.u.resize(21);
  log.y.resize(21);
  for (std::size_t k = 0; k < 21; ++k) log.t_s[k] = (static_cast<double>(k) - 10.0) * (max / 10);
  const TypedLog<double> typed(log);
  const auto check = pfollow::check_log(typed.view());
  CHECK(check.status == IdentificationStatus::NonFiniteTime);
  CHECK(check.bad_sample == 20);
  CHECK(std::isnan(check.sample_time_s));
  const auto fopdt = pfollow::identify_fopdt(typed.view());
  CHECK(fopdt.status == IdentificationStatus::NonFiniteTime);
  CHECK(fopdt.bad_sample == 20);
  CHECK(pfollow::identify_arx(typed.view(), ArxOrder{1, 1, 1}).status ==
        IdentificationStatus::NonFiniteTime);
  // The same log on a finite span of the same shape is fine.
  for (std::size_t k = 0; k < 21; ++k) log.t_s[k] = static_cast<double>(k) * 0.05;
  CHECK(pfollow::check_log(TypedLog<double>(log).view()).ok());
}

TEST_CASE("ARX: one output of 1.1e117 among 20 rows is NonFiniteResult, not Ok with a NaN fit",
          "[motor_identification]") {
  // y_k = 0.5 y_(k-1) + u_(k-1), u = +-1, then y_18 = 1.1e117: the simulated response of the
  // ARX(2, 1, 0) fit overflows (its fit was NaN with status Ok).
  Log data;
  std::mt19937 rng(3);
  for (std::size_t k = 0; k < 20; ++k) {
    data.t_s.push_back(0.01 * static_cast<double>(k));
    data.u.push_back(rng() % 2 ? 1.0 : -1.0);
    data.y.push_back(k > 0 ? 0.5 * data.y[k - 1] + data.u[k - 1] : 0.0);
  }
  data.y[18] = 1.1e117;
  const TypedLog<double> log(data);
  const auto fit = pfollow::identify_arx(log.view(), ArxOrder{2, 1, 0});
  CHECK(fit.status == IdentificationStatus::NonFiniteResult);
  CHECK(fit.a.empty());
  CHECK(std::isnan(fit.fit_percent));
  // Every other small order on this log: Ok only with finite numbers.
  for (int na = 0; na <= 2; ++na)
    for (int nb = 1; nb <= 2; ++nb)
      for (int nk = 0; nk <= 1; ++nk) {
        const auto f = pfollow::identify_arx(log.view(), ArxOrder{na, nb, nk});
        INFO(na << " " << nb << " " << nk << ": " << pfollow::to_string(f.status));
        CHECK((f.ok() ? arx_finite(f) : f.a.empty()));
      }
}

TEST_CASE("ARX (float): a coefficient beyond float's range is NonFiniteResult, not b1 = inf",
          "[motor_identification]") {
  // y_k = 0.5 y_(k-1) + 1e45 u_(k-1), with u ~ 1e-30: y ~ 1e15, b1 = 1e45 > FLT_MAX.
  std::vector<double> u = prbs_input(200, -1.0, 1.0, 9);
  for (double& x : u) x *= 1e-30;
  const Log data = discrete_plant({-0.5}, {1e45}, 1, 0.0, u);
  const auto in_double = pfollow::identify_arx(TypedLog<double>(data).view(), ArxOrder{1, 1, 1});
  REQUIRE(in_double.ok());
  CHECK(in_double.b[0] == Approx(1e45).epsilon(1e-6));
  const TypedLog<float> log(data);
  const auto fit = pfollow::identify_arx(log.view(), ArxOrder{1, 1, 1});
  CHECK(fit.status == IdentificationStatus::NonFiniteResult);
  CHECK(fit.b.empty());
  CHECK(std::string(pfollow::to_string(fit.status)) == "NonFiniteResult");
}

TEMPLATE_TEST_CASE("identification: randomised extreme logs, status Ok => every number finite",
                   "[motor_identification]", float, double) {
  using S = TestType;
  const unsigned seed = 424242;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  const double max = static_cast<double>(std::numeric_limits<S>::max());
  const double specials[] = {
      0.0,     1.0,    -1.0,     max,  -max,
      max / 3, 1e-300, 4.9e-324, kNaN, std::numeric_limits<double>::infinity(),
      1e117,   -1e30};
  int ok = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t n = 20 + rng() % 40;
    const double scale_u = std::pow(10.0, std::uniform_real_distribution<double>(-30, 30)(rng));
    const double scale_y = std::pow(10.0, std::uniform_real_distribution<double>(-30, 30)(rng));
    const double ts = std::pow(10.0, std::uniform_real_distribution<double>(-300, 300)(rng));
    Log data = discrete_plant({-0.6}, {0.8}, 1, 0.1,
                              prbs_input(n, -1.0, 1.0, static_cast<std::uint32_t>(rng())));
    for (std::size_t k = 0; k < n; ++k) {
      data.t_s.push_back(0);
      data.t_s[k] = static_cast<double>(k) * ts;
      data.u[k] *= scale_u;
      data.y[k] *= scale_y;
    }
    data.t_s.resize(n);
    for (int e = static_cast<int>(rng() % 3); e > 0; --e) {  // a few extreme samples
      std::vector<double>* column = rng() % 2 ? &data.y : &data.u;
      (*column)[rng() % n] = specials[rng() % (sizeof specials / sizeof specials[0])];
    }
    for (double& x : data.u) x = std::clamp(x, -max, max);  // finite in S, or a rejection
    for (double& x : data.y) x = std::isfinite(x) ? std::clamp(x, -max, max) : x;
    const TypedLog<S> log(data);
    INFO("trial " << trial);
    const auto fopdt = pfollow::identify_fopdt(log.view());
    if (fopdt.ok()) {
      ++ok;
      REQUIRE(fopdt_finite(fopdt));
    }
    const auto arx = pfollow::identify_arx(
        log.view(), ArxOrder{1 + static_cast<int>(rng() % 2), 1, static_cast<int>(rng() % 2)});
    if (arx.ok()) {
      ++ok;
      REQUIRE(arx_finite(arx));
    }
  }
  INFO("ok " << ok);
  CHECK(ok >= 3);  // not vacuous
}
