/// @file
/// Inner loops of the colour-look-up-table (CLUT) segmenter of paper 1, Sec. V: 8-bit normalised
/// chromaticity, per-pixel classification, pixel count and coordinate sums, chromaticity histograms.
/// Internal; the public API is pfollow/clut_tracker.hpp.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

// SSE2 intrinsics (x86-64 always has them); define PFOLLOW_CLUT_NO_SIMD to use only portable code.
#if !defined(PFOLLOW_CLUT_NO_SIMD) && \
    (defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2))
#include <emmintrin.h>
#define PFOLLOW_CLUT_HAVE_SSE2 1
#endif

#include "pfollow/image_view.hpp"

namespace pfollow::detail {

/// Nearest integer to x, ties to even, in the current rounding mode (round-to-nearest-even by
/// default), i.e. std::lrint / std::nearbyint. Precondition: x is finite and well inside int.
/// On x86 this is one cvtss2si instruction (GCC calls lrintf / nearbyintf out of line otherwise).
[[nodiscard]] inline int round_nearest_even(float x) noexcept {
#ifdef PFOLLOW_CLUT_HAVE_SSE2
  return _mm_cvtss_si32(_mm_set_ss(x));
#else
  return static_cast<int>(std::lrint(x));
#endif
}

/// 8-bit normalised chromaticity round(fl(fl(float(c) / float(s)) * 255.0f)) for s > 0: a division,
/// then a multiplication, each rounded to single precision (no add, so no FMA contraction can change
/// it), then round-half-even. Precondition: 0 <= c <= s, s > 0.
[[nodiscard]] inline int chroma8_nonzero(int c, int s) noexcept {
  const float q = static_cast<float>(c) / static_cast<float>(s);
  const float x = q * 255.0f;
  return round_nearest_even(x);
}

/// Number of target pixels and the sums of their full-image column (u) and row (v) indices.
struct ClutSums {
  std::int64_t count = 0;
  std::int64_t sum_u = 0;
  std::int64_t sum_v = 0;
};

/// Reference classifier loop, one pixel at a time. Classifies every pixel of window w (already
/// clipped to the image) of an interleaved 3-channel image whose R, G, B bytes sit at offsets RO,
/// GO, BO. A pixel is a target pixel when S = R + G + B >= min_sum (min_sum >= 1 so that S = 0 is
/// always background) and lut_r[r8] != 0 and lut_g[g8] != 0. With WriteMask, mask row j
/// (mask + j * mask_stride) gets 255 for target pixels and 0 otherwise.
template <int RO, int GO, int BO, bool WriteMask>
[[nodiscard]] inline ClutSums clut_scan_scalar(const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w,
                                               const std::uint8_t* lut_r, const std::uint8_t* lut_g, int min_sum,
                                               std::uint8_t* mask, std::ptrdiff_t mask_stride) noexcept {
  ClutSums acc;
  for (int j = 0; j < w.height; ++j) {
    const int v = w.y + j;
    const std::uint8_t* p = data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    std::int64_t row_sum_i = 0;  // sum of window-local column indices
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
      if constexpr (WriteMask) m[i] = static_cast<std::uint8_t>(-t);
    }
    acc.count += row_count;
    acc.sum_u += row_sum_i + static_cast<std::int64_t>(w.x) * row_count;
    acc.sum_v += static_cast<std::int64_t>(v) * row_count;
  }
  return acc;
}

/// Pixels per block of clut_scan_blocked (a multiple of 4).
inline constexpr int kClutBlock = 64;

