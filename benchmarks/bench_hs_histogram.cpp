// HS histogram ([P2] Eq. (1)) + histogram intersection (Eq. (2), one region) with a mask:
// pfollow::HsHistogrammer::compute_into + histogram_intersection beside the OpenCV pipeline
//   cvtColor(BGR2HSV) -> calcHist(30 x 32, ranges {0,180},{0,256}, mask) -> normalize(L1) ->
//   compareHist(HISTCMP_INTERSECT)
// on an 80 x 120 region inside a 640 x 480 frame and on the whole frame. Single-threaded OpenCV.
// Masks (range(1)): 0 the player silhouette (an ellipse, 35 % of the frame, 83 % of the region);
// 1 every pixel in the mask. Both sides get the same mask, but ours skips fully masked-out 64-pixel
// steps while cvtColor converts every pixel: with the silhouette ours does less work, so the fully
// masked case is the fair comparison (the silhouette one is what a robot sees with a player mask).
// Cases (range(0)): 0 the region, 1 the frame, hot (the same pixels every iteration); 2 and 3 the
// same, cold: each iteration reads the next slot of rings of image and mask copies larger than the
// last-level cache (bench_ring.hpp), ours and OpenCV the same rings; 4 real frames: the upper half
// (jacket) of the woman in the red jacket's box in 16 frames of vtest.avi, fully masked, against
// her histogram in the first, when the video is there (not registered otherwise).
// Per kernel (BM_Pfollow_HsCounts, the per-kernel table of the report): the bin counts alone with
// each HS kernel the CPU runs (detail/hs_kernel.hpp through hs_count_rows_with() into four
// interleaved sub-histograms, with the library's batching of rows, copied here since the library
// has no per-kernel entry for a whole histogram) + the division by the total, fully masked, beside
// BM_OpenCV_HsCounts (cvtColor + calcHist with the mask + normalize(L1)); the pipeline above runs
// kernel(KernelFamily::Hs) (printed first).
// Before timing each case, its first use checks that both give the same intersection (1e-5) and
// every kernel the same bins as calcHist (1e-6). Counters: Mpx_per_s, and on ours
// speedup_vs_opencv (ratio of the median thread-CPU times per iteration in this run).
// BM_IntersectionKernel_* time the sums of histogram_intersection
// (detail/hs_intersection_kernel.hpp) per kernel.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_common.hpp"
#include "bench_ring.hpp"
#include "pfollow/hs_histogram.hpp"
#include "pfollow/opencv/image_view.hpp"

namespace {

struct Fixture {
  cv::Mat frame;   // 640 x 480 BGR
  cv::Mat player;  // 640 x 480 Gray8 silhouette
  cv::Mat all;     // 640 x 480 Gray8, every pixel in the mask
  pfollow::ImageView view;
  pfollow::ImageView mask_view;
  pfollow::HsHistogrammer hist = *pfollow::HsHistogrammer::create({});
  pfollow::HsHistogram target;  // target's shirt histogram (ours)
  cv::Mat target_cv;            // the same, OpenCV, L1-normalised
  cv::Rect region{280, 180, 80, 120};
  cv::Rect full{0, 0, 640, 480};

  Fixture()
      : frame(480, 640, CV_8UC3),
        player(480, 640, CV_8U, cv::Scalar(0)),
        all(480, 640, CV_8U, cv::Scalar(255)) {
    std::mt19937 rng(7u);
    std::uniform_int_distribution<int> noise(-12, 12);
    for (int v = 0; v < frame.rows; ++v)
      for (int u = 0; u < frame.cols; ++u) {
        cv::Vec3b& px = frame.at<cv::Vec3b>(v, u);
        const int base[3] = {(u * 255) / 639, 110, (v * 255) / 479};
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<std::uint8_t>(base[k] + noise(rng));
      }
    cv::ellipse(player, cv::Point(320, 240), cv::Size(70, 150), 0.0, 0.0, 360.0, cv::Scalar(255),
                cv::FILLED);
    for (int v = 0; v < frame.rows; ++v)
      for (int u = 0; u < frame.cols; ++u)
        if (player.at<std::uint8_t>(v, u) != 0) {
          const int base[3] = {40, 60, 190};
          cv::Vec3b& px = frame.at<cv::Vec3b>(v, u);
          for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<std::uint8_t>(base[k] + noise(rng));
        }
    view = *pfollow::opencv::to_view(frame, pfollow::PixelFormat::Bgr8);
    mask_view = *pfollow::opencv::to_view(player, pfollow::PixelFormat::Gray8);
    // Target: a slightly shifted region (another frame of the same person).
    const cv::Rect t(285, 170, 80, 120);
    hist.compute_into(view, pfollow::opencv::from_cv(t), target, mask_view);
    target_cv = opencv_hist(t);
  }

