// Tests for pfollow/triangulation.hpp: law-of-sines triangulation (paper 1, Eq. (1)-(2)), its
// first-order uncertainty and the inverse bearing prediction.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <type_traits>
#include <utility>

#include "pfollow/triangulation.hpp"

using pfollow::TriangulationError;
using pfollow::TriangulationStatus;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

template <typename Scalar>
pfollow::TriangulationConfig<Scalar> config(double baseline_m, double max_range_m = 100.0) {
  pfollow::TriangulationConfig<Scalar> c;
  c.baseline_m = static_cast<Scalar>(baseline_m);
  c.max_range_m = static_cast<Scalar>(max_range_m);
  return c;
}

// Exact bearings of a point, computed here independently of the library (double).
struct Bearings {
  double left;
  double right;
};
Bearings true_bearings(double w, double x, double y) {
  return {std::atan2(y - w / 2, x), std::atan2(y + w / 2, x)};
}

template <typename Scalar>
bool all_zero(const pfollow::TriangulationResult<Scalar>& r) {
  return r.left_range_m == 0 && r.right_range_m == 0 && r.height_m == 0 && r.distance_m == 0 &&
         r.bearing_rad == 0 && r.x_m == 0 && r.y_m == 0 && r.interior_left_rad == 0 &&
         r.interior_right_rad == 0;
}
template <typename Scalar>
bool all_zero(const pfollow::TriangulationUncertainty<Scalar>& u) {
  return u.distance_sigma_m == 0 && u.bearing_sigma_rad == 0 && u.x_sigma_m == 0 && u.y_sigma_m == 0 &&
         u.xy_covariance_m2 == 0;
}

// Sample statistics of pairs (a, b), accumulated in double about a reference (a0, b0) close to the
// mean, so that the one-pass variance does not cancel.
struct Moments {
  double a0 = 0, b0 = 0;
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  void add(double a_in, double b_in) {
    const double a = a_in - a0, b = b_in - b0;
    n += 1;
    sx += a;
    sy += b;
    sxx += a * a;
    syy += b * b;
    sxy += a * b;
  }
  double var_a() const { return (sxx - sx * sx / n) / (n - 1); }
  double var_b() const { return (syy - sy * sy / n) / (n - 1); }
  double cov() const { return (sxy - sx * sy / n) / (n - 1); }
};

}  // namespace

TEST_CASE("TriangulationConfig::validate and to_string") {
  pfollow::TriangulationConfigd c;
  CHECK(c.validate() == TriangulationError::InvalidBaseline);  // baseline must be set
  c.baseline_m = 0.3;
  CHECK(c.validate() == TriangulationError::Ok);
  CHECK(c.max_range_m == 100.0);
  c.max_range_m = std::numeric_limits<double>::infinity();
  CHECK(c.validate() == TriangulationError::Ok);
  for (double bad : {0.0, -0.3, std::nan(""), std::numeric_limits<double>::infinity()}) {
    c.baseline_m = bad;
    CHECK(c.validate() == TriangulationError::InvalidBaseline);
  }
  c.baseline_m = 0.3;
  for (double bad : {0.0, -1.0, std::nan("")}) {
    c.max_range_m = bad;
    CHECK(c.validate() == TriangulationError::InvalidMaxRange);
  }
  static_assert(pfollow::TriangulationConfigf{0.3f, 10.0f}.validate() == TriangulationError::Ok);
  CHECK(std::string(to_string(TriangulationError::InvalidMaxRange)) == "InvalidMaxRange");
  CHECK(std::string(to_string(TriangulationStatus::RaysDoNotMeet)) == "RaysDoNotMeet");
  CHECK(std::string(to_string(TriangulationStatus::BehindBaseline)) == "BehindBaseline");
  CHECK(std::string(to_string(TriangulationStatus::Ok)) == "Ok");
}

