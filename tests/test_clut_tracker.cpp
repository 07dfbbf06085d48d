// Tests for pfollow/clut_tracker.hpp: the CLUT colour-blob segmenter and tracker of [P1] Sec.
// V.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pfollow/clut_tracker.hpp"
#include "pfollow/opencv/image_view.hpp"
#include "sim/synthetic_frames.hpp"
#include "support/alloc_counter.hpp"
#include "support/clut_kernel_paths.hpp"

using pfollow::Clut;
using pfollow::ClutConfigError;
using pfollow::ClutLearnConfig;
using pfollow::ClutLearnStatus;
using pfollow::ClutSegmentStatus;
using pfollow::ClutTrackStatus;
using pfollow::ImageView;
using pfollow::MutableImageView;
using pfollow::PixelFormat;
using pfollow::Rect;

namespace {

ImageView view_of(const cv::Mat& m, PixelFormat f) {
  const auto v = pfollow::opencv::to_view(m, f);
  REQUIRE(v.has_value());
  return *v;
}

MutableImageView mutable_view_of(cv::Mat& m) {
  const auto v = pfollow::opencv::to_mutable_view(m, PixelFormat::Gray8);
  REQUIRE(v.has_value());
  return *v;
}

// Reference r8 with the formula spelled out: nearest-even rounding of fl(fl(c / S) * 255).
int reference_chroma8(int c, int s) {
  const float q = static_cast<float>(c) / static_cast<float>(s);
  const float x = q * 255.0f;
  return static_cast<int>(std::nearbyint(x));
}

struct ReferenceSegmentation {
  Rect window;
  std::int64_t count = 0;
  std::int64_t sum_u = 0;
  std::int64_t sum_v = 0;
  std::int64_t sum_uu = 0;
  std::int64_t sum_vv = 0;
  cv::Mat mask;  // CV_8U, window size
};

// One 4096 x 4096 image holding every colour once: pixel k = v * 4096 + u has bytes (k >> 16,
// (k >> 8) & 255, k & 255).
cv::Mat all_colours_image() {
  cv::Mat all(4096, 4096, CV_8UC3);
  for (int v = 0; v < all.rows; ++v) {
    auto* p = all.ptr<cv::Vec3b>(v);
    for (int u = 0; u < all.cols; ++u) {
      const int k = v * 4096 + u;
      p[u] =
          cv::Vec3b(static_cast<std::uint8_t>(k >> 16), static_cast<std::uint8_t>((k >> 8) & 255),
                    static_cast<std::uint8_t>(k & 255));
    }
  }
  return all;
}

// Counts and first and second moments of a kernel's or segment_clut's result equal the reference's.
template <typename Sums, typename Ref>
void check_sums(const Sums& got, const Ref& ref) {
  CHECK(got.count == ref.count);
  CHECK(got.sum_u == ref.sum_u);
  CHECK(got.sum_v == ref.sum_v);
  CHECK(got.sum_uu == ref.sum_uu);
  CHECK(got.sum_vv == ref.sum_vv);
}

// Straightforward per-pixel reference of segment_clut (no shared code with the library).
ReferenceSegmentation reference_segment(const cv::Mat& img, PixelFormat f, const Rect& window,
                                        const Clut& clut) {
  ReferenceSegmentation out;
  const int x0 = std::max(window.x, 0);
  const int y0 = std::max(window.y, 0);
  const int x1 = std::min(window.x + window.width, img.cols);
  const int y1 = std::min(window.y + window.height, img.rows);
  if (window.width <= 0 || window.height <= 0 || x1 <= x0 || y1 <= y0) return out;
  out.window = Rect{x0, y0, x1 - x0, y1 - y0};
  out.mask = cv::Mat(y1 - y0, x1 - x0, CV_8U, cv::Scalar(0));
  for (int v = y0; v < y1; ++v) {
    for (int u = x0; u < x1; ++u) {
      const cv::Vec3b px = img.at<cv::Vec3b>(v, u);
      const int red = f == PixelFormat::Rgb8 ? px[0] : px[2];
      const int green = px[1];
      const int blue = f == PixelFormat::Rgb8 ? px[2] : px[0];
      const int s = red + green + blue;
      if (s == 0 || s < clut.min_intensity_sum) continue;
      const int r8 = reference_chroma8(red, s);
      const int g8 = reference_chroma8(green, s);
      if (clut.r[static_cast<std::size_t>(r8)] == 0 || clut.g[static_cast<std::size_t>(g8)] == 0)
        continue;
      ++out.count;
      out.sum_u += u;
      out.sum_v += v;
      out.sum_uu += static_cast<std::int64_t>(u) * u;
      out.sum_vv += static_cast<std::int64_t>(v) * v;
      out.mask.at<std::uint8_t>(v - y0, u - x0) = 255;
    }
  }
  return out;
}

// Bin index of an 8-bit value, spelled out.
int bin_of(int value, int bins) {
  return value * bins / 256;
}

// Number of maximal runs of non-zero entries in a table.
int runs(const std::array<std::uint8_t, 256>& t) {
  int n = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] != 0 && (i == 0 || t[i - 1] == 0)) ++n;
  return n;
}

// ---- synthetic scene for the tracker tests
// -------------------------------------------------------

constexpr int kSceneW = 320;
constexpr int kSceneH = 240;
const cv::Vec3b kShirt{190, 50, 40};  // RGB order

struct Frame {
  cv::Mat image;  // CV_8UC3, RGB order
  double true_u = std::numeric_limits<double>::quiet_NaN();
  double true_v = std::numeric_limits<double>::quiet_NaN();
  std::int64_t true_count = 0;                                     // visible shirt pixels
  double true_sigma_u = std::numeric_limits<double>::quiet_NaN();  // of the visible shirt pixels
  double true_sigma_v = std::numeric_limits<double>::quiet_NaN();
};

// Population standard deviations of the columns and rows of the non-zero pixels of a CV_8U mask
// whose pixel (0, 0) is image pixel (x0, y0): two passes in long double. NaN when there is none.
struct MaskSpread {
  std::int64_t count = 0;
  double sigma_u = std::numeric_limits<double>::quiet_NaN();
  double sigma_v = std::numeric_limits<double>::quiet_NaN();
};
MaskSpread brute_force_spread(const cv::Mat& mask, int x0, int y0) {
  MaskSpread out;
  long double su = 0;
  long double sv = 0;
  for (int j = 0; j < mask.rows; ++j)
    for (int i = 0; i < mask.cols; ++i)
      if (mask.at<std::uint8_t>(j, i) != 0) {
        ++out.count;
        su += x0 + i;
        sv += y0 + j;
      }
  if (out.count == 0) return out;
  const long double n = static_cast<long double>(out.count);
  const long double mu = su / n;
  const long double mv = sv / n;
  long double du = 0;
  long double dv = 0;
  for (int j = 0; j < mask.rows; ++j)
    for (int i = 0; i < mask.cols; ++i)
      if (mask.at<std::uint8_t>(j, i) != 0) {
        du += (x0 + i - mu) * (x0 + i - mu);
        dv += (y0 + j - mv) * (y0 + j - mv);
      }
  out.sigma_u = static_cast<double>(std::sqrt(du / n));
  out.sigma_v = static_cast<double>(std::sqrt(dv / n));
  return out;
}

class Scene {
 public:
  explicit Scene(std::uint32_t seed) : rng_(seed), background_(kSceneH, kSceneW, CV_8UC3) {
    // 8x8 blocks of colours whose chromaticity is far from the shirt's, with per-pixel noise.
    const cv::Vec3b palette[] = {{90, 90, 90},   {40, 60, 160},  {50, 140, 60}, {160, 160, 170},
                                 {120, 100, 80}, {70, 150, 150}, {200, 200, 90}};
    std::uniform_int_distribution<int> pick(0, 6);
    std::uniform_int_distribution<int> noise(-8, 8);
    for (int by = 0; by < kSceneH; by += 8) {
      for (int bx = 0; bx < kSceneW; bx += 8) {
        const cv::Vec3b c = palette[pick(rng_)];
        for (int v = by; v < std::min(by + 8, kSceneH); ++v)
          for (int u = bx; u < std::min(bx + 8, kSceneW); ++u)
            for (int k = 0; k < 3; ++k)
              background_.at<cv::Vec3b>(v, u)[k] =
                  cv::saturate_cast<std::uint8_t>(c[k] + noise(rng_));
      }
    }
  }

  // Background plus a filled ellipse (semi-axes ax, ay px, centre cx, cy px, sub-pixel) of the
  // noisy shirt colour; an optional grey occluder rectangle is drawn on top. The true centroid is
  // that of the visible shirt pixels of the rendered mask.
  Frame render(double cx, double cy, int ax, int ay, const cv::Rect& occluder = {}) {
    Frame f;
    f.image = background_.clone();
    cv::Mat mask(kSceneH, kSceneW, CV_8U, cv::Scalar(0));
    constexpr int kShift = 4;
    const cv::Point centre(static_cast<int>(std::lround(cx * 16)),
                           static_cast<int>(std::lround(cy * 16)));
    cv::ellipse(mask, centre, cv::Size(ax * 16, ay * 16), 0.0, 0.0, 360.0, cv::Scalar(255),
                cv::FILLED, cv::LINE_8, kShift);
    if (occluder.area() > 0) mask(occluder & cv::Rect(0, 0, kSceneW, kSceneH)).setTo(0);
    std::uniform_int_distribution<int> noise(-6, 6);
    double su = 0;
    double sv = 0;
    for (int v = 0; v < kSceneH; ++v) {
      for (int u = 0; u < kSceneW; ++u) {
        if (mask.at<std::uint8_t>(v, u) == 0) continue;
        cv::Vec3b& px = f.image.at<cv::Vec3b>(v, u);
        for (int k = 0; k < 3; ++k)
          px[k] = cv::saturate_cast<std::uint8_t>(kShirt[k] + noise(rng_));
        su += u;
        sv += v;
        ++f.true_count;
      }
    }
    if (occluder.area() > 0)
      cv::rectangle(f.image, occluder, cv::Scalar(128, 128, 128), cv::FILLED);
    if (f.true_count > 0) {
      f.true_u = su / static_cast<double>(f.true_count);
      f.true_v = sv / static_cast<double>(f.true_count);
      const MaskSpread spread = brute_force_spread(mask, 0, 0);
      f.true_sigma_u = spread.sigma_u;
      f.true_sigma_v = spread.sigma_v;
    }
    return f;
  }

 private:
  std::mt19937 rng_;
  cv::Mat background_;
};

// The paper's learning (ClutModel::Paper): the tests of the paper's table as printed.
const ClutLearnConfig kPaperLearn = [] {
  ClutLearnConfig c;
  c.model = pfollow::ClutModel::Paper;
  return c;
}();

constexpr int kAx = 22;                     // disc radius used by most tracker tests (px)
const Rect kLearnWindow{146, 106, 28, 28};  // inside the disc centred at (160, 120)

}  // namespace

// ---- chromaticity
// ---------------------------------------------------------------------------------

