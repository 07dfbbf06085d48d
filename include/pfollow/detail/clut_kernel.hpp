/// @file
/// Inner loops of the colour-look-up-table (CLUT) segmenter of [P1] Sec. V: 8-bit normalised
/// chromaticity, per-pixel classification, pixel count and coordinate sums, chromaticity
/// histograms. Internal; the public API is pfollow/clut_tracker.hpp.
///
/// Kernels (SimdKernel, chosen by kernel(KernelFamily::Clut)): Scalar, the reference; Sse2, blocks
/// of 64 pixels with r8 / g8 by SSE2 divisions and table look-ups (any x86-64 CPU); and the
/// threshold kernels, which test the run boundaries of the CLUTs by exact integer signs (below):
/// Sse41 (SSSE3 + SSE4.1 in 128 bits, no AVX instruction: CPUs without AVX2 such as the Atom /
/// Celeron / Pentium of the Goldmont family), Avx2, Avx512Vnni and Neon (AArch64).
///
/// Every kernel returns, besides the count and the coordinate sums, the sums of the squared
/// coordinates (ClutSums), exactly in int64, unless called with second_moments false (then 0).
/// Range: the largest per-pixel term is (image width - 1)^2 < 2^62, and the totals fit int64
/// whenever area * max(u)^2 and area * max(v)^2 do, e.g. for every window of an image up to
/// 50000 x 50000 px (segment_clut() asserts it). Row and chunk
/// partials that are int32 (or int16) are bounded below, each independent of the image size.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "pfollow/detail/simd.hpp"
#include "pfollow/image_view.hpp"

namespace pfollow::detail {

/// Nearest integer to x, ties to even, in the current rounding mode (round-to-nearest-even by
/// default), i.e. std::lrint / std::nearbyint. Precondition: x is finite and well inside int.
/// On x86 this is one cvtss2si instruction (GCC calls lrintf / nearbyintf out of line otherwise).
[[nodiscard]] inline int round_nearest_even(float x) noexcept {
#ifdef PFOLLOW_HAVE_SSE2
  return _mm_cvtss_si32(_mm_set_ss(x));
#else
  return static_cast<int>(std::lrint(x));
#endif
}

/// 8-bit normalised chromaticity round(fl(fl(float(c) / float(s)) * 255.0f)) for s > 0: a division,
/// then a multiplication, each rounded to single precision (no add, so no FMA contraction can
/// change it), then round-half-even. Precondition: 0 <= c <= s, s > 0.
[[nodiscard]] inline int chroma8_nonzero(int c, int s) noexcept {
  const float q = static_cast<float>(c) / static_cast<float>(s);
  const float x = q * 255.0f;
  return round_nearest_even(x);
}

/// Number of target pixels, the sums of their full-image column (u) and row (v) indices and of the
/// squares of those (second moments about the image origin), all exact.
struct ClutSums {
  std::int64_t count = 0;
  std::int64_t sum_u = 0;
  std::int64_t sum_v = 0;
  std::int64_t sum_uu = 0;  ///< sum of u^2
  std::int64_t sum_vv = 0;  ///< sum of v^2
};

/// True when the sums of squares of window w (clipped, non-empty) fit int64 for any mask:
/// area * max(u)^2 <= 2^63 - 1 and area * max(v)^2 <= 2^63 - 1.
[[nodiscard]] constexpr bool clut_sums_fit(const Rect& w) noexcept {
  const std::int64_t max_u = std::max<std::int64_t>(1, std::int64_t{w.x} + w.width - 1);
  const std::int64_t max_v = std::max<std::int64_t>(1, std::int64_t{w.y} + w.height - 1);
  const std::int64_t lim = std::numeric_limits<std::int64_t>::max();
  return w.area() <= lim / (max_u * max_u) && w.area() <= lim / (max_v * max_v);
}

/// Adds row v of window w to acc from the row's window-local sums over its target pixels: count,
/// sum_i = sum of i and sum_ii = sum of i^2, i = u - w.x. Every term added is a sum of non-negative
/// per-pixel terms of acc's totals, so none overflows when the totals fit int64.
inline void clut_add_row(ClutSums& acc, const Rect& w, int v, std::int64_t count,
                         std::int64_t sum_i, std::int64_t sum_ii) noexcept {
  const std::int64_t x = w.x;
  const std::int64_t y = v;
  acc.count += count;
  acc.sum_u += sum_i + x * count;
  acc.sum_v += y * count;
  acc.sum_uu += sum_ii + 2 * x * sum_i + x * x * count;  // sum (x + i)^2
  acc.sum_vv += y * y * count;
}

/// Population standard deviation sqrt(sum (x - mean)^2 / n) of n integers x from their exact sum
/// and sum of squares, or NaN when n <= 0. With q = floor(sum / n), r = sum - q n, the integer
/// T = sum (x - q)^2 = sum_sq - q (sum + r) is exact (0 <= T <= sum_sq for non-negative x), and
/// n^2 variance = n T - r^2. That numerator is formed exactly in int64 whenever n T fits, which
/// holds for every set of n values within a range of width W with n^2 (W^2 / 4 + 1) < 2^63, e.g.
/// all pixels of a whole 1920 x 1080 image (n W <= 6e9); the variance is then one correctly
/// rounded division of two exactly represented numbers (n < 2^26). Beyond, T / n - (r / n)^2 in
/// long double: no cancellation (T / n < variance + 1), absolute error ~1e-19 (variance + 1).
template <typename Scalar>
[[nodiscard]] inline Scalar population_sd_or_nan(std::int64_t sum, std::int64_t sum_sq,
                                                 std::int64_t n) noexcept {
  if (n <= 0) return std::numeric_limits<Scalar>::quiet_NaN();
  std::int64_t q = sum / n;
  std::int64_t r = sum % n;
  if (r < 0) {
    r += n;
    --q;
  }
  const std::int64_t t = sum_sq - q * (sum + r);
  double var = 0;
  if (t <= std::numeric_limits<std::int64_t>::max() / n) {
    const std::int64_t num = n * t - r * r;  // r^2 <= n T (Cauchy-Schwarz): no overflow
    var = static_cast<double>(num) / (static_cast<double>(n) * static_cast<double>(n));
  } else {
    const long double ln = static_cast<long double>(n);
    const long double frac = static_cast<long double>(r) / ln;
    var = static_cast<double>(std::max(0.0L, static_cast<long double>(t) / ln - frac * frac));
  }
  return static_cast<Scalar>(std::sqrt(var));
}

/// Reference classifier loop, one pixel at a time. Classifies every pixel of window w (already
/// clipped to the image) of an interleaved 3-channel image whose R, G, B bytes sit at offsets RO,
/// GO, BO. A pixel is a target pixel when S = R + G + B >= min_sum (min_sum >= 1 so that S = 0 is
/// always background) and lut_r[r8] != 0 and lut_g[g8] != 0. With WriteMask, mask row j
/// (mask + j * mask_stride) gets 255 for target pixels and 0 otherwise.
template <int RO, int GO, int BO, bool WriteMask>
[[nodiscard]] inline ClutSums clut_scan_scalar(const std::uint8_t* data, std::ptrdiff_t stride,
                                               const Rect& w, const std::uint8_t* lut_r,
                                               const std::uint8_t* lut_g, int min_sum,
                                               std::uint8_t* mask,
                                               std::ptrdiff_t mask_stride) noexcept {
  ClutSums acc;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* p =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    std::int64_t row_sum_i = 0;   // sum of window-local column indices
    std::int64_t row_sum_ii = 0;  // sum of their squares
    for (int i = 0; i < w.width; ++i, p += 3) {
      const int r = p[RO];
      const int g = p[GO];
      const int s = r + g + p[BO];
      const int s_safe = s + static_cast<int>(s == 0);  // S = 0 is background anyway; avoids 0 / 0
      const int r8 = chroma8_nonzero(r, s_safe);
      const int g8 = chroma8_nonzero(g, s_safe);
      const int t = static_cast<int>(s >= min_sum) & static_cast<int>(lut_r[r8] != 0) &
                    static_cast<int>(lut_g[g8] != 0);
      row_count += t;
      row_sum_i += static_cast<std::int64_t>(t) * i;
      row_sum_ii += static_cast<std::int64_t>(t) * i * i;
      if constexpr (WriteMask) m[i] = static_cast<std::uint8_t>(-t);
    }
    clut_add_row(acc, w, v, row_count, row_sum_i, row_sum_ii);
  }
  return acc;
}

/// Pixels per block of clut_scan_blocked (a multiple of 4).
inline constexpr int kClutBlock = 64;

/// For kClutBlock pixels with channel values c_r, c_g, c_b (0..255): out_r[k] = r8 of pixel k, or
/// 256 when it is background (S < min_sum, min_sum >= 1), and out_g[k] = its g8 (anything for
/// background). With SSE2 four lanes per instruction: divps / mulps are the same IEEE single
/// operations as divss / mulss and cvtps2dq rounds like cvtss2si (current mode, nearest-even by
/// default), so r8 / g8 are bit-identical to chroma8_nonzero(); the same with Neon (AArch64).
inline void chroma8_block(const std::int32_t* c_r, const std::int32_t* c_g, const std::int32_t* c_b,
                          int min_sum, std::int32_t* out_r, std::int32_t* out_g) noexcept {
#ifdef PFOLLOW_HAVE_SSE2
  const __m128 k255 = _mm_set1_ps(255.0f);
  const __m128i one = _mm_set1_epi32(1);
  const __m128i bg_index = _mm_set1_epi32(256);
  const __m128i min_minus_1 = _mm_set1_epi32(min_sum - 1);
  for (int k = 0; k < kClutBlock; k += 4) {
    const __m128i r = _mm_load_si128(reinterpret_cast<const __m128i*>(c_r + k));
    const __m128i g = _mm_load_si128(reinterpret_cast<const __m128i*>(c_g + k));
    const __m128i b = _mm_load_si128(reinterpret_cast<const __m128i*>(c_b + k));
    const __m128i sum = _mm_add_epi32(_mm_add_epi32(r, g), b);
    const __m128i fg = _mm_cmpgt_epi32(sum, min_minus_1);  // S >= min_sum
    const __m128i safe =
        _mm_add_epi32(sum, _mm_and_si128(_mm_cmpeq_epi32(sum, _mm_setzero_si128()), one));
    const __m128 sf = _mm_cvtepi32_ps(safe);
    const __m128i r8 = _mm_cvtps_epi32(_mm_mul_ps(_mm_div_ps(_mm_cvtepi32_ps(r), sf), k255));
    const __m128i g8 = _mm_cvtps_epi32(_mm_mul_ps(_mm_div_ps(_mm_cvtepi32_ps(g), sf), k255));
    _mm_store_si128(reinterpret_cast<__m128i*>(out_r + k),
                    _mm_or_si128(_mm_and_si128(fg, r8), _mm_andnot_si128(fg, bg_index)));
    _mm_store_si128(reinterpret_cast<__m128i*>(out_g + k), g8);
  }
#elif defined(PFOLLOW_HAVE_NEON_KERNELS)
  // fdiv / fmul are the IEEE single operations of the scalar code; frinti rounds in the current
  // mode as lrint does, and the conversion of the integral result is exact.
  const float32x4_t k255 = vdupq_n_f32(255.0f);
  const uint32x4_t one = vdupq_n_u32(1);
  const int32x4_t bg_index = vdupq_n_s32(256);
  const int32x4_t vmin = vdupq_n_s32(min_sum);
  for (int k = 0; k < kClutBlock; k += 4) {
    const int32x4_t r = vld1q_s32(c_r + k);
    const int32x4_t g = vld1q_s32(c_g + k);
    const int32x4_t sum = vaddq_s32(vaddq_s32(r, g), vld1q_s32(c_b + k));
    const uint32x4_t fg = vcgeq_s32(sum, vmin);  // S >= min_sum
    const int32x4_t safe =
        vaddq_s32(sum, vreinterpretq_s32_u32(vandq_u32(vceqq_s32(sum, vdupq_n_s32(0)), one)));
    const float32x4_t sf = vcvtq_f32_s32(safe);
    const int32x4_t r8 =
        vcvtq_s32_f32(vrndiq_f32(vmulq_f32(vdivq_f32(vcvtq_f32_s32(r), sf), k255)));
    const int32x4_t g8 =
        vcvtq_s32_f32(vrndiq_f32(vmulq_f32(vdivq_f32(vcvtq_f32_s32(g), sf), k255)));
    vst1q_s32(out_r + k, vbslq_s32(fg, r8, bg_index));
    vst1q_s32(out_g + k, g8);
  }
#else
  for (int k = 0; k < kClutBlock; ++k) {
    const int sum = c_r[k] + c_g[k] + c_b[k];
    const int safe = sum + static_cast<int>(sum == 0);
    out_r[k] = sum >= min_sum ? chroma8_nonzero(c_r[k], safe) : 256;
    out_g[k] = chroma8_nonzero(c_g[k], safe);
  }
#endif
}