  cv::Mat opencv_hist(const cv::Rect& roi) const {
    cv::Mat hsv;
    cv::Mat h;
    cv::cvtColor(frame(roi), hsv, cv::COLOR_BGR2HSV);
    const int channels[] = {0, 1};
    const int sizes[] = {30, 32};
    const float hr[] = {0.0f, 180.0f};
    const float sr[] = {0.0f, 256.0f};
    const float* ranges[] = {hr, sr};
    cv::calcHist(&hsv, 1, channels, player(roi), h, 2, sizes, ranges, true, false);
    cv::normalize(h, h, 1.0, 0.0, cv::NORM_L1);
    return h;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

struct OpenCvScratch {
  cv::Mat hsv, hist;
};

double run_opencv(const cv::Rect& roi, OpenCvScratch& s) {
  Fixture& f = fixture();
  cv::cvtColor(f.frame(roi), s.hsv, cv::COLOR_BGR2HSV);
  const int channels[] = {0, 1};
  const int sizes[] = {30, 32};
  const float hr[] = {0.0f, 180.0f};
  const float sr[] = {0.0f, 256.0f};
  const float* ranges[] = {hr, sr};
  cv::calcHist(&s.hsv, 1, channels, f.player(roi), s.hist, 2, sizes, ranges, true, false);
  cv::normalize(s.hist, s.hist, 1.0, 0.0, cv::NORM_L1);
  return cv::compareHist(s.hist, f.target_cv, cv::HISTCMP_INTERSECT);
}

double run_ours(const cv::Rect& roi, pfollow::HsHistogram& out) {
  Fixture& f = fixture();
  f.hist.compute_into(f.view, pfollow::opencv::from_cv(roi), out, f.mask_view);  // full-frame mask
  return pfollow::histogram_intersection(out, f.target).value;
}

// What one benchmark case reads: (image, roi, mask) inputs taken in turn, one per iteration, and
// the target histogram its intersections compare with.
struct Case {
  std::string key;   // e.g. "region80x120_full_cold"
  std::string name;  // for the per-kernel table (fully masked cases)
  const pfollow::HsHistogram* target = nullptr;
  const cv::Mat* target_cv = nullptr;
  std::vector<cv::Mat> images, masks;
  std::vector<cv::Rect> rois;
  std::vector<pfollow::ImageView> views, mask_views;
  pfollow::bench::Ring mask_ring;   // owns the mask pixels of a cold case
  pfollow::HsHistogram own_target;  // the real frames' target
  cv::Mat own_target_cv;
  double pixels = 0;  // mean roi area

  void add(const cv::Mat& image, const cv::Mat& mask, const cv::Rect& roi) {
    images.push_back(image);
    masks.push_back(mask);
    rois.push_back(roi);
    views.push_back(*pfollow::opencv::to_view(image, pfollow::PixelFormat::Bgr8));
    mask_views.push_back(*pfollow::opencv::to_view(mask, pfollow::PixelFormat::Gray8));
  }
};

constexpr int kScenarios = 5;
constexpr int kRealFrames = 16;

pfollow::bench::RealFrames& real_frames() {
  static pfollow::bench::RealFrames r = pfollow::bench::load_vtest(kRealFrames, 8);
  return r;
}

// The jacket: the upper half of a person box, below the head.
cv::Rect jacket_of(const cv::Rect& box) {
  return {box.x, box.y + box.height / 8, box.width, box.height * 3 / 8};
}

constexpr int kHBins = 30;
constexpr int kSBins = 32;

void opencv_hist_into(const cv::Mat& image, const cv::Mat& mask, cv::Mat& hsv, cv::Mat& hist) {
  cv::cvtColor(image, hsv, cv::COLOR_BGR2HSV);
  const int channels[] = {0, 1};
  const int sizes[] = {kHBins, kSBins};
  const float hr[] = {0.0f, 180.0f};
  const float sr[] = {0.0f, 256.0f};
  const float* ranges[] = {hr, sr};
  cv::calcHist(&hsv, 1, channels, mask, hist, 2, sizes, ranges, true, false);
  cv::normalize(hist, hist, 1.0, 0.0, cv::NORM_L1);
}

double run_opencv(const Case& c, std::size_t i, OpenCvScratch& s) {
  const cv::Rect& r = c.rois[i];
  opencv_hist_into(c.images[i](r), c.masks[i](r), s.hsv, s.hist);
  return cv::compareHist(s.hist, *c.target_cv, cv::HISTCMP_INTERSECT);
}

double run_ours(const Case& c, std::size_t i, pfollow::HsHistogram& out) {
  fixture().hist.compute_into(c.views[i], pfollow::opencv::from_cv(c.rois[i]), out,
                              c.mask_views[i]);  // image-sized mask
  return pfollow::histogram_intersection(out, *c.target).value;
}

// The per-kernel form: normalised bins of kernel k, the library's counting loop.
struct Counts {
  std::array<std::uint32_t, 4 * (kHBins * kSBins + 1)> c{};
  std::array<float, kHBins * kSBins> bins{};
};

std::int64_t run_counts(pfollow::SimdKernel k, const Case& c, std::size_t i, Counts& out) {
  constexpr int n = kHBins * kSBins;
  constexpr int stride = n + 1;
  std::fill(out.c.begin(), out.c.end(), 0u);
  std::uint32_t* c0 = out.c.data();
  const pfollow::detail::HsCounters sub{{c0, c0 + stride, c0 + 2 * stride, c0 + 3 * stride}};
  const cv::Rect& r = c.rois[i];
  const cv::Mat& img = c.images[i];
  const cv::Mat& mask = c.masks[i];
  const auto& tables = pfollow::detail::HsHistogrammerAccess::kernel_tables(fixture().hist);
  const int batch = pfollow::detail::kHsRowChunk / r.width;  // widths here are <= 1024
  for (int j = 0; j < r.height; j += batch) {
    const int rows = std::min(batch, r.height - j);
    pfollow::detail::hs_count_rows_with(k, img.ptr<std::uint8_t>(r.y + j) + 3 * r.x,
                                        static_cast<std::ptrdiff_t>(img.step[0]), r.width, rows,
                                        true, mask.ptr<std::uint8_t>(r.y + j) + r.x,
                                        static_cast<std::ptrdiff_t>(mask.step[0]), tables, sub);
  }
  std::int64_t total = 0;
  for (int b = 0; b < n; ++b) {
    c0[b] += c0[b + stride] + c0[b + 2 * stride] + c0[b + 3 * stride];
    total += c0[b];
  }
  const float t = static_cast<float>(std::max<std::int64_t>(total, 1));
  for (int b = 0; b < n; ++b) out.bins[static_cast<std::size_t>(b)] = static_cast<float>(c0[b]) / t;
  return total;
}

double run_opencv_counts(const Case& c, std::size_t i, OpenCvScratch& s) {
  const cv::Rect& r = c.rois[i];
  opencv_hist_into(c.images[i](r), c.masks[i](r), s.hsv, s.hist);
  return s.hist.at<float>(0);
}

// The HS kernels, the reference first, with their availability on this build and CPU.
std::vector<std::pair<std::string, pfollow::SimdKernel>> kernels() {
  return {{"Scalar", pfollow::SimdKernel::Scalar},
          {"Avx2", pfollow::SimdKernel::Avx2},
          {"Avx512Vbmi", pfollow::SimdKernel::Avx512Vbmi},
          {"Sse41", pfollow::SimdKernel::Sse41}};
}

// Agreement on input i of c: intersections (1e-5), every kernel's bins against calcHist (1e-6).
void check(const Case& c, std::size_t i) {
  OpenCvScratch s;
  pfollow::HsHistogram out;
  const double cv_value = run_opencv(c, i, s);
  const double ours = run_ours(c, i, out);
  bool ok = out.ok() && std::abs(ours - cv_value) <= 1e-5;
  for (const auto& [name, k] : kernels()) {
    if (!pfollow::kernel_available(pfollow::KernelFamily::Hs, k)) continue;
    Counts counts;
    ok = ok && run_counts(k, c, i, counts) == out.pixel_count;
    for (int b = 0; b < kHBins * kSBins; ++b)
      ok = ok && std::abs(counts.bins[static_cast<std::size_t>(b)] -
                          s.hist.at<float>(b / kSBins, b % kSBins)) <= 1e-6f;
  }
  if (!ok) {
    std::fprintf(stderr, "MISMATCH between pfollow and OpenCV on %s input %zu: %.7f vs %.7f\n",
                 c.key.c_str(), i, ours, cv_value);
    std::exit(1);
  }
}

const char* const kRegionName = "region80x120";
const char* const kFrameName = "frame640x480";

std::unique_ptr<Case> make_case(int scenario, int mask_kind) {
  auto c = std::make_unique<Case>();
  Fixture& f = fixture();
  c->target = &f.target;
  c->target_cv = &f.target_cv;
  const bool region = scenario % 2 == 0;
  const cv::Rect roi = region ? f.region : f.full;
  const cv::Mat& mask = mask_kind == 0 ? f.player : f.all;
  const std::string mask_key = mask_kind == 0 ? "_player" : "_full";
  const std::string base = region ? kRegionName : kFrameName;
  const std::string shown = region ? "80x120 region" : "640x480 frame";
  if (scenario < 2) {
    c->key = base + mask_key;
    c->name = shown;
    c->add(f.frame, mask, roi);
  } else if (scenario < 4) {
    c->key = base + mask_key + "_cold";
    c->name = shown + ", cold";
    const std::size_t slots = pfollow::bench::Ring::slots_for(roi, 3);
    // One image ring per size, shared by both masks (the same pixels); a mask ring per mask.
    static std::array<std::unique_ptr<pfollow::bench::Ring>, 2> image_rings;
    auto& ring = image_rings[region ? 0 : 1];
    if (!ring) ring = std::make_unique<pfollow::bench::Ring>(f.frame, roi, slots);
    c->mask_ring = pfollow::bench::Ring(mask, roi, slots);
    for (std::size_t i = 0; i < ring->size(); ++i)
      c->add(ring->image(i), c->mask_ring.image(i), ring->roi(i));
  } else {
    const auto& real = real_frames();
    c->key = "vtest_jacket_full";
    c->name = "vtest.avi jacket";
    static const cv::Mat all(real.frames.front().size(), CV_8U, cv::Scalar(255));
    const cv::Rect t = jacket_of(real.boxes.front());
    f.hist.compute_into(*pfollow::opencv::to_view(real.frames.front(), pfollow::PixelFormat::Bgr8),
                        pfollow::opencv::from_cv(t), c->own_target,
                        *pfollow::opencv::to_view(all, pfollow::PixelFormat::Gray8));
    cv::Mat hsv;
    opencv_hist_into(real.frames.front()(t), all(t), hsv, c->own_target_cv);
    c->target = &c->own_target;
    c->target_cv = &c->own_target_cv;
    for (std::size_t i = 0; i < real.frames.size(); ++i)
      c->add(real.frames[i], all, jacket_of(real.boxes[i]));
  }
  double area = 0;
  for (const cv::Rect& r : c->rois) area += r.area();
  c->pixels = area / static_cast<double>(c->rois.size());
  if (scenario < 4) {
    check(*c, 0);
    check(*c, c->rois.size() - 1);
  } else {
    for (std::size_t i = 0; i < c->rois.size(); ++i) check(*c, i);
  }
  return c;
}

// Case (scenario, mask), built (and checked) on first use; the rings stay for the rest of the run.
const Case& case_of(int scenario, int mask_kind) {
  static std::array<std::unique_ptr<Case>, 2 * kScenarios> cases;
  auto& c = cases[static_cast<std::size_t>(2 * scenario + mask_kind)];
  if (!c) c = make_case(scenario, mask_kind);
  return *c;
}

// bench_common's timed_loop over the inputs of c in turn, plus the Mpx_per_s counter.
template <typename Fn>
void timed_case(benchmark::State& state, const std::string& key, const Case& c, Fn&& fn) {
  std::size_t i = 0;
  const std::size_t n = c.rois.size();
  const double ns = pfollow::bench::timed_loop(state, key, [&] {
    const std::size_t k = i;
    i = i + 1 == n ? 0 : i + 1;
    return fn(k);
  });
  state.counters["Mpx_per_s"] = c.pixels / ns * 1e3;
}

void BM_OpenCV_HsHistIntersect(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  OpenCvScratch s;
  timed_case(state, "cv_" + c.key, c, [&](std::size_t i) { return run_opencv(c, i, s); });
}

void BM_Pfollow_HsHistIntersect(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  pfollow::HsHistogram out;
  timed_case(state, "ours_" + c.key, c, [&](std::size_t i) { return run_ours(c, i, out); });
  pfollow::bench::ratio_counter(state, "speedup_vs_opencv", "cv_" + c.key, "ours_" + c.key);
  const std::string kernel = pfollow::kernel_name(pfollow::KernelFamily::Hs);
  if (state.range(1) == 1)
    pfollow::bench::table_row("Hs", "library (" + kernel + "), + intersection", c.name,
                              "ours_" + c.key, "cv_" + c.key);
  state.SetLabel(kernel + (state.range(1) == 0 ? ", player mask" : ", full mask"));
}

void BM_OpenCV_HsCounts(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)), 1);
  OpenCvScratch s;
  timed_case(state, "cv_counts_" + c.key, c,
             [&](std::size_t i) { return run_opencv_counts(c, i, s); });
}