TEMPLATE_TEST_CASE("triangulate: closed-form configurations", "[triangulation]", float, double) {
  using S = TestType;
  const double tol = std::is_same_v<S, float> ? 2e-6 : 1e-13;
  const double w = 0.3;
  const auto c = config<S>(w);

  SECTION("symmetric target straight ahead: d == D, y == 0 exactly") {
    for (double dist : {0.5, 1.0, 2.0, 4.0, 8.0, 20.0}) {
      const S a = static_cast<S>(std::atan((w / 2) / dist));
      const auto res = pfollow::triangulate(c, -a, a);
      INFO("D " << dist);
      REQUIRE(res.ok());
      // Exact mirror symmetry of the implementation:
      CHECK(res.y_m == 0);
      CHECK(res.bearing_rad == 0);
      CHECK(res.left_range_m == res.right_range_m);
      CHECK(res.interior_left_rad == res.interior_right_rad);
      // Float input rounding of a (~3e-8 rad) is amplified by D/w; allow for it.
      const double t = tol * (1 + dist / w);
      CHECK(res.distance_m == Approx(dist).epsilon(t));
      CHECK(res.x_m == Approx(dist).epsilon(t));
      CHECK(res.height_m == res.x_m);
      CHECK(res.left_range_m == Approx(std::hypot(dist, w / 2)).epsilon(t));
      CHECK(res.interior_left_rad == Approx(kPi / 2 - std::atan((w / 2) / dist)).epsilon(tol));
    }
  }
  SECTION("target directly in front of the left camera: L = pi/2, l = x = D") {
    const double dist = 2.0;
    const auto res = pfollow::triangulate(c, S(0), static_cast<S>(std::atan2(w, dist)));
    REQUIRE(res.ok());
    CHECK(res.interior_left_rad == Approx(kPi / 2).epsilon(tol));
    CHECK(res.left_range_m == Approx(dist).epsilon(tol * 10));
    CHECK(res.x_m == Approx(dist).epsilon(tol * 10));
    CHECK(res.y_m == Approx(w / 2).epsilon(tol * 100));
    CHECK(res.right_range_m == Approx(std::hypot(dist, w)).epsilon(tol * 10));
    CHECK(res.distance_m == Approx(std::hypot(dist, w / 2)).epsilon(tol * 10));
    CHECK(res.bearing_rad == Approx(std::atan2(w / 2, dist)).epsilon(tol * 100));
  }
  SECTION("target directly in front of the right camera: R = pi/2, r = x = D") {
    const double dist = 3.0;
    const auto res = pfollow::triangulate(c, static_cast<S>(-std::atan2(w, dist)), S(0));
    REQUIRE(res.ok());
    CHECK(res.interior_right_rad == Approx(kPi / 2).epsilon(tol));
    CHECK(res.right_range_m == Approx(dist).epsilon(tol * 10));
    CHECK(res.x_m == Approx(dist).epsilon(tol * 10));
    CHECK(res.y_m == Approx(-w / 2).epsilon(tol * 100));
    CHECK(res.left_range_m == Approx(std::hypot(dist, w)).epsilon(tol * 10));
    CHECK(res.distance_m == Approx(std::hypot(dist, w / 2)).epsilon(tol * 10));
  }
  SECTION("equilateral triangle: L = R = pi/3, l = r = w, d = h = w sin(pi/3)") {
    const auto res = pfollow::triangulate(c, static_cast<S>(-kPi / 6), static_cast<S>(kPi / 6));
    REQUIRE(res.ok());
    CHECK(res.left_range_m == Approx(w).epsilon(tol));
    CHECK(res.right_range_m == Approx(w).epsilon(tol));
    CHECK(res.height_m == Approx(w * std::sqrt(3.0) / 2).epsilon(tol));
    CHECK(res.distance_m == Approx(w * std::sqrt(3.0) / 2).epsilon(tol));
  }
  SECTION("target far to the right, beyond the right camera (both cameras look right)") {
    // T = (1, -2): right triangle checks against independent hypot values.
    const Bearings b = true_bearings(w, 1.0, -2.0);
    const auto res = pfollow::triangulate(c, static_cast<S>(b.left), static_cast<S>(b.right));
    REQUIRE(res.ok());
    CHECK(res.x_m == Approx(1.0).epsilon(tol * 100));
    CHECK(res.y_m == Approx(-2.0).epsilon(tol * 100));
    CHECK(res.left_range_m == Approx(std::hypot(1.0, 2.0 + w / 2)).epsilon(tol * 100));
    CHECK(res.right_range_m == Approx(std::hypot(1.0, 2.0 - w / 2)).epsilon(tol * 100));
  }
  SECTION("mirrored bearings give exactly the mirrored target") {
    const S bl = static_cast<S>(0.1), br = static_cast<S>(0.25);
    const auto a = pfollow::triangulate(c, bl, br);
    const auto m = pfollow::triangulate(c, -br, -bl);
    REQUIRE(a.ok());
    REQUIRE(m.ok());
    CHECK(m.x_m == a.x_m);
    CHECK(m.y_m == -a.y_m);
    CHECK(m.distance_m == a.distance_m);
    CHECK(m.left_range_m == a.right_range_m);
  }
  SECTION("bearings are wrapped: adding 2 pi k changes nothing (up to rounding of the wrap)") {
    const double bl = -0.04, br = 0.07;
    const auto ref = pfollow::triangulate(c, static_cast<S>(bl), static_cast<S>(br));
    REQUIRE(ref.ok());
    for (int k : {-3, -1, 1, 2}) {
      const auto res = pfollow::triangulate(c, static_cast<S>(bl + 2 * kPi * k), static_cast<S>(br - 2 * kPi * k));
      INFO("k " << k);
      REQUIRE(res.ok());
      // |beta| ~ 20 rad in float carries ~1e-6 rad of rounding; the apex angle here is 0.11 rad.
      CHECK(res.distance_m == Approx(ref.distance_m).epsilon(std::is_same_v<S, float> ? 1e-4 : 1e-12));
    }
  }
}