/// Same contract and results as clut_scan_scalar, in blocks of kClutBlock pixels: gather the
/// channels, compute r8 / g8 for the block (chroma8_block), then look up 0/1 copies of the CLUTs
/// (the r copy has a 257th, zero, entry for background pixels).
template <int RO, int GO, int BO, bool WriteMask>
[[nodiscard]] inline ClutSums clut_scan_blocked(const std::uint8_t* data, std::ptrdiff_t stride,
                                                const Rect& w, const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask,
                                                std::ptrdiff_t mask_stride) noexcept {
  alignas(16) std::int32_t cr[kClutBlock];
  alignas(16) std::int32_t cg[kClutBlock];
  alignas(16) std::int32_t cb[kClutBlock];
  alignas(16) std::int32_t r8[kClutBlock];
  alignas(16) std::int32_t g8[kClutBlock];
  std::uint8_t lr[257];
  std::uint8_t lg[256];
  for (int k = 0; k < 256; ++k) {
    lr[k] = static_cast<std::uint8_t>(lut_r[k] != 0);
    lg[k] = static_cast<std::uint8_t>(lut_g[k] != 0);
  }
  lr[256] = 0;
  for (int k = 0; k < kClutBlock; ++k) cr[k] = cg[k] = cb[k] = 0;  // unused lanes: black, harmless
  ClutSums acc;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* row =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    std::int64_t row_sum_i = 0;
    std::int64_t row_sum_ii = 0;
    for (int i0 = 0; i0 < w.width; i0 += kClutBlock) {
      const int n = std::min(kClutBlock, w.width - i0);
      const std::uint8_t* p = row + static_cast<std::ptrdiff_t>(i0) * 3;
      for (int k = 0; k < n; ++k, p += 3) {
        cr[k] = p[RO];
        cg[k] = p[GO];
        cb[k] = p[BO];
      }
      chroma8_block(cr, cg, cb, min_sum, r8, g8);  // lanes >= n hold valid leftovers, ignored
      std::int32_t block_count = 0;
      std::int32_t block_sum = 0;     // < kClutBlock^2 / 2
      std::int32_t block_sum_sq = 0;  // < kClutBlock^3 / 3
      for (int k = 0; k < n; ++k) {
        const int t = lr[r8[k]] & lg[g8[k]];
        block_count += t;
        block_sum += t * k;
        block_sum_sq += t * k * k;
        if constexpr (WriteMask) m[i0 + k] = static_cast<std::uint8_t>(-t);
      }
      const std::int64_t b0 = i0;
      row_count += block_count;
      row_sum_i += block_sum + b0 * block_count;
      row_sum_ii += block_sum_sq + 2 * b0 * block_sum + b0 * b0 * block_count;
    }
    clut_add_row(acc, w, v, row_count, row_sum_i, row_sum_ii);
  }
  return acc;
}

/// Which inner loop clut_scan_view runs; both give identical results.
enum class ClutKernel : std::uint8_t { Scalar, Blocked };

/// The classifier loop for a view's format (Rgb8 or Bgr8; precondition). mask == nullptr: no mask.
template <ClutKernel K = ClutKernel::Blocked>
[[nodiscard]] inline ClutSums clut_scan_view(const ImageView& image, const Rect& w,
                                             const std::uint8_t* lut_r, const std::uint8_t* lut_g,
                                             int min_sum, std::uint8_t* mask,
                                             std::ptrdiff_t mask_stride) noexcept {
  const bool bgr = image.format == PixelFormat::Bgr8;
  const std::uint8_t* d = image.data;
  const std::ptrdiff_t st = image.stride;
  if constexpr (K == ClutKernel::Scalar) {
    if (mask != nullptr) {
      return bgr ? clut_scan_scalar<2, 1, 0, true>(d, st, w, lut_r, lut_g, min_sum, mask,
                                                   mask_stride)
                 : clut_scan_scalar<0, 1, 2, true>(d, st, w, lut_r, lut_g, min_sum, mask,
                                                   mask_stride);
    }
    return bgr ? clut_scan_scalar<2, 1, 0, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0)
               : clut_scan_scalar<0, 1, 2, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0);
  } else {
    if (mask != nullptr) {
      return bgr ? clut_scan_blocked<2, 1, 0, true>(d, st, w, lut_r, lut_g, min_sum, mask,
                                                    mask_stride)
                 : clut_scan_blocked<0, 1, 2, true>(d, st, w, lut_r, lut_g, min_sum, mask,
                                                    mask_stride);
    }
    return bgr ? clut_scan_blocked<2, 1, 0, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0)
               : clut_scan_blocked<0, 1, 2, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0);
  }
}

// ---- Threshold kernels (SSE4.1, AVX2, AVX-512, Neon)
// -------------------------------------------------------------
//
// For S > 0 and x = 255 R / S (exact), the float pipeline's r8 is the nearest integer to x unless x
// is a half-integer: its two roundings move x by at most 255 * 2^-23 < 3.1e-5, while a non-half-
// integer x = 255 R / S lies at least 1 / (2 S) >= 1 / 1530 from every half-integer. At the 1417
// half-integers (R, S) with R <= min(S, 255), S <= 765, it rounds half to even (checked by
// enumeration in the tests). Hence, with the exact integer
//   D_a = 510 R - (2a - 1) S = (511 - 2a) R - (2a - 1) (G + B)   and   e_a = a odd ? 1 : 0,
// r8 >= a exactly when D_a >= e_a, and a run [a, b] of non-zero CLUT entries is
// D_a >= e_a && D_{b+1} < e_{b+1}: a sign test, no division, no table lookup. D_a - e_a is one
// pmaddwd (AVX-512: one vpdpwssd, which also subtracts e_a) on the 16-bit pair (G + B, R), itself
// one pmaddubsw on the bytes (G, B, R, 0). CLUTs with more than kMaxClutRuns runs in r or g use the
// division kernel (clut_scan_blocked). The SSE4.1 kernel is the AVX2 one in 128 bits.

/// Runs (maximal ranges of non-zero entries) of a CLUT that the threshold kernels handle per
/// channel.
inline constexpr int kMaxClutRuns = 2;

/// The runs of a 256-entry CLUT as pmaddwd weights: run k = [a, b] gives lower[k] = the 16-bit pair
/// (-(2a - 1), 511 - 2a) (D_a from (G + B, R)) with lower_e[k] = e_a, and upper[k], upper_e[k] the
/// same for b + 1. count > kMaxClutRuns means "too many" (weights of the first two only).
struct ClutRuns {
  int count = 0;
  std::array<std::int32_t, kMaxClutRuns> lower{};
  std::array<std::int32_t, kMaxClutRuns> upper{};
  std::array<std::int32_t, kMaxClutRuns> lower_e{};
  std::array<std::int32_t, kMaxClutRuns> upper_e{};
};

/// pmaddwd weight pair (low word -(2a - 1), high word 511 - 2a) of boundary a (0..256).
[[nodiscard]] constexpr std::int32_t clut_boundary_weights(int a) noexcept {
  const int lo = -(2 * a - 1);
  const int hi = 511 - 2 * a;
  return static_cast<std::int32_t>(
      (static_cast<std::uint32_t>(static_cast<std::uint16_t>(hi)) << 16) |
      static_cast<std::uint32_t>(static_cast<std::uint16_t>(lo)));
}

[[nodiscard]] inline ClutRuns clut_runs(const std::uint8_t* lut) noexcept {
  ClutRuns out;
  int i = 0;
  while (i < 256) {
    if (lut[i] == 0) {
      ++i;
      continue;
    }
    const int a = i;
    while (i < 256 && lut[i] != 0) ++i;
    if (out.count < kMaxClutRuns) {
      const std::size_t k = static_cast<std::size_t>(out.count);
      out.lower[k] = clut_boundary_weights(a);
      out.upper[k] = clut_boundary_weights(i);
      out.lower_e[k] = a & 1;
      out.upper_e[k] = i & 1;
    }
    ++out.count;
  }
  return out;
}

/// Byte k of kMaskBytes[m] is 255 when bit k of m is set, else 0 (8-pixel mask rows).
[[nodiscard]] constexpr std::array<std::uint64_t, 256> make_mask_bytes() noexcept {
  std::array<std::uint64_t, 256> t{};
  for (int m = 0; m < 256; ++m) {
    std::uint64_t x = 0;
    for (int k = 0; k < 8; ++k)
      if ((m >> k) & 1) x |= std::uint64_t{0xFF} << (8 * k);
    t[static_cast<std::size_t>(m)] = x;
  }
  return t;
}
inline constexpr std::array<std::uint64_t, 256> kMaskBytes = make_mask_bytes();

#if defined(PFOLLOW_HAVE_AVX2_KERNELS)

/// pshufb control putting bytes (o1, o2, o0, zero) of pixel k (bytes 3k..3k+2 of a 128-bit lane)
/// into dword k (k = 0..3): pmaddubsw with ones then gives the 16-bit pair (c1 + c2, c0).
[[nodiscard]] inline __m128i clut_pair_shuffle(int o0, int o1, int o2) noexcept {
  const auto c = [](int x) { return static_cast<char>(x); };
  return _mm_setr_epi8(c(o1), c(o2), c(o0), -1, c(o1 + 3), c(o2 + 3), c(o0 + 3), -1, c(o1 + 6),
                       c(o2 + 6), c(o0 + 6), -1, c(o1 + 9), c(o2 + 9), c(o0 + 9), -1);
}

/// Where one step of the AVX2 threshold kernel finds its 8 pixels in the 32 bytes it loads:
/// vpermd puts the 16 bytes holding pixels 4h .. 4h + 3 into 128-bit lane h (steps whose pixels
/// already sit in their lanes skip it), then pshufb builds dword k from the bytes (B, G, R, B) of
/// pixel k (zeros for a pixel that is not there: black, hence background).
struct ClutAvx2Step {
  __m256i perm, shuf;
};

/// The step whose pixel k starts at byte offset[k] of the loaded 32 bytes (offset[k] < 0: no
/// pixel k; the others ascending by 3, within 0 .. 29). RO, GO, BO: the channel offsets. in_lane:
/// pixels 4h .. 4h + 3 lie in bytes 16h .. 16h + 15 (perm is then the identity).
PFOLLOW_TARGET_AVX2 inline ClutAvx2Step clut_avx2_step(const std::array<int, 8>& offset, int ro,
                                                       int go, int bo,
                                                       bool in_lane = false) noexcept {
  alignas(32) std::int32_t perm[8];
  alignas(32) std::int8_t shuf[32];
  for (int h = 0; h < 2; ++h) {
    int first = -1;
    for (int k = 4 * h; k < 4 * h + 4 && first < 0; ++k)
      if (offset[static_cast<std::size_t>(k)] >= 0) first = offset[static_cast<std::size_t>(k)];
    const int q = in_lane ? 4 * h : first < 0 ? 0 : first / 4;  // the lane's first dword
    for (int d = 0; d < 4; ++d) perm[4 * h + d] = std::min(q + d, 7);
    for (int k = 4 * h; k < 4 * h + 4; ++k) {
      const int o = offset[static_cast<std::size_t>(k)];
      const int channel[4] = {bo, go, ro, bo};
      for (int c = 0; c < 4; ++c)
        shuf[4 * k + c] = static_cast<std::int8_t>(o < 0 ? -1 : o + channel[c] - 4 * q);
    }
  }
  return {_mm256_load_si256(reinterpret_cast<const __m256i*>(perm)),
          _mm256_load_si256(reinterpret_cast<const __m256i*>(shuf))};
}

/// Constants of the AVX2 threshold kernel: pmaddubsw weights turning the bytes (B, G, R, B) into
/// the 16-bit pairs (G + B, R) and (G, R + B); per run boundary the pmaddwd weights (the g ones
/// with their words swapped); the 16-bit thresholds e - 1 and min_sum - 1.
struct ClutAvx2Consts {
  __m256i pick_r, pick_g, ones16, min_minus_1;
  __m256i r_lo[kMaxClutRuns], r_hi[kMaxClutRuns], g_lo[kMaxClutRuns], g_hi[kMaxClutRuns];
  __m256i r_lo_e[kMaxClutRuns], r_hi_e[kMaxClutRuns], g_lo_e[kMaxClutRuns],
      g_hi_e[kMaxClutRuns];  // e - 1
};