TEST_CASE(
    "chroma8 and segment_clut equal OpenCV's float pipeline A1 (split, convertTo 32F, divide, "
    "convertTo 8U x255, LUT, AND) for all 2^24 colours",
    "[clut]") {
  // One 4096 x 4096 image holding every colour once: pixel k has R = k >> 16, G = (k >> 8) & 255,
  // B = k & 255 (RGB order). OpenCV runs on 256-row strips to bound its temporaries. All 2^24
  // colours are checked in every build (about 3 s in Release, 4 s with ASan + UBSan).
  const cv::Mat all = all_colours_image();
  // A random CLUT for the whole-classifier comparison (A1: LUTs, AND, background test).
  const std::uint32_t seed = 987u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  Clut clut;
  cv::Mat lut_r(1, 256, CV_8U);
  cv::Mat lut_g(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) {
    clut.r[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(rng() % 2);
    clut.g[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(rng() % 3 != 0);
    lut_r.at<std::uint8_t>(i) = clut.r[static_cast<std::size_t>(i)] != 0 ? 255 : 0;
    lut_g.at<std::uint8_t>(i) = clut.g[static_cast<std::size_t>(i)] != 0 ? 255 : 0;
  }
  clut.min_intensity_sum = 30;
  std::int64_t checked = 0;
  std::int64_t mismatches = 0;
  std::int64_t mask_mismatches = 0;
  std::int64_t scalar_mismatches = 0;
  std::int64_t targets = 0;
  int first_bad = -1;
  constexpr int kStrip = 256;
  for (int s = 0; s < all.rows / kStrip; ++s) {
    const cv::Mat strip = all(cv::Rect(0, s * kStrip, all.cols, kStrip));
    std::vector<cv::Mat> ch;
    cv::split(strip, ch);
    cv::Mat rf, gf, bf, sum, rq, gq, r8, g8;
    ch[0].convertTo(rf, CV_32F);
    ch[1].convertTo(gf, CV_32F);
    ch[2].convertTo(bf, CV_32F);
    sum = rf + gf + bf;
    cv::divide(rf, sum, rq);
    cv::divide(gf, sum, gq);
    rq.convertTo(r8, CV_8U, 255.0);
    gq.convertTo(g8, CV_8U, 255.0);
    // Whole classifier: OpenCV A1 mask vs segment_clut's mask (blocked kernel) and the scalar
    // kernel.
    cv::Mat mr, mg, a1, fg;
    cv::LUT(r8, lut_r, mr);
    cv::LUT(g8, lut_g, mg);
    cv::bitwise_and(mr, mg, a1);
    cv::compare(sum, 30.0, fg, cv::CMP_GE);
    cv::bitwise_and(a1, fg, a1);
    cv::Mat ours(kStrip, strip.cols, CV_8U);
    const ImageView sv = view_of(strip, PixelFormat::Rgb8);
    const auto seg =
        pfollow::segment_clut(sv, Rect{0, 0, strip.cols, kStrip}, clut, mutable_view_of(ours));
    REQUIRE(seg.ok());
    mask_mismatches += cv::countNonZero(ours != a1);
    const cv::Moments mo = cv::moments(a1, true);
    targets += seg.pixel_count;
    CHECK(seg.pixel_count == static_cast<std::int64_t>(mo.m00));
    CHECK(seg.sum_u == static_cast<std::int64_t>(mo.m10));
    CHECK(seg.sum_v == static_cast<std::int64_t>(mo.m01));  // strip-local rows
    cv::Mat ours_scalar(kStrip, strip.cols, CV_8U);
    const auto sc = pfollow::detail::clut_scan_view<pfollow::detail::ClutKernel::Scalar>(
        sv, Rect{0, 0, strip.cols, kStrip}, clut.r.data(), clut.g.data(), clut.min_intensity_sum,
        ours_scalar.ptr<std::uint8_t>(0), static_cast<std::ptrdiff_t>(ours_scalar.step[0]));
    scalar_mismatches += cv::countNonZero(ours_scalar != a1);
    CHECK(sc.count == seg.pixel_count);
    for (int v = 0; v < kStrip; ++v) {
      const auto* px = strip.ptr<cv::Vec3b>(v);
      const auto* pr = r8.ptr<std::uint8_t>(v);
      const auto* pg = g8.ptr<std::uint8_t>(v);
      for (int u = 0; u < strip.cols; ++u) {
        const int red = px[u][0];
        const int green = px[u][1];
        const int total = red + green + px[u][2];
        const bool bad =
            pfollow::chroma8(red, total) != pr[u] || pfollow::chroma8(green, total) != pg[u];
        if (bad && first_bad < 0) first_bad = (s * kStrip + v) * 4096 + u;
        mismatches += bad ? 1 : 0;
        ++checked;
      }
    }
  }
  INFO("first mismatching colour index " << first_bad);
  CHECK(mismatches == 0);
  CHECK(mask_mismatches == 0);
  CHECK(scalar_mismatches == 0);
  CHECK(targets > std::int64_t{1} << 20);  // the CLUT selects a good share of colours
  CHECK(checked == std::int64_t{1} << 24);
}

TEST_CASE("chroma8: closed-form values", "[clut]") {
  CHECK(pfollow::chroma8(0, 0) == 0);  // black: cv::divide's x / 0 = 0
  CHECK(pfollow::chroma8(255, 255) == 255);
  CHECK(pfollow::chroma8(0, 765) == 0);
  CHECK(pfollow::chroma8(255, 765) == 85);   // grey: 255 / 3
  CHECK(pfollow::chroma8(1, 2) == 128);      // 127.5 rounds to even (128)
  CHECK(pfollow::chroma8(1, 6) == 42);       // 42.5 -> 42 (even)
  CHECK(pfollow::chroma8(100, 200) == 128);  // same ratio as 1 / 2
  CHECK(pfollow::chroma8(3, 6) == 128);
}

// ---- segmentation
// ---------------------------------------------------------------------------------

TEST_CASE("segment_clut equals a per-pixel reference on random images, windows, formats and ROIs",
          "[clut]") {
  const std::uint32_t seed = 20240611u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> small(0, 12);
  std::uniform_int_distribution<int> size(1, 41);
  std::uniform_int_distribution<int> pct(0, 99);
  int compared_pixels = 0;
  int clipped_windows = 0;
  for (int iter = 0; iter < 600; ++iter) {
    const PixelFormat f = (iter % 2 == 0) ? PixelFormat::Rgb8 : PixelFormat::Bgr8;
    const int w =
        (iter % 4 == 3) ? 60 + byte(rng) % 150 : size(rng);  // some span several 64-px blocks
    const int h = size(rng);
    // The view is a ROI inside a larger, randomly filled image: reads outside it would show.
    const int pad = 1 + small(rng);
    cv::Mat big(h + 2 * pad, w + 2 * pad + small(rng), CV_8UC3);
    for (int v = 0; v < big.rows; ++v)
      for (int u = 0; u < big.cols; ++u) {
        cv::Vec3b& px = big.at<cv::Vec3b>(v, u);
        const int kind = pct(rng);
        if (kind < 8) {
          px = cv::Vec3b(0, 0, 0);
        } else if (kind < 20) {  // dark pixels near the background threshold
          px = cv::Vec3b(static_cast<std::uint8_t>(small(rng)),
                         static_cast<std::uint8_t>(small(rng)),
                         static_cast<std::uint8_t>(small(rng)));
        } else {
          px = cv::Vec3b(static_cast<std::uint8_t>(byte(rng)), static_cast<std::uint8_t>(byte(rng)),
                         static_cast<std::uint8_t>(byte(rng)));
        }
      }
    const cv::Mat roi = big(cv::Rect(pad, pad, w, h));
    const ImageView view = view_of(roi, f);
    REQUIRE(view.stride == static_cast<std::ptrdiff_t>(big.step[0]));

    Clut clut;
    const int density = 30 + pct(rng) % 60;
    for (std::size_t i = 0; i < 256; ++i) {
      // Any non-zero entry selects (a few entries are 7, not 1).
      clut.r[i] = static_cast<std::uint8_t>(pct(rng) < density ? (pct(rng) < 10 ? 7 : 1) : 0);
      clut.g[i] = static_cast<std::uint8_t>(pct(rng) < density ? 1 : 0);
    }
    clut.min_intensity_sum = (iter % 5 == 0) ? 0 : small(rng) * 3;

    Rect window;
    switch (iter % 6) {
      case 0:
        window = Rect{0, 0, w, h};
        break;  // whole image
      case 1:
        window = Rect{byte(rng) % w, byte(rng) % h, 1, 1};
        break;  // one pixel
      case 2:
        window = Rect{-small(rng), -small(rng), w + small(rng) + 1, h + small(rng) + 1};
        break;
      default:
        window = Rect{byte(rng) % (w + 10) - 5, byte(rng) % (h + 10) - 5, 1 + byte(rng) % (w + 4),
                      1 + byte(rng) % (h + 4)};
    }
    const ReferenceSegmentation ref = reference_segment(roi, f, window, clut);
    INFO("iter " << iter << " image " << w << "x" << h << " window " << window.x << "," << window.y
                 << " " << window.width << "x" << window.height);
    if (ref.window.empty()) {
      CHECK(pfollow::segment_clut(view, window, clut).status == ClutSegmentStatus::EmptyWindow);
      continue;
    }
    if (ref.window != window) ++clipped_windows;
    // With a mask that is itself a ROI (stride > width), pre-filled with a sentinel.
    cv::Mat mask_big(ref.window.height + 2, ref.window.width + 3, CV_8U, cv::Scalar(77));
    cv::Mat mask = mask_big(cv::Rect(1, 1, ref.window.width, ref.window.height));
    const auto seg = pfollow::segment_clut(view, window, clut, mutable_view_of(mask));
    REQUIRE(seg.ok());
    CHECK(seg.window == ref.window);
    CHECK(seg.pixel_count == ref.count);
    CHECK(seg.sum_u == ref.sum_u);
    CHECK(seg.sum_v == ref.sum_v);
    CHECK(seg.sum_uu == ref.sum_uu);
    CHECK(seg.sum_vv == ref.sum_vv);
    CHECK(cv::countNonZero(mask != ref.mask) == 0);
    CHECK(cv::countNonZero(mask_big != 77) <=
          ref.window.area());  // nothing written outside the mask
    const auto no_mask = pfollow::segment_clut(view, window, clut);
    CHECK(no_mask.pixel_count == ref.count);
    CHECK(no_mask.sum_u == ref.sum_u);
    CHECK(no_mask.sum_v == ref.sum_v);
    CHECK(no_mask.sum_uu == ref.sum_uu);
    CHECK(no_mask.sum_vv == ref.sum_vv);
    CHECK(seg.moments == pfollow::ClutMoments::Spread);
    // Centroid: the same count, coordinate sums and mask, no sums of squares, no spread.
    cv::Mat mask_c(ref.window.height, ref.window.width, CV_8U, cv::Scalar(77));
    for (const auto& cen :
         {pfollow::segment_clut(view, window, clut, mutable_view_of(mask_c),
                                pfollow::ClutMoments::Centroid),
          pfollow::segment_clut(view, window, clut, {}, pfollow::ClutMoments::Centroid)}) {
      REQUIRE(cen.ok());
      CHECK(cen.moments == pfollow::ClutMoments::Centroid);
      CHECK(cen.window == ref.window);
      CHECK(cen.pixel_count == ref.count);
      CHECK(cen.sum_u == ref.sum_u);
      CHECK(cen.sum_v == ref.sum_v);
      CHECK(cen.sum_uu == 0);
      CHECK(cen.sum_vv == 0);
      CHECK(std::isnan(cen.sigma_u()));
      CHECK(std::isnan(cen.sigma_v<float>()));
    }
    CHECK(cv::countNonZero(mask_c != ref.mask) == 0);
    // The one-pixel-at-a-time kernel gives the same.
    cv::Mat mask_scalar(ref.window.height, ref.window.width, CV_8U, cv::Scalar(77));
    const auto sc = pfollow::detail::clut_scan_view<pfollow::detail::ClutKernel::Scalar>(
        view, ref.window, clut.r.data(), clut.g.data(), std::max(1, clut.min_intensity_sum),
        mask_scalar.ptr<std::uint8_t>(0), static_cast<std::ptrdiff_t>(mask_scalar.step[0]));
    check_sums(sc, ref);
    CHECK(cv::countNonZero(mask_scalar != ref.mask) == 0);
    if (ref.count > 0) {
      CHECK(seg.centroid_u() ==
            Approx(static_cast<double>(ref.sum_u) / static_cast<double>(ref.count)));
      CHECK(seg.centroid_v<float>() ==
            Approx(static_cast<double>(ref.sum_v) / static_cast<double>(ref.count)));
    } else {
      CHECK(std::isnan(seg.centroid_u()));
      CHECK(std::isnan(seg.centroid_v<float>()));
      CHECK(std::isnan(seg.sigma_u()));
      CHECK(std::isnan(seg.sigma_v<float>()));
    }
    compared_pixels += static_cast<int>(ref.window.area());
  }
  CHECK(compared_pixels > 100000);
  CHECK(clipped_windows > 100);
}

TEST_CASE("segment_clut: a single target pixel's centroid is its integer centre; Rgb8 vs Bgr8",
          "[clut]") {
  cv::Mat img(7, 9, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(5, 3) = cv::Vec3b(200, 30, 20);  // red in RGB order, blue when read as BGR
  Clut clut;
  const int s = 250;
  clut.r[pfollow::chroma8(200, s)] = 1;
  clut.g[pfollow::chroma8(30, s)] = 1;
  const auto rgb = pfollow::segment_clut(view_of(img, PixelFormat::Rgb8), Rect{0, 0, 9, 7}, clut);
  REQUIRE(rgb.ok());
  CHECK(rgb.pixel_count == 1);
  CHECK(rgb.centroid_u() == 3.0);
  CHECK(rgb.centroid_v() == 5.0);
  const auto bgr = pfollow::segment_clut(view_of(img, PixelFormat::Bgr8), Rect{0, 0, 9, 7}, clut);
  REQUIRE(bgr.ok());
  CHECK(bgr.pixel_count == 0);  // read as BGR the pixel has R = 20: not the learned colour
  // The same colour stored in BGR order is found through a Bgr8 view.
  img.at<cv::Vec3b>(5, 3) = cv::Vec3b(20, 30, 200);
  CHECK(
      pfollow::segment_clut(view_of(img, PixelFormat::Bgr8), Rect{0, 0, 9, 7}, clut).pixel_count ==
      1);
  // Background threshold: a dim pixel (S = 25) is a target only when S >= min_intensity_sum.
  clut.r[pfollow::chroma8(20, 25)] = 1;
  clut.g[pfollow::chroma8(3, 25)] = 1;
  img.at<cv::Vec3b>(5, 3) = cv::Vec3b(2, 3, 20);  // BGR order: R = 20, G = 3, B = 2
  clut.min_intensity_sum = 26;
  CHECK_FALSE(clut.is_target(20, 3, 2));
  CHECK(
      pfollow::segment_clut(view_of(img, PixelFormat::Bgr8), Rect{0, 0, 9, 7}, clut).pixel_count ==
      0);
  clut.min_intensity_sum = 25;
  CHECK(clut.is_target(20, 3, 2));
  CHECK(
      pfollow::segment_clut(view_of(img, PixelFormat::Bgr8), Rect{0, 0, 9, 7}, clut).pixel_count ==
      1);
  // Black is background even with min_intensity_sum = 0 and r[0] = g[0] = 1.
  clut.r[0] = 1;
  clut.g[0] = 1;
  clut.min_intensity_sum = 0;
  CHECK_FALSE(clut.is_target(0, 0, 0));
  CHECK(
      pfollow::segment_clut(view_of(img, PixelFormat::Bgr8), Rect{0, 0, 9, 7}, clut).pixel_count ==
      1);
}

TEST_CASE("segment_clut: bad inputs give documented statuses", "[clut]") {
  cv::Mat img(10, 12, CV_8UC3, cv::Scalar(200, 30, 20));
  cv::Mat gray(10, 12, CV_8U, cv::Scalar(100));
  Clut clut;
  clut.r.fill(1);
  clut.g.fill(1);
  const ImageView view = view_of(img, PixelFormat::Rgb8);
  CHECK(pfollow::segment_clut(ImageView{}, Rect{0, 0, 5, 5}, clut).status ==
        ClutSegmentStatus::InvalidImage);
  ImageView bad_stride = view;
  bad_stride.stride = 3 * 12 - 1;
  CHECK(pfollow::segment_clut(bad_stride, Rect{0, 0, 5, 5}, clut).status ==
        ClutSegmentStatus::InvalidImage);
  CHECK(pfollow::segment_clut(view_of(gray, PixelFormat::Gray8), Rect{0, 0, 5, 5}, clut).status ==
        ClutSegmentStatus::UnsupportedFormat);
  CHECK(pfollow::segment_clut(view, Rect{0, 0, 0, 5}, clut).status ==
        ClutSegmentStatus::EmptyWindow);
  CHECK(pfollow::segment_clut(view, Rect{12, 0, 3, 3}, clut).status ==
        ClutSegmentStatus::EmptyWindow);
  CHECK(pfollow::segment_clut(view, Rect{-3, -3, 3, 3}, clut).status ==
        ClutSegmentStatus::EmptyWindow);
  const auto empty = pfollow::segment_clut(view, Rect{-3, -3, 3, 3}, clut);
  CHECK(empty.pixel_count == 0);
  CHECK(empty.window.empty());
  cv::Mat wrong_size(4, 5, CV_8U);
  CHECK(pfollow::segment_clut(view, Rect{-1, 0, 5, 4}, clut, mutable_view_of(wrong_size)).status ==
        ClutSegmentStatus::InvalidMask);  // clipped window is 4 x 4
  cv::Mat right_size(4, 4, CV_8U);
  CHECK(pfollow::segment_clut(view, Rect{-1, 0, 5, 4}, clut, mutable_view_of(right_size))
            .pixel_count == 16);
  cv::Mat colour_mask(4, 4, CV_8UC3);
  MutableImageView cm = *pfollow::opencv::to_mutable_view(colour_mask, PixelFormat::Rgb8);
  CHECK(pfollow::segment_clut(view, Rect{0, 0, 4, 4}, clut, cm).status ==
        ClutSegmentStatus::InvalidMask);
  MutableImageView bad_mask = mutable_view_of(right_size);
  bad_mask.stride = 2;
  CHECK(pfollow::segment_clut(view, Rect{0, 0, 4, 4}, clut, bad_mask).status ==
        ClutSegmentStatus::InvalidMask);
  CHECK(std::string(pfollow::to_string(ClutSegmentStatus::InvalidMask)) == "InvalidMask");
}

TEST_CASE("segment_clut and learn_clut: windows at the int range's ends clip without overflow",
          "[clut]") {
  constexpr int kMax = std::numeric_limits<int>::max();
  constexpr int kMin = std::numeric_limits<int>::min();
  cv::Mat img(10, 12, CV_8UC3, cv::Scalar(200, 30, 20));
  const ImageView view = view_of(img, PixelFormat::Rgb8);
  Clut clut;
  clut.r.fill(1);
  clut.g.fill(1);
  // x + width = 2147483700 overflowed int.
  CHECK(pfollow::segment_clut(view, Rect{2147483600, 0, 100, 4}, clut).status ==
        ClutSegmentStatus::EmptyWindow);
  CHECK(pfollow::learn_clut(view, Rect{2147483600, 0, 100, 4}).status ==
        ClutLearnStatus::WindowOutsideImage);
  CHECK(pfollow::segment_clut(view, Rect{kMin, kMin, kMax, kMax}, clut).status ==
        ClutSegmentStatus::EmptyWindow);
  const auto all = pfollow::segment_clut(view, Rect{-100, -100, kMax, kMax}, clut);
  REQUIRE(all.ok());
  CHECK(all.window == Rect{0, 0, 12, 10});
  CHECK(all.pixel_count == 120);
  const auto edge = pfollow::segment_clut(view, Rect{-2147483600, 0, kMax, 4}, clut);
  REQUIRE(edge.ok());
  CHECK(edge.window == Rect{0, 0, 12, 4});
  const auto learned = pfollow::learn_clut(view, Rect{-100, kMin + 5, kMax, kMax});
  CHECK(learned.window == Rect{0, 0, 12, 4});  // bottom = INT_MIN + 5 + INT_MAX = 4
  CHECK(learned.ok());
  // An inner box at the int range's end: its ring was grown with an int x + width.
  const auto ring = pfollow::learn_clut(view, Rect{0, 0, 12, 10}, Rect{kMax - 19, 0, 19, 4});
  CHECK(ring.ring_outer.empty());  // the ring lies outside the image
}

// ---- learning
// ---------------------------------------------------------------------------------------

TEST_CASE("learn_clut: a bin needs MORE than 1 % of the learning window's pixels", "[clut]") {
  // A 100 x 100 window (10000 px, threshold 100): colour B has exactly 100 px, colour C 101 px.
  const cv::Vec3b a{200, 30, 30};
  const cv::Vec3b b{30, 200, 30};
  const cv::Vec3b c{100, 100, 60};
  const int bins = 32;
  auto bin_r = [&](const cv::Vec3b& x) {
    return bin_of(reference_chroma8(x[0], x[0] + x[1] + x[2]), bins);
  };
  auto bin_g = [&](const cv::Vec3b& x) {
    return bin_of(reference_chroma8(x[1], x[0] + x[1] + x[2]), bins);
  };
  // Premise: the three colours fall in different bins of each histogram.
  REQUIRE(bin_r(a) != bin_r(b));
  REQUIRE(bin_r(a) != bin_r(c));
  REQUIRE(bin_r(b) != bin_r(c));
  REQUIRE(bin_g(a) != bin_g(b));
  REQUIRE(bin_g(a) != bin_g(c));
  REQUIRE(bin_g(b) != bin_g(c));

  const int n_black =
      GENERATE(0, 4900);  // background pixels count in the window size, not the histogram
  cv::Mat img(120, 130, CV_8UC3, cv::Scalar(0, 0, 255));
  const Rect win{10, 12, 100, 100};
  std::vector<cv::Vec3b> pixels(10000, a);
  std::fill(pixels.begin(), pixels.begin() + 100, b);
  std::fill(pixels.begin() + 100, pixels.begin() + 201, c);
  std::fill(pixels.begin() + 201, pixels.begin() + 201 + n_black, cv::Vec3b(0, 0, 0));
  std::shuffle(pixels.begin(), pixels.end(), std::mt19937(7u));
  for (int k = 0; k < 10000; ++k)
    img.at<cv::Vec3b>(win.y + k / 100, win.x + k % 100) = pixels[static_cast<std::size_t>(k)];

  INFO("black pixels " << n_black);
  const auto r = pfollow::learn_clut(view_of(img, PixelFormat::Rgb8), win);
  REQUIRE(r.ok());
  CHECK(r.bins == bins);
  CHECK(r.window == win);
  CHECK(r.threshold_count == Approx(100.0));
  CHECK(r.foreground_pixels == 10000 - n_black);
  CHECK(r.hist_r[static_cast<std::size_t>(bin_r(a))] == 10000 - 201 - n_black);
  CHECK(r.hist_r[static_cast<std::size_t>(bin_r(b))] == 100);
  CHECK(r.hist_r[static_cast<std::size_t>(bin_r(c))] == 101);
  CHECK(r.hist_g[static_cast<std::size_t>(bin_g(b))] == 100);
  for (int x = 0; x < 256; ++x) {
    const int br = bin_of(x, bins);
    INFO("value " << x);
    CHECK(r.clut.r[static_cast<std::size_t>(x)] == ((br == bin_r(a) || br == bin_r(c)) ? 1 : 0));
    CHECK(r.clut.g[static_cast<std::size_t>(x)] == ((br == bin_g(a) || br == bin_g(c)) ? 1 : 0));
  }
  CHECK(r.target.pixel_count == 10000 - 100 - n_black);  // A and C pixels
  CHECK(r.clut.min_intensity_sum == 30);
}

TEST_CASE("learn_clut: a multi-coloured shirt gives several intervals", "[clut]") {
  // Red and blue stripes: r has two separate intervals, g one. Green is rejected.
  cv::Mat img(60, 60, CV_8UC3, cv::Scalar(128, 128, 128));
  const Rect win{10, 10, 40, 40};
  for (int v = win.y; v < win.bottom(); ++v)
    for (int u = win.x; u < win.right(); ++u)
      img.at<cv::Vec3b>(v, u) =
          ((v / 4) % 2 == 0) ? cv::Vec3b(200, 30, 30) : cv::Vec3b(30, 30, 200);
  const auto r = pfollow::learn_clut(view_of(img, PixelFormat::Rgb8), win);
  REQUIRE(r.ok());
  CHECK(runs(r.clut.r) == 2);
  CHECK(runs(r.clut.g) == 1);
  CHECK(r.clut.is_target(200, 30, 30));
  CHECK(r.clut.is_target(30, 30, 200));
  CHECK_FALSE(r.clut.is_target(30, 200, 30));
  CHECK_FALSE(r.clut.is_target(128, 128, 128));
  CHECK(r.target.pixel_count == win.area());
  CHECK(r.target.centroid_u() == Approx(29.5));
  CHECK(r.target.centroid_v() == Approx(29.5));
  // With 256 bins each colour's interval is a single value.
  ClutLearnConfig fine = kPaperLearn;
  fine.bins = 256;
  const auto r256 = pfollow::learn_clut(view_of(img, PixelFormat::Rgb8), win, fine);
  REQUIRE(r256.ok());
  CHECK(std::count(r256.clut.r.begin(), r256.clut.r.end(), 1) == 2);
  CHECK(std::count(r256.clut.g.begin(), r256.clut.g.end(), 1) == 1);
}

TEST_CASE("learn_clut: bad inputs and degenerate windows give documented statuses", "[clut]") {
  cv::Mat img(50, 60, CV_8UC3, cv::Scalar(200, 30, 30));
  const ImageView view = view_of(img, PixelFormat::Rgb8);
  cv::Mat gray(50, 60, CV_8U, cv::Scalar(100));
  const Rect win{5, 5, 20, 20};
  CHECK(pfollow::learn_clut(view, win, kPaperLearn).ok());
  // The default model on a uniform image: the window's colour is the ring's.
  const auto uniform = pfollow::learn_clut(view, win);
  CHECK(uniform.status == ClutLearnStatus::NotDiscriminative);
  CHECK(uniform.window_target_share == 0.0);  // no colour pays: the best table is empty
  CHECK(pfollow::learn_clut(ImageView{}, win).status == ClutLearnStatus::InvalidImage);
  CHECK(pfollow::learn_clut(view_of(gray, PixelFormat::Gray8), win).status ==
        ClutLearnStatus::UnsupportedFormat);
  CHECK(pfollow::learn_clut(view, Rect{5, 5, 0, 20}).status == ClutLearnStatus::EmptyWindow);
  CHECK(pfollow::learn_clut(view, Rect{5, 5, 20, -1}).status == ClutLearnStatus::EmptyWindow);
  CHECK(pfollow::learn_clut(view, Rect{60, 5, 20, 20}).status ==
        ClutLearnStatus::WindowOutsideImage);
  CHECK(pfollow::learn_clut(view, Rect{-20, -20, 20, 20}).status ==
        ClutLearnStatus::WindowOutsideImage);
  // Partly outside: clipped, and the threshold uses the clipped size.
  const auto part = pfollow::learn_clut(view, Rect{-10, -10, 20, 20}, kPaperLearn);
  REQUIRE(part.ok());
  CHECK(part.window == (Rect{0, 0, 10, 10}));
  CHECK(part.threshold_count == Approx(1.0));
  CHECK(part.target.pixel_count == 100);
  // All background (black, or darker than min_intensity_sum): no bin.
  img(cv::Rect(30, 30, 10, 10)).setTo(cv::Scalar(0, 0, 0));
  img(cv::Rect(40, 30, 10, 10)).setTo(cv::Scalar(9, 10, 10));  // S = 29 < 30
  CHECK(pfollow::learn_clut(view, Rect{30, 30, 10, 10}).status == ClutLearnStatus::NoBinSelected);
  const auto dark = pfollow::learn_clut(view, Rect{40, 30, 10, 10});
  CHECK(dark.status == ClutLearnStatus::NoBinSelected);
  CHECK(dark.foreground_pixels == 0);
  ClutLearnConfig no_bg = kPaperLearn;
  no_bg.min_intensity_sum = 29;  // S = 29 is no longer background
  CHECK(pfollow::learn_clut(view, Rect{40, 30, 10, 10}, no_bg).ok());
  // Invalid configs.
  for (const auto& [cfg, err] : std::vector<std::pair<ClutLearnConfig, ClutConfigError>>{
           {ClutLearnConfig{1, 0.01, 30}, ClutConfigError::InvalidBins},
           {ClutLearnConfig{257, 0.01, 30}, ClutConfigError::InvalidBins},
           {ClutLearnConfig{32, -0.01, 30}, ClutConfigError::InvalidThresholdFraction},
           {ClutLearnConfig{32, 1.0, 30}, ClutConfigError::InvalidThresholdFraction},
           {ClutLearnConfig{32, std::numeric_limits<double>::quiet_NaN(), 30},
            ClutConfigError::InvalidThresholdFraction},
           {ClutLearnConfig{32, 0.01, -1}, ClutConfigError::InvalidMinIntensitySum},
           {ClutLearnConfig{32, 0.01, 766}, ClutConfigError::InvalidMinIntensitySum}}) {
    INFO(pfollow::to_string(err));
    CHECK(cfg.validate() == err);
    CHECK(pfollow::learn_clut(view, win, cfg).status == ClutLearnStatus::InvalidConfig);
  }
  CHECK((ClutLearnConfig{2, 0.0, 0}).validate() == ClutConfigError::Ok);
  CHECK((ClutLearnConfig{256, 0.999, 765, pfollow::ClutModel::Paper}).validate() ==
        ClutConfigError::Ok);
}

TEST_CASE("learn_clut: selected r and g bins with no pixel in both -> NoTargetPixels", "[clut]") {
  // 2 x 2 window, threshold 0.3 * 4 = 1.2: r bin of P1/P2 and g bin of P3/P4 are selected, but no
  // pixel has both (the CLUTs are separable in r and g).
  cv::Mat img(2, 2, CV_8UC3);
  img.at<cv::Vec3b>(0, 0) = cv::Vec3b(200, 10, 50);
  img.at<cv::Vec3b>(0, 1) = cv::Vec3b(200, 50, 10);
  img.at<cv::Vec3b>(1, 0) = cv::Vec3b(10, 200, 50);
  img.at<cv::Vec3b>(1, 1) = cv::Vec3b(50, 200, 10);
  ClutLearnConfig cfg = kPaperLearn;
  cfg.threshold_fraction = 0.3;
  const auto r = pfollow::learn_clut(view_of(img, PixelFormat::Rgb8), Rect{0, 0, 2, 2}, cfg);
  CHECK(r.status == ClutLearnStatus::NoTargetPixels);
  CHECK(std::count(r.hist_r.begin(), r.hist_r.end(), 2) == 1);
  CHECK(std::count(r.hist_g.begin(), r.hist_g.end(), 2) == 1);
  CHECK(r.target.pixel_count == 0);
}

// ---- tracker
// ----------------------------------------------------------------------------------------

TEMPLATE_TEST_CASE("ClutTracker: config validation and create()", "[clut]", float, double) {
  using Tracker = pfollow::ClutTracker<TestType>;
  typename Tracker::Config cfg;
  CHECK(cfg.validate() == ClutConfigError::Ok);
  CHECK(Tracker::create(cfg).has_value());
  const TestType nan = std::numeric_limits<TestType>::quiet_NaN();
  const TestType inf = std::numeric_limits<TestType>::infinity();
  auto expect = [&](typename Tracker::Config c, ClutConfigError e) {
    INFO(pfollow::to_string(e));
    CHECK(c.validate() == e);
    CHECK_FALSE(Tracker::create(c).has_value());
    CHECK(Tracker::create(c).error() == e);
  };
  auto c = cfg;
  c.learning.bins = 300;
  expect(c, ClutConfigError::InvalidBins);
  c = cfg;
  c.search_scale = TestType(0.99);
  expect(c, ClutConfigError::InvalidSearchScale);
  c.search_scale = nan;
  expect(c, ClutConfigError::InvalidSearchScale);
  c.search_scale = inf;
  expect(c, ClutConfigError::InvalidSearchScale);
  c = cfg;
  c.min_pixels_fraction = TestType(1.01);
  expect(c, ClutConfigError::InvalidMinPixelsFraction);
  c.min_pixels_fraction = nan;
  expect(c, ClutConfigError::InvalidMinPixelsFraction);
  c = cfg;
  c.min_pixels_floor = 0;
  expect(c, ClutConfigError::InvalidMinPixelsFloor);
  c = cfg;
  c.lost_growth = TestType(0.9);
  expect(c, ClutConfigError::InvalidLostGrowth);
  c.lost_growth = inf;
  expect(c, ClutConfigError::InvalidLostGrowth);
  c.lost_growth = 1;  // no growth is allowed
  CHECK(c.validate() == ClutConfigError::Ok);
  CHECK(std::string(pfollow::to_string(ClutConfigError::InvalidLostGrowth)) == "InvalidLostGrowth");
}

TEMPLATE_TEST_CASE(
    "ClutTracker follows a moving blob within 1 px, loses it when it leaves or is occluded, "
    "and finds it again elsewhere",
    "[clut]", float, double) {
  const std::uint32_t seed = 1234u;
  INFO("seed " << seed);
  Scene scene(seed);
  auto tracker =
      pfollow::ClutTracker<TestType>::create(pfollow::ClutTracker<TestType>::Config::paper());
  REQUIRE(tracker.has_value());

  // Premise: the background alone has no target pixel; the learned model is the shirt's.
  Frame f0 = scene.render(160.0, 120.0, kAx, kAx);
  const auto learned = tracker->learn(view_of(f0.image, PixelFormat::Rgb8), kLearnWindow);
  REQUIRE(learned.ok());
  CHECK(learned.target.pixel_count > 700);  // 784 px window, a few noisy pixels fall in rare bins
  // min_pixels = max(floor 10, ceil(fraction * learned)), computed in double.
  CHECK(tracker->min_pixels() ==
        static_cast<std::int64_t>(std::ceil(static_cast<double>(TestType(0.1)) *
                                            static_cast<double>(learned.target.pixel_count))));
  const Frame empty = scene.render(-1000.0, -1000.0, kAx, kAx);
  REQUIRE(empty.true_count == 0);
  CHECK(pfollow::segment_clut(view_of(empty.image, PixelFormat::Rgb8), Rect{0, 0, kSceneW, kSceneH},
                              tracker->clut())
            .pixel_count == 0);

  double max_err = 0;
  auto expect_tracking = [&](const Frame& f, const char* what) {
    const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
    INFO(what << " true (" << f.true_u << ", " << f.true_v << ") got (" << r.u << ", " << r.v
              << ") status " << pfollow::to_string(r.status));
    REQUIRE(r.status == ClutTrackStatus::Tracking);
    CHECK(r.ok());
    CHECK(std::abs(static_cast<double>(r.u) - f.true_u) <= 1.0);
    CHECK(std::abs(static_cast<double>(r.v) - f.true_v) <= 1.0);
    // confidence = found / learned pixels: close to the visible share of the blob, at most 1.
    const double visible =
        static_cast<double>(f.true_count) / static_cast<double>(learned.target.pixel_count);
    CHECK(static_cast<double>(r.confidence) >= std::min(1.0, 0.9 * visible));
    CHECK(r.confidence <= TestType(1));
    CHECK(r.lost_frames == 0);
    CHECK(std::abs(static_cast<double>(tracker->centre_u()) - static_cast<double>(r.u)) == 0.0);
    // The spread is segment_clut's on the scanned window, and close to the rendered blob's.
    const auto seg = pfollow::segment_clut(view_of(f.image, PixelFormat::Rgb8), r.search_window,
                                           tracker->clut());
    CHECK(r.sigma_u == seg.template sigma_u<TestType>());
    CHECK(r.sigma_v == seg.template sigma_v<TestType>());
    CHECK(std::abs(static_cast<double>(r.sigma_u) - f.true_sigma_u) <= 0.5);
    CHECK(std::abs(static_cast<double>(r.sigma_v) - f.true_sigma_v) <= 0.5);
    max_err = std::max({max_err, std::abs(static_cast<double>(r.u) - f.true_u),
                        std::abs(static_cast<double>(r.v) - f.true_v)});
    return r;
  };

  // 1) Moving right and down along a curve (<= 4.1 px per frame), then an ellipse moving left.
  double cx = 160.0;
  double cy = 120.0;
  for (int k = 0; k < 30; ++k) {
    cx += 3.7;
    cy = 120.0 + 25.0 * std::sin(0.15 * k);
    const auto r = expect_tracking(scene.render(cx, cy, kAx, kAx), "moving disc");
    CHECK(r.search_window.width <= 56);
    CHECK(r.search_window.height <= 56);
  }
  for (int k = 0; k < 15; ++k) {
    cx -= 3.3;
    (void)expect_tracking(scene.render(cx, cy, kAx - 4, kAx), "moving ellipse");
  }
  CHECK(max_err < 1.0);
  UNSCOPED_INFO("max centroid error while tracking " << max_err << " px");

  // 2) Occluded by a grey board: Lost, the window grows; removed: found again.
  const cv::Rect board(static_cast<int>(cx) - 40, static_cast<int>(cy) - 40, 80, 80);
  int previous_width = 0;
  for (int k = 0; k < 3; ++k) {
    const auto r = tracker->update(
        view_of(scene.render(cx, cy, kAx - 4, kAx, board).image, PixelFormat::Rgb8));
    CHECK(r.status == ClutTrackStatus::Lost);
    CHECK_FALSE(r.ok());
    CHECK(std::isnan(r.u));
    CHECK(std::isnan(r.v));
    CHECK(std::isnan(r.sigma_u));
    CHECK(std::isnan(r.sigma_v));
    CHECK(r.lost_frames == k + 1);
    CHECK(r.search_window.width > previous_width);  // grows each lost frame
    previous_width = r.search_window.width;
  }
  (void)expect_tracking(scene.render(cx, cy, kAx - 4, kAx), "after occlusion");

  // 3) Leaves the image on the right: tracked while enough of it is visible, then Lost.
  bool lost = false;
  for (int k = 0; k < 40 && !lost; ++k) {
    cx += 4.0;
    const Frame f = scene.render(cx, cy, kAx, kAx);
    if (f.true_count >= 300) {
      (void)expect_tracking(f, "leaving");
    } else {
      const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
      if (f.true_count == 0) {
        CHECK(r.status == ClutTrackStatus::Lost);
        lost = r.status == ClutTrackStatus::Lost;
      }
    }
  }
  REQUIRE(lost);
  // Absent for a while: the window grows to the whole image and stays there.
  Rect last;
  for (int k = 0; k < 10; ++k) {
    const auto r = tracker->update(view_of(empty.image, PixelFormat::Rgb8));
    CHECK(r.status == ClutTrackStatus::Lost);
    CHECK(r.pixel_count == 0);
    CHECK(r.confidence == TestType(0));
    CHECK(std::isnan(r.sigma_u));
    CHECK(std::isnan(r.sigma_v));
    last = r.search_window;
  }
  CHECK(last == (Rect{0, 0, kSceneW, kSceneH}));
  CHECK(tracker->search_window() == (Rect{0, 0, kSceneW, kSceneH}));

  // 4) Reappears at the far side of the image: found at once, then tracked.
  cx = 50.0;
  cy = 190.0;
  (void)expect_tracking(scene.render(cx, cy, kAx, kAx), "reappeared far away");
  for (int k = 0; k < 5; ++k) {
    cx += 3.0;
    const auto r = expect_tracking(scene.render(cx, cy, kAx, kAx), "after reappearance");
    CHECK(r.search_window.width <= 56);  // back to the tracking window
  }

  // 5) Jumps far away while the window is small: Lost for a few frames until the growing window
  //    reaches it (56 * 1.5^k covers 320 x 240 after 5 lost frames).
  cx = 270.0;
  cy = 50.0;
  int frames_lost = 0;
  for (;;) {
    const Frame f = scene.render(cx, cy, kAx, kAx);
    const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
    if (r.status == ClutTrackStatus::Tracking) {
      CHECK(std::abs(static_cast<double>(r.u) - f.true_u) <= 1.0);
      CHECK(std::abs(static_cast<double>(r.v) - f.true_v) <= 1.0);
      break;
    }
    REQUIRE(r.status == ClutTrackStatus::Lost);
    ++frames_lost;
    REQUIRE(frames_lost <= 6);
  }
  CHECK(frames_lost >= 1);
}

TEMPLATE_TEST_CASE(
    "ClutTracker: search window is search_scale x the learning window, centred on the "
    "centre of mass and clipped at the borders",
    "[clut]", float, double) {
  Scene scene(99u);
  auto tracker =
      pfollow::ClutTracker<TestType>::create(pfollow::ClutTracker<TestType>::Config::paper());
  REQUIRE(tracker.has_value());
  REQUIRE(tracker
              ->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                      kLearnWindow)
              .ok());
  const Rect expected_first = Rect::centered(tracker->centre_u(), tracker->centre_v(), 56, 56);
  CHECK(tracker->search_window() == expected_first);
  // A blob near the top-left corner: the window is clipped.
  REQUIRE(tracker->set_search_centre(TestType(20), TestType(15)));
  const Frame f = scene.render(20.0, 15.0, kAx, kAx);
  const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
  REQUIRE(r.ok());
  CHECK(r.search_window ==
        pfollow::clip(Rect::centered(TestType(20), TestType(15), 56, 56), kSceneW, kSceneH));
  CHECK(r.search_window.x == 0);
  CHECK(r.search_window.y == 0);
  CHECK(std::abs(static_cast<double>(r.u) - f.true_u) <= 1.0);
  CHECK(std::abs(static_cast<double>(r.v) - f.true_v) <= 1.0);
  CHECK(tracker->search_window() ==
        pfollow::clip(Rect::centered(r.u, r.v, 56, 56), kSceneW, kSceneH));

  // search_scale 3 -> 84 x 84 window.
  auto cfg = pfollow::ClutTracker<TestType>::Config::paper();
  cfg.search_scale = 3;
  auto t3 = pfollow::ClutTracker<TestType>::create(cfg);
  REQUIRE(t3.has_value());
  REQUIRE(t3->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                    kLearnWindow)
              .ok());
  CHECK(t3->search_window().width == 84);
  CHECK(t3->search_window().height == 84);
  // min_pixels: the floor applies when the fraction gives less; capped at the learned count.
  cfg.min_pixels_fraction = 0;
  cfg.min_pixels_floor = 50;
  auto tf = pfollow::ClutTracker<TestType>::create(cfg);
  REQUIRE(tf.has_value());
  REQUIRE(tf->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                    kLearnWindow)
              .ok());
  CHECK(tf->min_pixels() == 50);
  cfg.min_pixels_floor = 100000;
  auto tc = pfollow::ClutTracker<TestType>::create(cfg);
  REQUIRE(tc.has_value());
  REQUIRE(tc->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                    kLearnWindow)
              .ok());
  CHECK(tc->min_pixels() == tc->learned_pixel_count());
}

