// CLUT segmentation + centre of mass ([P1] Sec. V): pfollow::segment_clut beside the obvious
// OpenCV pipelines, on a 160 x 240 search window inside a 640 x 480 frame and on the whole frame.
//   OpenCV LUT: split -> convertTo 32F -> R + G + B -> divide -> convertTo 8U (x255) -> two cv::LUT
//       -> bitwise_and (and the background test S >= min_intensity_sum) -> cv::moments(mask, true)
//   OpenCV back projection: as the LUT form up to r8 / g8, then cv::calcBackProject on a 256 x 256
//       (r8, g8) table -> moments.
//   ReadPass: the memory floor, the sum of every byte of the same pixels (bench_common.hpp
//       read_pass(): one explicit psadbw loop in every build, its kernel in the header).
// Both sides do the same work: every pixel of the window is classified and counted (ours also sums
// u^2 and v^2, cv::moments every moment up to the third order).
// Cases (range(0)): 0 the window, 1 the frame, hot (the same pixels every iteration, in cache);
// 2 and 3 the same, cold: each iteration reads the next slot of a ring of copies larger than the
// last-level cache (bench_ring.hpp), ours and OpenCV the same ring; 4 real frames: a 160 x 240
// window centred on the woman in the red jacket in 16 frames of vtest.avi (a CLUT learned on her
// jacket in the first), cycled, when the video is there (not registered otherwise).
// Single-threaded OpenCV. Before timing each case, the first use checks that all give the same
// pixel count and coordinate sums (every real frame, the first and last slot of a ring). Counters:
// Mpx_per_s, and on ours speedup_vs_opencv_lut / speedup_vs_backproject and x_read_pass (ratios of
// the median thread-CPU times per iteration in this run; the summary at the end has them over all
// repetitions). Every kernel this build has and this CPU runs is timed in every case (scalar
// reference, SSE2 divisions, AVX2 and AVX-512 thresholds: the per-kernel table of the report);
// segment_clut runs kernel(KernelFamily::Clut), chosen from the CPU at run time unless built with
// PFOLLOW_DISPATCH=compile.
#include <benchmark/benchmark.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_common.hpp"
#include "bench_ring.hpp"
#include "opencv_baselines.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "sim/synthetic_frames.hpp"

namespace {

struct Sums {
  std::int64_t count = 0;
  std::int64_t sum_u = 0;
  std::int64_t sum_v = 0;
};

bool same(const Sums& a, const Sums& b) {
  return a.count == b.count && a.sum_u == b.sum_u && a.sum_v == b.sum_v;
}

// A learned CLUT and its OpenCV forms.
struct Model {
  pfollow::Clut clut;
  pfollow::bench::OpenCvClutTables tables;  // 1 x 256 CV_8U, 0 / 255
  cv::Mat hist2d;  // 256 x 256 CV_32F, 255 where both r8 and g8 are selected
};

Model learn(const cv::Mat& frame, const pfollow::Rect& box) {
  const pfollow::ImageView view = *pfollow::opencv::to_view(frame, pfollow::PixelFormat::Bgr8);
  const auto learned = pfollow::learn_clut(view, box);
  if (!learned.ok()) {
    std::fprintf(stderr, "learning failed: %s\n", pfollow::to_string(learned.status));
    std::exit(1);
  }
  Model m;
  m.clut = learned.clut;
  m.tables = pfollow::bench::opencv_clut_tables(m.clut);
  m.hist2d = cv::Mat(256, 256, CV_32F, cv::Scalar(0));
  for (int r = 0; r < 256; ++r)
    for (int g = 0; g < 256; ++g)
      if (m.clut.r[static_cast<std::size_t>(r)] != 0 && m.clut.g[static_cast<std::size_t>(g)] != 0)
        m.hist2d.at<float>(r, g) = 255.0f;
  return m;
}

// The synthetic frame: a hallway, a dark band (background pixels) and a red shirt.
struct Synthetic {
  cv::Mat frame;  // 640 x 480, BGR
  Model model;
  cv::Rect window{240, 120, 160, 240};
  cv::Rect full{0, 0, 640, 480};