/// The 16-bit pairs of one step of 8 pixels: (G + B, R) and (G, R + B) in dword k = pixel k.
struct ClutAvx2Pairs {
  __m256i wr, wg;
};

/// The pairs of the 8 pixels of one step from its 32 loaded bytes. Permute false: s.perm is the
/// identity.
template <bool Permute>
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline ClutAvx2Pairs clut8_pairs_avx2(
    __m256i v, const ClutAvx2Step& s, const ClutAvx2Consts& k) noexcept {
  if constexpr (Permute) v = _mm256_permutevar8x32_epi32(v, s.perm);
  const __m256i x = _mm256_shuffle_epi8(v, s.shuf);
  return {_mm256_maddubs_epi16(x, k.pick_r), _mm256_maddubs_epi16(x, k.pick_g)};
}

/// x >= e for the pmaddwd values of steps a and b with weights w, packed to int16 (packssdw
/// saturates: the sign and the values 0 and 1 are kept, so the test is that of the int32 values):
/// all ones per 16-bit lane.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i clut_ge16_avx2(
    __m256i a, __m256i b, __m256i weights, __m256i e_minus_1) noexcept {
  return _mm256_cmpgt_epi16(
      _mm256_packs_epi32(_mm256_madd_epi16(a, weights), _mm256_madd_epi16(b, weights)), e_minus_1);
}

/// Target mask of the 16 pixels of two steps a and b: all ones per 16-bit lane. Lane 8 h + m
/// holds pixel 4 h + m of a (m < 4) or pixel 4 h + m - 4 of b (m >= 4), i.e. column 16 T + k with
/// k = 4 h + m (+ 4 when m >= 4) for the steps 2 T and 2 T + 1.
template <int NR, int NG>
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i clut16_hits_avx2(
    const ClutAvx2Pairs& a, const ClutAvx2Pairs& b, const ClutAvx2Consts& k) noexcept {
  const __m256i fg = clut_ge16_avx2(a.wr, b.wr, k.ones16, k.min_minus_1);  // S >= min_sum
  __m256i in_r = _mm256_andnot_si256(clut_ge16_avx2(a.wr, b.wr, k.r_hi[0], k.r_hi_e[0]),
                                     clut_ge16_avx2(a.wr, b.wr, k.r_lo[0], k.r_lo_e[0]));
  if constexpr (NR == 2)
    in_r = _mm256_or_si256(in_r,
                           _mm256_andnot_si256(clut_ge16_avx2(a.wr, b.wr, k.r_hi[1], k.r_hi_e[1]),
                                               clut_ge16_avx2(a.wr, b.wr, k.r_lo[1], k.r_lo_e[1])));
  __m256i in_g = _mm256_andnot_si256(clut_ge16_avx2(a.wg, b.wg, k.g_hi[0], k.g_hi_e[0]),
                                     clut_ge16_avx2(a.wg, b.wg, k.g_lo[0], k.g_lo_e[0]));
  if constexpr (NG == 2)
    in_g = _mm256_or_si256(in_g,
                           _mm256_andnot_si256(clut_ge16_avx2(a.wg, b.wg, k.g_hi[1], k.g_hi_e[1]),
                                               clut_ge16_avx2(a.wg, b.wg, k.g_lo[1], k.g_lo_e[1])));
  return _mm256_and_si256(fg, _mm256_and_si256(in_r, in_g));
}

/// Double steps (16 pixels) per segment of clut_scan_avx2_runs: the running sums of a segment of
/// n double steps reach n (n + 1) (n + 2) / 6 per lane, below 2^15 for n <= 57.
inline constexpr int kClutAvx2SegmentSteps = 57;

/// Sum of the 8 int32 lanes of x, each read as unsigned, in int64.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline std::int64_t clut_hsum_u32_avx2(
    __m256i x) noexcept {
  const __m256i s = _mm256_add_epi64(_mm256_cvtepu32_epi64(_mm256_castsi256_si128(x)),
                                     _mm256_cvtepu32_epi64(_mm256_extracti128_si256(x, 1)));
  const __m128i t = _mm_add_epi64(_mm256_castsi256_si128(s), _mm256_extracti128_si256(s, 1));
  return _mm_cvtsi128_si64(_mm_add_epi64(t, _mm_unpackhi_epi64(t, t)));
}

/// Sum of the 8 int32 lanes of x (non-negative, total below 2^31).
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline int clut_hsum_small_avx2(
    __m256i x) noexcept {
  __m128i t = _mm_add_epi32(_mm256_castsi256_si128(x), _mm256_extracti128_si256(x, 1));
  t = _mm_add_epi32(t, _mm_unpackhi_epi64(t, t));
  t = _mm_add_epi32(t, _mm_srli_epi64(t, 32));
  return _mm_cvtsi128_si32(t);
}

/// Lane sums of segments of clut_scan_avx2_runs, reduced by pmaddwd with the lane weights 1, k and
/// k^2 (k the lane's column in its double step): C = sum of the hit counts, kc = sum of k C, kkc =
/// sum of k^2 C, d1 = sum of D1, kd1 = sum of k D1, d2 = sum of D2 (int32 lanes).
struct ClutAvx2Sums {
  __m256i c, kc, kkc, d1, kd1, d2;
};

/// Adds a segment's 16-bit running sums (count c, r1, r2) to s; returns the segment's hits.
template <bool SecondMoments>
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i clut_add_segment_avx2(
    ClutAvx2Sums& s, __m256i c, __m256i r1, __m256i r2, __m256i ones16, __m256i lane_k,
    __m256i lane_kk) noexcept {
  const __m256i count = _mm256_madd_epi16(c, ones16);
  s.c = _mm256_add_epi32(s.c, count);
  s.kc = _mm256_add_epi32(s.kc, _mm256_madd_epi16(c, lane_k));
  s.d1 = _mm256_add_epi32(s.d1, _mm256_madd_epi16(r1, ones16));
  if constexpr (SecondMoments) {
    s.kkc = _mm256_add_epi32(s.kkc, _mm256_madd_epi16(c, lane_kk));
    s.kd1 = _mm256_add_epi32(s.kd1, _mm256_madd_epi16(r1, lane_k));
    s.d2 = _mm256_add_epi32(s.d2, _mm256_madd_epi16(r2, ones16));
  }
  return count;
}

/// The column sums of segments of n double steps (16 pixels each) from the lane sums of
/// clut_flush_avx2 / clut_flush_sse41 (the algebra there), added to sum_i and (SecondMoments)
/// sum_ii.
template <bool SecondMoments>
inline void clut_add_segments(int n, std::int64_t c0, std::int64_t c, std::int64_t kc,
                              std::int64_t d1, std::int64_t kkc, std::int64_t kd1, std::int64_t d2,
                              std::int64_t& sum_i, std::int64_t& sum_ii) noexcept {
  const std::int64_t m = n;
  const std::int64_t s1 = 16 * m * c + kc - 16 * d1;
  sum_i += s1 + c0 * c;
  if constexpr (SecondMoments) {
    const std::int64_t s2 =
        256 * m * m * c + 32 * m * kc + kkc - (512 * m + 256) * d1 - 32 * kd1 + 512 * d2;
    sum_ii += s2 + 2 * c0 * s1 + c0 * c0 * c;
  }
}

/// Adds segments of n double steps each, starting at column c0 (0 for a group of rows), to the
/// window-local column sums and clears s. Per lane k, over the hits with double step t and
/// d = n - t, column x = 16 t + k: sum x = (16 n + k) C - 16 D1 and
/// sum x^2 = (16 n + k)^2 C - (512 n + 256 + 32 k) D1 + 512 D2 (D2 = sum d (d + 1) / 2).
template <bool SecondMoments>
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline void clut_flush_avx2(
    ClutAvx2Sums& s, int n, std::int64_t c0, std::int64_t& sum_i, std::int64_t& sum_ii) noexcept {
  const std::int64_t c = clut_hsum_u32_avx2(s.c);
  const std::int64_t kc = clut_hsum_u32_avx2(s.kc);
  const std::int64_t d1 = clut_hsum_u32_avx2(s.d1);
  if constexpr (SecondMoments)
    clut_add_segments<true>(n, c0, c, kc, d1, clut_hsum_u32_avx2(s.kkc), clut_hsum_u32_avx2(s.kd1),
                            clut_hsum_u32_avx2(s.d2), sum_i, sum_ii);
  else
    clut_add_segments<false>(n, c0, c, kc, d1, 0, 0, 0, sum_i, sum_ii);
  s = ClutAvx2Sums{_mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256(),
                   _mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256()};
}

/// Where clut_scan_avx2_runs finds the steps of a row (see there).
struct ClutAvx2Row {
  ClutAvx2Step head, main, tail[2];
  int n = 0;           ///< steps per row
  int main_steps = 0;  ///< steps 1 .. main_steps - 1 load at byte 24 t - 4
  bool narrow = false;
};

/// The pairs of step t of a row (row: its first byte; tail: its last 32 bytes, or the padded copy
/// of a narrow row): zero, hence background, for t >= n.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline ClutAvx2Pairs clut_pairs_at_avx2(
    int t, const std::uint8_t* row, const std::uint8_t* tail, const ClutAvx2Row& r,
    const ClutAvx2Consts& k) noexcept {
  if (t == 0 && !r.narrow)
    return clut8_pairs_avx2<true>(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(row)), r.head,
                                  k);
  if (t < r.main_steps)
    return clut8_pairs_avx2<false>(
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + 24 * t - 4)), r.main, k);
  if (t < r.n) {
    const int q = t - r.main_steps;
    return clut8_pairs_avx2<true>(
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tail + (r.narrow ? 24 * q : 0))),
        r.tail[q], k);
  }
  return {_mm256_setzero_si256(), _mm256_setzero_si256()};
}

/// Writes the mask bytes of a double step (16 pixels at m, `valid` of them: 1..16).
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline void clut_store_mask_avx2(
    std::uint8_t* m, __m256i hit, int valid) noexcept {
  // Bytes of lane h: columns 4 h .. 4 h + 3, then 8 + 4 h .. 8 + 4 h + 3.
  const __m256i b = _mm256_packs_epi16(hit, hit);
  const __m128i cols = _mm256_castsi256_si128(
      _mm256_permutevar8x32_epi32(b, _mm256_setr_epi32(0, 4, 1, 5, 0, 0, 0, 0)));
  if (valid == 16) {
    _mm_storeu_si128(reinterpret_cast<__m128i*>(m), cols);
  } else {
    alignas(16) std::uint8_t t[16];
    _mm_store_si128(reinterpret_cast<__m128i*>(t), cols);
    for (int i = 0; i < valid; ++i) m[i] = t[i];
  }
}