TEMPLATE_TEST_CASE("ClutTracker: zero heap allocations per update (and learn) in steady state",
                   "[clut]", float, double) {
  // The counter itself works: a vector allocation is seen.
  {
    pfollow::test::AllocationCounter c;
    std::vector<int> v(100, 1);
    CHECK(c.allocations() >= 1);
    CHECK(c.bytes() >= static_cast<std::int64_t>(100 * sizeof(int)));
    v.clear();
    v.shrink_to_fit();
    CHECK(c.deallocations() >= 1);
  }
  Scene scene(5u);
  std::vector<Frame> frames;
  for (int k = 0; k < 8; ++k) frames.push_back(scene.render(160.0 + 3 * k, 120.0, kAx, kAx));
  const Frame empty = scene.render(-1000.0, -1000.0, kAx, kAx);
  auto tracker =
      pfollow::ClutTracker<TestType>::create(pfollow::ClutTracker<TestType>::Config::paper());
  REQUIRE(tracker.has_value());
  const ImageView first = view_of(frames[0].image, PixelFormat::Rgb8);
  std::vector<ImageView> views;
  for (const Frame& f : frames) views.push_back(view_of(f.image, PixelFormat::Rgb8));
  const ImageView empty_view = view_of(empty.image, PixelFormat::Rgb8);
  cv::Mat mask_mat(28, 28, CV_8U);
  const MutableImageView mask = mutable_view_of(mask_mat);

  pfollow::test::AllocationCounter counter;
  const bool learned_ok = tracker->learn(first, kLearnWindow).ok();
  int tracking = 0;
  int lost = 0;
  for (int rep = 0; rep < 3; ++rep) {
    for (const ImageView& v : views) tracking += tracker->update(v).ok() ? 1 : 0;
    for (int k = 0; k < 7; ++k)
      lost += tracker->update(empty_view).status == ClutTrackStatus::Lost ? 1 : 0;
  }
  const auto seg = pfollow::segment_clut(first, kLearnWindow, tracker->clut(), mask);
  const std::int64_t allocations = counter.allocations();
  REQUIRE(learned_ok);
  CHECK(seg.ok());
  CHECK(tracking == 24);
  CHECK(lost == 21);
  CHECK(allocations == 0);
}