// range(1): index into kernels().
void BM_Pfollow_HsCounts(benchmark::State& state) {
  const auto ks = kernels();
  const std::size_t ki = static_cast<std::size_t>(state.range(1));
  if (ki >= ks.size() || !pfollow::kernel_available(pfollow::KernelFamily::Hs, ks[ki].second)) {
    state.SkipWithError("kernel not available on this CPU");
    for (auto _ : state) {
    }
    return;
  }
  const Case& c = case_of(static_cast<int>(state.range(0)), 1);
  const std::string key = "counts_" + ks[ki].first + "_" + c.key;
  Counts counts;
  timed_case(state, key, c, [&](std::size_t i) { return run_counts(ks[ki].second, c, i, counts); });
  pfollow::bench::ratio_counter(state, "speedup_vs_opencv", "cv_counts_" + c.key, key);
  pfollow::bench::table_row("Hs", ks[ki].first, c.name, key, "cv_counts_" + c.key);
  state.SetLabel(ks[ki].first + ", full mask");
}

// range(0): 0 the 80 x 120 region, 1 the 640 x 480 frame, 2 and 3 the same cold (rings), 4 real
// frames (registered in main() when vtest.avi is there); range(1): 0 player mask, 1 full mask.
BENCHMARK(BM_OpenCV_HsHistIntersect)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Pfollow_HsHistIntersect)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
// Fully masked only; range(1): 0 Scalar, 1 Avx2, 2 Avx512Vbmi, 3 Sse41 (skipped where the CPU
// lacks it).
BENCHMARK(BM_OpenCV_HsCounts)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Pfollow_HsCounts)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2, 3}})
    ->Unit(benchmark::kMicrosecond);