/// Threshold kernel, 16 pixels a double step (AVX2 only: no AVX-512 instruction). Per step of 8
/// pixels: one 32-byte load and pshufb give per pixel the bytes (B, G, R, B); two pmaddubsw make
/// the pairs (G + B, R) and (G, R + B); one pmaddwd per run boundary gives D_a and one S. Two
/// steps' int32 values are packed to int16 (packssdw saturates: the sign and 0, 1 are kept) and
/// compared 16 lanes at a time. Loads: step 0 at the row's first byte with vpermd, steps 1 ..
/// main_steps - 1 at byte 24 t - 4 (pixels 0-3 and 4-7 already in the low and high 128-bit lanes),
/// the last 1 or 2 steps from the row's last 32 bytes with a vpermd / pshufb pair per step computed
/// once per call that keeps each pixel in its lane and zeroes missing pixels (black = background):
/// no per-row copy, no load past the row (rows under 11 pixels go through a zero-padded copy).
/// Column sums without a horizontal reduction per step: lane k of double step t holds column
/// x = 16 t + k of its segment (at most kClutAvx2SegmentSteps double steps); per lane c counts the
/// hits, r1 += c and r2 += r1 after every double step (r1 = sum d, r2 = sum d (d + 1) / 2 over the
/// hits, d = n - t), int16 exactly. At a segment's end pmaddwd with the lane weights 1, k, k^2
/// adds them to int32 sums (clut_add_segment_avx2), reduced to int64 once per group of rows
/// (clut_flush_avx2; a group keeps every int32 lane below 2^31) or once per segment of a wider
/// row; the row count is one reduction per row. SecondMoments false: sum_uu and sum_vv are 0.
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG, bool SecondMoments = true>
[[nodiscard]] PFOLLOW_TARGET_AVX2 inline ClutSums clut_scan_avx2_runs(
    const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w, int min_sum,
    const ClutRuns& runs_r, const ClutRuns& runs_g, std::uint8_t* mask,
    std::ptrdiff_t mask_stride) noexcept {
  const auto swap_words = [](std::int32_t x) {
    const std::uint32_t u = static_cast<std::uint32_t>(x);
    return static_cast<std::int32_t>((u >> 16) | (u << 16));
  };
  const auto e16 = [](int e) { return static_cast<std::int16_t>(e - 1); };
  ClutAvx2Consts k;
  k.pick_r = _mm256_set1_epi32(0x00010101);  // bytes (1, 1, 1, 0)
  k.pick_g = _mm256_set1_epi32(0x01010100);  // bytes (0, 1, 1, 1)
  k.ones16 = _mm256_set1_epi16(1);
  // S <= 765: a larger threshold selects nothing, as 766 does.
  k.min_minus_1 = _mm256_set1_epi16(e16(std::min(min_sum, 766)));
  for (int q = 0; q < kMaxClutRuns; ++q) {
    const std::size_t u = static_cast<std::size_t>(q);
    k.r_lo[q] = _mm256_set1_epi32(runs_r.lower[u]);
    k.r_hi[q] = _mm256_set1_epi32(runs_r.upper[u]);
    k.g_lo[q] = _mm256_set1_epi32(swap_words(runs_g.lower[u]));
    k.g_hi[q] = _mm256_set1_epi32(swap_words(runs_g.upper[u]));
    k.r_lo_e[q] = _mm256_set1_epi16(e16(runs_r.lower_e[u]));
    k.r_hi_e[q] = _mm256_set1_epi16(e16(runs_r.upper_e[u]));
    k.g_lo_e[q] = _mm256_set1_epi16(e16(runs_g.lower_e[u]));
    k.g_hi_e[q] = _mm256_set1_epi16(e16(runs_g.upper_e[u]));
  }
  const int width = w.width;
  ClutAvx2Row r;
  r.n = (width + 7) / 8;
  r.narrow = width < 11;  // the row's last 32 bytes would start before it
  r.main_steps = r.narrow ? 0 : (3 * width - 28) / 24 + 1;
  const std::ptrdiff_t last32 = r.narrow ? 0 : 3 * static_cast<std::ptrdiff_t>(width) - 32;
  std::array<int, 8> offset{};
  for (int p = 0; p < 8; ++p) offset[static_cast<std::size_t>(p)] = 3 * p;
  r.head = clut_avx2_step(offset, RO, GO, BO);
  for (int p = 0; p < 8; ++p) offset[static_cast<std::size_t>(p)] = 4 + 3 * p;
  r.main = clut_avx2_step(offset, RO, GO, BO, true);
  r.tail[0] = r.tail[1] = r.head;
  if (!r.narrow) {
    for (int q = 0; q < r.n - r.main_steps; ++q) {
      for (int p = 0; p < 8; ++p) {
        const int col = 8 * (r.main_steps + q) + p;
        offset[static_cast<std::size_t>(p)] = col < width ? 3 * col - static_cast<int>(last32) : -1;
      }
      r.tail[q] = clut_avx2_step(offset, RO, GO, BO);
    }
  }
  alignas(32) std::uint8_t padded[64] = {};  // a narrow row, then zeros (black = background)
  const int n2 = (r.n + 1) / 2;              // double steps per row
  const bool one_segment = n2 <= kClutAvx2SegmentSteps;
  // A row adds to an int32 lane (two 16-bit lanes, k + k' <= 29, k^2 + k'^2 <= 421) at most
  // 421 n2 (k^2 C), 29 n2 (n2 + 1) / 2 (k D1) or n2 (n2 + 1) (n2 + 2) / 3 (D2): a group of rows
  // keeps every lane below 2^31.
  const std::int64_t m2 = n2;
  const std::int64_t per_row =
      std::max({450 * m2, 15 * m2 * (m2 + 1), m2 * (m2 + 1) * (m2 + 2) / 3});
  const int rows_per_group =
      one_segment ? static_cast<int>(((std::int64_t{1} << 31) - 1) / per_row) : 1;
  // Lane 8 h + m: k = 4 h + m, + 4 for m >= 4.
  const __m256i lane_k = _mm256_setr_epi16(0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7, 12, 13, 14, 15);
  const __m256i lane_kk = _mm256_mullo_epi16(lane_k, lane_k);
  ClutSums acc;
  std::int64_t sum_i = 0;   // window-local columns
  std::int64_t sum_ii = 0;  // and their squares
  const __m256i zero = _mm256_setzero_si256();
  ClutAvx2Sums g{zero, zero, zero, zero, zero, zero};
  int group_rows = 0;
  // Double steps 1 .. main_end - 1 have two main steps.
  const int main_end = std::max(1, r.main_steps / 2);
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* row =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    const std::uint8_t* tail = row + last32;
    if (r.narrow) {
      __builtin_memcpy(padded, row, static_cast<std::size_t>(3 * width));
      tail = padded;
    }
    std::int64_t row_count = 0;
    for (int s0 = 0; s0 < n2; s0 += kClutAvx2SegmentSteps) {
      const int s1 = std::min(n2, s0 + kClutAvx2SegmentSteps);
      __m256i c = zero;
      __m256i r1 = zero;
      __m256i r2 = zero;
      int t = s0;
      for (; t < s1; ++t) {
        __m256i hit;
        if (t >= 1 && t < main_end) {
          const std::uint8_t* p = row + 48 * t - 4;
          hit = clut16_hits_avx2<NR, NG>(
              clut8_pairs_avx2<false>(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)),
                                      r.main, k),
              clut8_pairs_avx2<false>(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 24)),
                                      r.main, k),
              k);
        } else {
          hit = clut16_hits_avx2<NR, NG>(clut_pairs_at_avx2(2 * t, row, tail, r, k),
                                         clut_pairs_at_avx2(2 * t + 1, row, tail, r, k), k);
        }
        c = _mm256_sub_epi16(c, hit);
        r1 = _mm256_add_epi16(r1, c);
        if constexpr (SecondMoments) r2 = _mm256_add_epi16(r2, r1);
        if constexpr (WriteMask)
          clut_store_mask_avx2(m + 16 * t, hit, std::min(16, width - 16 * t));
      }
      const __m256i count =
          clut_add_segment_avx2<SecondMoments>(g, c, r1, r2, k.ones16, lane_k, lane_kk);
      const std::int64_t seg_count = clut_hsum_small_avx2(count);
      row_count += seg_count;
      if (!one_segment)
        clut_flush_avx2<SecondMoments>(g, s1 - s0, 16 * std::int64_t{s0}, sum_i, sum_ii);
    }
    if (one_segment && (++group_rows == rows_per_group || j + 1 == w.height)) {
      clut_flush_avx2<SecondMoments>(g, n2, 0, sum_i, sum_ii);
      group_rows = 0;
    }
    const std::int64_t y = v;
    acc.count += row_count;
    acc.sum_v += y * row_count;
    if constexpr (SecondMoments) acc.sum_vv += y * y * row_count;
  }
  const std::int64_t x = w.x;
  acc.sum_u = sum_i + x * acc.count;
  if constexpr (SecondMoments) acc.sum_uu = sum_ii + 2 * x * sum_i + x * x * acc.count;
  return acc;
}

#endif  // PFOLLOW_HAVE_AVX2_KERNELS

#if defined(PFOLLOW_HAVE_SSE41_KERNELS)

/// Double steps (16 pixels) per segment of clut_scan_sse41_runs: the running sums of a segment of
/// n double steps reach n (n + 1) (n + 2) / 6 per lane, below 2^15 for n <= 57.
inline constexpr int kClutSse41SegmentSteps = 57;

/// pshufb control of the SSE4.1 threshold kernel: dword k gets the bytes (B, G, R, B) of pixel k,
/// whose bytes start at byte base + 3 k of the 16 loaded ones (k = 0..3).
PFOLLOW_TARGET_SSE41 inline __m128i clut_sse41_shuffle(int base, int ro, int go, int bo) noexcept {
  alignas(16) std::int8_t s[16];
  for (int p = 0; p < 4; ++p) {
    const int o = base + 3 * p;
    const int channel[4] = {bo, go, ro, bo};
    for (int c = 0; c < 4; ++c) s[4 * p + c] = static_cast<std::int8_t>(o + channel[c]);
  }
  return _mm_load_si128(reinterpret_cast<const __m128i*>(s));
}

/// Constants of the SSE4.1 threshold kernel, as those of the AVX2 one (ClutAvx2Consts) in 128 bits,
/// with the pshufb controls for pixels at bytes 0 .. 11 (sh0) and 4 .. 15 (sh4) of a load.
struct ClutSse41Consts {
  __m128i sh0, sh4, pick_r, pick_g, ones16, min_minus_1;
  __m128i r_lo[kMaxClutRuns], r_hi[kMaxClutRuns], g_lo[kMaxClutRuns], g_hi[kMaxClutRuns];
  __m128i r_lo_e[kMaxClutRuns], r_hi_e[kMaxClutRuns], g_lo_e[kMaxClutRuns],
      g_hi_e[kMaxClutRuns];  // e - 1
};

/// The 16-bit pairs (G + B, R) and (G, R + B) of 4 pixels, dword k = pixel k.
struct ClutSse41Pairs {
  __m128i wr, wg;
};

PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline ClutSse41Pairs clut4_pairs_sse41(
    __m128i v, __m128i shuf, const ClutSse41Consts& k) noexcept {
  const __m128i x = _mm_shuffle_epi8(v, shuf);
  return {_mm_maddubs_epi16(x, k.pick_r), _mm_maddubs_epi16(x, k.pick_g)};
}

/// x >= e for the pmaddwd values of the 4-pixel groups a and b with weights w, packed to int16
/// (packssdw saturates: the sign and 0, 1 are kept): all ones per 16-bit lane.
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline __m128i clut_ge16_sse41(
    __m128i a, __m128i b, __m128i weights, __m128i e_minus_1) noexcept {
  return _mm_cmpgt_epi16(_mm_packs_epi32(_mm_madd_epi16(a, weights), _mm_madd_epi16(b, weights)),
                         e_minus_1);
}

/// Target mask of 8 pixels (a: pixels 0..3, b: pixels 4..7): all ones per 16-bit lane, lane k =
/// pixel k.
template <int NR, int NG>
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline __m128i clut8_hits_sse41(
    const ClutSse41Pairs& a, const ClutSse41Pairs& b, const ClutSse41Consts& k) noexcept {
  const __m128i fg = clut_ge16_sse41(a.wr, b.wr, k.ones16, k.min_minus_1);  // S >= min_sum
  __m128i in_r = _mm_andnot_si128(clut_ge16_sse41(a.wr, b.wr, k.r_hi[0], k.r_hi_e[0]),
                                  clut_ge16_sse41(a.wr, b.wr, k.r_lo[0], k.r_lo_e[0]));
  if constexpr (NR == 2)
    in_r =
        _mm_or_si128(in_r, _mm_andnot_si128(clut_ge16_sse41(a.wr, b.wr, k.r_hi[1], k.r_hi_e[1]),
                                            clut_ge16_sse41(a.wr, b.wr, k.r_lo[1], k.r_lo_e[1])));
  __m128i in_g = _mm_andnot_si128(clut_ge16_sse41(a.wg, b.wg, k.g_hi[0], k.g_hi_e[0]),
                                  clut_ge16_sse41(a.wg, b.wg, k.g_lo[0], k.g_lo_e[0]));
  if constexpr (NG == 2)
    in_g =
        _mm_or_si128(in_g, _mm_andnot_si128(clut_ge16_sse41(a.wg, b.wg, k.g_hi[1], k.g_hi_e[1]),
                                            clut_ge16_sse41(a.wg, b.wg, k.g_lo[1], k.g_lo_e[1])));
  return _mm_and_si128(fg, _mm_and_si128(in_r, in_g));
}