TEMPLATE_TEST_CASE("ClutTracker: bad inputs give documented outcomes and leave the state unchanged",
                   "[clut]", float, double) {
  Scene scene(77u);
  auto tracker =
      pfollow::ClutTracker<TestType>::create(pfollow::ClutTracker<TestType>::Config::paper());
  REQUIRE(tracker.has_value());
  const Frame f0 = scene.render(160.0, 120.0, kAx, kAx);
  const ImageView v0 = view_of(f0.image, PixelFormat::Rgb8);

  // Before learning.
  const auto before = tracker->update(v0);
  CHECK(before.status == ClutTrackStatus::NotLearned);
  CHECK(std::isnan(before.u));
  CHECK(std::isnan(before.sigma_u));
  CHECK(std::isnan(before.sigma_v));
  CHECK(before.search_window.empty());
  CHECK_FALSE(tracker->learned());
  CHECK(tracker->search_window().empty());
  CHECK_FALSE(tracker->set_search_centre(TestType(10), TestType(10)));
  // Failed learning keeps "not learned".
  cv::Mat gray(kSceneH, kSceneW, CV_8U, cv::Scalar(90));
  CHECK(tracker->learn(view_of(gray, PixelFormat::Gray8), kLearnWindow).status ==
        ClutLearnStatus::UnsupportedFormat);
  CHECK(tracker->learn(ImageView{}, kLearnWindow).status == ClutLearnStatus::InvalidImage);
  CHECK(tracker->learn(v0, Rect{}).status == ClutLearnStatus::EmptyWindow);
  CHECK(tracker->learn(v0, Rect{kSceneW, 0, 10, 10}).status == ClutLearnStatus::WindowOutsideImage);
  CHECK_FALSE(tracker->learned());
  CHECK(tracker->update(v0).status == ClutTrackStatus::NotLearned);

  REQUIRE(tracker->learn(v0, kLearnWindow).ok());
  const Clut model = tracker->clut();
  const TestType cu = tracker->centre_u();
  const TestType cv_ = tracker->centre_v();
  // A failed re-learn (all-background window) keeps the previous model.
  const cv::Mat black(kSceneH, kSceneW, CV_8UC3, cv::Scalar(0, 0, 0));
  CHECK(tracker->learn(view_of(black, PixelFormat::Rgb8), kLearnWindow).status ==
        ClutLearnStatus::NoBinSelected);
  CHECK(tracker->learned());
  CHECK(tracker->clut().r == model.r);
  CHECK(tracker->centre_u() == cu);

  // Invalid image, Gray8, other size: documented statuses, no state change.
  const auto invalid = tracker->update(ImageView{});
  CHECK(invalid.status == ClutTrackStatus::InvalidImage);
  CHECK(invalid.pixel_count == 0);
  CHECK(std::isnan(invalid.sigma_u));
  CHECK(tracker->update(view_of(gray, PixelFormat::Gray8)).status ==
        ClutTrackStatus::UnsupportedFormat);
  const cv::Mat smaller = f0.image(cv::Rect(0, 0, kSceneW - 1, kSceneH));
  CHECK(tracker->update(view_of(smaller, PixelFormat::Rgb8)).status ==
        ClutTrackStatus::SizeMismatch);
  CHECK(tracker->centre_u() == cu);
  CHECK(tracker->centre_v() == cv_);
  CHECK(tracker->lost_frames() == 0);

  // Rgb8 -> Bgr8 is accepted: the same scene stored in BGR order tracks identically.
  cv::Mat bgr;
  cv::cvtColor(f0.image, bgr, cv::COLOR_RGB2BGR);
  auto twin = *tracker;
  const auto r_rgb = tracker->update(v0);
  const auto r_bgr = twin.update(view_of(bgr, PixelFormat::Bgr8));
  REQUIRE(r_rgb.ok());
  REQUIRE(r_bgr.ok());
  CHECK(r_rgb.u == r_bgr.u);
  CHECK(r_rgb.v == r_bgr.v);
  CHECK(r_rgb.sigma_u == r_bgr.sigma_u);
  CHECK(r_rgb.sigma_v == r_bgr.sigma_v);
  CHECK(r_rgb.pixel_count == r_bgr.pixel_count);
  CHECK(std::abs(static_cast<double>(r_rgb.u) - f0.true_u) <= 1.0);

  // NaN / infinite centres are refused.
  const TestType nan = std::numeric_limits<TestType>::quiet_NaN();
  const TestType inf = std::numeric_limits<TestType>::infinity();
  CHECK_FALSE(tracker->set_search_centre(nan, TestType(10)));
  CHECK_FALSE(tracker->set_search_centre(TestType(10), inf));
  CHECK(tracker->centre_u() == r_rgb.u);
  // A finite centre far outside the image: empty window -> Lost, then the growing window finds it.
  REQUIRE(tracker->set_search_centre(TestType(1e12), TestType(-1e12)));
  CHECK(tracker->search_window().empty());
  const auto far = tracker->update(v0);
  CHECK(far.status == ClutTrackStatus::Lost);
  CHECK(far.search_window.empty());
  int frames = 0;
  while (tracker->update(v0).status == ClutTrackStatus::Lost) REQUIRE(++frames < 10);
  CHECK(std::abs(static_cast<double>(tracker->centre_u()) - f0.true_u) <= 1.0);

  // reset() forgets the model.
  tracker->reset();
  CHECK_FALSE(tracker->learned());
  CHECK(tracker->update(v0).status == ClutTrackStatus::NotLearned);
  CHECK(std::string(pfollow::to_string(ClutTrackStatus::SizeMismatch)) == "SizeMismatch");
  CHECK(std::string(pfollow::to_string(ClutLearnStatus::NoTargetPixels)) == "NoTargetPixels");
}