TEMPLATE_TEST_CASE("triangulate: random targets match the true point", "[triangulation]", float, double) {
  using S = TestType;
  const std::uint64_t seed = 20240917;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> dist_u(0.5, 10.0), phi_u(-kPi / 2, kPi / 2);
  // Double: 1e-9 relative (the brief). Float: bearings are rounded to float (|error| <= 2^-24 rad
  // for |beta| < pi/2). The apex angle is about w x / d^2, so this moves d by up to about
  // k = d^2 / (w x) times 2^-24 relative (k = d / w straight ahead, much more for targets near the
  // baseline's extension). Tolerance: 16 * 2^-24 * (1 + k) relative for d, l, r; times d for x, y
  // (absolute, m) and as is for the bearing (rad). The interior angles carry the float rounding of
  // pi/2 + beta: 4e-7 rad absolute (1e-15 in double).
  const double eps_f = std::ldexp(1.0, -24);
  double worst = 0;
  int n = 0;
  for (double w : {0.1, 0.3, 1.0}) {
    const auto c = config<S>(w);
    while (n < 3000) {
      const double d = dist_u(rng), phi = phi_u(rng);
      const double x = d * std::cos(phi), y = d * std::sin(phi);
      if (x <= 0.3) continue;
      ++n;
      const Bearings b = true_bearings(w, x, y);
      const auto res = pfollow::triangulate(c, static_cast<S>(b.left), static_cast<S>(b.right));
      INFO("w " << w << " x " << x << " y " << y);
      REQUIRE(res.ok());
      const double k = d * d / (w * x);
      const double rel = std::is_same_v<S, float> ? 16 * eps_f * (1 + k) : 1e-9;
      CHECK(res.distance_m == Approx(d).epsilon(rel));
      CHECK(std::abs(res.x_m - x) <= rel * d);
      CHECK(std::abs(res.y_m - y) <= rel * d);
      CHECK(std::abs(res.bearing_rad - phi) <= rel);
      CHECK(res.left_range_m == Approx(std::hypot(x, y - w / 2)).epsilon(rel));
      CHECK(res.right_range_m == Approx(std::hypot(x, y + w / 2)).epsilon(rel));
      CHECK(res.height_m == res.x_m);
      const double angle_tol = std::is_same_v<S, float> ? 4e-7 : 1e-15;
      CHECK(std::abs(res.interior_left_rad - (kPi / 2 + b.left)) <= angle_tol);
      CHECK(std::abs(res.interior_right_rad - (kPi / 2 - b.right)) <= angle_tol);
      worst = std::max(worst, std::abs(static_cast<double>(res.distance_m) - d) / d / (1 + k));
    }
    n = 0;
  }
  UNSCOPED_INFO("worst relative d error / (1 + d^2/(w x)): " << worst);
  CHECK(worst < (std::is_same_v<S, float> ? 16 * eps_f : 1e-12));
}