// Eq. (2) alone on two 30 x 32 histograms (the target's and the region's): compareHist's
// HISTCMP_INTERSECT beside histogram_intersection (which also checks the bins and takes the
// symmetric denominator).
void BM_OpenCV_CompareHist(benchmark::State& state) {
  Fixture& f = fixture();
  OpenCvScratch s;
  static_cast<void>(run_opencv(f.region, s));
  const cv::Mat probe = s.hist.clone();
  pfollow::bench::timed_loop(state, "cv_intersection", [&] {
    return cv::compareHist(probe, f.target_cv, cv::HISTCMP_INTERSECT);
  });
}

void BM_Pfollow_Intersection(benchmark::State& state) {
  Fixture& f = fixture();
  pfollow::HsHistogram probe;
  static_cast<void>(run_ours(f.region, probe));
  pfollow::bench::timed_loop(state, "ours_intersection", [&] {
    return pfollow::histogram_intersection(probe, f.target).value;
  });
  pfollow::bench::ratio_counter(state, "speedup_vs_opencv", "cv_intersection", "ours_intersection");
}

BENCHMARK(BM_OpenCV_CompareHist)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_Pfollow_Intersection)->Unit(benchmark::kNanosecond);

// The intersection sums alone (detail/hs_intersection_kernel.hpp) on the same two histograms:
// the scalar reference and each SIMD kernel the CPU supports; histogram_intersection runs
// kernel(KernelFamily::HsIntersection) (printed first).
template <pfollow::SimdKernel K>
void BM_IntersectionKernel(benchmark::State& state) {
  if (!pfollow::kernel_available(pfollow::KernelFamily::HsIntersection, K)) {
    state.SkipWithError("kernel not available on this CPU");
    return;
  }
  state.SetLabel(pfollow::to_string(K));
  Fixture& f = fixture();
  pfollow::HsHistogram probe;
  static_cast<void>(run_ours(f.region, probe));
  for (auto _ : state) {
    const pfollow::detail::HsIntersectionSums s = pfollow::detail::hs_intersection_sums_with(
        K, probe.bins.data(), f.target.bins.data(), probe.bin_count());
    benchmark::DoNotOptimize(s);
  }
}
void BM_IntersectionKernel_Scalar(benchmark::State& state) {
  BM_IntersectionKernel<pfollow::SimdKernel::Scalar>(state);
}
void BM_IntersectionKernel_Sse2(benchmark::State& state) {
  BM_IntersectionKernel<pfollow::SimdKernel::Sse2>(state);
}
void BM_IntersectionKernel_Avx2(benchmark::State& state) {
  BM_IntersectionKernel<pfollow::SimdKernel::Avx2>(state);
}
void BM_IntersectionKernel_Avx512(benchmark::State& state) {
  BM_IntersectionKernel<pfollow::SimdKernel::Avx512Bw>(state);
}
BENCHMARK(BM_IntersectionKernel_Scalar)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_IntersectionKernel_Sse2)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_IntersectionKernel_Avx2)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_IntersectionKernel_Avx512)->Unit(benchmark::kNanosecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  for (int scenario = 0; scenario < 2; ++scenario)
    for (int mask_kind = 0; mask_kind < 2; ++mask_kind) {
      const Case& c = case_of(scenario, mask_kind);
      OpenCvScratch s;
      pfollow::HsHistogram out;
      const double cv_value = run_opencv(c, 0, s);
      const double ours = run_ours(c, 0, out);
      std::printf("%s: intersection ours %.7f opencv %.7f (%lld px)\n", c.key.c_str(), ours,
                  cv_value, static_cast<long long>(out.pixel_count));
    }
  if (!real_frames().empty()) {
    std::printf(
        "real frames: %zu frames of %s (from frame %d, every 8th), the red jacket's box, "
        "full mask\n",
        real_frames().frames.size(), real_frames().path.c_str(), real_frames().indices.front());
    const auto reg = [](const char* name, void (*fn)(benchmark::State&)) {
      return benchmark::RegisterBenchmark(name, fn)->Unit(benchmark::kMicrosecond);
    };
    reg("BM_OpenCV_HsHistIntersect", BM_OpenCV_HsHistIntersect)->Args({4, 1});
    reg("BM_Pfollow_HsHistIntersect", BM_Pfollow_HsHistIntersect)->Args({4, 1});
    reg("BM_OpenCV_HsCounts", BM_OpenCV_HsCounts)->Arg(4);
    reg("BM_Pfollow_HsCounts", BM_Pfollow_HsCounts)->ArgsProduct({{4}, {0, 1, 2}});
  }
  return pfollow::bench::run(argc, argv);
}