TEMPLATE_TEST_CASE("ClutTracker: lost_growth 1 never grows the window", "[clut]", float, double) {
  Scene scene(3u);
  auto cfg = pfollow::ClutTracker<TestType>::Config::paper();
  cfg.lost_growth = 1;
  auto tracker = pfollow::ClutTracker<TestType>::create(cfg);
  REQUIRE(tracker.has_value());
  REQUIRE(tracker
              ->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                      kLearnWindow)
              .ok());
  const Frame far = scene.render(40.0, 40.0, kAx, kAx);
  const Rect w0 = tracker->search_window();
  for (int k = 0; k < 10; ++k) {
    const auto r = tracker->update(view_of(far.image, PixelFormat::Rgb8));
    CHECK(r.status == ClutTrackStatus::Lost);
    CHECK(r.search_window == w0);
  }
}

// ---- every kernel (test_clut_kernel compares them with a reference on all colours, edge widths,
// strides)
// ---------------------------------------------------------

namespace {

using KernelPath = pfollow::test::ClutKernelPath;
using pfollow::test::clut_kernel_paths;
std::vector<KernelPath> kernel_paths(bool with_choice = true) {
  return clut_kernel_paths(with_choice);
}

}  // namespace

// ---- spread (second moments)
// ----------------------------------------------------------------------