/// Target masks of the 16 pixels at p (48 bytes read): lo = pixels 0..7, hi = pixels 8..15. Three
/// loads; palignr brings pixels 4..7 and 8..11 to bytes 0..11, pixels 12..15 are bytes 4..15 of
/// the third load.
template <int NR, int NG>
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline void clut16_hits_sse41(
    const std::uint8_t* p, const ClutSse41Consts& k, __m128i& lo, __m128i& hi) noexcept {
  const __m128i v0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i v1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16));
  const __m128i v2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32));
  lo = clut8_hits_sse41<NR, NG>(clut4_pairs_sse41(v0, k.sh0, k),
                                clut4_pairs_sse41(_mm_alignr_epi8(v1, v0, 12), k.sh0, k), k);
  hi = clut8_hits_sse41<NR, NG>(clut4_pairs_sse41(_mm_alignr_epi8(v2, v1, 8), k.sh0, k),
                                clut4_pairs_sse41(v2, k.sh4, k), k);
}

/// Sum of the 4 int32 lanes of x, each read as unsigned, in int64.
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline std::int64_t clut_hsum_u32_sse41(
    __m128i x) noexcept {
  const __m128i s = _mm_add_epi64(_mm_cvtepu32_epi64(x), _mm_cvtepu32_epi64(_mm_srli_si128(x, 8)));
  return _mm_cvtsi128_si64(_mm_add_epi64(s, _mm_unpackhi_epi64(s, s)));
}

/// Sum of the 4 int32 lanes of x (non-negative, total below 2^31).
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline int clut_hsum_small_sse41(
    __m128i x) noexcept {
  const __m128i t = _mm_add_epi32(x, _mm_unpackhi_epi64(x, x));
  return _mm_cvtsi128_si32(_mm_add_epi32(t, _mm_srli_epi64(t, 32)));
}

/// Lane sums of segments of clut_scan_sse41_runs, as ClutAvx2Sums (int32 lanes).
struct ClutSse41Sums {
  __m128i c, kc, kkc, d1, kd1, d2;
};

/// Adds a segment's 16-bit running sums of the low (columns 0..7 of a double step) and high
/// (8..15) halves to s; returns the segment's hits per int32 lane.
template <bool SecondMoments>
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline __m128i clut_add_segment_sse41(
    ClutSse41Sums& s, const __m128i (&c)[2], const __m128i (&r1)[2], const __m128i (&r2)[2],
    __m128i ones16, const __m128i (&lane_k)[2], const __m128i (&lane_kk)[2]) noexcept {
  const __m128i count = _mm_add_epi32(_mm_madd_epi16(c[0], ones16), _mm_madd_epi16(c[1], ones16));
  s.c = _mm_add_epi32(s.c, count);
  s.kc = _mm_add_epi32(
      s.kc, _mm_add_epi32(_mm_madd_epi16(c[0], lane_k[0]), _mm_madd_epi16(c[1], lane_k[1])));
  s.d1 = _mm_add_epi32(s.d1,
                       _mm_add_epi32(_mm_madd_epi16(r1[0], ones16), _mm_madd_epi16(r1[1], ones16)));
  if constexpr (SecondMoments) {
    s.kkc = _mm_add_epi32(
        s.kkc, _mm_add_epi32(_mm_madd_epi16(c[0], lane_kk[0]), _mm_madd_epi16(c[1], lane_kk[1])));
    s.kd1 = _mm_add_epi32(
        s.kd1, _mm_add_epi32(_mm_madd_epi16(r1[0], lane_k[0]), _mm_madd_epi16(r1[1], lane_k[1])));
    s.d2 = _mm_add_epi32(
        s.d2, _mm_add_epi32(_mm_madd_epi16(r2[0], ones16), _mm_madd_epi16(r2[1], ones16)));
  }
  return count;
}

/// clut_flush_avx2 for the SSE4.1 lane sums (same algebra: lane k of double step t is column
/// 16 t + k of its segment).
template <bool SecondMoments>
PFOLLOW_TARGET_SSE41 __attribute__((always_inline)) inline void clut_flush_sse41(
    ClutSse41Sums& s, int n, std::int64_t c0, std::int64_t& sum_i, std::int64_t& sum_ii) noexcept {
  const std::int64_t c = clut_hsum_u32_sse41(s.c);
  const std::int64_t kc = clut_hsum_u32_sse41(s.kc);
  const std::int64_t d1 = clut_hsum_u32_sse41(s.d1);
  if constexpr (SecondMoments)
    clut_add_segments<true>(n, c0, c, kc, d1, clut_hsum_u32_sse41(s.kkc),
                            clut_hsum_u32_sse41(s.kd1), clut_hsum_u32_sse41(s.d2), sum_i, sum_ii);
  else
    clut_add_segments<false>(n, c0, c, kc, d1, 0, 0, 0, sum_i, sum_ii);
  const __m128i zero = _mm_setzero_si128();
  s = ClutSse41Sums{zero, zero, zero, zero, zero, zero};
}

/// Threshold kernel, SSSE3 + SSE4.1 only (no AVX instruction): the AVX2 kernel in 128 bits.
/// A double step is 16 pixels (48 bytes): three loads, two palignr, and per 4 pixels one pshufb
/// (bytes (B, G, R, B) per pixel) and two pmaddubsw (pairs (G + B, R) and (G, R + B)); per run
/// boundary one pmaddwd per 4 pixels gives D_a (and one S), packed to int16 (packssdw saturates:
/// the sign and 0, 1 are kept) and compared 8 lanes at a time. The last 1..15 pixels of a row go
/// through a zero-padded copy (black = background): no load past the row. Column sums as in
/// clut_scan_avx2_runs: per 16-bit lane (lane k of the low half is column 16 t + k, of the high
/// half 16 t + 8 + k) c counts the hits, r1 += c and r2 += r1 after every double step, int16
/// exactly over a segment of at most kClutSse41SegmentSteps double steps; pmaddwd with the lane
/// weights 1, k, k^2 at a segment's end, reduced to int64 once per group of rows or per segment
/// of a wider row. SecondMoments false: sum_uu and sum_vv are 0.
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG, bool SecondMoments = true>
[[nodiscard]] PFOLLOW_TARGET_SSE41 inline ClutSums clut_scan_sse41_runs(
    const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w, int min_sum,
    const ClutRuns& runs_r, const ClutRuns& runs_g, std::uint8_t* mask,
    std::ptrdiff_t mask_stride) noexcept {
  const auto swap_words = [](std::int32_t x) {
    const std::uint32_t u = static_cast<std::uint32_t>(x);
    return static_cast<std::int32_t>((u >> 16) | (u << 16));
  };
  const auto e16 = [](int e) { return static_cast<std::int16_t>(e - 1); };
  ClutSse41Consts k;
  k.sh0 = clut_sse41_shuffle(0, RO, GO, BO);
  k.sh4 = clut_sse41_shuffle(4, RO, GO, BO);
  k.pick_r = _mm_set1_epi32(0x00010101);  // bytes (1, 1, 1, 0)
  k.pick_g = _mm_set1_epi32(0x01010100);  // bytes (0, 1, 1, 1)
  k.ones16 = _mm_set1_epi16(1);
  // S <= 765: a larger threshold selects nothing, as 766 does.
  k.min_minus_1 = _mm_set1_epi16(e16(std::min(min_sum, 766)));
  for (int q = 0; q < kMaxClutRuns; ++q) {
    const std::size_t u = static_cast<std::size_t>(q);
    k.r_lo[q] = _mm_set1_epi32(runs_r.lower[u]);
    k.r_hi[q] = _mm_set1_epi32(runs_r.upper[u]);
    k.g_lo[q] = _mm_set1_epi32(swap_words(runs_g.lower[u]));
    k.g_hi[q] = _mm_set1_epi32(swap_words(runs_g.upper[u]));
    k.r_lo_e[q] = _mm_set1_epi16(e16(runs_r.lower_e[u]));
    k.r_hi_e[q] = _mm_set1_epi16(e16(runs_r.upper_e[u]));
    k.g_lo_e[q] = _mm_set1_epi16(e16(runs_g.lower_e[u]));
    k.g_hi_e[q] = _mm_set1_epi16(e16(runs_g.upper_e[u]));
  }
  const int width = w.width;
  const int full = width / 16;         // double steps without a copy
  const int rest = width - 16 * full;  // pixels of the padded last double step (0..15)
  const int n2 = full + (rest > 0 ? 1 : 0);
  alignas(16) std::uint8_t padded[48] = {};  // the last pixels of a row, then zeros (background)
  const bool one_segment = n2 <= kClutSse41SegmentSteps;
  // A row adds to an int32 lane (four 16-bit lanes, columns {2 l, 2 l + 1, 8 + 2 l, 9 + 2 l}:
  // sum k <= 42, sum k^2 <= 506) at most 506 n2 (k^2 C), 21 n2 (n2 + 1) (k D1) or
  // 2 n2 (n2 + 1) (n2 + 2) / 3 (D2): a group of rows keeps every lane below 2^31.
  const std::int64_t m2 = n2;
  const std::int64_t per_row =
      std::max({506 * m2, 21 * m2 * (m2 + 1), (2 * m2 * (m2 + 1) * (m2 + 2) + 2) / 3});
  const int rows_per_group =
      one_segment ? static_cast<int>(((std::int64_t{1} << 31) - 1) / per_row) : 1;
  const __m128i lane_k[2] = {_mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7),
                             _mm_setr_epi16(8, 9, 10, 11, 12, 13, 14, 15)};
  const __m128i lane_kk[2] = {_mm_mullo_epi16(lane_k[0], lane_k[0]),
                              _mm_mullo_epi16(lane_k[1], lane_k[1])};
  ClutSums acc;
  std::int64_t sum_i = 0;   // window-local columns
  std::int64_t sum_ii = 0;  // and their squares
  const __m128i zero = _mm_setzero_si128();
  ClutSse41Sums g{zero, zero, zero, zero, zero, zero};
  int group_rows = 0;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* row =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    if (rest > 0)  // the bytes past 3 rest stay zero: every row has the same rest
      __builtin_memcpy(padded, row + 48 * static_cast<std::ptrdiff_t>(full),
                       static_cast<std::size_t>(3 * rest));
    std::int64_t row_count = 0;
    for (int s0 = 0; s0 < n2; s0 += kClutSse41SegmentSteps) {
      const int s1 = std::min(n2, s0 + kClutSse41SegmentSteps);
      __m128i c[2] = {zero, zero};
      __m128i r1[2] = {zero, zero};
      __m128i r2[2] = {zero, zero};
      for (int t = s0; t < s1; ++t) {
        const std::uint8_t* p = t < full ? row + 48 * static_cast<std::ptrdiff_t>(t) : padded;
        __m128i lo;
        __m128i hi;
        clut16_hits_sse41<NR, NG>(p, k, lo, hi);
        c[0] = _mm_sub_epi16(c[0], lo);
        c[1] = _mm_sub_epi16(c[1], hi);
        r1[0] = _mm_add_epi16(r1[0], c[0]);
        r1[1] = _mm_add_epi16(r1[1], c[1]);
        if constexpr (SecondMoments) {
          r2[0] = _mm_add_epi16(r2[0], r1[0]);
          r2[1] = _mm_add_epi16(r2[1], r1[1]);
        }
        if constexpr (WriteMask) {
          const __m128i bytes = _mm_packs_epi16(lo, hi);
          if (t < full) {
            _mm_storeu_si128(reinterpret_cast<__m128i*>(m + 16 * t), bytes);
          } else {
            alignas(16) std::uint8_t b[16];
            _mm_store_si128(reinterpret_cast<__m128i*>(b), bytes);
            for (int i = 0; i < rest; ++i) m[16 * t + i] = b[i];
          }
        }
      }
      const __m128i count =
          clut_add_segment_sse41<SecondMoments>(g, c, r1, r2, k.ones16, lane_k, lane_kk);
      row_count += clut_hsum_small_sse41(count);
      if (!one_segment)
        clut_flush_sse41<SecondMoments>(g, s1 - s0, 16 * std::int64_t{s0}, sum_i, sum_ii);
    }
    if (one_segment && (++group_rows == rows_per_group || j + 1 == w.height)) {
      clut_flush_sse41<SecondMoments>(g, n2, 0, sum_i, sum_ii);
      group_rows = 0;
    }
    const std::int64_t y = v;
    acc.count += row_count;
    acc.sum_v += y * row_count;
    if constexpr (SecondMoments) acc.sum_vv += y * y * row_count;
  }
  const std::int64_t x = w.x;
  acc.sum_u = sum_i + x * acc.count;
  if constexpr (SecondMoments) acc.sum_uu = sum_ii + 2 * x * sum_i + x * x * acc.count;
  return acc;
}