  Synthetic() {
    std::mt19937 rng(42u);
    frame = pfollow::sim::hallway_tiles(6, rng);
    frame(cv::Rect(0, 400, 640, 30)).setTo(cv::Scalar(5, 4, 6));
    pfollow::sim::paint_red_shirt(frame, cv::Point(320, 240), rng);
    model = learn(frame, pfollow::Rect{280, 180, 80, 120});
  }
};

Synthetic& synthetic() {
  static Synthetic f;
  return f;
}

// What one benchmark case reads: (image, roi) inputs taken in turn, one per iteration.
struct Case {
  std::string key;   // "window", "full", "window_cold", "full_cold", "vtest_window"
  std::string name;  // for the per-kernel table
  const Model* model = nullptr;
  std::vector<cv::Mat> images;
  std::vector<cv::Rect> rois;
  std::vector<pfollow::ImageView> views;
  pfollow::bench::Ring ring;   // owns the pixels of a cold case
  std::unique_ptr<Model> own;  // the model of the real frames
  double pixels = 0;           // mean roi area

  void add(const cv::Mat& image, const cv::Rect& roi) {
    images.push_back(image);
    rois.push_back(roi);
    views.push_back(*pfollow::opencv::to_view(image, pfollow::PixelFormat::Bgr8));
  }
};

constexpr int kCases = 5;
constexpr int kRealFrames = 16;

pfollow::bench::RealFrames& real_frames() {
  static pfollow::bench::RealFrames r = pfollow::bench::load_vtest(kRealFrames, 8);
  return r;
}

using OpenCvScratch = pfollow::bench::OpenCvClutScratch;
using pfollow::bench::opencv_chroma;
using pfollow::bench::ratio_counter;

Sums moments_sums(const cv::Moments& m, const cv::Rect& roi) {
  Sums out;
  out.count = static_cast<std::int64_t>(m.m00);
  out.sum_u = static_cast<std::int64_t>(m.m10) + out.count * roi.x;
  out.sum_v = static_cast<std::int64_t>(m.m01) + out.count * roi.y;
  return out;
}

Sums run_opencv_lut(const Case& c, std::size_t i, OpenCvScratch& s) {
  return moments_sums(pfollow::bench::opencv_lut_moments(c.images[i](c.rois[i]), c.model->tables,
                                                         c.model->clut.min_intensity_sum, s),
                      c.rois[i]);
}

Sums run_backproject(const Case& c, std::size_t i, OpenCvScratch& s) {
  opencv_chroma(c.images[i](c.rois[i]), s, c.model->clut.min_intensity_sum);
  const cv::Mat images[] = {s.r8, s.g8};
  const int channels[] = {0, 1};
  const float range[] = {0.0f, 256.0f};
  const float* ranges[] = {range, range};
  cv::calcBackProject(images, 2, channels, c.model->hist2d, s.mask, ranges, 1.0, true);
  cv::bitwise_and(s.mask, s.bg, s.mask);
  return moments_sums(cv::moments(s.mask, true), c.rois[i]);
}

Sums run_ours(const Case& c, std::size_t i) {
  const auto seg =
      pfollow::segment_clut(c.views[i], pfollow::opencv::from_cv(c.rois[i]), c.model->clut);
  return {seg.pixel_count, seg.sum_u, seg.sum_v};
}

using KernelFn = pfollow::detail::ClutSums (*)(const pfollow::ImageView&, const pfollow::Rect&,
                                               const std::uint8_t*, const std::uint8_t*, int,
                                               std::uint8_t*, std::ptrdiff_t) noexcept;

// Kernel K through clut_segment_with().
template <pfollow::SimdKernel K>
pfollow::detail::ClutSums clut_with(const pfollow::ImageView& image, const pfollow::Rect& w,
                                    const std::uint8_t* lut_r, const std::uint8_t* lut_g,
                                    int min_sum, std::uint8_t* mask,
                                    std::ptrdiff_t mask_stride) noexcept {
  return pfollow::detail::clut_segment_with(K, image, w, lut_r, lut_g, min_sum, mask, mask_stride);
}

// Every CLUT kernel, the reference first; `fn` is null where this build or CPU lacks it.
std::vector<std::pair<std::string, KernelFn>> kernels() {
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  const auto if_available = [](SimdKernel k, KernelFn fn) {
    return pfollow::kernel_available(KernelFamily::Clut, k) ? fn : nullptr;
  };
  return {{"Scalar", &clut_with<SimdKernel::Scalar>},
          {"Sse2", if_available(SimdKernel::Sse2, &clut_with<SimdKernel::Sse2>)},
          {"Avx2", if_available(SimdKernel::Avx2, &clut_with<SimdKernel::Avx2>)},
          {"Avx512Vnni", if_available(SimdKernel::Avx512Vnni, &clut_with<SimdKernel::Avx512Vnni>)},
          {"Sse41", if_available(SimdKernel::Sse41, &clut_with<SimdKernel::Sse41>)}};
}

Sums run_kernel(KernelFn fn, const Case& c, std::size_t i) {
  const pfollow::Clut& clut = c.model->clut;
  const auto s = fn(c.views[i], pfollow::opencv::from_cv(c.rois[i]), clut.r.data(), clut.g.data(),
                    std::max(1, clut.min_intensity_sum), nullptr, 0);
  return {s.count, s.sum_u, s.sum_v};
}

std::uint64_t run_read(const Case& c, std::size_t i) {
  const cv::Mat& m = c.images[i];
  const cv::Rect& r = c.rois[i];
  return pfollow::bench::read_pass(m.ptr<std::uint8_t>(r.y) + static_cast<std::ptrdiff_t>(r.x) * 3,
                                   static_cast<std::ptrdiff_t>(m.step[0]),
                                   static_cast<std::size_t>(r.width) * 3, r.height);
}

// Agreement of every formulation on input i of c; exits on a mismatch.
void check(const Case& c, std::size_t i) {
  OpenCvScratch s;
  const Sums ours = run_ours(c, i);
  const Sums lut = run_opencv_lut(c, i, s);
  const Sums backproject = run_backproject(c, i, s);
  bool kernels_agree = true;
  for (const auto& k : kernels())
    if (k.second != nullptr)
      kernels_agree = kernels_agree && same(run_kernel(k.second, c, i), ours);
  if (!same(ours, lut) || !same(ours, backproject) || !kernels_agree || ours.count == 0) {
    std::fprintf(stderr,
                 "MISMATCH between pfollow and OpenCV on %s input %zu: ours %lld %lld %lld, OpenCV "
                 "LUT %lld %lld %lld\n",
                 c.key.c_str(), i, static_cast<long long>(ours.count),
                 static_cast<long long>(ours.sum_u), static_cast<long long>(ours.sum_v),
                 static_cast<long long>(lut.count), static_cast<long long>(lut.sum_u),
                 static_cast<long long>(lut.sum_v));
    std::exit(1);
  }
}

std::unique_ptr<Case> make_case(int which) {
  auto c = std::make_unique<Case>();
  Synthetic& f = synthetic();
  const bool window = which % 2 == 0;
  const cv::Rect roi = window ? f.window : f.full;
  c->model = &f.model;
  if (which < 2) {
    c->key = window ? "window" : "full";
    c->name = window ? "160x240 window" : "640x480 frame";
    c->add(f.frame, roi);
  } else if (which < 4) {
    c->key = window ? "window_cold" : "full_cold";
    c->name = window ? "160x240 window, cold" : "640x480 frame, cold";
    c->ring = pfollow::bench::Ring(f.frame, roi, pfollow::bench::Ring::slots_for(roi, 3));
    for (std::size_t i = 0; i < c->ring.size(); ++i) c->add(c->ring.image(i), c->ring.roi(i));
  } else {
    const auto& real = real_frames();
    c->key = "vtest_window";
    c->name = "vtest.avi 160x240 window";
    // The CLUT: her jacket, the upper half of her box without the head (first frame).
    const cv::Rect b = real.boxes.front();
    c->own = std::make_unique<Model>(
        learn(real.frames.front(),
              pfollow::Rect{b.x + b.width / 6, b.y + b.height / 6, b.width * 2 / 3, b.height / 3}));
    c->model = c->own.get();
    for (std::size_t i = 0; i < real.frames.size(); ++i)
      c->add(real.frames[i],
             pfollow::bench::centred_window(real.boxes[i], 160, 240, real.frames[i].size()));
  }
  double area = 0;
  for (const cv::Rect& r : c->rois) area += r.area();
  c->pixels = area / static_cast<double>(c->rois.size());
  if (which < 4) {
    check(*c, 0);
    check(*c, c->rois.size() - 1);
  } else {
    for (std::size_t i = 0; i < c->rois.size(); ++i) check(*c, i);
  }
  return c;
}

// Case `which`, built (and checked) on first use; the rings stay for the rest of the run.
const Case& case_of(int which) {
  static std::array<std::unique_ptr<Case>, kCases> cases;
  auto& c = cases[static_cast<std::size_t>(which)];
  if (!c) c = make_case(which);
  return *c;
}

// bench_common's timed_loop over the inputs of c in turn, plus the Mpx_per_s counter.
template <typename Fn>
void timed_loop(benchmark::State& state, const std::string& key, const Case& c, Fn&& fn) {
  pfollow::bench::RingCursor cursor;
  const std::size_t n = c.rois.size();
  const double ns = pfollow::bench::timed_loop(state, key, [&] {
    const std::size_t i = cursor.i;
    cursor.i = i + 1 == n ? 0 : i + 1;
    return fn(i);
  });
  state.counters["Mpx_per_s"] = c.pixels / ns * 1e3;
}

void BM_OpenCV_Lut(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)));
  OpenCvScratch s;
  timed_loop(state, "opencv_lut_" + c.key, c,
             [&](std::size_t i) { return run_opencv_lut(c, i, s); });
}