TEST_CASE("sigma_u / sigma_v of an axis-aligned w x h rectangle equal sqrt((w^2 - 1) / 12)",
          "[clut]") {
  // A uniform rectangle of integer pixels: the columns are w consecutive integers, each h times,
  // whose population variance is (w^2 - 1) / 12. Black elsewhere (background). Every kernel's sums
  // equal the closed forms too; the tracker reports the same spread.
  Clut clut;
  clut.r[pfollow::chroma8(190, 280)] = 1;
  clut.g[pfollow::chroma8(50, 280)] = 1;
  const auto paths = kernel_paths();
  int checked = 0;
  for (int w = 1; w <= 70; w += (w < 20 ? 1 : 7)) {
    for (const int h : {1, 2, 5, 33}) {
      const int x0 = 3 + (w * 7) % 11;
      const int y0 = 1 + (h * 5) % 7;
      cv::Mat img(y0 + h + 4, x0 + w + 5, CV_8UC3, cv::Scalar(0, 0, 0));
      img(cv::Rect(x0, y0, w, h)).setTo(cv::Scalar(190, 50, 40));  // RGB order
      const ImageView view = view_of(img, PixelFormat::Rgb8);
      INFO("rectangle " << w << " x " << h << " at " << x0 << "," << y0);
      const auto seg = pfollow::segment_clut(view, Rect{0, 0, img.cols, img.rows}, clut);
      REQUIRE(seg.ok());
      REQUIRE(seg.pixel_count == std::int64_t{w} * h);
      const double want_u = std::sqrt((static_cast<double>(w) * w - 1.0) / 12.0);
      const double want_v = std::sqrt((static_cast<double>(h) * h - 1.0) / 12.0);
      CHECK(std::abs(seg.sigma_u() - want_u) <= 1e-12);
      CHECK(std::abs(seg.sigma_v() - want_v) <= 1e-12);
      CHECK(std::abs(static_cast<double>(seg.sigma_u<float>()) - want_u) <= 1e-6 * (1 + want_u));
      CHECK(std::abs(static_cast<double>(seg.sigma_v<float>()) - want_v) <= 1e-6 * (1 + want_v));
      // The exact sums: h * sum_{u = x0}^{x0 + w - 1} u^2 etc.
      std::int64_t sum_uu = 0;
      std::int64_t sum_vv = 0;
      for (int u = x0; u < x0 + w; ++u) sum_uu += std::int64_t{h} * u * u;
      for (int v = y0; v < y0 + h; ++v) sum_vv += std::int64_t{w} * v * v;
      for (const auto& p : paths) {
        INFO("kernel " << p.name);
        const auto got = p.fn(view, Rect{0, 0, img.cols, img.rows}, clut.r.data(), clut.g.data(),
                              30, nullptr, 0);
        CHECK(got.sum_uu == sum_uu);
        CHECK(got.sum_vv == sum_vv);
      }
      // Through the tracker (learning window = the rectangle; the search window covers it).
      auto tracker = pfollow::ClutTrackerd::create(pfollow::ClutTrackerd::Config::paper());
      REQUIRE(tracker.has_value());
      REQUIRE(tracker->learn(view, Rect{x0, y0, w, h}).ok());
      const auto r = tracker->update(view);
      REQUIRE(r.status == ClutTrackStatus::Tracking);
      CHECK(r.sigma_u == seg.sigma_u());
      CHECK(r.sigma_v == seg.sigma_v());
      ++checked;
    }
  }
  CHECK(checked == 4 * (19 + 8));
}

TEST_CASE("sigma_u / sigma_v equal a brute-force two-pass recomputation over the mask", "[clut]") {
  const std::uint32_t seed = 31337u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> noise(-6, 6);
  int nonempty = 0;
  for (int iter = 0; iter < 200; ++iter) {
    const int cols = 20 + static_cast<int>(rng() % 300);
    const int rows = 10 + static_cast<int>(rng() % 200);
    cv::Mat img(rows, cols, CV_8UC3);
    cv::randu(img, cv::Scalar::all(0), cv::Scalar::all(256));
    // A few blobs (ellipses, rectangles) of the noisy shirt colour over random pixels.
    cv::Mat blob(rows, cols, CV_8U, cv::Scalar(0));
    const int blobs = static_cast<int>(rng() % 4);
    for (int b = 0; b < blobs; ++b) {
      const cv::Point c(static_cast<int>(unit(rng) * cols), static_cast<int>(unit(rng) * rows));
      const cv::Size ax(1 + static_cast<int>(unit(rng) * cols / 3),
                        1 + static_cast<int>(unit(rng) * rows / 3));
      if (rng() % 2 == 0)
        cv::ellipse(blob, c, ax, unit(rng) * 180.0, 0.0, 360.0, cv::Scalar(255), cv::FILLED);
      else
        cv::rectangle(blob, cv::Rect(c, ax), cv::Scalar(255), cv::FILLED);
    }
    for (int v = 0; v < rows; ++v)
      for (int u = 0; u < cols; ++u)
        if (blob.at<std::uint8_t>(v, u) != 0) {
          cv::Vec3b& px = img.at<cv::Vec3b>(v, u);
          for (int k = 0; k < 3; ++k)
            px[k] = cv::saturate_cast<std::uint8_t>(kShirt[k] + noise(rng));
        }
    Clut clut;
    for (int r = 0; r < 256; ++r) {
      clut.r[static_cast<std::size_t>(r)] = static_cast<std::uint8_t>(r >= 150 && r <= 200);
      clut.g[static_cast<std::size_t>(r)] = static_cast<std::uint8_t>(r >= 30 && r <= 60);
    }
    const Rect window{static_cast<int>(rng() % 40) - 20, static_cast<int>(rng() % 40) - 20,
                      cols / 2 + static_cast<int>(rng() % static_cast<unsigned>(cols)),
                      rows / 2 + static_cast<int>(rng() % static_cast<unsigned>(rows))};
    const PixelFormat f = iter % 2 == 0 ? PixelFormat::Rgb8 : PixelFormat::Bgr8;
    const Rect clipped = pfollow::clip(window, cols, rows);
    if (clipped.empty()) {
      CHECK(pfollow::segment_clut(view_of(img, f), window, clut).status ==
            ClutSegmentStatus::EmptyWindow);
      continue;
    }
    cv::Mat mask(clipped.height, clipped.width, CV_8U, cv::Scalar(0));
    const auto seg = pfollow::segment_clut(view_of(img, f), window, clut, mutable_view_of(mask));
    REQUIRE(seg.ok());
    const MaskSpread bf = brute_force_spread(mask, clipped.x, clipped.y);
    INFO("iter " << iter << " image " << cols << "x" << rows << " pixels " << bf.count);
    REQUIRE(seg.pixel_count == bf.count);
    if (bf.count == 0) {
      CHECK(std::isnan(seg.sigma_u()));
      CHECK(std::isnan(seg.sigma_v()));
      continue;
    }
    ++nonempty;
    CHECK(std::abs(seg.sigma_u() - bf.sigma_u) <= 1e-12 * std::max(1.0, bf.sigma_u));
    CHECK(std::abs(seg.sigma_v() - bf.sigma_v) <= 1e-12 * std::max(1.0, bf.sigma_v));
    CHECK(std::abs(static_cast<double>(seg.sigma_u<float>()) - bf.sigma_u) <=
          1e-6 * std::max(1.0, bf.sigma_u));
  }
  CHECK(nonempty > 100);
}

TEST_CASE("population_sd_or_nan: exact path, long-double fallback, negative values, n = 0",
          "[clut]") {
  using pfollow::detail::population_sd_or_nan;
  CHECK(std::isnan(population_sd_or_nan<double>(0, 0, 0)));
  CHECK(std::isnan(population_sd_or_nan<float>(5, 25, 0)));
  CHECK(population_sd_or_nan<double>(7, 49, 1) == 0.0);           // one value
  CHECK(population_sd_or_nan<double>(7000, 49000, 1000) == 0.0);  // all equal
  // Two values a and b, n / 2 times each: sd = |b - a| / 2 exactly. n T stays within int64 for
  // the first, exceeds it for the second (n = 4e6, T = 4e12): both paths.
  const auto two_point = [](std::int64_t a, std::int64_t b, std::int64_t n) {
    return population_sd_or_nan<double>(n / 2 * (a + b), n / 2 * (a * a + b * b), n);
  };
  CHECK(two_point(10, 20, 1000) == 5.0);
  CHECK(two_point(1000000, 1002000, 4000000) == 1000.0);
  CHECK(std::abs(two_point(1000000, 1002000, 4000000) - 1000.0) <= 1e-12);
  CHECK(std::abs(two_point(0, 3000000, 2000000) - 1500000.0) <= 1e-9);
  // Negative values (floor division): -3, -1 -> sd 1; -5, 4 -> 4.5.
  CHECK(two_point(-3, -1, 10) == 1.0);
  CHECK(two_point(-5, 4, 2) == 4.5);
  // 0..9: variance 8.25; 1..4 with sum 10 (q = 2, r = 2): variance 1.25.
  CHECK(std::abs(population_sd_or_nan<double>(45, 285, 10) - std::sqrt(8.25)) <= 1e-15);
  CHECK(std::abs(population_sd_or_nan<double>(10, 30, 4) - std::sqrt(1.25)) <= 1e-15);
  // The asserted range: windows of images up to 50000 x 50000 fit.
  CHECK(pfollow::detail::clut_sums_fit(Rect{0, 0, 50000, 50000}));
  CHECK(pfollow::detail::clut_sums_fit(Rect{0, 0, 1920, 1080}));
  CHECK_FALSE(pfollow::detail::clut_sums_fit(Rect{0, 0, 70000, 70000}));
  CHECK_FALSE(pfollow::detail::clut_sums_fit(Rect{0, 0, 4000000, 2}));
}

// ---- discriminative learning, confidence, size (beyond the paper)
// -------------------------------------------------------------------------

namespace {

// Fills r with colour c (RGB) plus uniform noise in [-6, 6] per channel.
void paint(cv::Mat& rgb, const cv::Rect& r, const cv::Vec3b& c, std::mt19937& rng) {
  std::uniform_int_distribution<int> noise(-6, 6);
  const cv::Rect in = r & cv::Rect(0, 0, rgb.cols, rgb.rows);
  for (int v = in.y; v < in.y + in.height; ++v)
    for (int u = in.x; u < in.x + in.width; ++u)
      for (int k = 0; k < 3; ++k)
        rgb.at<cv::Vec3b>(v, u)[k] = cv::saturate_cast<std::uint8_t>(c[k] + noise(rng));
}

// Fills the pixels where mask (CV_8U) is set with colour c (RGB) plus noise in [-6, 6].
void paint_mask(cv::Mat& rgb, const cv::Mat& mask, const cv::Vec3b& c, std::mt19937& rng) {
  std::uniform_int_distribution<int> noise(-6, 6);
  for (int v = 0; v < rgb.rows; ++v)
    for (int u = 0; u < rgb.cols; ++u)
      if (mask.at<std::uint8_t>(v, u) != 0)
        for (int k = 0; k < 3; ++k)
          rgb.at<cv::Vec3b>(v, u)[k] = cv::saturate_cast<std::uint8_t>(c[k] + noise(rng));
}

}  // namespace

