// Benchmark: pfollow::triangulate (law of sines, [P1] Eq. (1)-(2)) against the obvious OpenCV
// way, intersecting the two rays by solving the 2x2 linear system [u_l, -u_r] (t, s)^T = Rc - Lc
// with cv::solve (cv::Matx22d, DECOMP_LU) and taking the norm of the intersection. Both start from
// the two bearings (so both pay for the sines and cosines) and both reject rays that do not meet in
// front. Inputs cycle through a precomputed array of random targets so that nothing constant-folds.
// At the end the binary prints the time ratios (OpenCV / ours) measured in this run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "bench_common.hpp"
#include "pfollow/triangulation.hpp"

namespace {

constexpr double kBaselineM = 0.30;   // paper 1's rig
constexpr std::size_t kCount = 1024;  // power of two

struct BearingPair {
  double left;
  double right;
};

const std::vector<BearingPair>& inputs() {
  static const std::vector<BearingPair> pairs = [] {
    std::vector<BearingPair> v;
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> dist_u(0.5, 10.0), phi_u(-1.2, 1.2);
    while (v.size() < kCount) {
      const double d = dist_u(rng), phi = phi_u(rng);
      const double x = d * std::cos(phi), y = d * std::sin(phi);
      if (x <= 0.3) continue;
      v.push_back({std::atan2(y - kBaselineM / 2, x), std::atan2(y + kBaselineM / 2, x)});
    }
    return v;
  }();
  return pairs;
}

template <typename Scalar>
void BM_Triangulate(benchmark::State& state) {
  pfollow::TriangulationConfig<Scalar> config;
  config.baseline_m = static_cast<Scalar>(kBaselineM);
  std::vector<Scalar> bl, br;
  for (const BearingPair& p : inputs()) {
    bl.push_back(static_cast<Scalar>(p.left));
    br.push_back(static_cast<Scalar>(p.right));
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto res = pfollow::triangulate(config, bl[i], br[i]);
    benchmark::DoNotOptimize(res.distance_m);
    i = (i + 1) & (kCount - 1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK_TEMPLATE(BM_Triangulate, double);
BENCHMARK_TEMPLATE(BM_Triangulate, float);

/// triangulate_planar_target: 3 passes of triangulate() plus the corrections; spreads of a 30 cm
/// sheet at 1-4 m (0.02-0.09 rad).
template <typename Scalar>
void BM_TriangulatePlanar(benchmark::State& state) {
  pfollow::TriangulationConfig<Scalar> config;
  config.baseline_m = static_cast<Scalar>(kBaselineM);
  std::vector<Scalar> bl, br, sigma;
  std::mt19937_64 rng(54321);
  std::uniform_real_distribution<double> sigma_u(0.02, 0.09);
  for (const BearingPair& p : inputs()) {
    bl.push_back(static_cast<Scalar>(p.left));
    br.push_back(static_cast<Scalar>(p.right));
    sigma.push_back(static_cast<Scalar>(sigma_u(rng)));
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto res = pfollow::triangulate_planar_target(config, bl[i], br[i], sigma[i], sigma[i]);
    benchmark::DoNotOptimize(res.distance_m);
    i = (i + 1) & (kCount - 1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK_TEMPLATE(BM_TriangulatePlanar, double);
BENCHMARK_TEMPLATE(BM_TriangulatePlanar, float);

void BM_TriangulationUncertainty(benchmark::State& state) {
  pfollow::TriangulationConfigd config;
  config.baseline_m = kBaselineM;
  const pfollow::TriangulationNoised noise{1e-3, 1e-3, 1e-3};
  const auto& in = inputs();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto u = pfollow::triangulation_uncertainty(config, in[i].left, in[i].right, noise);
    benchmark::DoNotOptimize(u.distance_sigma_m);
    benchmark::DoNotOptimize(u.bearing_sigma_rad);
    i = (i + 1) & (kCount - 1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_TriangulationUncertainty);

// Rays Lc + t u_l and Rc + s u_r; returns the distance from the baseline midpoint, or -1.
inline double opencv_distance(double bl, double br, bool use_member_solve) {
  const cv::Vec2d ul(std::cos(bl), std::sin(bl));
  const cv::Vec2d ur(std::cos(br), std::sin(br));
  const cv::Matx22d a(ul[0], -ur[0], ul[1], -ur[1]);
  const cv::Vec2d b(0.0, -kBaselineM);  // Rc - Lc
  cv::Vec2d ts;
  if (use_member_solve) {
    ts = a.solve(b, cv::DECOMP_LU);  // inline Matx path (returns zeros when singular)
  } else if (!cv::solve(a, b, ts, cv::DECOMP_LU)) {
    return -1.0;
  }
  if (!(ts[0] > 0.0 && ts[1] > 0.0)) return -1.0;  // intersection behind a camera
  const cv::Vec2d t = cv::Vec2d(0.0, kBaselineM / 2) + ts[0] * ul;
  return cv::norm(t);
}

void BM_OpenCvSolve(benchmark::State& state) {
  const auto& in = inputs();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(opencv_distance(in[i].left, in[i].right, false));
    i = (i + 1) & (kCount - 1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_OpenCvSolve);

void BM_OpenCvMatxSolve(benchmark::State& state) {
  const auto& in = inputs();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(opencv_distance(in[i].left, in[i].right, true));
    i = (i + 1) & (kCount - 1);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_OpenCvMatxSolve);

// Console output as usual, plus the OpenCV / ours time ratios at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  RatioReporter() : ConsoleReporter(OO_None) {}  // plain text (--benchmark_color does not reach it)
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && !r.error_occurred)
        ns_[r.benchmark_name()] = r.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    const auto ratio = [&](const char* num, const char* den) {
      const auto n = ns_.find(num), d = ns_.find(den);
      if (n != ns_.end() && d != ns_.end() && d->second > 0)
        std::printf("ratio %s / %s = %.2f\n", num, den, n->second / d->second);
    };
    ratio("BM_OpenCvSolve", "BM_Triangulate<double>");
    ratio("BM_OpenCvMatxSolve", "BM_Triangulate<double>");
    ratio("BM_Triangulate<float>", "BM_Triangulate<double>");
  }

 private:
  std::map<std::string, double> ns_;
};

}  // namespace

int main(int argc, char** argv) {
  // Sanity: both methods agree on the inputs (a broken benchmark would time the wrong thing).
  pfollow::TriangulationConfigd config;
  config.baseline_m = kBaselineM;
  for (const BearingPair& p : inputs()) {
    const double ours = pfollow::triangulate(config, p.left, p.right).distance_m;
    const double cv_d = opencv_distance(p.left, p.right, false);
    if (!(std::abs(ours - cv_d) <= 1e-9 * ours)) {
      std::fprintf(stderr, "mismatch: ours %.12g opencv %.12g\n", ours, cv_d);
      return 1;
    }
  }
  RatioReporter reporter;
  return pfollow::bench::run(argc, argv, &reporter);
}