TEMPLATE_TEST_CASE("predict_bearings: inverse of triangulate", "[triangulation]", float, double) {
  using S = TestType;
  const double w = 0.3;
  const auto c = config<S>(w);
  const double tol = std::is_same_v<S, float> ? 1e-6 : 1e-15;  // rounding of the predicted angles

  const auto ahead = pfollow::predict_bearings(c, S(2), S(0));
  REQUIRE(ahead.ok());
  CHECK(ahead.left_rad == -ahead.right_rad);
  CHECK(ahead.right_rad == Approx(std::atan(0.15 / 2.0)).epsilon(tol));
  const auto in_front_of_left = pfollow::predict_bearings(c, S(1.5), static_cast<S>(w / 2));
  REQUIRE(in_front_of_left.ok());
  CHECK(in_front_of_left.left_rad == 0);

  // Each predicted ray passes through the point (cross product of ray direction and offset ~ 0),
  // and triangulate() inverts the prediction.
  const std::uint64_t seed = 7;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> xu(0.4, 8.0), yu(-5.0, 5.0);
  for (int i = 0; i < 500; ++i) {
    const double x = xu(rng), y = yu(rng);
    const auto p = pfollow::predict_bearings(c, static_cast<S>(x), static_cast<S>(y));
    REQUIRE(p.ok());
    const double cross_l = std::cos(double(p.left_rad)) * (y - w / 2) - std::sin(double(p.left_rad)) * x;
    const double cross_r = std::cos(double(p.right_rad)) * (y + w / 2) - std::sin(double(p.right_rad)) * x;
    CHECK(std::abs(cross_l) <= 10 * tol * std::hypot(x, y));
    CHECK(std::abs(cross_r) <= 10 * tol * std::hypot(x, y));
    const auto res = pfollow::triangulate(c, p.left_rad, p.right_rad);
    REQUIRE(res.ok());
    const double d = std::hypot(x, y);
    const double rel = std::is_same_v<S, float> ? 64 * 6e-8 * (1 + d / w) : 1e-11;
    CHECK(std::abs(res.x_m - x) <= rel * d);
    CHECK(std::abs(res.y_m - y) <= rel * d);
  }

  // Bad inputs: documented statuses, zeroed bearings.
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  struct Case {
    pfollow::TriangulationConfig<S> cfg;
    S x, y;
    TriangulationStatus expected;
  };
  const Case cases[] = {
      {config<S>(0.0), S(1), S(0), TriangulationStatus::InvalidBaseline},
      {config<S>(-0.3), S(1), S(0), TriangulationStatus::InvalidBaseline},
      {config<S>(std::nan("")), S(1), S(0), TriangulationStatus::InvalidBaseline},
      {c, nan, S(0), TriangulationStatus::NonFiniteInput},
      {c, S(1), inf, TriangulationStatus::NonFiniteInput},
      {c, S(0), S(1), TriangulationStatus::BehindBaseline},
      {c, S(-1), S(0), TriangulationStatus::BehindBaseline},
  };
  for (const Case& k : cases) {
    const auto p = pfollow::predict_bearings(k.cfg, k.x, k.y);
    INFO("x " << k.x << " y " << k.y << " w " << k.cfg.baseline_m);
    CHECK(p.status == k.expected);
    CHECK_FALSE(p.ok());
    CHECK(p.left_rad == 0);
    CHECK(p.right_rad == 0);
  }
  // max_range_m is not used by the prediction.
  CHECK(pfollow::predict_bearings(config<S>(w, -1.0), S(1), S(0)).ok());
}