TEST_CASE("learn_clut (discriminative): the ring's colours are left out, the paper's are not",
          "[clut]") {
  // A 40 x 40 window of the shirt colour A with a 40 x 8 stripe of colour B (a bag strap); the
  // ring around it holds B over a third of its area and grey elsewhere. The paper's table takes
  // both colours; the discriminative one only A. Oracle: the colours' own chromaticity bins.
  const std::uint32_t seed = 11u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  const cv::Vec3b a{190, 50, 40};
  const cv::Vec3b b{60, 150, 70};
  cv::Mat img(160, 160, CV_8UC3);
  paint(img, {0, 0, 160, 160}, {100, 100, 100}, rng);
  paint(img, {0, 0, 160, 60}, b, rng);  // top third of the ring: B
  const Rect win{60, 60, 40, 40};       // ring: grown by 0.5 (gap) then by 0.5 of 80
  paint(img, {60, 60, 40, 40}, a, rng);
  paint(img, {60, 92, 40, 8}, b, rng);
  const ImageView view = view_of(img, PixelFormat::Rgb8);

  const auto paper = pfollow::learn_clut(view, win, kPaperLearn);
  REQUIRE(paper.ok());
  CHECK(paper.clut.is_target(a[0], a[1], a[2]));
  CHECK(paper.clut.is_target(b[0], b[1], b[2]));

  const auto d = pfollow::learn_clut(view, win);
  REQUIRE(d.ok());
  CHECK(d.model == pfollow::ClutModel::Discriminative);
  CHECK(d.clut.is_target(a[0], a[1], a[2]));
  CHECK_FALSE(d.clut.is_target(b[0], b[1], b[2]));
  CHECK_FALSE(d.clut.is_target(100, 100, 100));
  // The discriminative table is a subset of the paper's.
  for (std::size_t x = 0; x < 256; ++x) {
    CHECK(d.clut.r[x] <= paper.clut.r[x]);
    CHECK(d.clut.g[x] <= paper.clut.g[x]);
  }
  // Shares: the window is 80 % A; the ring (inner 80 x 80 at 40,40; outer 160 x 160, 19200 px)
  // is B in rows 0-59: 160 x 40 px above the inner box and 2 x 40 x 20 px beside it.
  CHECK(d.inner == (Rect{40, 40, 80, 80}));
  CHECK(d.ring_outer == (Rect{0, 0, 160, 160}));
  CHECK(d.ring_pixels == 160 * 160 - 80 * 80);
  CHECK(d.window_target_share == Approx(0.8).margin(0.02));
  CHECK(d.ring_target_share < 0.01);
  CHECK(paper.ring_target_share ==
        Approx((160.0 * 40 + 2 * 40 * 20) / (160 * 160 - 80 * 80)).margin(0.02));
  CHECK(paper.window_target_share == Approx(1.0).margin(0.01));

  // A person box as the inner box: the ring lies around it.
  const auto pb = pfollow::learn_clut(view, win, Rect{50, 50, 60, 60});
  REQUIRE(pb.ok());
  CHECK(pb.inner == (Rect{50, 50, 60, 60}));
  CHECK(pb.ring_outer == (Rect{20, 20, 120, 120}));

  // The ring all A: nothing tells the shirt from its surroundings.
  paint(img, {0, 0, 160, 160}, a, rng);
  const auto same = pfollow::learn_clut(view, win);
  CHECK(same.status == ClutLearnStatus::NotDiscriminative);
  CHECK(same.window_target_share < 0.15);
  CHECK(pfollow::learn_clut(view, win, kPaperLearn).ring_target_share > 0.9);
  CHECK(std::string(pfollow::to_string(ClutLearnStatus::NotDiscriminative)) == "NotDiscriminative");
}

TEST_CASE("learn_clut (discriminative): config validation", "[clut]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect = [](ClutLearnConfig c, ClutConfigError e) {
    INFO(pfollow::to_string(e));
    CHECK(c.validate() == e);
  };
  ClutLearnConfig c;
  c.bins = 65;  // the discriminative model's cell histograms hold up to 64 x 64
  expect(c, ClutConfigError::InvalidModel);
  c.model = pfollow::ClutModel::Paper;
  expect(c, ClutConfigError::Ok);
  c = {};
  c.ring_width_fraction = 0;
  expect(c, ClutConfigError::InvalidRingWidth);
  c = {};
  c.ring_gap_fraction = nan;
  expect(c, ClutConfigError::InvalidRingWidth);
  c = {};
  c.background_weight = -1;
  expect(c, ClutConfigError::InvalidBackgroundWeight);
  c = {};
  c.image_background_weight = nan;
  expect(c, ClutConfigError::InvalidBackgroundWeight);
  c = {};
  c.max_ring_share = 1.5;
  expect(c, ClutConfigError::InvalidShareLimits);
  c = {};
  c.min_window_share = nan;
  expect(c, ClutConfigError::InvalidShareLimits);
  c = {};
  c.model = static_cast<pfollow::ClutModel>(7);
  expect(c, ClutConfigError::InvalidModel);
}

TEST_CASE("torso_window, to_rect, box_of: closed-form values", "[clut]") {
  // A 40 x 100 person box at (10, 20): columns 20..30, rows 40..70 by the default fractions.
  CHECK(pfollow::torso_window(Rect{10, 20, 40, 100}) == (Rect{20, 40, 20, 30}));
  CHECK(pfollow::torso_window(Rect{10, 20, 40, 100}, {0, 1, 0, 1}) == (Rect{10, 20, 40, 100}));
  CHECK(pfollow::torso_window(Rect{0, 0, 1, 1}).area() == 1);  // never empty
  CHECK(pfollow::torso_window(Rect{0, 0, 0, 10}).empty());
  CHECK(pfollow::torso_window(Rect{0, 0, 10, 10}, {0.6, 0.5, 0, 1}).empty());
  const auto b = pfollow::box_of<double>(Rect{10, 20, 40, 100});
  CHECK(b.u == 29.5);
  CHECK(b.v == 69.5);
  CHECK(pfollow::to_rect(b) == (Rect{10, 20, 40, 100}));
  CHECK(pfollow::to_rect(pfollow::ClutBox<float>{5.2f, 7.7f, 3.4f, 2.6f}) == (Rect{4, 7, 3, 3}));
  CHECK(pfollow::to_rect(pfollow::ClutBox<double>{}).empty());
  CHECK(pfollow::to_rect(pfollow::ClutBox<double>{1, 1, 1e12, 5}).empty());
}

// Confidence falls and the status turns Ambiguous when the background takes the shirt's colour;
// the box follows the blob's size.
TEMPLATE_TEST_CASE("ClutTracker (default): confidence, Ambiguous and size", "[clut]", float,
                   double) {
  using Tracker = pfollow::ClutTracker<TestType>;
  const std::uint32_t seed = 21u;
  INFO("seed " << seed);
  Scene scene(seed);
  auto tracker = Tracker::create({});
  REQUIRE(tracker.has_value());
  Frame f0 = scene.render(160.0, 120.0, kAx, kAx);
  const Rect person{138, 98, 45, 45};  // the disc's box
  const auto learned = tracker->learn(view_of(f0.image, PixelFormat::Rgb8), kLearnWindow, person);
  REQUIRE(learned.ok());
  CHECK(learned.ring_target_share < 0.01);
  // The box starts as the person's box.
  CHECK(pfollow::to_rect(tracker->box()) == person);

  SECTION("the shirt's colour spreads over the background around the disc") {
    std::mt19937 rng(seed);
    TestType last_confidence = 2;
    bool ambiguous = false;
    for (int k = 0; k <= 12; ++k) {
      Frame f = scene.render(160.0, 120.0, kAx, kAx);
      const int half = 22 + 4 * k;  // a growing square of the shirt's colour, disc on top
      paint(f.image, {160 - half, 120 - half, 2 * half, 2 * half}, kShirt, rng);
      const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
      INFO("k " << k << " status " << pfollow::to_string(r.status) << " confidence " << r.confidence
                << " fill " << r.fill_fraction);
      CHECK(std::isfinite(static_cast<double>(r.confidence)));
      if (k >= 3) CHECK(r.confidence <= last_confidence + TestType(0.05));
      if (k >= 3) CHECK(r.confidence < TestType(0.9));
      if (r.status == ClutTrackStatus::Ambiguous) {
        ambiguous = true;
        CHECK(r.fill_fraction > TestType(0.5));
        CHECK(std::isnan(r.u));
      }
      if (k >= 8) CHECK(r.status != ClutTrackStatus::Tracking);  // the window is full
      last_confidence = r.confidence;
    }
    CHECK(ambiguous);
  }

  SECTION("the disc grows by 1.5 over 20 frames: the scale follows, at most 5 % a frame") {
    TestType previous = tracker->scale();
    for (int k = 1; k <= 20; ++k) {
      const int ax = static_cast<int>(std::lround(kAx * (1.0 + 0.5 * k / 20.0)));
      const Frame f = scene.render(160.0, 120.0, ax, ax);
      const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
      INFO("k " << k << " radius " << ax << " scale " << r.scale);
      REQUIRE(r.status == ClutTrackStatus::Tracking);
      CHECK(r.scale <= previous * TestType(1.05) + TestType(1e-5));
      CHECK(r.scale >= previous * TestType(0.95) - TestType(1e-5));
      CHECK(std::abs(static_cast<double>(r.u) - f.true_u) <= 1.0);
      CHECK(r.box.width == Approx(static_cast<double>(45 * r.scale)).epsilon(1e-5));
      previous = r.scale;
    }
    for (int k = 0; k < 10; ++k) {  // settle at radius 33
      const Frame f = scene.render(160.0, 120.0, 33, 33);
      (void)tracker->update(view_of(f.image, PixelFormat::Rgb8));
    }
    // The learned blob's spread was measured in the core window (1.5 x 28 px), which cut the disc
    // of radius 22 a little; at 33 the core window has grown with the scale.
    CHECK(static_cast<double>(tracker->scale()) == Approx(1.5).margin(0.12));
  }
}

TEMPLATE_TEST_CASE("ClutTracker (default): zero allocations, also through Lost and reacquiring",
                   "[clut]", float, double) {
  Scene scene(6u);
  std::vector<Frame> frames;
  for (int k = 0; k < 6; ++k) frames.push_back(scene.render(160.0 + 3 * k, 120.0, kAx, kAx));
  const Frame empty = scene.render(-1000.0, -1000.0, kAx, kAx);
  // 40 px on from where it was lost, along its motion (the motion gate, reacquire_gate, distrusts
  // a jump back against it): inside the grown window (max_lost_growth 3), not at its centre.
  const Frame far = scene.render(215.0, 110.0, kAx, kAx);
  auto tracker = pfollow::ClutTracker<TestType>::create({});
  REQUIRE(tracker.has_value());
  const ImageView first = view_of(frames[0].image, PixelFormat::Rgb8);
  std::vector<ImageView> views;
  for (const Frame& f : frames) views.push_back(view_of(f.image, PixelFormat::Rgb8));
  pfollow::test::AllocationCounter counter;
  const bool learned_ok = tracker->learn(first, kLearnWindow).ok();
  int tracking = 0;
  int lost = 0;
  for (const ImageView& v : views) tracking += tracker->update(v).ok() ? 1 : 0;
  for (int k = 0; k < 4; ++k)
    lost += tracker->update(view_of(empty.image, PixelFormat::Rgb8)).status == ClutTrackStatus::Lost
                ? 1
                : 0;
  bool found = false;
  double found_u = 0;
  for (int k = 0; k < 6 && !found; ++k) {
    const auto r = tracker->update(view_of(far.image, PixelFormat::Rgb8));
    found = r.ok();
    found_u = static_cast<double>(r.u);
  }
  const std::int64_t allocations = counter.allocations();
  REQUIRE(learned_ok);
  CHECK(tracking == 6);
  CHECK(lost == 4);
  CHECK(found);  // reacquired by the candidate search in the grown window
  CHECK(std::abs(found_u - far.true_u) < 2.0);
  CHECK(allocations == 0);
}