#endif  // PFOLLOW_HAVE_SSE41_KERNELS

#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
PFOLLOW_AVX512_WARNINGS_BEGIN

/// Constants of the AVX-512 threshold kernel.
struct ClutAvx512Consts {
  __m512i perm, sh_r, sh_g, ones8, ones16, neg_min_sum;
  __m512i r_lo[kMaxClutRuns], r_hi[kMaxClutRuns], g_lo[kMaxClutRuns], g_hi[kMaxClutRuns];
  __m512i r_lo_e[kMaxClutRuns], r_hi_e[kMaxClutRuns], g_lo_e[kMaxClutRuns],
      g_hi_e[kMaxClutRuns];  // -e
};

/// D_a - e_a per lane (negative: r8 < a) from the pair w = (G + B, R): one vpdpwssd.
PFOLLOW_TARGET_AVX512 __attribute__((always_inline)) inline __m512i clut_d_avx512(
    __m512i w, __m512i weights, __m512i minus_e) noexcept {
  return _mm512_dpwssd_epi32(minus_e, w, weights);
}

/// Classifies up to 16 pixels at p (only the bytes of `bytes` are read; bytes == 0: all 64 bytes
/// at p are read, 48 used): the target mask.
template <int NR, int NG>
PFOLLOW_TARGET_AVX512 __attribute__((always_inline)) inline __mmask16 clut16_avx512(
    const std::uint8_t* p, __mmask64 bytes, const ClutAvx512Consts& k) noexcept {
  // bytes == 0 (Full): a plain 64-byte load (p + 64 readable; bytes 48-63 are not used). A masked
  // load costs little from the cache but ~4x from memory (measured: a 640 x 480 frame out of the
  // last-level cache, 166 us masked against 37 us plain, Zen 4), so it is kept for row ends.
  __m512i v = bytes == 0 ? _mm512_loadu_si512(p) : _mm512_maskz_loadu_epi8(bytes, p);
  v = _mm512_permutexvar_epi32(k.perm, v);  // 128-bit lane l: pixels 4l .. 4l + 3
  const __m512i wr = _mm512_maddubs_epi16(_mm512_shuffle_epi8(v, k.sh_r), k.ones8);  // (G + B, R)
  const __m512i wg = _mm512_maddubs_epi16(_mm512_shuffle_epi8(v, k.sh_g), k.ones8);  // (R + B, G)
  const __m512i bg = _mm512_dpwssd_epi32(k.neg_min_sum, wr, k.ones16);  // S - min_sum < 0
  // Sign bits: lo < 0 means below the run, hi < 0 means not above it.
  __m512i in_r = _mm512_andnot_si512(clut_d_avx512(wr, k.r_lo[0], k.r_lo_e[0]),
                                     clut_d_avx512(wr, k.r_hi[0], k.r_hi_e[0]));
  if constexpr (NR == 2)
    in_r = _mm512_ternarylogic_epi32(in_r, clut_d_avx512(wr, k.r_lo[1], k.r_lo_e[1]),
                                     clut_d_avx512(wr, k.r_hi[1], k.r_hi_e[1]),
                                     0xF2);  // in_r | (~lo & hi)
  __m512i in_g = _mm512_andnot_si512(clut_d_avx512(wg, k.g_lo[0], k.g_lo_e[0]),
                                     clut_d_avx512(wg, k.g_hi[0], k.g_hi_e[0]));
  if constexpr (NG == 2)
    in_g = _mm512_ternarylogic_epi32(in_g, clut_d_avx512(wg, k.g_lo[1], k.g_lo_e[1]),
                                     clut_d_avx512(wg, k.g_hi[1], k.g_hi_e[1]), 0xF2);
  return _mm512_movepi32_mask(
      _mm512_ternarylogic_epi32(in_r, in_g, bg, 0x40));  // in_r & in_g & ~bg
}

/// Rows of n steps (n <= 256) per group of clut_scan_avx512_runs: the largest G >= 1 with
/// G S(n) < 2^31, S(n) = sum_{t < n} (16 t + 15)^2 (a lane's sum of squared columns, all hits).
[[nodiscard]] constexpr int clut_avx512_group_rows(int n) noexcept {
  const std::int64_t m = n;
  const std::int64_t s = 256 * (m - 1) * m * (2 * m - 1) / 6 + 240 * m * (m - 1) + 225 * m;
  return static_cast<int>(std::max<std::int64_t>(1, ((std::int64_t{1} << 31) - 1) / s));
}
static_assert(clut_avx512_group_rows(256) == 1 && clut_avx512_group_rows(40) == 380 &&
              clut_avx512_group_rows(10) == 22182);

/// Per-lane sums of the AVX-512 threshold kernel (see clut_scan_avx512_runs).
struct ClutAvx512Sums {
  __m512i count, d1, d2;  // of the current group
};

/// Adds a group's lane sums to the window-local column sums and clears them: a group of segments of
/// n steps each, starting at segment column c0 (a single segment; 0 for a group of rows) with
/// `count` target pixels (used only when c0 != 0). Per lane k, over the hits with segment-local
/// step t and d = n - t: sum t = n C - D1, sum t^2 = n^2 C - 2 n D1 + 2 D2 - D1, then x = 16 t + k.
PFOLLOW_TARGET_AVX512 __attribute__((always_inline)) inline void clut_flush_avx512(
    ClutAvx512Sums& g, __m512i lane_index, int n, std::int64_t c0, std::int64_t count,
    std::int64_t& sum_i, std::int64_t& sum_ii) noexcept {
  const __m512i vn = _mm512_set1_epi32(n);
  const __m512i st = _mm512_sub_epi32(_mm512_mullo_epi32(vn, g.count), g.d1);  // sum t
  const __m512i st2 = _mm512_add_epi32(
      _mm512_mullo_epi32(
          vn, _mm512_sub_epi32(_mm512_mullo_epi32(vn, g.count), _mm512_slli_epi32(g.d1, 1))),
      _mm512_sub_epi32(_mm512_slli_epi32(g.d2, 1), g.d1));  // sum t^2
  const __m512i sx =
      _mm512_add_epi32(_mm512_slli_epi32(st, 4), _mm512_mullo_epi32(lane_index, g.count));  // sum x
  const __m512i sx2 = _mm512_add_epi32(  // 256 sum t^2 + 32 k sum t + k^2 C
      _mm512_slli_epi32(st2, 8),
      _mm512_mullo_epi32(lane_index, _mm512_add_epi32(_mm512_slli_epi32(st, 5),
                                                      _mm512_mullo_epi32(lane_index, g.count))));
  const std::int64_t s1 = _mm512_reduce_add_epi64(
      _mm512_add_epi64(_mm512_cvtepu32_epi64(_mm512_castsi512_si256(sx)),
                       _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(sx, 1))));
  const std::int64_t s2 = _mm512_reduce_add_epi64(
      _mm512_add_epi64(_mm512_cvtepu32_epi64(_mm512_castsi512_si256(sx2)),
                       _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(sx2, 1))));
  sum_i += s1 + c0 * count;
  sum_ii += s2 + 2 * c0 * s1 + c0 * c0 * count;
  g.count = _mm512_setzero_si512();
  g.d1 = _mm512_setzero_si512();
  g.d2 = _mm512_setzero_si512();
}

template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
[[nodiscard]] PFOLLOW_TARGET_AVX512 inline ClutSums clut_scan_avx512_runs(
    const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w, int min_sum,
    const ClutRuns& runs_r, const ClutRuns& runs_g, std::uint8_t* mask,
    std::ptrdiff_t mask_stride) noexcept {
  ClutAvx512Consts k;
  k.perm = _mm512_setr_epi32(0, 1, 2, 3, 3, 4, 5, 6, 6, 7, 8, 9, 9, 10, 11, 12);
  k.sh_r = _mm512_broadcast_i32x4(clut_pair_shuffle(RO, GO, BO));
  k.sh_g = _mm512_broadcast_i32x4(clut_pair_shuffle(GO, RO, BO));
  k.ones8 = _mm512_set1_epi8(1);
  k.ones16 = _mm512_set1_epi16(1);
  k.neg_min_sum = _mm512_set1_epi32(-min_sum);
  for (int q = 0; q < kMaxClutRuns; ++q) {
    const std::size_t u = static_cast<std::size_t>(q);
    k.r_lo[q] = _mm512_set1_epi32(runs_r.lower[u]);
    k.r_hi[q] = _mm512_set1_epi32(runs_r.upper[u]);
    k.g_lo[q] = _mm512_set1_epi32(runs_g.lower[u]);
    k.g_hi[q] = _mm512_set1_epi32(runs_g.upper[u]);
    k.r_lo_e[q] = _mm512_set1_epi32(-runs_r.lower_e[u]);
    k.r_hi_e[q] = _mm512_set1_epi32(-runs_r.upper_e[u]);
    k.g_lo_e[q] = _mm512_set1_epi32(-runs_g.lower_e[u]);
    k.g_hi_e[q] = _mm512_set1_epi32(-runs_g.upper_e[u]);
  }
  const __m512i lane_index =
      _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i minus_one = _mm512_set1_epi32(-1);
  // Column sums without a horizontal reduction per row and without a column index vector. A row
  // is cut into segments of at most kChunk pixels, scanned in n steps of 16 pixels; lane k of step
  // t holds the segment-local column x = 16 t + k. Per lane and segment: c counts the hits, r1 +=
  // c and r2 += r1 after every step, so that with d = n - t, r1 = sum d and r2 = sum d (d + 1) / 2
  // over the hits: one masked subtract and two adds per 16 pixels. A group of segments adds them
  // up and is then reduced (clut_flush_avx512): G rows of a window at most kChunk wide (one
  // segment of n steps each), or one segment of a wider row. Exactness: per lane, all hits,
  // sum x <= sum x^2 <= G S(n) with S(n) = sum_{t < n} (16 t + 15)^2 (S(256) = 1439002880), and G
  // is the largest with G S(n) < 2^31 (1 for n = 256, 380 for a 640-px row). The int32 lane
  // arithmetic (vpaddd / vpsubd / vpmulld / shifts) is exact modulo 2^32, and both results lie in
  // [0, 2^31), so they are exact even where intermediate products wrap. Lanes are added in int64.
  constexpr int kChunk = 4096;
  const bool one_segment = w.width <= kChunk;
  const int row_steps = (w.width + 15) / 16;
  const int rows_per_group = one_segment ? clut_avx512_group_rows(row_steps) : 1;
  ClutSums acc;
  std::int64_t sum_i = 0;   // window-local columns
  std::int64_t sum_ii = 0;  // and their squares
  ClutAvx512Sums g{_mm512_setzero_si512(), _mm512_setzero_si512(), _mm512_setzero_si512()};
  int group_rows = 0;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* row =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    for (int c0 = 0; c0 < w.width; c0 += kChunk) {
      const int c1 = std::min(w.width, c0 + kChunk);
      __m512i c = _mm512_setzero_si512();
      __m512i r1 = _mm512_setzero_si512();
      __m512i r2 = _mm512_setzero_si512();
      std::int64_t seg_count = 0;
      int i = c0;
      for (; i + 16 <= c1; i += 16) {
        // 64 readable bytes inside the row: a plain load; the last full steps: 48 bytes, masked.
        const __mmask64 bytes =
            3 * i + 64 <= 3 * w.width ? __mmask64{0} : __mmask64{0xFFFFFFFFFFFF};
        const __mmask16 hit = clut16_avx512<NR, NG>(row + 3 * i, bytes, k);
        seg_count += __builtin_popcount(static_cast<unsigned>(hit));
        c = _mm512_mask_sub_epi32(c, hit, c, minus_one);
        r1 = _mm512_add_epi32(r1, c);
        r2 = _mm512_add_epi32(r2, r1);
        if constexpr (WriteMask)
          _mm_storeu_si128(reinterpret_cast<__m128i*>(m + i), _mm_movm_epi8(hit));
      }
      if (i < c1) {  // 1..15 pixels: masked load and store
        const int n = c1 - i;
        const __mmask16 lanes = static_cast<__mmask16>((1u << n) - 1u);
        const __mmask16 hit = static_cast<__mmask16>(
            clut16_avx512<NR, NG>(row + 3 * i, (__mmask64{1} << (3 * n)) - 1, k) & lanes);
        seg_count += __builtin_popcount(static_cast<unsigned>(hit));
        c = _mm512_mask_sub_epi32(c, hit, c, minus_one);
        r1 = _mm512_add_epi32(r1, c);
        r2 = _mm512_add_epi32(r2, r1);
        if constexpr (WriteMask) _mm_mask_storeu_epi8(m + i, lanes, _mm_movm_epi8(hit));
      }
      g.count = _mm512_add_epi32(g.count, c);
      g.d1 = _mm512_add_epi32(g.d1, r1);
      g.d2 = _mm512_add_epi32(g.d2, r2);
      row_count += seg_count;
      if (!one_segment)
        clut_flush_avx512(g, lane_index, (c1 - c0 + 15) / 16, c0, seg_count, sum_i, sum_ii);
    }
    if (one_segment && (++group_rows == rows_per_group || j + 1 == w.height)) {
      clut_flush_avx512(g, lane_index, row_steps, 0, 0, sum_i, sum_ii);
      group_rows = 0;
    }
    const std::int64_t y = v;
    acc.count += row_count;
    acc.sum_v += y * row_count;
    acc.sum_vv += y * y * row_count;
  }
  const std::int64_t x = w.x;
  acc.sum_u = sum_i + x * acc.count;
  acc.sum_uu = sum_ii + 2 * x * sum_i + x * x * acc.count;
  return acc;
}