TEMPLATE_TEST_CASE("triangulate: every bad input gives its status and zeroed fields", "[triangulation]", float,
                   double) {
  using S = TestType;
  const double w = 0.3;
  const auto c = config<S>(w);
  const S nan = std::numeric_limits<S>::quiet_NaN(), inf = std::numeric_limits<S>::infinity();
  const S a = static_cast<S>(std::atan(0.15 / 2.0));  // valid pair: (-a, a), target 2 m ahead
  const Bearings behind = true_bearings(w, -1.0, 0.2);
  const Bearings at_150 = true_bearings(w, 150.0, 3.0);
  struct Case {
    const char* what;
    pfollow::TriangulationConfig<S> cfg;
    S bl, br;
    TriangulationStatus expected;
  };
  const Case cases[] = {
      {"NaN left bearing", c, nan, a, TriangulationStatus::NonFiniteInput},
      {"NaN right bearing", c, -a, nan, TriangulationStatus::NonFiniteInput},
      {"+inf left bearing", c, inf, a, TriangulationStatus::NonFiniteInput},
      {"-inf right bearing", c, -a, -inf, TriangulationStatus::NonFiniteInput},
      {"zero baseline", config<S>(0.0), -a, a, TriangulationStatus::InvalidBaseline},
      {"negative baseline", config<S>(-0.3), -a, a, TriangulationStatus::InvalidBaseline},
      {"NaN baseline", config<S>(std::nan("")), -a, a, TriangulationStatus::InvalidBaseline},
      {"inf baseline", config<S>(std::numeric_limits<double>::infinity()), -a, a,
       TriangulationStatus::InvalidBaseline},
      {"NaN baseline wins over NaN bearing", config<S>(std::nan("")), nan, a, TriangulationStatus::InvalidBaseline},
      {"zero max range", config<S>(w, 0.0), -a, a, TriangulationStatus::InvalidMaxRange},
      {"NaN max range", config<S>(w, std::nan("")), -a, a, TriangulationStatus::InvalidMaxRange},
      {"parallel rays straight ahead", c, S(0), S(0), TriangulationStatus::RaysDoNotMeet},
      {"parallel rays at 30 deg", c, static_cast<S>(kPi / 6), static_cast<S>(kPi / 6),
       TriangulationStatus::RaysDoNotMeet},
      {"diverging rays", c, a, -a, TriangulationStatus::RaysDoNotMeet},
      {"diverging, slightly", c, S(0.01f), S(0.0f), TriangulationStatus::RaysDoNotMeet},
      {"target behind the baseline (true bearings)", c, static_cast<S>(behind.left), static_cast<S>(behind.right),
       TriangulationStatus::BehindBaseline},
      {"left ray backwards, L < 0", c, static_cast<S>(-kPi / 2 - 0.1), a, TriangulationStatus::BehindBaseline},
      {"left ray along the baseline, L = pi", c, static_cast<S>(kPi / 2 + 1e-6), S(1.58f),
       TriangulationStatus::BehindBaseline},
      {"right ray backwards, R > pi", c, -a, static_cast<S>(-2.0), TriangulationStatus::BehindBaseline},
      {"right ray exactly backwards (beta = pi)", c, -a, static_cast<S>(kPi), TriangulationStatus::BehindBaseline},
      {"target at 150 m, max 100 m", c, static_cast<S>(at_150.left), static_cast<S>(at_150.right),
       TriangulationStatus::BeyondMaxRange},
      {"2 m target, max 1.9 m", config<S>(w, 1.9), -a, a, TriangulationStatus::BeyondMaxRange},
      {"nearly parallel rays (apex 1e-30 rad)", c, S(0), static_cast<S>(1e-30), TriangulationStatus::BeyondMaxRange},
      {"nearly parallel rays, no range limit (overflow)", config<S>(w, std::numeric_limits<double>::infinity()), S(0),
       std::numeric_limits<S>::denorm_min(), TriangulationStatus::BeyondMaxRange},
  };
  for (const Case& k : cases) {
    INFO(k.what);
    const auto res = pfollow::triangulate(k.cfg, k.bl, k.br);
    CHECK(res.status == k.expected);
    CHECK_FALSE(res.ok());
    CHECK(all_zero(res));
    const auto u = pfollow::triangulation_uncertainty(k.cfg, k.bl, k.br, pfollow::TriangulationNoise<S>{S(1e-3f), S(1e-3f), S(0)});
    CHECK(u.status == k.expected);
    CHECK(all_zero(u));
  }

  SECTION("range limit boundary and huge-but-finite limits stay finite") {
    CHECK(pfollow::triangulate(config<S>(w, 2.1), -a, a).ok());
    // No limit: a 1e-6 rad apex gives a huge but finite, positive distance.
    const auto far = pfollow::triangulate(config<S>(w, std::numeric_limits<double>::infinity()), S(0),
                                          static_cast<S>(1e-6));
    REQUIRE(far.ok());
    CHECK(std::isfinite(far.distance_m));
    CHECK(far.distance_m == Approx(w / 1e-6).epsilon(1e-3));
  }
  SECTION("invalid sigmas") {
    const S bad[] = {S(-1e-3f), nan, inf};
    for (S s : bad) {
      for (int which = 0; which < 3; ++which) {
        pfollow::TriangulationNoise<S> noise{S(1e-3f), S(1e-3f), S(1e-3f)};
        (which == 0 ? noise.left_bearing_sigma_rad : which == 1 ? noise.right_bearing_sigma_rad
                                                                : noise.baseline_sigma_m) = s;
        const auto u = pfollow::triangulation_uncertainty(c, -a, a, noise);
        INFO("sigma " << s << " slot " << which);
        CHECK(u.status == TriangulationStatus::InvalidSigma);
        CHECK(all_zero(u));
      }
    }
    // Triangulation failures take precedence over the sigma check.
    const auto u = pfollow::triangulation_uncertainty(c, S(0), S(0), pfollow::TriangulationNoise<S>{nan, nan, nan});
    CHECK(u.status == TriangulationStatus::RaysDoNotMeet);
  }
}