TEMPLATE_TEST_CASE("ClutTracker (default): a partly hidden blob does not move the prediction",
                   "[clut]", float, double) {
  Scene scene(31u);
  auto tracker = pfollow::ClutTracker<TestType>::create({});
  REQUIRE(tracker.has_value());
  const auto at = [&](const Frame& f) {
    return tracker->update(view_of(f.image, PixelFormat::Rgb8));
  };
  REQUIRE(tracker
              ->learn(view_of(scene.render(160.0, 120.0, kAx, kAx).image, PixelFormat::Rgb8),
                      kLearnWindow)
              .ok());
  double cx = 160;
  for (int k = 0; k < 10; ++k) REQUIRE(at(scene.render(cx += 4, 120.0, kAx, kAx)).ok());
  // The top 60 % of the disc hidden for three frames: its centroid drops by ~10 px, no motion.
  for (int k = 0; k < 3; ++k) {
    cx += 4;
    const cv::Rect top(static_cast<int>(cx) - 30, 120 - kAx - 2, 60, 28);
    const auto r = at(scene.render(cx, 120.0, kAx, kAx, top));
    INFO("occluded frame " << k << ": " << pfollow::to_string(r.status) << ", confidence "
                           << r.confidence << ", v " << r.v);
    REQUIRE(r.confidence < tracker->config().min_reacquire_confidence);
  }
  // Then hidden: the prediction carries on at the speed from before the occlusion, 4 px a frame
  // in u and none in v (the occluded frames' downward shift of the centroid is no motion).
  const Frame empty = scene.render(-1000.0, -1000.0, kAx, kAx);
  double last_u = static_cast<double>(tracker->centre_u());
  double last_v = static_cast<double>(tracker->centre_v());
  for (int k = 1; k <= 5; ++k) {
    REQUIRE(at(empty).status == ClutTrackStatus::Lost);
    const double u = static_cast<double>(tracker->centre_u());
    const double v = static_cast<double>(tracker->centre_v());
    INFO("Lost frame " << k << ": centre (" << u << ", " << v << ")");
    CHECK(std::abs(u - last_u - 4.0) < 0.5);
    CHECK(std::abs(v - last_v) < 0.5);
    last_u = u;
    last_v = v;
  }
}

TEMPLATE_TEST_CASE("ClutTracker (default): reacquisition prefers the blob near the prediction",
                   "[clut]", float, double) {
  // After Lost frames two blobs of the shirt's colour lie in the grown window: a slightly smaller
  // one 15 px from where the disc was lost, a whole one 60 px away. Without the motion gate the
  // whole one, which agrees better with the learned blob, is taken.
  Scene scene(32u);
  const Frame learn_frame = scene.render(160.0, 120.0, kAx, kAx);
  const Frame empty = scene.render(-1000.0, -1000.0, kAx, kAx);
  Frame both = scene.render(100.0, 120.0, kAx, kAx);
  {
    std::mt19937 rng(32u);
    cv::Mat disc(kSceneH, kSceneW, CV_8U, cv::Scalar(0));
    cv::circle(disc, {175, 120}, kAx - 3, cv::Scalar(255), cv::FILLED);
    paint_mask(both.image, disc, kShirt, rng);
  }
  const auto reacquired_u = [&](TestType gate) {
    typename pfollow::ClutTracker<TestType>::Config c;
    c.reacquire_gate = gate;
    auto tracker = pfollow::ClutTracker<TestType>::create(c);
    REQUIRE(tracker.has_value());
    REQUIRE(tracker->learn(view_of(learn_frame.image, PixelFormat::Rgb8), kLearnWindow).ok());
    for (int k = 0; k < 3; ++k)
      REQUIRE(tracker->update(view_of(learn_frame.image, PixelFormat::Rgb8)).ok());
    for (int k = 0; k < 4; ++k)
      REQUIRE(tracker->update(view_of(empty.image, PixelFormat::Rgb8)).status ==
              ClutTrackStatus::Lost);
    const auto r = tracker->update(view_of(both.image, PixelFormat::Rgb8));
    INFO("gate " << gate << ": " << pfollow::to_string(r.status) << " at u " << r.u
                 << ", confidence " << r.confidence);
    REQUIRE(r.ok());
    return static_cast<double>(r.u);
  };
  CHECK(std::abs(reacquired_u(typename pfollow::ClutTracker<TestType>::Config{}.reacquire_gate) -
                 175.0) < 3.0);
  CHECK(std::abs(reacquired_u(0) - 100.0) < 3.0);
}

TEMPLATE_TEST_CASE("ClutTracker (default): new config fields validate", "[clut]", float, double) {
  using Config = typename pfollow::ClutTracker<TestType>::Config;
  const TestType nan = std::numeric_limits<TestType>::quiet_NaN();
  auto expect = [](Config c, ClutConfigError e) {
    INFO(pfollow::to_string(e));
    CHECK(c.validate() == e);
    CHECK_FALSE(pfollow::ClutTracker<TestType>::create(c).has_value());
    CHECK(pfollow::ClutTracker<TestType>::create(c).error() == e);
  };
  CHECK(Config::paper().validate() == ClutConfigError::Ok);
  CHECK(Config::paper().learning.model == pfollow::ClutModel::Paper);
  Config c;
  c.max_size_step = 1;
  expect(c, ClutConfigError::InvalidSizeLimits);
  c = {};
  c.min_size_scale = nan;
  expect(c, ClutConfigError::InvalidSizeLimits);
  c = {};
  c.max_excess_fill = 0;
  expect(c, ClutConfigError::InvalidAmbiguityLimits);
  c = {};
  c.max_count_ratio = TestType(0.5);
  expect(c, ClutConfigError::InvalidAmbiguityLimits);
  c = {};
  c.min_reacquire_confidence = nan;
  expect(c, ClutConfigError::InvalidAmbiguityLimits);
  c = {};
  c.mean_shift_iterations = 11;
  expect(c, ClutConfigError::InvalidMeanShift);
  c = {};
  c.velocity_gain = 1;
  expect(c, ClutConfigError::InvalidMeanShift);
  c = {};
  c.reacquire_candidates = 9;
  expect(c, ClutConfigError::InvalidMeanShift);
  c = {};
  c.reacquire_gate = -1;
  expect(c, ClutConfigError::InvalidMeanShift);
  c = {};
  c.reacquire_gate = std::numeric_limits<TestType>::infinity();
  expect(c, ClutConfigError::InvalidMeanShift);
  c = {};
  c.model_update_min_confidence = 2;
  expect(c, ClutConfigError::InvalidModelUpdate);
  CHECK(std::string(pfollow::to_string(ClutTrackStatus::Ambiguous)) == "Ambiguous");
}

// The tracker either follows the person or says Lost / Ambiguous, never Tracking on the background.
TEST_CASE("ClutTracker (default): simulated hallway, a poster close to the shirt's colour",
          "[clut]") {
  // sim::hallway_tiles with a 128 x 96 px poster of a red close to the shirt's (BGR 60, 70, 170:
  // normalised r 145 against the shirt's 173, their noisy bins overlap) or of the shirt's own red
  // (BGR 40, 50, 190). The shirt (sim::paint_red_shirt, 120 x 200 px) walks from x = 160 to 480
  // across the poster's lower edge, then leaves the image for 15 frames.
  const std::uint32_t seed = GENERATE(31u, 32u);
  const bool same_colour = GENERATE(false, true);
  INFO("seed " << seed << (same_colour ? ", poster of the shirt's colour" : ", close colour"));
  std::mt19937 rng(seed);
  const cv::Mat tiles = pfollow::sim::hallway_tiles(6, rng);
  std::uniform_int_distribution<int> noise(-10, 10);
  const cv::Vec3b poster = same_colour ? cv::Vec3b(40, 50, 190) : cv::Vec3b(60, 70, 170);
  const cv::Rect poster_box(380, 40, 128, 96);
  auto frame = [&](int cx, bool present) {
    cv::Mat f = tiles.clone();
    for (int v = poster_box.y; v < poster_box.y + poster_box.height; ++v)
      for (int u = poster_box.x; u < poster_box.x + poster_box.width; ++u)
        for (int k = 0; k < 3; ++k)
          f.at<cv::Vec3b>(v, u)[k] = cv::saturate_cast<std::uint8_t>(poster[k] + noise(rng));
    if (present) pfollow::sim::paint_red_shirt(f, cv::Point(cx, 240), rng);
    return f;
  };
  auto bgr = [](const cv::Mat& m) {
    return ImageView{m.ptr<std::uint8_t>(0), m.cols, m.rows, static_cast<std::ptrdiff_t>(m.step[0]),
                     PixelFormat::Bgr8};
  };
  auto tracker = pfollow::ClutTrackerd::create({});
  REQUIRE(tracker.has_value());
  const Rect person{100, 140, 121, 201};
  const cv::Mat f0 = frame(160, true);
  const auto learned = tracker->learn(bgr(f0), pfollow::torso_window(person), person);
  INFO("learning " << pfollow::to_string(learned.status) << ": window "
                   << learned.window_target_share << ", ring " << learned.ring_target_share
                   << ", image " << learned.image_target_share);
  if (!same_colour) REQUIRE(learned.ok());  // the close colour is told apart
  int tracking = 0;
  int present_frames = 0;
  for (int k = 1; k <= 47; ++k) {
    const bool present = k <= 32;
    const int cx = 160 + 10 * std::min(k, 32);
    const cv::Mat f = frame(cx, present);
    const auto r = tracker->update(bgr(f));
    INFO("frame " << k << " shirt at " << (present ? std::to_string(cx) : "none") << ": "
                  << pfollow::to_string(r.status) << " at (" << r.u << ", " << r.v
                  << "), confidence " << r.confidence);
    if (r.status == ClutTrackStatus::Tracking) {
      CHECK(present);
      CHECK(std::abs(r.u - cx) <= 15.0);
      CHECK(std::abs(r.v - 240.0) <= 25.0);
      ++tracking;
    }
    present_frames += present ? 1 : 0;
  }
  // With the close colour it follows the person (nearly) throughout.
  if (!same_colour) CHECK(tracking >= present_frames - 2);
}

TEST_CASE("ClutTracker (default): the guarded model update follows a slow change of light",
          "[clut]") {
  // The shirt's red turns orange over 60 frames (RGB 190, 50, 40 -> 170, 110, 30: normalised g
  // from 45 to 91, far outside the learned g run). Without the update the tracker loses it; with an
  // update after every 3 confident frames it follows. Oracle: the disc's rendered centre.
  const std::uint32_t seed = 41u;
  INFO("seed " << seed);
  const int interval = GENERATE(0, 3);
  INFO("model_update_interval " << interval);
  Scene scene(seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-6, 6);
  auto shirt_frame = [&](double t, double cx) {
    Frame f = scene.render(cx, 120.0, kAx, kAx);  // the disc's pixels, then recoloured
    const cv::Vec3d c = cv::Vec3d(190, 50, 40) * (1 - t) + cv::Vec3d(170, 110, 30) * t;
    cv::Mat mask(f.image.size(), CV_8U, cv::Scalar(0));
    cv::circle(mask, cv::Point(static_cast<int>(std::lround(cx)), 120), kAx - 1, cv::Scalar(255),
               cv::FILLED);
    for (int v = 0; v < mask.rows; ++v)
      for (int u = 0; u < mask.cols; ++u)
        if (mask.at<std::uint8_t>(v, u) != 0)
          for (int k = 0; k < 3; ++k)
            f.image.at<cv::Vec3b>(v, u)[k] = cv::saturate_cast<std::uint8_t>(c[k] + noise(rng));
    return f;
  };
  pfollow::ClutTrackerd::Config cfg;
  cfg.model_update_interval = interval;
  auto tracker = pfollow::ClutTrackerd::create(cfg);
  REQUIRE(tracker.has_value());
  const Frame f0 = shirt_frame(0, 160);
  REQUIRE(
      tracker->learn(view_of(f0.image, PixelFormat::Rgb8), kLearnWindow, {138, 98, 45, 45}).ok());
  int tracking_late = 0;
  int updates = 0;
  for (int k = 1; k <= 60; ++k) {
    const double cx = 160 + 20 * std::sin(k / 10.0);
    const Frame f = shirt_frame(k / 60.0, cx);
    const auto r = tracker->update(view_of(f.image, PixelFormat::Rgb8));
    updates += r.model_updated ? 1 : 0;
    if (r.ok()) CHECK(std::abs(r.u - cx) <= 2.0);  // never Tracking off the disc
    if (k > 50) tracking_late += r.ok() ? 1 : 0;
  }
  if (interval == 0) {
    CHECK(updates == 0);
    CHECK(tracking_late == 0);  // the orange disc is no longer the learned colour
  } else {
    CHECK(updates >= 5);
    CHECK(tracking_late == 10);
  }
}