PFOLLOW_AVX512_WARNINGS_END
#endif  // PFOLLOW_HAVE_AVX512_KERNELS

#if defined(PFOLLOW_HAVE_NEON_KERNELS)

/// The runs of one channel as the Neon threshold kernel uses them: boundary a's D_a = c_w c +
/// rest_w rest (c the channel, rest the sum of the other two), compared with e_a.
struct ClutNeonRuns {
  std::array<std::int16_t, kMaxClutRuns> lower_c{}, lower_rest{}, upper_c{}, upper_rest{};
  std::array<std::int32_t, kMaxClutRuns> lower_e{}, upper_e{};
};

[[nodiscard]] inline ClutNeonRuns clut_neon_runs(const ClutRuns& runs) noexcept {
  const auto lo_word = [](std::int32_t w) {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(static_cast<std::uint32_t>(w)));
  };
  const auto hi_word = [](std::int32_t w) {
    return static_cast<std::int16_t>(
        static_cast<std::uint16_t>(static_cast<std::uint32_t>(w) >> 16));
  };
  ClutNeonRuns out;
  for (std::size_t q = 0; q < static_cast<std::size_t>(kMaxClutRuns); ++q) {
    out.lower_c[q] = hi_word(runs.lower[q]);
    out.lower_rest[q] = lo_word(runs.lower[q]);
    out.upper_c[q] = hi_word(runs.upper[q]);
    out.upper_rest[q] = lo_word(runs.upper[q]);
    out.lower_e[q] = runs.lower_e[q];
    out.upper_e[q] = runs.upper_e[q];
  }
  return out;
}

/// Membership of 4 pixels in the first N runs of a channel (all ones per lane): D_a >= e_a for the
/// run's lower boundary a and not for its upper one (D exact in int32: |D| < 2^19).
template <int N>
[[nodiscard]] inline uint32x4_t clut_in_runs_neon(int16x4_t c, int16x4_t rest,
                                                  const ClutNeonRuns& r) noexcept {
  uint32x4_t in = vdupq_n_u32(0);
  for (std::size_t q = 0; q < static_cast<std::size_t>(N); ++q) {
    const int32x4_t d_lo = vmlal_n_s16(vmull_n_s16(c, r.lower_c[q]), rest, r.lower_rest[q]);
    const int32x4_t d_hi = vmlal_n_s16(vmull_n_s16(c, r.upper_c[q]), rest, r.upper_rest[q]);
    in = vorrq_u32(in, vbicq_u32(vcgeq_s32(d_lo, vdupq_n_s32(r.lower_e[q])),
                                 vcgeq_s32(d_hi, vdupq_n_s32(r.upper_e[q]))));
  }
  return in;
}

/// Target mask (0xFF / 0 per pixel) of 8 pixels from their 16-bit channels.
template <int NR, int NG>
[[nodiscard]] inline uint8x8_t clut8_neon(uint16x8_t r, uint16x8_t g, uint16x8_t b,
                                          uint16x8_t min_sum, const ClutNeonRuns& rr,
                                          const ClutNeonRuns& rg) noexcept {
  const uint16x8_t gb = vaddq_u16(g, b);
  const uint16x8_t rb = vaddq_u16(r, b);
  const uint16x8_t fg = vcgeq_u16(vaddq_u16(gb, r), min_sum);  // S >= min_sum
  const auto s16 = [](uint16x4_t x) { return vreinterpret_s16_u16(x); };
  const uint32x4_t lo =
      vandq_u32(clut_in_runs_neon<NR>(s16(vget_low_u16(r)), s16(vget_low_u16(gb)), rr),
                clut_in_runs_neon<NG>(s16(vget_low_u16(g)), s16(vget_low_u16(rb)), rg));
  const uint32x4_t hi =
      vandq_u32(clut_in_runs_neon<NR>(s16(vget_high_u16(r)), s16(vget_high_u16(gb)), rr),
                clut_in_runs_neon<NG>(s16(vget_high_u16(g)), s16(vget_high_u16(rb)), rg));
  return vmovn_u16(vandq_u16(fg, vcombine_u16(vmovn_u32(lo), vmovn_u32(hi))));
}

/// Target mask of 16 pixels at p (48 bytes read).
template <int RO, int GO, int BO, int NR, int NG>
[[nodiscard]] inline uint8x16_t clut16_neon(const std::uint8_t* p, uint16x8_t min_sum,
                                            const ClutNeonRuns& rr,
                                            const ClutNeonRuns& rg) noexcept {
  const uint8x16x3_t px = vld3q_u8(p);
  const uint8x16_t r = px.val[RO];
  const uint8x16_t g = px.val[GO];
  const uint8x16_t b = px.val[BO];
  const uint8x8_t lo = clut8_neon<NR, NG>(vmovl_u8(vget_low_u8(r)), vmovl_u8(vget_low_u8(g)),
                                          vmovl_u8(vget_low_u8(b)), min_sum, rr, rg);
  const uint8x8_t hi = clut8_neon<NR, NG>(vmovl_u8(vget_high_u8(r)), vmovl_u8(vget_high_u8(g)),
                                          vmovl_u8(vget_high_u8(b)), min_sum, rr, rg);
  return vcombine_u8(lo, hi);
}

/// Threshold kernel (see above), 16 pixels a step: vld3 deinterleaves the channels, D_a in 32-bit
/// lanes (vmull / vmlal), the 0xFF / 0 bytes are the mask row; count, sum of i and sum of i^2 of a
/// step by three horizontal adds over the mask and the lane indices (i, i^2 < 256). The last 1..15
/// pixels of a row go through a zero-padded copy (black = background).
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
[[nodiscard]] inline ClutSums clut_scan_neon_runs(const std::uint8_t* data, std::ptrdiff_t stride,
                                                  const Rect& w, int min_sum,
                                                  const ClutRuns& runs_r, const ClutRuns& runs_g,
                                                  std::uint8_t* mask,
                                                  std::ptrdiff_t mask_stride) noexcept {
  const ClutNeonRuns rr = clut_neon_runs(runs_r);
  const ClutNeonRuns rg = clut_neon_runs(runs_g);
  // S <= 765: a larger threshold selects nothing, as 766 does.
  const uint16x8_t vmin = vdupq_n_u16(static_cast<std::uint16_t>(std::min(min_sum, 766)));
  alignas(16) static constexpr std::uint8_t kIndex[16] = {0, 1, 2,  3,  4,  5,  6,  7,
                                                          8, 9, 10, 11, 12, 13, 14, 15};
  alignas(16) static constexpr std::uint8_t kIndexSq[16] = {0,  1,  4,   9,   16,  25,  36,  49,
                                                            64, 81, 100, 121, 144, 169, 196, 225};
  const uint8x16_t index = vld1q_u8(kIndex);
  const uint8x16_t index_sq = vld1q_u8(kIndexSq);
  const uint8x16_t ones = vdupq_n_u8(1);
  alignas(16) std::uint8_t tail[48] = {};
  ClutSums acc;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* row =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    std::int64_t row_sum_i = 0;
    std::int64_t row_sum_ii = 0;
    for (int i = 0; i < w.width; i += 16) {
      const int n = std::min(16, w.width - i);
      const std::uint8_t* p = row + 3 * static_cast<std::ptrdiff_t>(i);
      if (n < 16) {
        std::copy(p, p + 3 * n, tail);
        std::fill(tail + 3 * n, tail + 48, std::uint8_t{0});
        p = tail;
      }
      const uint8x16_t hit = clut16_neon<RO, GO, BO, NR, NG>(p, vmin, rr, rg);
      // 16 pixels at i with hits k: sum (i + k)^2 = c i^2 + 2 i S1 + S2.
      const std::int64_t c = vaddvq_u8(vandq_u8(hit, ones));        // <= 16
      const std::int64_t s1 = vaddlvq_u8(vandq_u8(hit, index));     // <= 120
      const std::int64_t s2 = vaddlvq_u8(vandq_u8(hit, index_sq));  // <= 1240
      const std::int64_t ii = i;
      row_count += c;
      row_sum_i += c * ii + s1;
      row_sum_ii += ii * (c * ii + 2 * s1) + s2;
      if constexpr (WriteMask) {
        if (n == 16) {
          vst1q_u8(m + i, hit);
        } else {
          alignas(16) std::uint8_t t[16];
          vst1q_u8(t, hit);
          std::copy(t, t + n, m + i);
        }
      }
    }
    clut_add_row(acc, w, v, row_count, row_sum_i, row_sum_ii);
  }
  return acc;
}

#endif  // PFOLLOW_HAVE_NEON_KERNELS

/// Signature shared by the threshold kernels.
using ClutRunsKernel = ClutSums (*)(const std::uint8_t*, std::ptrdiff_t, const Rect&, int,
                                    const ClutRuns&, const ClutRuns&, std::uint8_t*,
                                    std::ptrdiff_t) noexcept;

/// s without its second moments (sum_uu = sum_vv = 0): the contract of every kernel asked for
/// no second moments.
[[nodiscard]] constexpr ClutSums clut_first_moments(ClutSums s) noexcept {
  s.sum_uu = 0;
  s.sum_vv = 0;
  return s;
}

/// Picks the instantiation of threshold kernel family K for the format, the mask and the run counts
/// (1..kMaxClutRuns each), then runs it: K::run, or K::run_first (no second moments) when
/// second_moments is false.
template <template <int, int, int, bool, int, int> class K>
[[nodiscard]] inline ClutSums clut_run_dispatch(const ImageView& image, const Rect& w, int min_sum,
                                                const ClutRuns& rr, const ClutRuns& rg,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments) noexcept {
  const bool bgr = image.format == PixelFormat::Bgr8;
  const bool with_mask = mask != nullptr;
  const int which = (bgr ? 8 : 0) + (with_mask ? 4 : 0) + (rr.count - 1) * 2 + (rg.count - 1);
  static constexpr ClutRunsKernel table[16] = {
      K<0, 1, 2, false, 1, 1>::run, K<0, 1, 2, false, 1, 2>::run, K<0, 1, 2, false, 2, 1>::run,
      K<0, 1, 2, false, 2, 2>::run, K<0, 1, 2, true, 1, 1>::run,  K<0, 1, 2, true, 1, 2>::run,
      K<0, 1, 2, true, 2, 1>::run,  K<0, 1, 2, true, 2, 2>::run,  K<2, 1, 0, false, 1, 1>::run,
      K<2, 1, 0, false, 1, 2>::run, K<2, 1, 0, false, 2, 1>::run, K<2, 1, 0, false, 2, 2>::run,
      K<2, 1, 0, true, 1, 1>::run,  K<2, 1, 0, true, 1, 2>::run,  K<2, 1, 0, true, 2, 1>::run,
      K<2, 1, 0, true, 2, 2>::run};
  static constexpr ClutRunsKernel table_first[16] = {
      K<0, 1, 2, false, 1, 1>::run_first, K<0, 1, 2, false, 1, 2>::run_first,
      K<0, 1, 2, false, 2, 1>::run_first, K<0, 1, 2, false, 2, 2>::run_first,
      K<0, 1, 2, true, 1, 1>::run_first,  K<0, 1, 2, true, 1, 2>::run_first,
      K<0, 1, 2, true, 2, 1>::run_first,  K<0, 1, 2, true, 2, 2>::run_first,
      K<2, 1, 0, false, 1, 1>::run_first, K<2, 1, 0, false, 1, 2>::run_first,
      K<2, 1, 0, false, 2, 1>::run_first, K<2, 1, 0, false, 2, 2>::run_first,
      K<2, 1, 0, true, 1, 1>::run_first,  K<2, 1, 0, true, 1, 2>::run_first,
      K<2, 1, 0, true, 2, 1>::run_first,  K<2, 1, 0, true, 2, 2>::run_first};
  return (second_moments ? table : table_first)[which](image.data, image.stride, w, min_sum, rr, rg,
                                                       mask, mask_stride);
}

