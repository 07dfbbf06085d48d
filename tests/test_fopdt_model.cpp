// Tests for pfollow/fopdt_model.hpp: the FOPDT model's validation, its step response and its exact
// sampled response to a zero-order-hold input (checked against the continuous closed form, a sum of
// delayed step responses).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "pfollow/fopdt_model.hpp"

using pfollow::FopdtError;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// y(k Ts) = offset + K u_0 + sum_j K (u_j - u_(j-1)) (1 - exp(-(k Ts - j Ts - θ) / T)) for
/// k Ts > j Ts + θ: the continuous plant, at rest at u_0, driven by u_j held from j Ts.
std::vector<double> closed_form(double k_gain, double tc, double delay, double ts,
                                const std::vector<double>& u, double offset = 0.0) {
  std::vector<double> y;
  for (std::size_t k = 0; k < u.size(); ++k) {
    const double t = static_cast<double>(k) * ts;
    double v = offset + k_gain * u[0];
    for (std::size_t j = 1; j < u.size(); ++j) {
      const double t_on = static_cast<double>(j) * ts + delay;
      if (t > t_on) v += k_gain * (u[j] - u[j - 1]) * (1.0 - std::exp(-(t - t_on) / tc));
    }
    y.push_back(v);
  }
  return y;
}

std::vector<double> random_input(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> level(-1.0, 1.0);
  std::vector<double> u(n);
  for (double& v : u) v = level(rng);
  return u;
}

}  // namespace

TEMPLATE_TEST_CASE("FopdtModel: validate() names each bad field, create() refuses them",
                   "[fopdt_model]", float, double) {
  using M = pfollow::FopdtModel<TestType>;
  const auto nan = static_cast<TestType>(kNaN), inf = static_cast<TestType>(kInf);
  CHECK(M{}.validate() == FopdtError::Ok);
  CHECK(M{TestType(-2), TestType(0.5), TestType(0)}.validate() ==
        FopdtError::Ok);  // reverse acting
  CHECK(M{nan, 1, 0}.validate() == FopdtError::NonFinite);
  CHECK(M{1, inf, 0}.validate() == FopdtError::NonFinite);
  CHECK(M{1, 1, nan}.validate() == FopdtError::NonFinite);
  CHECK(M{0, 1, 0}.validate() == FopdtError::ZeroGain);
  CHECK(M{1, 0, 0}.validate() == FopdtError::BadTimeConstant);
  CHECK(M{1, -1, 0}.validate() == FopdtError::BadTimeConstant);
  CHECK(M{1, 1, TestType(-0.01)}.validate() == FopdtError::NegativeDelay);
  CHECK_FALSE(M::create(0, 1, 0).has_value());
  CHECK(M::create(0, 1, 0).error() == FopdtError::ZeroGain);
  CHECK(M::create(1, 1, -1).error() == FopdtError::NegativeDelay);
  const auto m = M::create(TestType(0.9), TestType(0.6), TestType(0.15));
  REQUIRE(m.has_value());
  CHECK(m->gain == TestType(0.9));
  CHECK(m->time_constant_s == TestType(0.6));
  CHECK(m->delay_s == TestType(0.15));
  CHECK(std::string(pfollow::to_string(FopdtError::NegativeDelay)) == "NegativeDelay");
  CHECK(std::string(pfollow::to_string(FopdtError::Ok)) == "Ok");
}

TEMPLATE_TEST_CASE("FopdtModel: step response is K (1 - e^(-(t - θ) / T)) after the delay",
                   "[fopdt_model]", float, double) {
  const pfollow::FopdtModel<TestType> m{TestType(2), TestType(0.5), TestType(0.2)};
  CHECK(m.step_response(TestType(0)) == 0);
  CHECK(m.step_response(TestType(0.2)) == 0);
  CHECK(m.step_response(TestType(-1)) == 0);
  // One time constant after the delay: 63.2 % of K; three: 95 %.
  CHECK(m.step_response(TestType(0.7)) == Approx(2 * (1 - std::exp(-1.0))).epsilon(1e-6));
  CHECK(m.step_response(TestType(1.7)) == Approx(2 * (1 - std::exp(-3.0))).epsilon(1e-6));
  CHECK(m.step_response(TestType(0.7), TestType(-0.5)) ==
        Approx(-(1 - std::exp(-1.0))).epsilon(1e-6));
  CHECK(m.step_response(TestType(100)) == Approx(2).epsilon(1e-6));
}

TEST_CASE("simulate_zoh equals the continuous response at the samples, for any delay",
          "[fopdt_model]") {
  const double ts = 0.05;
  const std::vector<double> u = random_input(120, 42);
  INFO("seed 42");
  // Integer, fractional, sub-sample, zero and beyond-the-record delays.
  for (const double delay : {0.0, 0.01, 0.05, 0.0749, 0.075, 0.15, 0.4321, 1.0, 5.99, 7.0, 100.0}) {
    INFO("delay " << delay);
    const pfollow::FopdtModeld m{-1.3, 0.37, delay};
    const std::vector<double> want = closed_form(m.gain, m.time_constant_s, delay, ts, u, 0.25);
    std::vector<double> got(u.size());
    pfollow::simulate_zoh(m, ts, u.data(), u.size(), got.data(), 0.25);
    for (std::size_t k = 0; k < u.size(); ++k) {
      INFO("k " << k);
      CHECK(got[k] == Approx(want[k]).margin(1e-12));
    }
  }
}

TEST_CASE("simulate_zoh: from rest at u_0, steady state K u + offset, empty input",
          "[fopdt_model]") {
  const pfollow::FopdtModeld m{0.9, 0.6, 0.15};
  const std::vector<double> u(300, 0.7);
  std::vector<double> y(300);
  pfollow::simulate_zoh(m, 0.05, u.data(), u.size(), y.data(), -0.04);
  for (double v : y) CHECK(v == Approx(0.9 * 0.7 - 0.04).margin(1e-12));
  pfollow::simulate_zoh(m, 0.05, u.data(), 0, y.data());  // writes nothing, does not read
  // A step: the sampled response equals step_response() at the sample times.
  std::vector<double> step(200, 0.0);
  for (std::size_t k = 1; k < step.size(); ++k) step[k] = 1.0;
  pfollow::simulate_zoh(m, 0.05, step.data(), step.size(), y.data());
  for (std::size_t k = 0; k < step.size(); ++k) {
    CHECK(y[k] == Approx(m.step_response(0.05 * static_cast<double>(k) - 0.05)).margin(1e-12));
  }
}

TEST_CASE("simulate_zoh in float stays within float rounding of the double response",
          "[fopdt_model]") {
  const std::vector<double> u = random_input(200, 7);
  INFO("seed 7");
  std::vector<float> uf(u.begin(), u.end());
  const std::vector<double> want =
      closed_form(2.0, 0.4, 0.123, 0.02, std::vector<double>(uf.begin(), uf.end()));
  std::vector<float> got(uf.size());
  pfollow::simulate_zoh(pfollow::FopdtModelf{2.0f, 0.4f, 0.123f}, 0.02f, uf.data(), uf.size(),
                        got.data());
  for (std::size_t k = 0; k < got.size(); ++k) CHECK(got[k] == Approx(want[k]).margin(1e-5));
}