void BM_OpenCV_BackProject(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)));
  OpenCvScratch s;
  timed_loop(state, "backproject_" + c.key, c,
             [&](std::size_t i) { return run_backproject(c, i, s); });
}

void BM_Pfollow_SegmentClut(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)));
  timed_loop(state, "ours_" + c.key, c, [&](std::size_t i) { return run_ours(c, i); });
  ratio_counter(state, "speedup_vs_opencv_lut", "opencv_lut_" + c.key, "ours_" + c.key);
  ratio_counter(state, "speedup_vs_backproject", "backproject_" + c.key, "ours_" + c.key);
  ratio_counter(state, "x_read_pass", "ours_" + c.key, "read_" + c.key);
  const std::string kernel = pfollow::kernel_name(pfollow::KernelFamily::Clut);
  pfollow::bench::table_row("Clut", "library (" + kernel + ")", c.name, "ours_" + c.key,
                            "opencv_lut_" + c.key);
  state.SetLabel(kernel);
}

void BM_ReadPass(benchmark::State& state) {
  const Case& c = case_of(static_cast<int>(state.range(0)));
  timed_loop(state, "read_" + c.key, c, [&](std::size_t i) { return run_read(c, i); });
  state.SetLabel(pfollow::to_string(pfollow::bench::read_pass_kernel()));
}