TEST_CASE("triangulation_uncertainty: derivatives agree with central finite differences") {
  const double w = 0.3;
  const auto c = config<double>(w);
  const double h = 1e-6;
  for (const auto& p : {std::pair{1.0, 0.0}, std::pair{2.5, 1.0}, std::pair{6.0, -3.0}, std::pair{0.8, -1.5}}) {
    const Bearings b = true_bearings(w, p.first, p.second);
    INFO("x " << p.first << " y " << p.second);
    // One unit sigma at a time: sigma = |partial derivative|.
    const auto ul = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{1, 0, 0});
    const auto ur = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{0, 1, 0});
    const auto uw = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{0, 0, 1});
    REQUIRE(ul.ok());
    REQUIRE(ur.ok());
    REQUIRE(uw.ok());
    const auto fl = [&](double dl) { return pfollow::triangulate(c, b.left + dl, b.right); };
    const auto fr = [&](double dr) { return pfollow::triangulate(c, b.left, b.right + dr); };
    const auto fw = [&](double dw) { return pfollow::triangulate(config<double>(w + dw), b.left, b.right); };
    const auto check = [&](const pfollow::TriangulationUncertaintyd& u, const auto& f) {
      const auto plus = f(h), minus = f(-h);
      REQUIRE(plus.ok());
      REQUIRE(minus.ok());
      const double dd = (plus.distance_m - minus.distance_m) / (2 * h);
      const double db = (plus.bearing_rad - minus.bearing_rad) / (2 * h);
      const double dx = (plus.x_m - minus.x_m) / (2 * h);
      const double dy = (plus.y_m - minus.y_m) / (2 * h);
      CHECK(u.distance_sigma_m == Approx(std::abs(dd)).epsilon(1e-5).margin(1e-7));
      CHECK(u.bearing_sigma_rad == Approx(std::abs(db)).epsilon(1e-5).margin(1e-7));
      CHECK(u.x_sigma_m == Approx(std::abs(dx)).epsilon(1e-5).margin(1e-7));
      CHECK(u.y_sigma_m == Approx(std::abs(dy)).epsilon(1e-5).margin(1e-7));
      CHECK(u.xy_covariance_m2 == Approx(dx * dy).epsilon(1e-5).margin(1e-6));
    };
    check(ul, fl);
    check(ur, fr);
    check(uw, fw);
    // Scale invariance: the bearing does not depend on the baseline; d scales with it.
    CHECK(uw.bearing_sigma_rad == Approx(0).margin(1e-12));
    CHECK(uw.distance_sigma_m == Approx(pfollow::triangulate(c, b.left, b.right).distance_m / w).epsilon(1e-12));
  }
  // Zero noise gives zero sigmas; sigma is linear in the input sigma.
  const Bearings b = true_bearings(w, 3.0, 0.5);
  const auto zero = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{});
  REQUIRE(zero.ok());
  CHECK(all_zero(zero));
  const auto u1 = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{1e-3, 2e-3, 0});
  const auto u2 = pfollow::triangulation_uncertainty(c, b.left, b.right, pfollow::TriangulationNoised{3e-3, 6e-3, 0});
  CHECK(u2.distance_sigma_m == Approx(3 * u1.distance_sigma_m).epsilon(1e-12));
  // Straight ahead closed form: sigma_d = (d^2/w + w/4) sqrt(sl^2 + sr^2).
  const Bearings s = true_bearings(w, 4.0, 0.0);
  const auto us = pfollow::triangulation_uncertainty(c, s.left, s.right, pfollow::TriangulationNoised{1e-3, 2e-3, 0});
  CHECK(us.distance_sigma_m == Approx((16.0 / w + w / 4) * std::sqrt(5e-6)).epsilon(1e-9));
}