/// For kClutBlock pixels with channel values c_r, c_g, c_b (0..255): out_r[k] = r8 of pixel k, or
/// 256 when it is background (S < min_sum, min_sum >= 1), and out_g[k] = its g8 (anything for
/// background). With SSE2 four lanes per instruction: divps / mulps are the same IEEE single
/// operations as divss / mulss and cvtps2dq rounds like cvtss2si (current mode, nearest-even by
/// default), so r8 / g8 are bit-identical to chroma8_nonzero().
inline void chroma8_block(const std::int32_t* c_r, const std::int32_t* c_g, const std::int32_t* c_b, int min_sum,
                          std::int32_t* out_r, std::int32_t* out_g) noexcept {
#ifdef PFOLLOW_CLUT_HAVE_SSE2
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
    const __m128i safe = _mm_add_epi32(sum, _mm_and_si128(_mm_cmpeq_epi32(sum, _mm_setzero_si128()), one));
    const __m128 sf = _mm_cvtepi32_ps(safe);
    const __m128i r8 = _mm_cvtps_epi32(_mm_mul_ps(_mm_div_ps(_mm_cvtepi32_ps(r), sf), k255));
    const __m128i g8 = _mm_cvtps_epi32(_mm_mul_ps(_mm_div_ps(_mm_cvtepi32_ps(g), sf), k255));
    _mm_store_si128(reinterpret_cast<__m128i*>(out_r + k),
                    _mm_or_si128(_mm_and_si128(fg, r8), _mm_andnot_si128(fg, bg_index)));
    _mm_store_si128(reinterpret_cast<__m128i*>(out_g + k), g8);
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
[[nodiscard]] inline ClutSums clut_scan_blocked(const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w,
                                                const std::uint8_t* lut_r, const std::uint8_t* lut_g, int min_sum,
                                                std::uint8_t* mask, std::ptrdiff_t mask_stride) noexcept {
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
    const std::uint8_t* row = data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    std::uint8_t* m = nullptr;
    if constexpr (WriteMask) m = mask + static_cast<std::ptrdiff_t>(j) * mask_stride;
    std::int64_t row_count = 0;
    std::int64_t row_sum_i = 0;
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
      std::int32_t block_sum = 0;  // < kClutBlock^2
      for (int k = 0; k < n; ++k) {
        const int t = lr[r8[k]] & lg[g8[k]];
        block_count += t;
        block_sum += t * k;
        if constexpr (WriteMask) m[i0 + k] = static_cast<std::uint8_t>(-t);
      }
      row_count += block_count;
      row_sum_i += block_sum + static_cast<std::int64_t>(i0) * block_count;
    }
    acc.count += row_count;
    acc.sum_u += row_sum_i + static_cast<std::int64_t>(w.x) * row_count;
    acc.sum_v += static_cast<std::int64_t>(v) * row_count;
  }
  return acc;
}

/// Which inner loop clut_scan_view runs; both give identical results.
enum class ClutKernel : std::uint8_t { Scalar, Blocked };

/// The classifier loop for a view's format (Rgb8 or Bgr8; precondition). mask == nullptr: no mask.
template <ClutKernel K = ClutKernel::Blocked>
[[nodiscard]] inline ClutSums clut_scan_view(const ImageView& image, const Rect& w, const std::uint8_t* lut_r,
                                             const std::uint8_t* lut_g, int min_sum, std::uint8_t* mask,
                                             std::ptrdiff_t mask_stride) noexcept {
  const bool bgr = image.format == PixelFormat::Bgr8;
  const std::uint8_t* d = image.data;
  const std::ptrdiff_t st = image.stride;
  if constexpr (K == ClutKernel::Scalar) {
    if (mask != nullptr) {
      return bgr ? clut_scan_scalar<2, 1, 0, true>(d, st, w, lut_r, lut_g, min_sum, mask, mask_stride)
                 : clut_scan_scalar<0, 1, 2, true>(d, st, w, lut_r, lut_g, min_sum, mask, mask_stride);
    }
    return bgr ? clut_scan_scalar<2, 1, 0, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0)
               : clut_scan_scalar<0, 1, 2, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0);
  } else {
    if (mask != nullptr) {
      return bgr ? clut_scan_blocked<2, 1, 0, true>(d, st, w, lut_r, lut_g, min_sum, mask, mask_stride)
                 : clut_scan_blocked<0, 1, 2, true>(d, st, w, lut_r, lut_g, min_sum, mask, mask_stride);
    }
    return bgr ? clut_scan_blocked<2, 1, 0, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0)
               : clut_scan_blocked<0, 1, 2, false>(d, st, w, lut_r, lut_g, min_sum, nullptr, 0);
  }
}

/// Adds the r8 and g8 values of every non-background pixel (S >= min_sum, min_sum >= 1) of window w
/// (clipped) to 256-entry value histograms. Returns the number of non-background pixels.
template <int RO, int GO, int BO>
inline std::int64_t chroma_value_histograms(const std::uint8_t* data, std::ptrdiff_t stride, const Rect& w,
                                            int min_sum, std::array<std::int64_t, 256>& hist_r,
                                            std::array<std::int64_t, 256>& hist_g) noexcept {
  std::int64_t n = 0;
  for (int v = w.y; v < w.bottom(); ++v) {
    const std::uint8_t* p = data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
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