/// Common front of the threshold kernels: no run in r or g = no target pixel (the mask is cleared);
/// more than kMaxClutRuns runs = the division kernel.
template <template <int, int, int, bool, int, int> class K>
[[nodiscard]] inline ClutSums clut_segment_runs(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments) noexcept {
  const ClutRuns rr = clut_runs(lut_r);
  const ClutRuns rg = clut_runs(lut_g);
  if (rr.count == 0 || rg.count == 0) {
    if (mask != nullptr)
      for (int j = 0; j < w.height; ++j)
        std::fill(mask + static_cast<std::ptrdiff_t>(j) * mask_stride,
                  mask + static_cast<std::ptrdiff_t>(j) * mask_stride + w.width, std::uint8_t{0});
    return {};
  }
  if (rr.count > kMaxClutRuns || rg.count > kMaxClutRuns) {
    const ClutSums s =
        clut_scan_view<ClutKernel::Blocked>(image, w, lut_r, lut_g, min_sum, mask, mask_stride);
    return second_moments ? s : clut_first_moments(s);
  }
  return clut_run_dispatch<K>(image, w, min_sum, rr, rg, mask, mask_stride, second_moments);
}

#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
struct ClutAvx2Kernel {
  static ClutSums run(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                      const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                      std::ptrdiff_t ms) noexcept {
    return clut_scan_avx2_runs<RO, GO, BO, WriteMask, NR, NG, true>(d, st, w, min_sum, rr, rg, m,
                                                                    ms);
  }
  static ClutSums run_first(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                            const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                            std::ptrdiff_t ms) noexcept {
    return clut_scan_avx2_runs<RO, GO, BO, WriteMask, NR, NG, false>(d, st, w, min_sum, rr, rg, m,
                                                                     ms);
  }
};
#endif
#if defined(PFOLLOW_HAVE_SSE41_KERNELS)
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
struct ClutSse41Kernel {
  static ClutSums run(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                      const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                      std::ptrdiff_t ms) noexcept {
    return clut_scan_sse41_runs<RO, GO, BO, WriteMask, NR, NG, true>(d, st, w, min_sum, rr, rg, m,
                                                                     ms);
  }
  static ClutSums run_first(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                            const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                            std::ptrdiff_t ms) noexcept {
    return clut_scan_sse41_runs<RO, GO, BO, WriteMask, NR, NG, false>(d, st, w, min_sum, rr, rg, m,
                                                                      ms);
  }
};
#endif
#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
struct ClutAvx512Kernel {
  static ClutSums run(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                      const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                      std::ptrdiff_t ms) noexcept {
    return clut_scan_avx512_runs<RO, GO, BO, WriteMask, NR, NG>(d, st, w, min_sum, rr, rg, m, ms);
  }
  static ClutSums run_first(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                            const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                            std::ptrdiff_t ms) noexcept {
    return clut_first_moments(run(d, st, w, min_sum, rr, rg, m, ms));
  }
};
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
template <int RO, int GO, int BO, bool WriteMask, int NR, int NG>
struct ClutNeonKernel {
  static ClutSums run(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                      const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                      std::ptrdiff_t ms) noexcept {
    return clut_scan_neon_runs<RO, GO, BO, WriteMask, NR, NG>(d, st, w, min_sum, rr, rg, m, ms);
  }
  static ClutSums run_first(const std::uint8_t* d, std::ptrdiff_t st, const Rect& w, int min_sum,
                            const ClutRuns& rr, const ClutRuns& rg, std::uint8_t* m,
                            std::ptrdiff_t ms) noexcept {
    return clut_first_moments(run(d, st, w, min_sum, rr, rg, m, ms));
  }
};
#endif

// ---- The kernels by instruction set
// -------------------------------------------------------------- All share one contract: classify
// window w (clipped, non-empty) of an Rgb8 / Bgr8 view with CLUTs lut_r / lut_g (non-zero =
// selected) and background threshold min_sum >= 1; mask == nullptr: no mask, else mask row j at
// mask + j * mask_stride gets 255 / 0. second_moments false: sum_uu = sum_vv = 0 (the AVX2 kernel
// then skips them; the others drop them), count, sum_u, sum_v and the mask unchanged; the
// overloads without it form them. Results are bit-identical.

/// One pixel at a time, portable: the reference.
[[nodiscard]] inline ClutSums clut_segment_scalar(const ImageView& image, const Rect& w,
                                                  const std::uint8_t* lut_r,
                                                  const std::uint8_t* lut_g, int min_sum,
                                                  std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                  bool second_moments) noexcept {
  const ClutSums s =
      clut_scan_view<ClutKernel::Scalar>(image, w, lut_r, lut_g, min_sum, mask, mask_stride);
  return second_moments ? s : clut_first_moments(s);
}
[[nodiscard]] inline ClutSums clut_segment_scalar(const ImageView& image, const Rect& w,
                                                  const std::uint8_t* lut_r,
                                                  const std::uint8_t* lut_g, int min_sum,
                                                  std::uint8_t* mask,
                                                  std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_scalar(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}

/// Blocks of 64 pixels, r8 / g8 by SSE2 divisions (Neon ones on AArch64, a portable loop
/// elsewhere), then the CLUTs.
[[nodiscard]] inline ClutSums clut_segment_sse2(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments) noexcept {
  const ClutSums s =
      clut_scan_view<ClutKernel::Blocked>(image, w, lut_r, lut_g, min_sum, mask, mask_stride);
  return second_moments ? s : clut_first_moments(s);
}
[[nodiscard]] inline ClutSums clut_segment_sse2(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask,
                                                std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_sse2(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}

#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
/// Threshold kernel, AVX2 only (no AVX-512 instruction): 8 pixels per pmaddwd, 16 per comparison.
/// Precondition: cpu_supports(SimdKernel::Avx2).
[[nodiscard]] inline ClutSums clut_segment_avx2(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments) noexcept {
  return clut_segment_runs<ClutAvx2Kernel>(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                           second_moments);
}
[[nodiscard]] inline ClutSums clut_segment_avx2(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask,
                                                std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_avx2(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}
#endif

#if defined(PFOLLOW_HAVE_SSE41_KERNELS)
/// Threshold kernel, SSSE3 + SSE4.1 only (no AVX instruction): 4 pixels per pmaddwd, 8 per
/// comparison. Precondition: cpu_supports(SimdKernel::Sse41).
[[nodiscard]] inline ClutSums clut_segment_sse41(const ImageView& image, const Rect& w,
                                                 const std::uint8_t* lut_r,
                                                 const std::uint8_t* lut_g, int min_sum,
                                                 std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                 bool second_moments) noexcept {
  return clut_segment_runs<ClutSse41Kernel>(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                            second_moments);
}
[[nodiscard]] inline ClutSums clut_segment_sse41(const ImageView& image, const Rect& w,
                                                 const std::uint8_t* lut_r,
                                                 const std::uint8_t* lut_g, int min_sum,
                                                 std::uint8_t* mask,
                                                 std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_sse41(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}
#endif

#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
/// Threshold kernel, 16 pixels per AVX-512 instruction (with VNNI's vpdpwssd), masked loads and
/// stores at row ends. Precondition: cpu_supports(SimdKernel::Avx512Vnni).
[[nodiscard]] inline ClutSums clut_segment_avx512(const ImageView& image, const Rect& w,
                                                  const std::uint8_t* lut_r,
                                                  const std::uint8_t* lut_g, int min_sum,
                                                  std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                  bool second_moments) noexcept {
  return clut_segment_runs<ClutAvx512Kernel>(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                             second_moments);
}
[[nodiscard]] inline ClutSums clut_segment_avx512(const ImageView& image, const Rect& w,
                                                  const std::uint8_t* lut_r,
                                                  const std::uint8_t* lut_g, int min_sum,
                                                  std::uint8_t* mask,
                                                  std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_avx512(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}
#endif

#if defined(PFOLLOW_HAVE_NEON_KERNELS)
/// Threshold kernel, 16 pixels per step with AArch64 Neon (CLUTs of more than two runs: the blocked
/// division loop, its r8 / g8 by Neon divisions).
[[nodiscard]] inline ClutSums clut_segment_neon(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments) noexcept {
  return clut_segment_runs<ClutNeonKernel>(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                           second_moments);
}
[[nodiscard]] inline ClutSums clut_segment_neon(const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask,
                                                std::ptrdiff_t mask_stride) noexcept {
  return clut_segment_neon(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}
#endif

/// The kernel k (Scalar when this build lacks it). Precondition: k runs on this CPU
/// (kernel_available(KernelFamily::Clut, k)). second_moments false: sum_uu = sum_vv = 0.
[[nodiscard]] inline ClutSums clut_segment_with(SimdKernel k, const ImageView& image, const Rect& w,
                                                const std::uint8_t* lut_r,
                                                const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                                bool second_moments = true) noexcept {
  switch (k) {
#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
    case SimdKernel::Avx512Vnni:
      return clut_segment_avx512(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                 second_moments);
#endif
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
    case SimdKernel::Avx2:
      return clut_segment_avx2(image, w, lut_r, lut_g, min_sum, mask, mask_stride, second_moments);
#endif
#if defined(PFOLLOW_HAVE_SSE41_KERNELS)
    case SimdKernel::Sse41:
      return clut_segment_sse41(image, w, lut_r, lut_g, min_sum, mask, mask_stride, second_moments);
#endif
#if defined(PFOLLOW_HAVE_SSE2)
    case SimdKernel::Sse2:
      return clut_segment_sse2(image, w, lut_r, lut_g, min_sum, mask, mask_stride, second_moments);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
    case SimdKernel::Neon:
      return clut_segment_neon(image, w, lut_r, lut_g, min_sum, mask, mask_stride, second_moments);
#endif
    default:
      return clut_segment_scalar(image, w, lut_r, lut_g, min_sum, mask, mask_stride,
                                 second_moments);
  }
}

/// The kernel the library runs: kernel(KernelFamily::Clut). second_moments false: sum_uu =
/// sum_vv = 0.
[[nodiscard]] inline ClutSums clut_segment(const ImageView& image, const Rect& w,
                                           const std::uint8_t* lut_r, const std::uint8_t* lut_g,
                                           int min_sum, std::uint8_t* mask,
                                           std::ptrdiff_t mask_stride,
                                           bool second_moments) noexcept {
  return clut_segment_with(kernel(KernelFamily::Clut), image, w, lut_r, lut_g, min_sum, mask,
                           mask_stride, second_moments);
}
[[nodiscard]] inline ClutSums clut_segment(const ImageView& image, const Rect& w,
                                           const std::uint8_t* lut_r, const std::uint8_t* lut_g,
                                           int min_sum, std::uint8_t* mask,
                                           std::ptrdiff_t mask_stride) noexcept {
  return clut_segment(image, w, lut_r, lut_g, min_sum, mask, mask_stride, true);
}

/// Adds the r8 and g8 values of every non-background pixel (S >= min_sum, min_sum >= 1) of window w
/// (clipped) to 256-entry value histograms. Returns the number of non-background pixels.
template <int RO, int GO, int BO>
inline std::int64_t chroma_value_histograms(const std::uint8_t* data, std::ptrdiff_t stride,
                                            const Rect& w, int min_sum,
                                            std::array<std::int64_t, 256>& hist_r,
                                            std::array<std::int64_t, 256>& hist_g) noexcept {
  std::int64_t n = 0;
  for (int v = w.y; v < w.bottom(); ++v) {
    const std::uint8_t* p =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    for (int i = 0; i < w.width; ++i, p += 3) {
      const int r = p[RO];
      const int g = p[GO];
      const int s = r + g + p[BO];
      if (s < min_sum) continue;
      ++hist_r[static_cast<std::size_t>(chroma8_nonzero(r, s))];
      ++hist_g[static_cast<std::size_t>(chroma8_nonzero(g, s))];
      ++n;
    }
  }
  return n;
}

}  // namespace pfollow::detail