TEMPLATE_TEST_CASE("triangulation_uncertainty agrees with a Monte Carlo within 10 %", "[triangulation]", float,
                   double) {
  using S = TestType;
  const std::uint64_t seed = 424242;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double w = 0.3;
  const int samples = 20000;
  struct Noise {
    double left_deg, right_deg, baseline_m;
  };
  for (const Noise nz : {Noise{0.05, 0.05, 0.0}, Noise{0.1, 0.06, 0.0}, Noise{0.05, 0.08, 0.002}}) {
    for (double d : {1.0, 2.0, 4.0, 8.0}) {
      for (double phi_deg : {0.0, 30.0, -50.0}) {
        const double x = d * std::cos(phi_deg * kDeg), y = d * std::sin(phi_deg * kDeg);
        const Bearings b = true_bearings(w, x, y);
        const auto c = config<S>(w);
        const pfollow::TriangulationNoise<S> noise{static_cast<S>(nz.left_deg * kDeg),
                                                   static_cast<S>(nz.right_deg * kDeg),
                                                   static_cast<S>(nz.baseline_m)};
        const auto u = pfollow::triangulation_uncertainty(c, static_cast<S>(b.left), static_cast<S>(b.right), noise);
        INFO("d " << d << " phi " << phi_deg << " deg, sigma " << nz.left_deg << "/" << nz.right_deg << " deg, "
                  << nz.baseline_m << " m");
        REQUIRE(u.ok());
        Moments db{d, phi_deg * kDeg}, xy{x, y};
        for (int i = 0; i < samples; ++i) {
          const double bl = b.left + nz.left_deg * kDeg * gauss(rng);
          const double br = b.right + nz.right_deg * kDeg * gauss(rng);
          const double ww = w + nz.baseline_m * gauss(rng);
          const auto res = pfollow::triangulate(config<S>(ww), static_cast<S>(bl), static_cast<S>(br));
          REQUIRE(res.ok());
          db.add(res.distance_m, res.bearing_rad);
          xy.add(res.x_m, res.y_m);
        }
        CHECK(std::sqrt(db.var_a()) == Approx(u.distance_sigma_m).epsilon(0.10));
        CHECK(std::sqrt(db.var_b()) == Approx(u.bearing_sigma_rad).epsilon(0.10));
        CHECK(std::sqrt(xy.var_a()) == Approx(u.x_sigma_m).epsilon(0.10));
        CHECK(std::sqrt(xy.var_b()) == Approx(u.y_sigma_m).epsilon(0.10));
        // Correlation coefficient of x and y within 0.05.
        const double rho_mc = xy.cov() / std::sqrt(xy.var_a() * xy.var_b());
        const double rho = double(u.xy_covariance_m2) / (double(u.x_sigma_m) * double(u.y_sigma_m));
        CHECK(std::abs(rho_mc - rho) < 0.05);
      }
    }
  }
}