// range(1): index into kernels().
void BM_Pfollow_Kernel(benchmark::State& state) {
  const auto ks = kernels();
  const std::size_t ki = static_cast<std::size_t>(state.range(1));
  if (ki >= ks.size() || ks[ki].second == nullptr) {
    state.SkipWithError("kernel not available on this CPU");
    for (auto _ : state) {
    }
    return;
  }
  const Case& c = case_of(static_cast<int>(state.range(0)));
  const std::string name = ks[ki].first + "_" + c.key;
  state.SetLabel(ks[ki].first);
  timed_loop(state, name, c, [&](std::size_t i) { return run_kernel(ks[ki].second, c, i); });
  ratio_counter(state, "speedup_vs_opencv_lut", "opencv_lut_" + c.key, name);
  ratio_counter(state, "x_read_pass", name, "read_" + c.key);
  pfollow::bench::table_row("Clut", ks[ki].first, c.name, name, "opencv_lut_" + c.key);
}

// range(0): 0 the 160 x 240 window, 1 the 640 x 480 frame, 2 and 3 the same cold (rings), 4 real
// frames (registered in main() when vtest.avi is there).
BENCHMARK(BM_OpenCV_Lut)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OpenCV_BackProject)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ReadPass)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Pfollow_SegmentClut)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);
// range(1): 0 Scalar, 1 Sse2, 2 Avx2, 3 Avx512Vnni, 4 Sse41 (skipped where the CPU lacks it).
BENCHMARK(BM_Pfollow_Kernel)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2, 3, 4}})
    ->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);
  for (int which = 0; which < 2; ++which) {
    const Case& c = case_of(which);
    OpenCvScratch s;
    const Sums ours = run_ours(c, 0);
    std::printf(
        "%s: count %lld sum_u %lld sum_v %lld (pfollow, both OpenCV forms and every kernel "
        "agree)\n",
        c.key.c_str(), static_cast<long long>(ours.count), static_cast<long long>(ours.sum_u),
        static_cast<long long>(ours.sum_v));
  }
  if (!real_frames().empty()) {
    std::printf(
        "real frames: %zu frames of %s (from frame %d, every 8th), 160 x 240 windows on "
        "the red jacket\n",
        real_frames().frames.size(), real_frames().path.c_str(), real_frames().indices.front());
    const auto reg = [](const char* name, void (*fn)(benchmark::State&)) {
      return benchmark::RegisterBenchmark(name, fn)->Unit(benchmark::kMicrosecond);
    };
    reg("BM_OpenCV_Lut", BM_OpenCV_Lut)->Arg(4);
    reg("BM_ReadPass", BM_ReadPass)->Arg(4);
    reg("BM_Pfollow_SegmentClut", BM_Pfollow_SegmentClut)->Arg(4);
    reg("BM_Pfollow_Kernel", BM_Pfollow_Kernel)->ArgsProduct({{4}, {0, 1, 2, 3, 4}});
  }
  return pfollow::bench::run(argc, argv);
}