TEMPLATE_TEST_CASE("Paper 1 Table I context: sigma_d grows ~ d^2 with a 0.30 m baseline", "[triangulation]", float,
                   double) {
  using S = TestType;
  const double w = 0.30;
  const auto c = config<S>(w);
  const auto sigma_at = [&](double d, double sigma_rad) {
    const Bearings b = true_bearings(w, d, 0.0);
    const auto u = pfollow::triangulation_uncertainty(c, static_cast<S>(b.left), static_cast<S>(b.right),
                                                      pfollow::TriangulationNoise<S>{static_cast<S>(sigma_rad),
                                                                                     static_cast<S>(sigma_rad), S(0)});
    REQUIRE(u.ok());
    return static_cast<double>(u.distance_sigma_m);
  };
  const double sigma_beta = 0.08 * kDeg;
  const double ratio = sigma_at(4.0, sigma_beta) / sigma_at(1.0, sigma_beta);
  INFO("sigma(4 m) / sigma(1 m) = " << ratio);
  CHECK(std::abs(ratio / 16.0 - 1.0) < 0.2);
  CHECK(ratio == Approx((16.0 / w + w / 4) / (1.0 / w + w / 4)).epsilon(1e-5));  // 15.67

  // Table I's measured standard deviations (m) at the true distances. Their 4 m / 1 m ratio is 15.7.
  // One bearing sigma fitted (geometric mean over the rows) explains every row within a factor of 1.5.
  const double table_d[] = {1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0};
  const double table_sigma[] = {0.0067, 0.0125, 0.0216, 0.0302, 0.0334, 0.0643, 0.1052};
  double log_sum = 0;
  for (int i = 0; i < 7; ++i) log_sum += std::log(table_sigma[i] / sigma_at(table_d[i], 1.0));
  const double fitted = std::exp(log_sum / 7);
  UNSCOPED_INFO("fitted per-camera bearing sigma: " << fitted / kDeg << " deg");
  CHECK(fitted > 0.02 * kDeg);
  CHECK(fitted < 0.2 * kDeg);
  for (int i = 0; i < 7; ++i) {
    const double model = sigma_at(table_d[i], fitted);
    INFO("d " << table_d[i] << " table " << table_sigma[i] << " model " << model);
    CHECK(table_sigma[i] / model > 1 / 1.5);
    CHECK(table_sigma[i] / model < 1.5);
  }
}
