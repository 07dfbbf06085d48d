/// @file
/// Inner loops of the hue-saturation histogram of [P2] (Eq. (1), Sec. 3.1): one image row of
/// 8-bit RGB / BGR pixels -> one flat bin index per pixel, OpenCV's 8-bit HSV (detail/hsv.hpp) and
/// cv::calcHist's bins. Internal; the public API is pfollow/hs_histogram.hpp.
///
/// Five implementations with identical output (tested on all 2^24 colours against OpenCV, random
/// rows of every length 1..200 and more, with and without mask, gating, RGB and BGR):
/// - hs_bins_row_scalar: the portable reference, detail::rgb_to_hsv8 and look-up tables per pixel.
/// - hs_bins_row_avx2 (x86 AVX2, 32 pixels a step, no table read per pixel): the channels
///   deinterleaved by byte blends and pshufb, V and diff in bytes, h' = x + k diff - y in 16-bit
///   lanes (vpmaddubsw), OpenCV's division tables rebuilt exactly by float division
///   (sdiv[V] = round((255 << 12) / V), hdiv[diff] = round((30 << 12) / diff), vcvtps2dq; see
///   hs_round_quotient_avx2) and the fixed-point products in 32-bit lanes, the bins in 16-bit
///   lanes with the hue bin as (H h_mul) >> 16, a multiplier found and checked at table build
///   (hs_hue_multiplier; h_offset read with vpgatherdd for tables that have none). Needs the
///   default MXCSR rounding (to nearest): it runs the scalar reference otherwise.
/// - hs_bins_row_sse41 (x86 SSSE3 + SSE4.1, no AVX, e.g. Goldmont Atom / Celeron; 16 pixels a
///   step): the AVX2 kernel's steps on one 128-bit lane (pblendvb, pshufb, pmaddubsw, divps,
///   pmulld), the same tables. Tables without a hue multiplier (h_mul == 0) and a rounding mode
///   other than to nearest run the scalar reference.
/// - hs_bins_row_avx512 (x86 AVX-512 F + BW + VBMI, 64 pixels a step): the channels deinterleaved
///   with vpermi2b, every 256-entry byte table looked up in registers (two vpermi2b and a blend),
///   the fixed-point products in 16-bit lanes (even and odd pixels in the low and high bytes of the
///   words, interleaved back at the end), each table value split so that no product needs more
///   than 16 bits (below). Steps whose mask is all zero are skipped.
/// - hs_bins_row_neon (AArch64 Neon, 16 pixels a step): OpenCV's integer formulas in 32-bit lanes,
///   every table (the bytes of the division tables, the bin tables) read with vqtbl4q / vqtbx4q.
/// The hs_bins_rows_* forms take several rows at once (same multiset of indices, any order); the
/// AVX-512 one packs the short tails (width % 64 <= 21 pixels) of several rows into one step, the
/// AVX2 one the last 16 pixels of two rows (width % 32 <= 16), which matters for narrow regions
/// such as 80 x 120 clothing boxes; the SSE4.1 one goes row by row. hs_count_rows_with() /
/// hs_count_rows() count the indices into four interleaved sub-histograms (HsCounters); the AVX2
/// form counts each step's indices during the next step (hs_count_rows_avx2), so that the scalar
/// increments overlap the vector work (the others count from a buffer).
/// On GCC and Clang for x86 the three SIMD kernels are always compiled (function target
/// attributes), so one test binary compares all of them on any build; call a SIMD kernel only when
/// the CPU runs it (kernel_available(KernelFamily::Hs, ...)). hs_bins_row() / hs_bins_rows() are
/// the ones the library uses: kernel(KernelFamily::Hs) (detail/simd.hpp), by default the best the
/// CPU runs, chosen once at run time (SimdKernel::Avx512Vbmi, Avx2, Sse41, Scalar); with
/// PFOLLOW_COMPILE_TIME_DISPATCH the best the compiler flags target (on AArch64: Neon);
/// PFOLLOW_FORCE_SCALAR selects the scalar reference everywhere. The choice costs one switch per
/// call (a row, or a few rows).
///
/// 16-bit form of OpenCV's fixed point (shift 12, detail/hsv.hpp), exact for every input, with
/// mulhrs(x, y) = (x y + 2^14) >> 15 (vpmulhrsw, signed 16-bit, exact 32-bit product):
///   sdiv[V] = 4096 a + b (a < 256, b < 4096), B = 8 b < 32768:
///     S = (diff sdiv + 2048) >> 12 = diff a + ((diff b + 2048) >> 12) = diff a + mulhrs(diff, B)
///   hdiv[diff] = 4096 c + d (c <= 30, d < 4096), D = 8 d < 32768, h' in [-255, 1275]:
///     H = (h' hdiv + 2048) >> 12 = h' c + mulhrs(h', D)
///   h' c can exceed 16 bits, but the sum is exact modulo 2^16 and H lies in [-30, 180).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include "pfollow/detail/hsv.hpp"
#include "pfollow/detail/simd.hpp"

#if defined(PFOLLOW_HAVE_TARGET_ATTRIBUTES)
#include <immintrin.h>
#define PFOLLOW_HS_X86_KERNELS 1  ///< hs_bins_row_sse41 / _avx2 / _avx512 are declared
#endif

namespace pfollow::detail {

/// Largest number of pixels hs_bins_row() takes in one call (callers split longer rows).
inline constexpr int kHsRowChunk = 1024;
/// Room the output of hs_bins_row() needs: kHsRowChunk indices plus the SIMD kernels' slack.
inline constexpr int kHsRowBuffer = kHsRowChunk + 64;

/// Per-configuration look-up tables of the kernels (built by HsHistogrammer).
struct HsKernelTables {
  alignas(64) std::array<std::uint8_t, 256> h_bin{};  ///< hue bin of H (H >= 180: never produced)
  alignas(64) std::array<std::int32_t, 256> h_offset{};  ///< h_bin * s_bins; trash for H >= 180
  alignas(64) std::array<std::uint8_t, 256> s_bin{};  ///< saturation bin of S = (S * s_bins) >> 8
  int s_bins = 1;                                     ///< saturation bins
  /// hue bin = (H h_mul) >> 16 for every H < 180, with h_offset = hue bin * s_bins there (0: no
  /// such multiplier; hs_hue_multiplier() finds it; the AVX2 kernel then reads h_offset)
  std::uint16_t h_mul = 0;
  int trash = 0;  ///< index given to gated pixels (= h_bins * s_bins: one past the last bin)
  int s_min = 0;  ///< gating: S < s_min -> trash
  int v_min = 0;  ///< gating: V < v_min -> trash
};

/// The multiplier of HsKernelTables::h_mul for tables t (h_bin, h_offset, s_bins set): the
/// smallest m in [1, 65535] with (H m) >> 16 == h_bin[H] and h_offset[H] == h_bin[H] * s_bins for
/// every H < 180, or 0 when there is none. Each H > 0 bounds m to
/// [ceil(2^16 h_bin[H] / H), ceil(2^16 (h_bin[H] + 1) / H) - 1]; the intersection is checked again
/// pixel value by pixel value.
[[nodiscard]] inline std::uint16_t hs_hue_multiplier(const HsKernelTables& t) noexcept {
  std::int64_t lo = 1;
  std::int64_t hi = 65535;
  for (std::int64_t h = 0; h < 180; ++h) {
    const std::int64_t b = t.h_bin[static_cast<std::size_t>(h)];
    if (t.h_offset[static_cast<std::size_t>(h)] != b * t.s_bins) return 0;
    if (h == 0) {
      if (b != 0) return 0;
      continue;
    }
    lo = std::max(lo, (b * 65536 + h - 1) / h);
    hi = std::min(hi, ((b + 1) * 65536 + h - 1) / h - 1);
  }
  if (lo > hi) return 0;
  for (std::int64_t h = 0; h < 180; ++h) {
    if (((h * lo) >> 16) != t.h_bin[static_cast<std::size_t>(h)]) return 0;
  }
  return static_cast<std::uint16_t>(lo);
}

/// Four interleaved sub-histograms of flat bin indices (they may be the same one): index i of a
/// run goes to c[i % 4] (the caller adds them up). Interleaving keeps runs of one bin from waiting
/// on store-to-load forwarding.
struct HsCounters {
  std::array<std::uint32_t*, 4> c{};
};

/// Counts the n indices at ix into k (one load per index: unpacking four from one 64-bit load
/// costs more ALU work than the loads it saves).
inline void hs_count_indices(const std::uint16_t* ix, int n, const HsCounters& k) noexcept {
  std::uint32_t* const c0 = k.c[0];
  std::uint32_t* const c1 = k.c[1];
  std::uint32_t* const c2 = k.c[2];
  std::uint32_t* const c3 = k.c[3];
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    ++c0[ix[i]];
    ++c1[ix[i + 1]];
    ++c2[ix[i + 2]];
    ++c3[ix[i + 3]];
  }
  for (; i < n; ++i) ++c0[ix[i]];
}

/// Reference kernel. Writes the flat bin index (h_bin * s_bins + s_bin, or t.trash when gated) of
/// each pixel of the row px[0 .. 3 width) (bytes R, G, B, or B, G, R when bgr) to out[0 .. width)
/// and returns width; with a mask (nonzero = counted), only the counted pixels' indices, in order,
/// and returns how many. Preconditions: 0 < width <= kHsRowChunk, out holds kHsRowBuffer entries.
[[nodiscard]] inline int hs_bins_row_scalar(const std::uint8_t* px, int width, bool bgr,
                                            const std::uint8_t* mask, const HsKernelTables& t,
                                            std::uint16_t* out) noexcept {
  const int ro = bgr ? 2 : 0;
  const int bo = 2 - ro;
  int n = 0;
  for (int i = 0; i < width; ++i, px += 3) {
    if (mask != nullptr && mask[i] == 0) continue;
    const Hsv8 hsv = rgb_to_hsv8(px[ro], px[1], px[bo]);
    const bool gated = hsv.s < t.s_min || hsv.v < t.v_min;
    const int idx = t.h_offset[hsv.h] + t.s_bin[hsv.s];
    out[n++] = static_cast<std::uint16_t>(gated ? t.trash : idx);
  }
  return n;
}

/// Bin indices of `rows` rows of `width` pixels (row j at px + j stride, its mask row at
/// mask + j mask_stride): hs_bins_row_scalar row after row. Returns the number written. The SIMD
/// forms write the same multiset of indices in another order. Preconditions: width > 0, rows > 0,
/// width * rows <= kHsRowChunk, out holds kHsRowBuffer entries.
[[nodiscard]] inline int hs_bins_rows_scalar(const std::uint8_t* px, std::ptrdiff_t stride,
                                             int width, int rows, bool bgr,
                                             const std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                             const HsKernelTables& t, std::uint16_t* out) noexcept {
  int n = 0;
  for (int j = 0; j < rows; ++j) {
    n += hs_bins_row_scalar(px + j * stride, width, bgr,
                            mask != nullptr ? mask + j * mask_stride : nullptr, t, out + n);
  }
  return n;
}

#ifdef PFOLLOW_HS_X86_KERNELS

/// The 16-bit split of OpenCV's division tables (see the file comment), one byte table each.
struct HsSplitTables {
  alignas(64) std::array<std::uint8_t, 256> s_a{};     ///< sdiv[V] >> 12
  alignas(64) std::array<std::uint8_t, 256> s_b_lo{};  ///< low byte of B = 8 (sdiv[V] & 4095)
  alignas(64) std::array<std::uint8_t, 256> s_b_hi{};  ///< high byte of it
  alignas(64) std::array<std::uint8_t, 256> h_c{};     ///< hdiv[diff] >> 12
  alignas(64) std::array<std::uint8_t, 256> h_d_lo{};  ///< low byte of 8 (hdiv[diff] & 4095)
  alignas(64) std::array<std::uint8_t, 256> h_d_hi{};  ///< high byte of it
  /// Channel deinterleave for vpermi2b: lane i of channel c reads byte 3 i + c of 192 bytes, from
  /// the first two 64-byte blocks (lo) or, when 3 i + c >= 128, the last two (hi, minus 64).
  alignas(64) std::array<std::array<std::uint8_t, 64>, 3> deint_lo{};
  alignas(64) std::array<std::array<std::uint8_t, 64>, 3> deint_hi{};
  /// vpermt2b indices: 16-bit lanes lo | hi << 8 of the even (word_even) or odd (word_odd) byte
  /// lanes of two byte vectors lo, hi.
  alignas(64) std::array<std::uint8_t, 64> word_even{};
  alignas(64) std::array<std::uint8_t, 64> word_odd{};
  /// vpermt2w indices: pixels 0-31 (interleave_lo) or 32-63 (interleave_hi) in order from the
  /// even-pixel and odd-pixel 16-bit vectors.
  alignas(64) std::array<std::uint16_t, 32> interleave_lo{};
  alignas(64) std::array<std::uint16_t, 32> interleave_hi{};
  /// tail_base[c][i] = 3 i + c: vpermb indices of channel c of packed pixels.
  alignas(64) std::array<std::array<std::uint8_t, 64>, 3> tail_base{};
};

[[nodiscard]] constexpr HsSplitTables make_hs_split_tables() noexcept {
  HsSplitTables t{};
  for (std::size_t i = 0; i < 256; ++i) {
    const std::int32_t s = kHsvDivTables.sdiv[i];
    const std::int32_t h = kHsvDivTables.hdiv180[i];
    const std::int32_t sb = (s & 4095) << 3;
    const std::int32_t hd = (h & 4095) << 3;
    t.s_a[i] = static_cast<std::uint8_t>(s >> 12);
    t.s_b_lo[i] = static_cast<std::uint8_t>(sb & 255);
    t.s_b_hi[i] = static_cast<std::uint8_t>(sb >> 8);
    t.h_c[i] = static_cast<std::uint8_t>(h >> 12);
    t.h_d_lo[i] = static_cast<std::uint8_t>(hd & 255);
    t.h_d_hi[i] = static_cast<std::uint8_t>(hd >> 8);
  }
  for (std::size_t j = 0; j < 64; ++j) {
    const bool odd = (j & 1) != 0;
    t.word_even[j] = static_cast<std::uint8_t>(odd ? 64 + j - 1 : j);
    t.word_odd[j] = static_cast<std::uint8_t>(odd ? 64 + j : j + 1);
  }
  for (std::size_t c = 0; c < 3; ++c) {
    for (std::size_t i = 0; i < 64; ++i) t.tail_base[c][i] = static_cast<std::uint8_t>(3 * i + c);
  }
  for (std::size_t i = 0; i < 32; ++i) {
    const std::size_t from_odd = (i & 1) != 0 ? 32 : 0;
    t.interleave_lo[i] = static_cast<std::uint16_t>(from_odd + (i >> 1));
    t.interleave_hi[i] = static_cast<std::uint16_t>(from_odd + 16 + (i >> 1));
  }
  for (std::size_t c = 0; c < 3; ++c) {
    for (std::size_t i = 0; i < 64; ++i) {
      const std::size_t byte = 3 * i + c;
      t.deint_lo[c][i] = static_cast<std::uint8_t>(byte & 127);
      t.deint_hi[c][i] = static_cast<std::uint8_t>((byte - 64) & 127);
    }
  }
  return t;
}

inline constexpr HsSplitTables kHsSplitTables = make_hs_split_tables();

/// Appends out[...] = tmp[i] for the set bits i of `live` (ascending); returns the new end.
[[nodiscard]] inline std::uint16_t* hs_compress_indices(const std::uint16_t* tmp,
                                                        std::uint64_t live,
                                                        std::uint16_t* out) noexcept {
  while (live != 0) {
    *out++ = tmp[__builtin_ctzll(live)];
    live &= live - 1;
  }
  return out;
}

#define PFOLLOW_HS_AVX2 __attribute__((target("avx2")))
#define PFOLLOW_UNROLL_2 _Pragma("GCC unroll 2")
#define PFOLLOW_HS_AVX512 __attribute__((target("avx512f,avx512bw,avx512vbmi")))

/// The SSE rounding mode (MXCSR) is round to nearest, the default, which the AVX2 kernel's float
/// quotients need (it runs the scalar reference otherwise).
[[nodiscard]] inline bool hs_mxcsr_round_to_nearest() noexcept {
  return (_mm_getcsr() & 0x6000u) == 0;  // rounding control bits 13-14
}

/// pshufb tables of the AVX2 kernel (both 128-bit lanes alike).
struct HsAvx2Tables {
  /// Channel deinterleave of 16 pixels a lane from the blocks a0, a1, a2 of their 48 bytes (bytes
  /// 0-15, 16-31, 32-47): byte p of a_k belongs to channel (p + k) % 3, so channel c takes a_k
  /// where p % 3 == (c - k) % 3, blended by residue[r] (0xFF where p % 3 == r), then put in pixel
  /// order by order[c] (pixel i: position (3 i + c) % 16).
  alignas(32) std::array<std::array<std::uint8_t, 32>, 3> residue{};
  alignas(32) std::array<std::array<std::uint8_t, 32>, 3> order{};
  /// dword[2 h + e]: bytes 8 h + e, 8 h + e + 2, 8 h + e + 4, 8 h + e + 6 of each lane to 32-bit
  /// lanes (h = 0, 1; e = 0, 1)
  alignas(32) std::array<std::array<std::uint8_t, 32>, 4> dword{};
  /// compress[m]: the 16-bit lanes i of 8 with bit i of m set, moved to the front in order
  alignas(16) std::array<std::array<std::uint8_t, 16>, 256> compress{};
};

[[nodiscard]] constexpr HsAvx2Tables make_hs_avx2_tables() noexcept {
  HsAvx2Tables t{};
  for (std::size_t lane = 0; lane < 2; ++lane) {
    for (std::size_t c = 0; c < 3; ++c) {
      for (std::size_t i = 0; i < 16; ++i) {
        t.residue[c][16 * lane + i] = static_cast<std::uint8_t>(i % 3 == c ? 0xFF : 0);
        t.order[c][16 * lane + i] = static_cast<std::uint8_t>((3 * i + c) % 16);
      }
    }
    for (std::size_t k = 0; k < 4; ++k) {
      for (std::size_t j = 0; j < 16; ++j) {
        const std::size_t byte = 8 * (k / 2) + k % 2 + 2 * (j / 4);
        t.dword[k][16 * lane + j] = static_cast<std::uint8_t>(j % 4 == 0 ? byte : 0x80);
      }
    }
  }
  for (std::size_t m = 0; m < 256; ++m) {
    std::size_t n = 0;
    for (std::size_t i = 0; i < 8; ++i) {
      if (((m >> i) & 1) == 0) continue;
      t.compress[m][2 * n] = static_cast<std::uint8_t>(2 * i);
      t.compress[m][2 * n + 1] = static_cast<std::uint8_t>(2 * i + 1);
      ++n;
    }
    for (std::size_t j = 2 * n; j < 16; ++j) t.compress[m][j] = 0x80;
  }
  return t;
}

inline constexpr HsAvx2Tables kHsAvx2Tables = make_hs_avx2_tables();

PFOLLOW_HS_AVX2 inline __m256i hs_load32_avx2(const std::array<std::uint8_t, 32>& a) noexcept {
  return _mm256_load_si256(reinterpret_cast<const __m256i*>(a.data()));
}

/// Channel c (0, 1, 2) of 32 pixels: lane l of a0, a1, a2 holds bytes 0-15, 16-31, 32-47 of the
/// 16 pixels of lane l.
PFOLLOW_HS_AVX2 inline __m256i hs_channel_avx2(__m256i a0, __m256i a1, __m256i a2,
                                               std::size_t c) noexcept {
  const HsAvx2Tables& at = kHsAvx2Tables;
  const __m256i x = _mm256_blendv_epi8(a0, a1, hs_load32_avx2(at.residue[(c + 2) % 3]));
  const __m256i y = _mm256_blendv_epi8(x, a2, hs_load32_avx2(at.residue[(c + 1) % 3]));
  return _mm256_shuffle_epi8(y, hs_load32_avx2(at.order[c]));
}

/// State of the AVX2 counting form: a step's indices go to one of two buffers and are counted
/// during the next step.
struct HsCountState {
  HsCounters counters;
  std::array<std::uint16_t*, 2> buffer{};  ///< room for 32 entries each
  std::uint16_t* pending = nullptr;        ///< indices not counted yet
  int pending_n = 0;
};

/// The per-configuration values and the constants of the AVX2 kernel, set once a call (the
/// compiler may not keep them in registers itself: every vector store might alias the tables).
struct HsAvx2Params {
  __m256i s_bins;     ///< 16-bit lanes
  __m256i s_bins256;  ///< s_bins << 8, 16-bit lanes
  __m256i h_mul;      ///< 16-bit lanes
  __m256i s_min;      ///< clamped to [0, 256] (S, V <= 255), 16-bit lanes
  __m256i v_min;
  __m256i trash;
  __m256i one8;    ///< 1 in bytes
  __m256i two8;    ///< 2 in bytes
  __m256i four8;   ///< 4 in bytes
  __m256i k180;    ///< 180 in 16-bit lanes
  __m256i half32;  ///< 2048 in 32-bit lanes
  __m256 s_num;    ///< 255 << 12
  __m256 h_num;    ///< 30 << 12
  __m256i even16;  ///< 1 in 32-bit lanes: vpmaddwd by it sign-extends the even 16-bit lanes
  __m256i odd16;   ///< 1 << 16 in 32-bit lanes: the same for the odd 16-bit lanes
  HsCountState* count = nullptr;  ///< the counting form's state (kCount)
};

PFOLLOW_HS_AVX2 inline HsAvx2Params hs_avx2_params(const HsKernelTables& t) noexcept {
  const auto clamp256 = [](int x) { return static_cast<short>(x < 0 ? 0 : x > 256 ? 256 : x); };
  HsAvx2Params c;
  c.s_bins = _mm256_set1_epi16(static_cast<short>(t.s_bins));
  c.s_bins256 = _mm256_set1_epi16(static_cast<short>(t.s_bins << 8));
  c.h_mul = _mm256_set1_epi16(static_cast<short>(t.h_mul));
  c.s_min = _mm256_set1_epi16(clamp256(t.s_min));
  c.v_min = _mm256_set1_epi16(clamp256(t.v_min));
  c.trash = _mm256_set1_epi16(static_cast<short>(t.trash));
  c.one8 = _mm256_set1_epi8(1);
  c.two8 = _mm256_set1_epi8(2);
  c.four8 = _mm256_set1_epi8(4);
  c.k180 = _mm256_set1_epi16(180);
  c.half32 = _mm256_set1_epi32(1 << (kHsvShift - 1));
  c.s_num = _mm256_set1_ps(static_cast<float>(255 << kHsvShift));
  c.h_num = _mm256_set1_ps(static_cast<float>(30 << kHsvShift));
  c.even16 = _mm256_set1_epi32(1);
  c.odd16 = _mm256_set1_epi32(1 << 16);
  return c;
}

/// round(num / x) in 32-bit lanes for x in 1..255 (OpenCV's sdiv, num = 255 << 12, and hdiv180,
/// num = (180 << 12) / 6 = 30 << 12, detail/hsv.hpp), exact in the default rounding mode (round
/// to nearest, hs_mxcsr_round_to_nearest()): the float quotient q is correctly rounded (relative
/// error <= 2^-24); no exact quotient num / x is a half-integer (num has 12 or 13 factors of 2, x
/// at most 7) and each lies at least 1 / (2 x) from one, more than num / x 2^-24 (num < 2^23); so
/// vcvtps2dq (to nearest) gives the rounded quotient.
PFOLLOW_HS_AVX2 inline __m256i hs_round_quotient_avx2(__m256 num, __m256i x) noexcept {
  return _mm256_cvtps_epi32(_mm256_div_ps(num, _mm256_cvtepi32_ps(x)));
}

/// S and H (OpenCV's formulas of detail/hsv.hpp) of 8 pixels before the final shift, in 32-bit
/// lanes: ps = diff sdiv[V] + 2048 (< 2^20), ph = h' hdiv[diff] + 2048 (|ph| < 2^20), from the
/// divisors V and diff with 0 replaced by 1 (whose quotient a zero diff or h' then multiplies),
/// diff and h'.
PFOLLOW_HS_AVX2 inline void hs_sh8_avx2(__m256i v_div, __m256i d_div, __m256i diff, __m256i hp,
                                        const HsAvx2Params& c, __m256i& ps, __m256i& ph) noexcept {
  const __m256i sdiv = hs_round_quotient_avx2(c.s_num, v_div);
  const __m256i hdiv = hs_round_quotient_avx2(c.h_num, d_div);
  ps = _mm256_add_epi32(_mm256_mullo_epi32(diff, sdiv), c.half32);
  ph = _mm256_add_epi32(_mm256_mullo_epi32(hp, hdiv), c.half32);
}

/// Bin indices of 32 pixels (channels r, g, b, bytes; lane l holds pixels 16 l .. 16 l + 15):
/// pixels 0-7 | 16-23 to idx0, 8-15 | 24-31 to idx1, 16-bit lanes. kMul: the hue bin is (H h_mul)
/// >> 16 (HsKernelTables::h_mul != 0), else h_offset is read with vpgatherdd. kGate: s_min or v_min
/// is above 0 (else no pixel is gated).
template <bool kMul, bool kGate>
PFOLLOW_HS_AVX2 inline __attribute__((always_inline)) void hs_bins32_avx2(
    __m256i r, __m256i g, __m256i b, const HsAvx2Params& c, const HsKernelTables& t, __m256i& idx0,
    __m256i& idx1) noexcept {
  const HsAvx2Tables& at = kHsAvx2Tables;
  const __m256i zero = _mm256_setzero_si256();
  const __m256i one8 = c.one8;
  const __m256i v = _mm256_max_epu8(_mm256_max_epu8(r, g), b);
  const __m256i diff = _mm256_sub_epi8(v, _mm256_min_epu8(_mm256_min_epu8(r, g), b));
  const __m256i vr = _mm256_cmpeq_epi8(v, r);
  const __m256i vg = _mm256_cmpeq_epi8(v, g);
  // h' = x - y + k diff, (x, y, k) = (G, B, 0) if V == R, else (B, R, 2) if V == G, else (R, G, 4)
  // (in [-255, 1275]); x + k diff by vpmaddubsw of the byte pairs (x, diff) and (1, k).
  const __m256i x = _mm256_blendv_epi8(_mm256_blendv_epi8(r, b, vg), g, vr);
  const __m256i y = _mm256_blendv_epi8(_mm256_blendv_epi8(g, r, vg), b, vr);
  const __m256i k = _mm256_andnot_si256(vr, _mm256_blendv_epi8(c.four8, c.two8, vg));
  const __m256i v_div = _mm256_max_epu8(v, one8);
  const __m256i d_div = _mm256_max_epu8(diff, one8);
  // Halves hx in 16-bit lanes: [0] pixels 0-7 | 16-23 (unpacklo), [1] pixels 8-15 | 24-31
  // (unpackhi).
  const __m256i hp[2] = {// NOLINT: std::array drops the vector type's attributes
                         _mm256_sub_epi16(_mm256_maddubs_epi16(_mm256_unpacklo_epi8(x, diff),
                                                               _mm256_unpacklo_epi8(one8, k)),
                                          _mm256_unpacklo_epi8(y, zero)),
                         _mm256_sub_epi16(_mm256_maddubs_epi16(_mm256_unpackhi_epi8(x, diff),
                                                               _mm256_unpackhi_epi8(one8, k)),
                                          _mm256_unpackhi_epi8(y, zero))};
  __m256i res[2];  // NOLINT
  PFOLLOW_UNROLL_2
  for (int hx = 0; hx < 2; ++hx) {
    // 32-bit lanes: the even 16-bit lanes of half hx (e), then the odd ones (o); the results go
    // back to the 16-bit lanes they came from: the low half of x >> 12, the high half of x << 4
    // (= (x >> 12) << 16 there, |x| < 2^20).
    const __m256i dm_e = hs_load32_avx2(at.dword[static_cast<std::size_t>(2 * hx)]);
    const __m256i dm_o = hs_load32_avx2(at.dword[static_cast<std::size_t>(2 * hx + 1)]);
    __m256i ps_e;
    __m256i ps_o;
    __m256i ph_e;
    __m256i ph_o;
    hs_sh8_avx2(_mm256_shuffle_epi8(v_div, dm_e), _mm256_shuffle_epi8(d_div, dm_e),
                _mm256_shuffle_epi8(diff, dm_e), _mm256_madd_epi16(hp[hx], c.even16), c, ps_e,
                ph_e);
    hs_sh8_avx2(_mm256_shuffle_epi8(v_div, dm_o), _mm256_shuffle_epi8(d_div, dm_o),
                _mm256_shuffle_epi8(diff, dm_o), _mm256_madd_epi16(hp[hx], c.odd16), c, ps_o, ph_o);
    const __m256i s = _mm256_blend_epi16(_mm256_srli_epi32(ps_e, kHsvShift),  // S <= 255
                                         _mm256_slli_epi32(ps_o, 4), 0xAA);
    __m256i h = _mm256_blend_epi16(_mm256_srli_epi32(ph_e, kHsvShift),  // H in [-30, 180)
                                   _mm256_slli_epi32(ph_o, 4), 0xAA);
    h = _mm256_min_epu16(h, _mm256_add_epi16(h, c.k180));   // + 180 where negative
    const __m256i sb = _mm256_mulhi_epu16(s, c.s_bins256);  // (S s_bins) >> 8
    __m256i bin;
    if constexpr (kMul) {
      bin = _mm256_add_epi16(_mm256_mullo_epi16(_mm256_mulhi_epu16(h, c.h_mul), c.s_bins), sb);
    } else {
      const __m256i o_lo =
          _mm256_i32gather_epi32(t.h_offset.data(), _mm256_unpacklo_epi16(h, zero), 4);
      const __m256i o_hi =
          _mm256_i32gather_epi32(t.h_offset.data(), _mm256_unpackhi_epi16(h, zero), 4);
      bin = _mm256_add_epi16(_mm256_packus_epi32(o_lo, o_hi), sb);  // h_offset <= trash < 2^16
    }
    if constexpr (kGate) {
      const __m256i v16 = hx == 0 ? _mm256_unpacklo_epi8(v, zero) : _mm256_unpackhi_epi8(v, zero);
      const __m256i gated =
          _mm256_or_si256(_mm256_cmpgt_epi16(c.s_min, s), _mm256_cmpgt_epi16(c.v_min, v16));
      res[hx] = _mm256_blendv_epi8(bin, c.trash, gated);
    } else {
      res[hx] = bin;
    }
  }
  idx0 = res[0];
  idx1 = res[1];
}

/// 16 bytes at lo in lane 0, 16 at hi in lane 1.
PFOLLOW_HS_AVX2 inline __m256i hs_load2x16_avx2(const std::uint8_t* lo,
                                                const std::uint8_t* hi) noexcept {
  return _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo))),
      _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi)), 1);
}

/// 32 contiguous pixels at p (96 bytes) as hs_channel_avx2 takes them: three loads, two blends
/// and one lane permutation.
PFOLLOW_HS_AVX2 inline void hs_load96_avx2(const std::uint8_t* p, __m256i& a0, __m256i& a1,
                                           __m256i& a2) noexcept {
  const __m256i l0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  const __m256i l1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 32));
  const __m256i l2 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 64));
  a0 = _mm256_blend_epi32(l0, l1, 0xF0);         // bytes 0-15 | 48-63
  a1 = _mm256_permute2x128_si256(l0, l2, 0x21);  // bytes 16-31 | 64-79
  a2 = _mm256_blend_epi32(l1, l2, 0xF0);         // bytes 32-47 | 80-95
}

/// One 32-pixel step on the blocks a0, a1, a2 of hs_channel_avx2: writes the indices of the
/// pixels set in `live` (bit i: pixel i, ascending) to o and returns the new end (o has room for
/// 32 more); kCount: counts them into c.count (the pending indices of the step before, then these
/// are pending) and returns its other buffer.
template <bool kMul, bool kGate, bool kCount>
PFOLLOW_HS_AVX2 inline __attribute__((always_inline)) std::uint16_t* hs_step_avx2(
    __m256i a0, __m256i a1, __m256i a2, bool bgr, std::uint32_t live, const HsAvx2Params& c,
    const HsKernelTables& t, std::uint16_t* o) noexcept {
  const __m256i c0 = hs_channel_avx2(a0, a1, a2, 0);
  const __m256i c1 = hs_channel_avx2(a0, a1, a2, 1);
  const __m256i c2 = hs_channel_avx2(a0, a1, a2, 2);
  __m256i idx0;
  __m256i idx1;
  hs_bins32_avx2<kMul, kGate>(bgr ? c2 : c0, c1, bgr ? c0 : c2, c, t, idx0, idx1);
  // Pixels 0-7, 8-15, 16-23, 24-31.
  const __m128i q[4] = {_mm256_castsi256_si128(idx0), _mm256_castsi256_si128(idx1),  // NOLINT
                        _mm256_extracti128_si256(idx0, 1), _mm256_extracti128_si256(idx1, 1)};
  std::uint16_t* e = o;
  if ((live & (live + 1)) == 0) {  // pixels 0 .. n-1 (always so without a mask)
    for (int j = 0; j < 4; ++j) _mm_storeu_si128(reinterpret_cast<__m128i*>(o + 8 * j), q[j]);
    e += popcount32(live);
  } else {
    for (int j = 0; j < 4; ++j) {
      const std::uint32_t m = (live >> (8 * j)) & 255u;
      const __m128i sel =
          _mm_load_si128(reinterpret_cast<const __m128i*>(kHsAvx2Tables.compress[m].data()));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(e), _mm_shuffle_epi8(q[j], sel));
      e += popcount32(m);
    }
  }
  if constexpr (kCount) {
    // Count the previous step's indices (stored long enough ago to be read without waiting on
    // store forwarding), keep these for the next step, write the next ones to the other buffer.
    HsCountState& st = *c.count;
    hs_count_indices(st.pending, st.pending_n, st.counters);
    st.pending = o;
    st.pending_n = static_cast<int>(e - o);
    return o == st.buffer[0] ? st.buffer[1] : st.buffer[0];
  } else {
    return e;
  }
}

/// Mask bits of 32 (n = 32) or 16 (n = 16) mask bytes at m (bit i: m[i] != 0).
PFOLLOW_HS_AVX2 inline std::uint32_t hs_mask_bits_avx2(const std::uint8_t* m, int n) noexcept {
  if (n == 32) {
    const __m256i x = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(m));
    return ~static_cast<std::uint32_t>(
        _mm256_movemask_epi8(_mm256_cmpeq_epi8(x, _mm256_setzero_si256())));
  }
  const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(m));
  return ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(x, _mm_setzero_si128()))) &
         0xFFFFu;
}

/// The AVX2 row kernel for one hue-bin form: 32-pixel steps; the last 1..31 pixels by a step over
/// the row's last 32 pixels (width >= 32, the ones done before not counted again) or through a
/// zero-padded copy.
template <bool kMul, bool kGate, bool kCount>
[[nodiscard]] PFOLLOW_HS_AVX2 inline int hs_bins_row_avx2_impl(const std::uint8_t* px, int width,
                                                               bool bgr, const std::uint8_t* mask,
                                                               const HsAvx2Params& c,
                                                               const HsKernelTables& t,
                                                               std::uint16_t* out) noexcept {
  std::uint16_t* o = out;
  int i = 0;
  for (; i + 32 <= width; i += 32) {
    const std::uint32_t live = mask != nullptr ? hs_mask_bits_avx2(mask + i, 32) : ~0u;
    if (live == 0) continue;
    __m256i a0;
    __m256i a1;
    __m256i a2;
    hs_load96_avx2(px + static_cast<std::ptrdiff_t>(i) * 3, a0, a1, a2);
    o = hs_step_avx2<kMul, kGate, kCount>(a0, a1, a2, bgr, live, c, t, o);
  }
  const int rest = width - i;
  if (rest == 0) return static_cast<int>(o - out);
  if (width >= 32) {
    const int i0 = width - 32;
    std::uint32_t live = ~0u << (32 - rest);
    if (mask != nullptr) live &= hs_mask_bits_avx2(mask + i0, 32);
    if (live != 0) {
      __m256i a0;
      __m256i a1;
      __m256i a2;
      hs_load96_avx2(px + static_cast<std::ptrdiff_t>(i0) * 3, a0, a1, a2);
      o = hs_step_avx2<kMul, kGate, kCount>(a0, a1, a2, bgr, live, c, t, o);
    }
    return static_cast<int>(o - out);
  }
  std::uint32_t live = (1u << rest) - 1u;
  if (mask != nullptr) {
    std::uint32_t m = 0;
    for (int k = 0; k < rest; ++k) m |= static_cast<std::uint32_t>(mask[k] != 0) << k;
    live &= m;
  }
  if (live != 0) {
    alignas(32) std::array<std::uint8_t, 96> tail_px{};
    std::copy(px, px + 3 * rest, tail_px.begin());
    __m256i a0;
    __m256i a1;
    __m256i a2;
    hs_load96_avx2(tail_px.data(), a0, a1, a2);
    o = hs_step_avx2<kMul, kGate, kCount>(a0, a1, a2, bgr, live, c, t, o);
  }
  return static_cast<int>(o - out);
}

/// AVX2 kernel, same contract and output as hs_bins_row_scalar. The CPU must support AVX2.
[[nodiscard]] PFOLLOW_HS_AVX2 inline int hs_bins_row_avx2(const std::uint8_t* px, int width,
                                                          bool bgr, const std::uint8_t* mask,
                                                          const HsKernelTables& t,
                                                          std::uint16_t* out) noexcept {
  if (!hs_mxcsr_round_to_nearest()) return hs_bins_row_scalar(px, width, bgr, mask, t, out);
  const HsAvx2Params c = hs_avx2_params(t);
  const bool gate = t.s_min > 0 || t.v_min > 0;
  if (t.h_mul != 0) {
    return gate ? hs_bins_row_avx2_impl<true, true, false>(px, width, bgr, mask, c, t, out)
                : hs_bins_row_avx2_impl<true, false, false>(px, width, bgr, mask, c, t, out);
  }
  return gate ? hs_bins_row_avx2_impl<false, true, false>(px, width, bgr, mask, c, t, out)
              : hs_bins_row_avx2_impl<false, false, false>(px, width, bgr, mask, c, t, out);
}

/// The AVX2 rows kernel for one hue-bin form (hs_bins_rows_avx2).
template <bool kMul, bool kGate, bool kCount>
[[nodiscard]] PFOLLOW_HS_AVX2 inline int hs_bins_rows_avx2_impl(
    const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows, bool bgr,
    const std::uint8_t* mask, std::ptrdiff_t mask_stride, const HsAvx2Params& c,
    const HsKernelTables& t, std::uint16_t* out) noexcept {
  const int full = width / 32 * 32;
  const int tail = width - full;
  std::uint16_t* o = out;
  const auto mask_row = [&](int j) { return mask != nullptr ? mask + j * mask_stride : nullptr; };
  if (tail == 0 || tail > 16 || width < 16 || rows == 1) {
    for (int j = 0; j < rows; ++j)
      o += hs_bins_row_avx2_impl<kMul, kGate, kCount>(px + j * stride, width, bgr, mask_row(j), c,
                                                      t, o);
    return static_cast<int>(o - out);
  }
  // The last 16 pixels of rows j and j + 1 (of which the last `tail` are not done yet) in one
  // step, lanes 0 and 1.
  const std::uint32_t tail_bits = (0xFFFFu << (16 - tail)) & 0xFFFFu;
  const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(width - 16) * 3;
  for (int j = 0; j < rows; j += 2) {
    const bool pair = j + 1 < rows;
    const std::uint8_t* row0 = px + j * stride;
    const std::uint8_t* row1 = pair ? row0 + stride : row0;
    if (full > 0) {
      o += hs_bins_row_avx2_impl<kMul, kGate, kCount>(row0, full, bgr, mask_row(j), c, t, o);
      if (pair)
        o += hs_bins_row_avx2_impl<kMul, kGate, kCount>(row1, full, bgr, mask_row(j + 1), c, t, o);
    }
    std::uint32_t live = tail_bits | (pair ? tail_bits << 16 : 0u);
    if (mask != nullptr) {
      std::uint32_t m = hs_mask_bits_avx2(mask_row(j) + width - 16, 16);
      if (pair) m |= hs_mask_bits_avx2(mask_row(j + 1) + width - 16, 16) << 16;
      live &= m;
    }
    if (live != 0) {
      const std::uint8_t* p0 = row0 + at;
      const std::uint8_t* p1 = row1 + at;
      o = hs_step_avx2<kMul, kGate, kCount>(hs_load2x16_avx2(p0, p1),
                                            hs_load2x16_avx2(p0 + 16, p1 + 16),
                                            hs_load2x16_avx2(p0 + 32, p1 + 32), bgr, live, c, t, o);
    }
  }
  return static_cast<int>(o - out);
}

/// AVX2 form of hs_bins_rows_scalar (same multiset of indices, not the same order): rows whose
/// width w has w % 32 <= 16 (and w >= 16) get the last 16 pixels of two rows in one step.
[[nodiscard]] PFOLLOW_HS_AVX2 inline int hs_bins_rows_avx2(
    const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows, bool bgr,
    const std::uint8_t* mask, std::ptrdiff_t mask_stride, const HsKernelTables& t,
    std::uint16_t* out) noexcept {
  if (!hs_mxcsr_round_to_nearest()) {
    return hs_bins_rows_scalar(px, stride, width, rows, bgr, mask, mask_stride, t, out);
  }
  const HsAvx2Params c = hs_avx2_params(t);
  const bool gate = t.s_min > 0 || t.v_min > 0;
  if (t.h_mul != 0) {
    return gate ? hs_bins_rows_avx2_impl<true, true, false>(px, stride, width, rows, bgr, mask,
                                                            mask_stride, c, t, out)
                : hs_bins_rows_avx2_impl<true, false, false>(px, stride, width, rows, bgr, mask,
                                                             mask_stride, c, t, out);
  }
  return gate ? hs_bins_rows_avx2_impl<false, true, false>(px, stride, width, rows, bgr, mask,
                                                           mask_stride, c, t, out)
              : hs_bins_rows_avx2_impl<false, false, false>(px, stride, width, rows, bgr, mask,
                                                            mask_stride, c, t, out);
}

/// Counting form of hs_bins_rows_avx2: the same indices counted into k (the per-step counting
/// overlaps the next step's vector work). Preconditions as hs_bins_rows_scalar.
PFOLLOW_HS_AVX2 inline void hs_count_rows_avx2(const std::uint8_t* px, std::ptrdiff_t stride,
                                               int width, int rows, bool bgr,
                                               const std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                               const HsKernelTables& t,
                                               const HsCounters& k) noexcept {
  if (!hs_mxcsr_round_to_nearest()) {
    std::array<std::uint16_t, kHsRowBuffer> idx;
    hs_count_indices(
        idx.data(),
        hs_bins_rows_scalar(px, stride, width, rows, bgr, mask, mask_stride, t, idx.data()), k);
    return;
  }
  alignas(32) std::array<std::uint16_t, 128> scratch;  // two steps' indices
  HsCountState st;
  st.counters = k;
  st.buffer = {scratch.data(), scratch.data() + 64};
  st.pending = scratch.data();
  HsAvx2Params c = hs_avx2_params(t);
  c.count = &st;
  std::uint16_t* o = scratch.data();
  const bool gate = t.s_min > 0 || t.v_min > 0;
  if (t.h_mul != 0) {
    static_cast<void>(gate ? hs_bins_rows_avx2_impl<true, true, true>(px, stride, width, rows, bgr,
                                                                      mask, mask_stride, c, t, o)
                           : hs_bins_rows_avx2_impl<true, false, true>(px, stride, width, rows, bgr,
                                                                       mask, mask_stride, c, t, o));
  } else {
    static_cast<void>(gate ? hs_bins_rows_avx2_impl<false, true, true>(px, stride, width, rows, bgr,
                                                                       mask, mask_stride, c, t, o)
                           : hs_bins_rows_avx2_impl<false, false, true>(
                                 px, stride, width, rows, bgr, mask, mask_stride, c, t, o));
  }
  hs_count_indices(st.pending, st.pending_n, k);
}

/// The per-configuration values of the SSE4.1 kernel (as HsAvx2Params, 128-bit).
struct HsSse41Params {
  __m128i s_bins;     ///< 16-bit lanes
  __m128i s_bins256;  ///< s_bins << 8, 16-bit lanes
  __m128i h_mul;      ///< 16-bit lanes
  __m128i s_min;      ///< clamped to [0, 256] (S, V <= 255), 16-bit lanes
  __m128i v_min;
  __m128i trash;
  __m128i one8;    ///< 1 in bytes
  __m128i two8;    ///< 2 in bytes
  __m128i four8;   ///< 4 in bytes
  __m128i k180;    ///< 180 in 16-bit lanes
  __m128i half32;  ///< 2048 in 32-bit lanes
  __m128 s_num;    ///< 255 << 12
  __m128 h_num;    ///< 30 << 12
  __m128i even16;  ///< 1 in 32-bit lanes (pmaddwd: sign-extends the even 16-bit lanes)
  __m128i odd16;   ///< 1 << 16 in 32-bit lanes (the odd 16-bit lanes)
};

PFOLLOW_TARGET_SSE41 inline HsSse41Params hs_sse41_params(const HsKernelTables& t) noexcept {
  const auto clamp256 = [](int x) { return static_cast<short>(x < 0 ? 0 : x > 256 ? 256 : x); };
  HsSse41Params c;
  c.s_bins = _mm_set1_epi16(static_cast<short>(t.s_bins));
  c.s_bins256 = _mm_set1_epi16(static_cast<short>(t.s_bins << 8));
  c.h_mul = _mm_set1_epi16(static_cast<short>(t.h_mul));
  c.s_min = _mm_set1_epi16(clamp256(t.s_min));
  c.v_min = _mm_set1_epi16(clamp256(t.v_min));
  c.trash = _mm_set1_epi16(static_cast<short>(t.trash));
  c.one8 = _mm_set1_epi8(1);
  c.two8 = _mm_set1_epi8(2);
  c.four8 = _mm_set1_epi8(4);
  c.k180 = _mm_set1_epi16(180);
  c.half32 = _mm_set1_epi32(1 << (kHsvShift - 1));
  c.s_num = _mm_set1_ps(static_cast<float>(255 << kHsvShift));
  c.h_num = _mm_set1_ps(static_cast<float>(30 << kHsvShift));
  c.even16 = _mm_set1_epi32(1);
  c.odd16 = _mm_set1_epi32(1 << 16);
  return c;
}

/// The first 16 bytes of an HsAvx2Tables row (its 128-bit lanes are alike).
PFOLLOW_TARGET_SSE41 inline __m128i hs_load16_sse41(const std::uint8_t* a) noexcept {
  return _mm_load_si128(reinterpret_cast<const __m128i*>(a));
}

/// Channel c (0, 1, 2) of 16 pixels from their 48 bytes a0, a1, a2 (hs_channel_avx2, one lane).
PFOLLOW_TARGET_SSE41 inline __m128i hs_channel_sse41(__m128i a0, __m128i a1, __m128i a2,
                                                     std::size_t c) noexcept {
  const HsAvx2Tables& at = kHsAvx2Tables;
  const __m128i x = _mm_blendv_epi8(a0, a1, hs_load16_sse41(at.residue[(c + 2) % 3].data()));
  const __m128i y = _mm_blendv_epi8(x, a2, hs_load16_sse41(at.residue[(c + 1) % 3].data()));
  return _mm_shuffle_epi8(y, hs_load16_sse41(at.order[c].data()));
}

/// round(num / x) in 32-bit lanes (hs_round_quotient_avx2; same proof, round to nearest).
PFOLLOW_TARGET_SSE41 inline __m128i hs_round_quotient_sse41(__m128 num, __m128i x) noexcept {
  return _mm_cvtps_epi32(_mm_div_ps(num, _mm_cvtepi32_ps(x)));
}

/// Bin indices of 16 pixels (channels r, g, b, bytes): pixels 0-7 to idx0, 8-15 to idx1, 16-bit
/// lanes; the hue bin is (H h_mul) >> 16 (HsKernelTables::h_mul != 0). kGate: s_min or v_min is
/// above 0. The steps of hs_bins32_avx2 on one 128-bit lane.
template <bool kGate>
PFOLLOW_TARGET_SSE41 inline __attribute__((always_inline)) void hs_bins16_sse41(
    __m128i r, __m128i g, __m128i b, const HsSse41Params& c, __m128i& idx0,
    __m128i& idx1) noexcept {
  const HsAvx2Tables& at = kHsAvx2Tables;
  const __m128i zero = _mm_setzero_si128();
  const __m128i one8 = c.one8;
  const __m128i v = _mm_max_epu8(_mm_max_epu8(r, g), b);
  const __m128i diff = _mm_sub_epi8(v, _mm_min_epu8(_mm_min_epu8(r, g), b));
  const __m128i vr = _mm_cmpeq_epi8(v, r);
  const __m128i vg = _mm_cmpeq_epi8(v, g);
  // h' = x - y + k diff (see hs_bins32_avx2), x + k diff by pmaddubsw.
  const __m128i x = _mm_blendv_epi8(_mm_blendv_epi8(r, b, vg), g, vr);
  const __m128i y = _mm_blendv_epi8(_mm_blendv_epi8(g, r, vg), b, vr);
  const __m128i k = _mm_andnot_si128(vr, _mm_blendv_epi8(c.four8, c.two8, vg));
  const __m128i v_div = _mm_max_epu8(v, one8);
  const __m128i d_div = _mm_max_epu8(diff, one8);
  const __m128i hp[2] = {
      // NOLINT: [0] pixels 0-7, [1] pixels 8-15
      _mm_sub_epi16(_mm_maddubs_epi16(_mm_unpacklo_epi8(x, diff), _mm_unpacklo_epi8(one8, k)),
                    _mm_unpacklo_epi8(y, zero)),
      _mm_sub_epi16(_mm_maddubs_epi16(_mm_unpackhi_epi8(x, diff), _mm_unpackhi_epi8(one8, k)),
                    _mm_unpackhi_epi8(y, zero))};
  __m128i res[2];  // NOLINT
  PFOLLOW_UNROLL_2
  for (int hx = 0; hx < 2; ++hx) {
    const __m128i dm_e = hs_load16_sse41(at.dword[static_cast<std::size_t>(2 * hx)].data());
    const __m128i dm_o = hs_load16_sse41(at.dword[static_cast<std::size_t>(2 * hx + 1)].data());
    const __m128i sdiv_e = hs_round_quotient_sse41(c.s_num, _mm_shuffle_epi8(v_div, dm_e));
    const __m128i sdiv_o = hs_round_quotient_sse41(c.s_num, _mm_shuffle_epi8(v_div, dm_o));
    const __m128i hdiv_e = hs_round_quotient_sse41(c.h_num, _mm_shuffle_epi8(d_div, dm_e));
    const __m128i hdiv_o = hs_round_quotient_sse41(c.h_num, _mm_shuffle_epi8(d_div, dm_o));
    const __m128i ps_e =
        _mm_add_epi32(_mm_mullo_epi32(_mm_shuffle_epi8(diff, dm_e), sdiv_e), c.half32);
    const __m128i ps_o =
        _mm_add_epi32(_mm_mullo_epi32(_mm_shuffle_epi8(diff, dm_o), sdiv_o), c.half32);
    const __m128i ph_e =
        _mm_add_epi32(_mm_mullo_epi32(_mm_madd_epi16(hp[hx], c.even16), hdiv_e), c.half32);
    const __m128i ph_o =
        _mm_add_epi32(_mm_mullo_epi32(_mm_madd_epi16(hp[hx], c.odd16), hdiv_o), c.half32);
    const __m128i s = _mm_blend_epi16(_mm_srli_epi32(ps_e, kHsvShift),  // S <= 255
                                      _mm_slli_epi32(ps_o, 4), 0xAA);
    __m128i h = _mm_blend_epi16(_mm_srli_epi32(ph_e, kHsvShift),  // H in [-30, 180)
                                _mm_slli_epi32(ph_o, 4), 0xAA);
    h = _mm_min_epu16(h, _mm_add_epi16(h, c.k180));      // + 180 where negative
    const __m128i sb = _mm_mulhi_epu16(s, c.s_bins256);  // (S s_bins) >> 8
    const __m128i bin = _mm_add_epi16(_mm_mullo_epi16(_mm_mulhi_epu16(h, c.h_mul), c.s_bins), sb);
    if constexpr (kGate) {
      const __m128i v16 = hx == 0 ? _mm_unpacklo_epi8(v, zero) : _mm_unpackhi_epi8(v, zero);
      const __m128i gated =
          _mm_or_si128(_mm_cmpgt_epi16(c.s_min, s), _mm_cmpgt_epi16(c.v_min, v16));
      res[hx] = _mm_blendv_epi8(bin, c.trash, gated);
    } else {
      res[hx] = bin;
    }
  }
  idx0 = res[0];
  idx1 = res[1];
}

/// Number of set bits of each byte value (the SSE4.1 kernel's target has no POPCNT: the builtin
/// would call libgcc).
[[nodiscard]] constexpr std::array<std::uint8_t, 256> make_hs_popcount8() noexcept {
  std::array<std::uint8_t, 256> t{};
  for (std::size_t m = 0; m < 256; ++m) {
    t[m] = static_cast<std::uint8_t>((m & 1) + t[m >> 1]);
  }
  return t;
}

inline constexpr std::array<std::uint8_t, 256> kHsPopcount8 = make_hs_popcount8();

/// One 16-pixel step on the 48 bytes at p: writes the indices of the pixels set in `live` (bit i:
/// pixel i, ascending; live != 0) to o and returns the new end (o has room for 16 more).
template <bool kGate>
PFOLLOW_TARGET_SSE41 inline __attribute__((always_inline)) std::uint16_t* hs_step_sse41(
    const std::uint8_t* p, bool bgr, std::uint32_t live, const HsSse41Params& c,
    std::uint16_t* o) noexcept {
  const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16));
  const __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32));
  const __m128i c0 = hs_channel_sse41(a0, a1, a2, 0);
  const __m128i c1 = hs_channel_sse41(a0, a1, a2, 1);
  const __m128i c2 = hs_channel_sse41(a0, a1, a2, 2);
  __m128i q[2];  // NOLINT: pixels 0-7, 8-15
  hs_bins16_sse41<kGate>(bgr ? c2 : c0, c1, bgr ? c0 : c2, c, q[0], q[1]);
  if ((live & (live + 1)) == 0) {  // pixels 0 .. n-1 (always so without a mask)
    _mm_storeu_si128(reinterpret_cast<__m128i*>(o), q[0]);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(o + 8), q[1]);
    return o + highest_bit32(live) + 1;  // live != 0
  }
  for (int j = 0; j < 2; ++j) {
    const std::uint32_t m = (live >> (8 * j)) & 255u;
    const __m128i sel = hs_load16_sse41(kHsAvx2Tables.compress[m].data());
    _mm_storeu_si128(reinterpret_cast<__m128i*>(o), _mm_shuffle_epi8(q[j], sel));
    o += kHsPopcount8[m];
  }
  return o;
}

/// Mask bits of the 16 mask bytes at m (bit i: m[i] != 0).
PFOLLOW_TARGET_SSE41 inline std::uint32_t hs_mask_bits_sse41(const std::uint8_t* m) noexcept {
  const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(m));
  return ~static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(x, _mm_setzero_si128()))) &
         0xFFFFu;
}

/// The SSE4.1 row kernel: 16-pixel steps; the last 1..15 pixels by a step over the row's last 16
/// pixels (width >= 16, the ones done before not counted again) or through a zero-padded copy.
template <bool kGate>
[[nodiscard]] PFOLLOW_TARGET_SSE41 inline int hs_bins_row_sse41_impl(const std::uint8_t* px,
                                                                     int width, bool bgr,
                                                                     const std::uint8_t* mask,
                                                                     const HsSse41Params& c,
                                                                     std::uint16_t* out) noexcept {
  std::uint16_t* o = out;
  int i = 0;
  for (; i + 16 <= width; i += 16) {
    const std::uint32_t live = mask != nullptr ? hs_mask_bits_sse41(mask + i) : 0xFFFFu;
    if (live == 0) continue;
    o = hs_step_sse41<kGate>(px + static_cast<std::ptrdiff_t>(i) * 3, bgr, live, c, o);
  }
  const int rest = width - i;
  if (rest == 0) return static_cast<int>(o - out);
  if (width >= 16) {
    const int i0 = width - 16;
    std::uint32_t live = (0xFFFFu << (16 - rest)) & 0xFFFFu;
    if (mask != nullptr) live &= hs_mask_bits_sse41(mask + i0);
    if (live != 0)
      o = hs_step_sse41<kGate>(px + static_cast<std::ptrdiff_t>(i0) * 3, bgr, live, c, o);
    return static_cast<int>(o - out);
  }
  std::uint32_t live = (1u << rest) - 1u;
  if (mask != nullptr) {
    std::uint32_t m = 0;
    for (int k = 0; k < rest; ++k) m |= static_cast<std::uint32_t>(mask[k] != 0) << k;
    live &= m;
  }
  if (live != 0) {
    alignas(16) std::array<std::uint8_t, 48> tail_px{};
    std::copy(px, px + 3 * rest, tail_px.begin());
    o = hs_step_sse41<kGate>(tail_px.data(), bgr, live, c, o);
  }
  return static_cast<int>(o - out);
}

/// SSSE3 + SSE4.1 kernel (no AVX), same contract and output as hs_bins_row_scalar: the AVX2
/// kernel's steps on 16 pixels. Runs the scalar reference for tables without a hue multiplier
/// (h_mul == 0) and when MXCSR does not round to nearest. The CPU must support SSSE3 and SSE4.1.
[[nodiscard]] PFOLLOW_TARGET_SSE41 inline int hs_bins_row_sse41(const std::uint8_t* px, int width,
                                                                bool bgr, const std::uint8_t* mask,
                                                                const HsKernelTables& t,
                                                                std::uint16_t* out) noexcept {
  if (t.h_mul == 0 || !hs_mxcsr_round_to_nearest())
    return hs_bins_row_scalar(px, width, bgr, mask, t, out);
  const HsSse41Params c = hs_sse41_params(t);
  return t.s_min > 0 || t.v_min > 0 ? hs_bins_row_sse41_impl<true>(px, width, bgr, mask, c, out)
                                    : hs_bins_row_sse41_impl<false>(px, width, bgr, mask, c, out);
}

/// SSE4.1 form of hs_bins_rows_scalar (same indices, same order): the row kernel row after row.
[[nodiscard]] PFOLLOW_TARGET_SSE41 inline int hs_bins_rows_sse41(
    const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows, bool bgr,
    const std::uint8_t* mask, std::ptrdiff_t mask_stride, const HsKernelTables& t,
    std::uint16_t* out) noexcept {
  if (t.h_mul == 0 || !hs_mxcsr_round_to_nearest())
    return hs_bins_rows_scalar(px, stride, width, rows, bgr, mask, mask_stride, t, out);
  const HsSse41Params c = hs_sse41_params(t);
  const bool gate = t.s_min > 0 || t.v_min > 0;
  std::uint16_t* o = out;
  for (int j = 0; j < rows; ++j) {
    const std::uint8_t* m = mask != nullptr ? mask + j * mask_stride : nullptr;
    o += gate ? hs_bins_row_sse41_impl<true>(px + j * stride, width, bgr, m, c, o)
              : hs_bins_row_sse41_impl<false>(px + j * stride, width, bgr, m, c, o);
  }
  return static_cast<int>(o - out);
}

/// 256-entry byte table look-up of 64 byte indices (two vpermi2b, one blend on the top bit).
PFOLLOW_HS_AVX512 inline __m512i hs_lut256_avx512(__m512i idx, const std::uint8_t* table) noexcept {
  const __m512i t0 = _mm512_load_si512(table);
  const __m512i t1 = _mm512_load_si512(table + 64);
  const __m512i t2 = _mm512_load_si512(table + 128);
  const __m512i t3 = _mm512_load_si512(table + 192);
  const __m512i lo = _mm512_permutex2var_epi8(t0, idx, t1);
  const __m512i hi = _mm512_permutex2var_epi8(t2, idx, t3);
  return _mm512_mask_blend_epi8(_mm512_movepi8_mask(idx), lo, hi);
}

/// Mask of the lowest k bits, 0 <= k (all 64 from k = 64 on).
[[nodiscard]] constexpr std::uint64_t hs_low_bits(int k) noexcept {
  return k >= 64 ? ~std::uint64_t{0} : k <= 0 ? 0 : (std::uint64_t{1} << k) - 1;
}

/// Lanes i of 64 whose byte 3 i + c is >= 128 (they read the (a1, a2) permutation).
[[nodiscard]] constexpr std::uint64_t hs_high_lanes(int c) noexcept {
  std::uint64_t m = 0;
  for (int i = 0; i < 64; ++i) m |= static_cast<std::uint64_t>(3 * i + c >= 128) << i;
  return m;
}

/// One 64-pixel step of the AVX-512 kernel on deinterleaved channels r, g, b (bytes): writes the
/// bin indices of the lanes set in `live` (ascending) to o and returns the new end. 16-bit work is
/// done on the even pixels (low bytes of the words) and the odd pixels (high bytes), interleaved
/// back at the end.
PFOLLOW_HS_AVX512 inline __attribute__((always_inline)) std::uint16_t* hs_step_avx512(
    __m512i r, __m512i g, __m512i b, std::uint64_t live, const HsKernelTables& t,
    std::uint16_t* o) noexcept {
  const HsSplitTables& st = kHsSplitTables;
  const __m512i low8 = _mm512_set1_epi16(0x00FF);
  const __m512i zero = _mm512_setzero_si512();
  const __m512i sbins = _mm512_set1_epi16(static_cast<short>(t.s_bins));
  const __m512i v = _mm512_max_epu8(_mm512_max_epu8(r, g), b);
  const __m512i diff = _mm512_sub_epi8(v, _mm512_min_epu8(_mm512_min_epu8(r, g), b));
  const __m512i s_a = hs_lut256_avx512(v, st.s_a.data());
  const __m512i s_b_lo = hs_lut256_avx512(v, st.s_b_lo.data());
  const __m512i s_b_hi = hs_lut256_avx512(v, st.s_b_hi.data());
  const __m512i h_c = hs_lut256_avx512(diff, st.h_c.data());
  const __m512i h_d_lo = hs_lut256_avx512(diff, st.h_d_lo.data());
  const __m512i h_d_hi = hs_lut256_avx512(diff, st.h_d_hi.data());
  const __m512i w_even = _mm512_load_si512(st.word_even.data());
  const __m512i w_odd = _mm512_load_si512(st.word_odd.data());
  // [0]: even pixels, [1]: odd pixels, 16-bit lanes.
  const __m512i r16[2] = {_mm512_and_si512(r, low8), _mm512_srli_epi16(r, 8)};        // NOLINT
  const __m512i g16[2] = {_mm512_and_si512(g, low8), _mm512_srli_epi16(g, 8)};        // NOLINT
  const __m512i b16[2] = {_mm512_and_si512(b, low8), _mm512_srli_epi16(b, 8)};        // NOLINT
  const __m512i v16[2] = {_mm512_and_si512(v, low8), _mm512_srli_epi16(v, 8)};        // NOLINT
  const __m512i d16[2] = {_mm512_and_si512(diff, low8), _mm512_srli_epi16(diff, 8)};  // NOLINT
  const __m512i sa16[2] = {_mm512_and_si512(s_a, low8), _mm512_srli_epi16(s_a, 8)};   // NOLINT
  const __m512i hc16[2] = {_mm512_and_si512(h_c, low8), _mm512_srli_epi16(h_c, 8)};   // NOLINT
  const __m512i sb16[2] = {_mm512_permutex2var_epi8(s_b_lo, w_even, s_b_hi),          // NOLINT
                           _mm512_permutex2var_epi8(s_b_lo, w_odd, s_b_hi)};
  const __m512i hd16[2] = {_mm512_permutex2var_epi8(h_d_lo, w_even, h_d_hi),  // NOLINT
                           _mm512_permutex2var_epi8(h_d_lo, w_odd, h_d_hi)};
  __m512i hue[2];      // NOLINT: std::array drops the vector type's attributes
  __m512i sat[2];      // NOLINT
  __mmask32 gated[2];  // NOLINT
  // Unrolled at -O2 too (a default-flags build): a rolled loop keeps these arrays on the stack.
  PFOLLOW_UNROLL_2
  for (int hx = 0; hx < 2; ++hx) {
    // S = diff a + mulhrs(diff, 8 b), H = h' c + mulhrs(h', 8 d) (file comment).
    const __m512i s = _mm512_add_epi16(_mm512_mullo_epi16(d16[hx], sa16[hx]),
                                       _mm512_mulhrs_epi16(d16[hx], sb16[hx]));
    const __m512i d2 = _mm512_add_epi16(d16[hx], d16[hx]);
    const __m512i not_g =
        _mm512_add_epi16(_mm512_sub_epi16(r16[hx], g16[hx]), _mm512_add_epi16(d2, d2));
    const __m512i at_g = _mm512_add_epi16(_mm512_sub_epi16(b16[hx], r16[hx]), d2);
    const __mmask32 k_r = _mm512_cmpeq_epi16_mask(v16[hx], r16[hx]);
    const __mmask32 k_g = _mm512_cmpeq_epi16_mask(v16[hx], g16[hx]);
    const __m512i hp = _mm512_mask_blend_epi16(k_r, _mm512_mask_blend_epi16(k_g, not_g, at_g),
                                               _mm512_sub_epi16(g16[hx], b16[hx]));
    __m512i h =
        _mm512_add_epi16(_mm512_mullo_epi16(hp, hc16[hx]), _mm512_mulhrs_epi16(hp, hd16[hx]));
    h = _mm512_mask_add_epi16(h, _mm512_cmplt_epi16_mask(h, zero), h, _mm512_set1_epi16(180));
    hue[hx] = h;
    sat[hx] = _mm512_srli_epi16(_mm512_mullo_epi16(s, sbins), 8);
    gated[hx] = static_cast<__mmask32>(
        _mm512_cmplt_epu16_mask(s, _mm512_set1_epi16(static_cast<short>(t.s_min))) |
        _mm512_cmplt_epu16_mask(v16[hx], _mm512_set1_epi16(static_cast<short>(t.v_min))));
  }
  // Hue bin: H (< 180) back to bytes in pixel order, 256-entry look-up, h_bin * s_bins + s_bin.
  const __m512i hb =
      hs_lut256_avx512(_mm512_or_si512(hue[0], _mm512_slli_epi16(hue[1], 8)), t.h_bin.data());
  const __m512i hb16[2] = {_mm512_and_si512(hb, low8), _mm512_srli_epi16(hb, 8)};  // NOLINT
  const __m512i trash = _mm512_set1_epi16(static_cast<short>(t.trash));
  __m512i idx[2];  // NOLINT
  PFOLLOW_UNROLL_2
  for (int hx = 0; hx < 2; ++hx) {
    const __m512i x = _mm512_add_epi16(_mm512_mullo_epi16(hb16[hx], sbins), sat[hx]);
    idx[hx] = _mm512_mask_mov_epi16(x, gated[hx], trash);
  }
  const __m512i first =
      _mm512_permutex2var_epi16(idx[0], _mm512_load_si512(st.interleave_lo.data()), idx[1]);
  const __m512i second =
      _mm512_permutex2var_epi16(idx[0], _mm512_load_si512(st.interleave_hi.data()), idx[1]);
  if ((live & (live + 1)) == 0) {  // lanes 0 .. n-1 (always so without a mask)
    _mm512_mask_storeu_epi16(o, static_cast<__mmask32>(live), first);
    _mm512_mask_storeu_epi16(o + 32, static_cast<__mmask32>(live >> 32), second);
    return o + __builtin_popcountll(live);
  }
  alignas(64) std::uint16_t tmp[64];  // NOLINT
  _mm512_store_si512(tmp, first);
  _mm512_store_si512(tmp + 32, second);
  return hs_compress_indices(tmp, live, o);
}

/// AVX-512 (F, BW, VBMI) kernel, same contract and output as hs_bins_row_scalar. The CPU must
/// support those extensions.
[[nodiscard]] PFOLLOW_HS_AVX512 inline int hs_bins_row_avx512(const std::uint8_t* px, int width,
                                                              bool bgr, const std::uint8_t* mask,
                                                              const HsKernelTables& t,
                                                              std::uint16_t* out) noexcept {
  const HsSplitTables& st = kHsSplitTables;
  const std::size_t cr = bgr ? 2 : 0;
  const std::size_t cb = 2 - cr;
  const __m512i r_lo = _mm512_load_si512(st.deint_lo[cr].data());
  const __m512i r_hi = _mm512_load_si512(st.deint_hi[cr].data());
  const __m512i g_lo = _mm512_load_si512(st.deint_lo[1].data());
  const __m512i g_hi = _mm512_load_si512(st.deint_hi[1].data());
  const __m512i b_lo = _mm512_load_si512(st.deint_lo[cb].data());
  const __m512i b_hi = _mm512_load_si512(st.deint_hi[cb].data());
  constexpr std::uint64_t kHigh0 = hs_high_lanes(0);
  constexpr std::uint64_t kHigh1 = hs_high_lanes(1);
  constexpr std::uint64_t kHigh2 = hs_high_lanes(2);
  const auto r_sel = static_cast<__mmask64>(bgr ? kHigh2 : kHigh0);
  const auto g_sel = static_cast<__mmask64>(kHigh1);
  const auto b_sel = static_cast<__mmask64>(bgr ? kHigh0 : kHigh2);
  std::uint16_t* o = out;
  for (int i = 0; i < width; i += 64) {
    const int n = width - i < 64 ? width - i : 64;
    std::uint64_t live = hs_low_bits(n);
    // Full steps use plain loads: a masked load is ~4x slower from memory than from the cache
    // (Zen 4), the row's last partial step keeps them.
    if (mask != nullptr) {
      const __m512i m = n == 64 ? _mm512_loadu_si512(mask + i)
                                : _mm512_maskz_loadu_epi8(static_cast<__mmask64>(live), mask + i);
      live = static_cast<std::uint64_t>(_mm512_test_epi8_mask(m, m));
      if (live == 0) continue;
    }
    const std::uint8_t* p = px + static_cast<std::ptrdiff_t>(i) * 3;
    const int nb = 3 * n;
    __m512i a0;
    __m512i a1;
    __m512i a2;
    if (n == 64) {
      a0 = _mm512_loadu_si512(p);
      a1 = _mm512_loadu_si512(p + 64);
      a2 = _mm512_loadu_si512(p + 128);
    } else {
      a0 = _mm512_maskz_loadu_epi8(static_cast<__mmask64>(hs_low_bits(nb)), p);
      a1 = _mm512_maskz_loadu_epi8(static_cast<__mmask64>(hs_low_bits(nb - 64)), p + 64);
      a2 = _mm512_maskz_loadu_epi8(static_cast<__mmask64>(hs_low_bits(nb - 128)), p + 128);
    }
    const __m512i r = _mm512_mask_blend_epi8(r_sel, _mm512_permutex2var_epi8(a0, r_lo, a1),
                                             _mm512_permutex2var_epi8(a1, r_hi, a2));
    const __m512i g = _mm512_mask_blend_epi8(g_sel, _mm512_permutex2var_epi8(a0, g_lo, a1),
                                             _mm512_permutex2var_epi8(a1, g_hi, a2));
    const __m512i b = _mm512_mask_blend_epi8(b_sel, _mm512_permutex2var_epi8(a0, b_lo, a1),
                                             _mm512_permutex2var_epi8(a1, b_hi, a2));
    o = hs_step_avx512(r, g, b, live, t, o);
  }
  return static_cast<int>(o - out);
}

/// AVX-512 form of hs_bins_rows_scalar (same multiset of indices, not the same order). Rows whose
/// width is not a multiple of 64 leave a tail of w % 64 pixels; tails of up to 21 pixels (one
/// 64-byte load) from several rows are packed into one 64-pixel step.
[[nodiscard]] PFOLLOW_HS_AVX512 inline int hs_bins_rows_avx512(
    const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows, bool bgr,
    const std::uint8_t* mask, std::ptrdiff_t mask_stride, const HsKernelTables& t,
    std::uint16_t* out) noexcept {
  const int full = width / 64 * 64;
  const int tail = width - full;
  std::uint16_t* o = out;
  if (tail == 0 || 3 * tail > 64 || rows == 1) {
    for (int j = 0; j < rows; ++j) {
      o += hs_bins_row_avx512(px + j * stride, width, bgr,
                              mask != nullptr ? mask + j * mask_stride : nullptr, t, o);
    }
    return static_cast<int>(o - out);
  }
  const HsSplitTables& st = kHsSplitTables;
  const std::size_t cr = bgr ? 2 : 0;
  const std::size_t cb = 2 - cr;
  const __m512i base_r = _mm512_load_si512(st.tail_base[cr].data());
  const __m512i base_g = _mm512_load_si512(st.tail_base[1].data());
  const __m512i base_b = _mm512_load_si512(st.tail_base[cb].data());
  const int slots = 64 / tail;
  const std::uint64_t tail_bits = hs_low_bits(tail);
  const auto tail_bytes = static_cast<__mmask64>(hs_low_bits(3 * tail));
  __m512i r = _mm512_setzero_si512();
  __m512i g = r;
  __m512i b = r;
  std::uint64_t live = 0;
  int slot = 0;
  for (int j = 0; j < rows; ++j) {
    const std::uint8_t* row = px + j * stride;
    const std::uint8_t* mrow = mask != nullptr ? mask + j * mask_stride : nullptr;
    if (full > 0) o += hs_bins_row_avx512(row, full, bgr, mrow, t, o);
    // Tail pixel k of this row goes to lane slot * tail + k: channel c reads byte 3 k + c.
    const int lane0 = slot * tail;
    std::uint64_t bits = tail_bits << lane0;
    if (mrow != nullptr) {
      const __m512i m = _mm512_maskz_loadu_epi8(static_cast<__mmask64>(tail_bits), mrow + full);
      bits = static_cast<std::uint64_t>(_mm512_test_epi8_mask(m, m)) << lane0;
    }
    if (bits != 0) {
      const __m512i a = _mm512_maskz_loadu_epi8(tail_bytes, row + 3 * full);
      const __m512i shift = _mm512_set1_epi8(static_cast<char>(3 * lane0));
      const auto k = static_cast<__mmask64>(tail_bits << lane0);
      r = _mm512_mask_permutexvar_epi8(r, k, _mm512_sub_epi8(base_r, shift), a);
      g = _mm512_mask_permutexvar_epi8(g, k, _mm512_sub_epi8(base_g, shift), a);
      b = _mm512_mask_permutexvar_epi8(b, k, _mm512_sub_epi8(base_b, shift), a);
      live |= bits;
    }
    if (++slot == slots || j == rows - 1) {
      if (live != 0) o = hs_step_avx512(r, g, b, live, t, o);
      live = 0;
      slot = 0;
    }
  }
  return static_cast<int>(o - out);
}

#undef PFOLLOW_HS_AVX2
#undef PFOLLOW_HS_AVX512
#undef PFOLLOW_UNROLL_2

#endif  // PFOLLOW_HS_X86_KERNELS

#if defined(PFOLLOW_HAVE_NEON_KERNELS)

/// The bytes of OpenCV's division tables (byte k of sdiv[i] and hdiv180[i], k = 0, 1, 2: both
/// are below 2^24), for 16 look-ups at once with vqtbl4q / vqtbx4q.
struct HsNeonTables {
  alignas(16) std::array<std::array<std::uint8_t, 256>, 3> sdiv{};
  alignas(16) std::array<std::array<std::uint8_t, 256>, 3> hdiv{};
};

[[nodiscard]] constexpr HsNeonTables make_hs_neon_tables() noexcept {
  HsNeonTables t{};
  for (std::size_t i = 0; i < 256; ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      t.sdiv[k][i] = static_cast<std::uint8_t>((kHsvDivTables.sdiv[i] >> (8 * k)) & 255);
      t.hdiv[k][i] = static_cast<std::uint8_t>((kHsvDivTables.hdiv180[i] >> (8 * k)) & 255);
    }
  }
  return t;
}

inline constexpr HsNeonTables kHsNeonTables = make_hs_neon_tables();

/// table[idx] for 16 byte indices into a 256-entry byte table: one vqtbl4q (entries 0..63), then
/// one vqtbx4q per further 64 entries (an index out of a look-up's range leaves the lane alone).
[[nodiscard]] inline uint8x16_t hs_lut256_neon(uint8x16_t idx, const std::uint8_t* table) noexcept {
  const uint8x16_t k64 = vdupq_n_u8(64);
  uint8x16_t r = vqtbl4q_u8(vld1q_u8_x4(table), idx);
  idx = vsubq_u8(idx, k64);
  r = vqtbx4q_u8(r, vld1q_u8_x4(table + 64), idx);
  idx = vsubq_u8(idx, k64);
  r = vqtbx4q_u8(r, vld1q_u8_x4(table + 128), idx);
  idx = vsubq_u8(idx, k64);
  return vqtbx4q_u8(r, vld1q_u8_x4(table + 192), idx);
}

/// 32-bit table values of 4 pixels from their bytes b0, b1, b2 (16-bit lanes lo = b0 | b1 << 8,
/// hi = b2).
[[nodiscard]] inline uint32x4_t hs_join_neon(uint16x4_t lo, uint16x4_t hi) noexcept {
  return vorrq_u32(vmovl_u16(lo), vshll_n_u16(hi, 16));
}

/// S and H of 4 pixels by OpenCV's formulas of detail/hsv.hpp in 32-bit lanes (exact: |products|
/// < 2^28): diff, h' and the tables' sdiv[V], hdiv180[diff].
inline void hs_sh4_neon(uint32x4_t diff, int32x4_t hp, uint32x4_t sdiv, int32x4_t hdiv,
                        uint32x4_t& s, int32x4_t& h) noexcept {
  constexpr int kHalf = 1 << (kHsvShift - 1);
  s = vshrq_n_u32(vmlaq_u32(vdupq_n_u32(kHalf), diff, sdiv), kHsvShift);
  h = vshrq_n_s32(vmlaq_s32(vdupq_n_s32(kHalf), hp, hdiv), kHsvShift);  // arithmetic shift
  h = vaddq_s32(h, vandq_s32(vreinterpretq_s32_u32(vcltzq_s32(h)), vdupq_n_s32(180)));
}

/// Bin indices of 16 pixels (channels r, g, b) into idx[0 .. 16).
inline void hs_bins16_neon(uint8x16_t r, uint8x16_t g, uint8x16_t b, const HsKernelTables& t,
                           std::uint16_t* idx) noexcept {
  const HsNeonTables& nt = kHsNeonTables;
  const uint8x16_t v = vmaxq_u8(vmaxq_u8(r, g), b);
  const uint8x16_t diff = vsubq_u8(v, vminq_u8(vminq_u8(r, g), b));
  const uint8x16_t vr = vceqq_u8(v, r);
  const uint8x16_t vg = vceqq_u8(v, g);
  const uint8x16_t sd0 = hs_lut256_neon(v, nt.sdiv[0].data());
  const uint8x16_t sd1 = hs_lut256_neon(v, nt.sdiv[1].data());
  const uint8x16_t sd2 = hs_lut256_neon(v, nt.sdiv[2].data());
  const uint8x16_t hd0 = hs_lut256_neon(diff, nt.hdiv[0].data());
  const uint8x16_t hd1 = hs_lut256_neon(diff, nt.hdiv[1].data());
  const uint8x16_t hd2 = hs_lut256_neon(diff, nt.hdiv[2].data());
  uint16x8_t s16[2];  // NOLINT: per half of the 16 pixels
  uint16x8_t h16[2];  // NOLINT
  for (int half = 0; half < 2; ++half) {
    const auto part = [half](uint8x16_t x) { return half == 0 ? vget_low_u8(x) : vget_high_u8(x); };
    const int16x8_t r16 = vreinterpretq_s16_u16(vmovl_u8(part(r)));
    const int16x8_t g16 = vreinterpretq_s16_u16(vmovl_u8(part(g)));
    const int16x8_t b16 = vreinterpretq_s16_u16(vmovl_u8(part(b)));
    const uint16x8_t d16 = vmovl_u8(part(diff));
    const int16x8_t d2 = vreinterpretq_s16_u16(vshlq_n_u16(d16, 1));
    // h' = G - B if V == R, else B - R + 2 diff if V == G, else R - G + 4 diff (in [-255, 1275]).
    const int16x8_t at_r = vsubq_s16(g16, b16);
    const int16x8_t at_g = vaddq_s16(vsubq_s16(b16, r16), d2);
    const int16x8_t at_b = vaddq_s16(vsubq_s16(r16, g16), vaddq_s16(d2, d2));
    const uint16x8_t m_r = vreinterpretq_u16_s16(vmovl_s8(vreinterpret_s8_u8(part(vr))));
    const uint16x8_t m_g = vreinterpretq_u16_s16(vmovl_s8(vreinterpret_s8_u8(part(vg))));
    const int16x8_t hp = vbslq_s16(m_r, at_r, vbslq_s16(m_g, at_g, at_b));
    const uint16x8_t sd_lo = vorrq_u16(vmovl_u8(part(sd0)), vshll_n_u8(part(sd1), 8));
    const uint16x8_t sd_hi = vmovl_u8(part(sd2));
    const uint16x8_t hd_lo = vorrq_u16(vmovl_u8(part(hd0)), vshll_n_u8(part(hd1), 8));
    const uint16x8_t hd_hi = vmovl_u8(part(hd2));
    uint32x4_t s_a;
    uint32x4_t s_b;
    int32x4_t h_a;
    int32x4_t h_b;
    hs_sh4_neon(vmovl_u16(vget_low_u16(d16)), vmovl_s16(vget_low_s16(hp)),
                hs_join_neon(vget_low_u16(sd_lo), vget_low_u16(sd_hi)),
                vreinterpretq_s32_u32(hs_join_neon(vget_low_u16(hd_lo), vget_low_u16(hd_hi))), s_a,
                h_a);
    hs_sh4_neon(vmovl_u16(vget_high_u16(d16)), vmovl_s16(vget_high_s16(hp)),
                hs_join_neon(vget_high_u16(sd_lo), vget_high_u16(sd_hi)),
                vreinterpretq_s32_u32(hs_join_neon(vget_high_u16(hd_lo), vget_high_u16(hd_hi))),
                s_b, h_b);
    s16[half] = vcombine_u16(vmovn_u32(s_a), vmovn_u32(s_b));  // S <= 255
    h16[half] = vcombine_u16(vmovn_u32(vreinterpretq_u32_s32(h_a)),
                             vmovn_u32(vreinterpretq_u32_s32(h_b)));  // H in [0, 180)
  }
  // Bins by the histogrammer's byte tables: h_bin[H] * s_bins + s_bin[S] (= h_offset[H] +
  // s_bin[S] for H < 180), trash when gated.
  const uint8x16_t hb =
      hs_lut256_neon(vcombine_u8(vmovn_u16(h16[0]), vmovn_u16(h16[1])), t.h_bin.data());
  const uint8x16_t sb =
      hs_lut256_neon(vcombine_u8(vmovn_u16(s16[0]), vmovn_u16(s16[1])), t.s_bin.data());
  const auto clamp256 = [](int x) {
    return static_cast<std::uint16_t>(x < 0 ? 0 : x > 256 ? 256 : x);  // S, V <= 255
  };
  const uint16x8_t s_min = vdupq_n_u16(clamp256(t.s_min));
  const uint16x8_t v_min = vdupq_n_u16(clamp256(t.v_min));
  const uint16x8_t trash = vdupq_n_u16(static_cast<std::uint16_t>(t.trash));
  const uint16x8_t s_bins = vdupq_n_u16(static_cast<std::uint16_t>(t.s_bins));
  for (int half = 0; half < 2; ++half) {
    const auto part = [half](uint8x16_t x) { return half == 0 ? vget_low_u8(x) : vget_high_u8(x); };
    const uint16x8_t x = vmlaq_u16(vmovl_u8(part(sb)), vmovl_u8(part(hb)), s_bins);
    const uint16x8_t gated =
        vorrq_u16(vcltq_u16(s16[half], s_min), vcltq_u16(vmovl_u8(part(v)), v_min));
    vst1q_u16(idx + 8 * half, vbslq_u16(gated, trash, x));
  }
}

/// Neon kernel (AArch64), same contract and output as hs_bins_row_scalar: 16 pixels a step (vld3
/// deinterleaves the channels), OpenCV's integer formulas in 32-bit lanes, every table read by
/// vqtbl4q / vqtbx4q; the last 1..15 pixels through a zero-padded copy. Steps whose mask is all
/// zero are skipped.
[[nodiscard]] inline int hs_bins_row_neon(const std::uint8_t* px, int width, bool bgr,
                                          const std::uint8_t* mask, const HsKernelTables& t,
                                          std::uint16_t* out) noexcept {
  alignas(16) static constexpr std::uint8_t kBit[16] = {1, 2, 4, 8, 16, 32, 64, 128,
                                                        1, 2, 4, 8, 16, 32, 64, 128};
  const uint8x16_t bit = vld1q_u8(kBit);
  const int cr = bgr ? 2 : 0;
  const int cb = 2 - cr;
  std::uint16_t* o = out;
  alignas(16) std::uint16_t tmp[16];
  alignas(16) std::uint8_t tail_px[48];
  for (int i = 0; i < width; i += 16) {
    const int n = width - i < 16 ? width - i : 16;
    std::uint32_t live = n == 16 ? 0xFFFFu : (1u << n) - 1u;
    if (mask != nullptr) {
      std::uint32_t m = 0;
      if (n == 16) {
        const uint8x16_t mk = vld1q_u8(mask + i);
        const uint8x16_t nz = vandq_u8(vtstq_u8(mk, mk), bit);
        m = static_cast<std::uint32_t>(vaddv_u8(vget_low_u8(nz))) |
            static_cast<std::uint32_t>(vaddv_u8(vget_high_u8(nz))) << 8;
      } else {
        for (int k = 0; k < n; ++k) m |= static_cast<std::uint32_t>(mask[i + k] != 0) << k;
      }
      live &= m;
      if (live == 0) continue;
    }
    const std::uint8_t* p = px + static_cast<std::ptrdiff_t>(i) * 3;
    if (n < 16) {
      std::copy(p, p + 3 * n, tail_px);
      std::fill(tail_px + 3 * n, tail_px + 48, std::uint8_t{0});
      p = tail_px;
    }
    const uint8x16x3_t c = vld3q_u8(p);
    const uint8x16_t r = cr == 0 ? c.val[0] : c.val[2];
    const uint8x16_t b = cb == 0 ? c.val[0] : c.val[2];
    if (live == 0xFFFFu) {
      hs_bins16_neon(r, c.val[1], b, t, o);  // out has room for 16 more
      o += 16;
    } else {
      hs_bins16_neon(r, c.val[1], b, t, tmp);
      for (; live != 0; live &= live - 1) *o++ = tmp[lowest_bit32(live)];
    }
  }
  return static_cast<int>(o - out);
}

/// Neon form of hs_bins_rows_scalar (same indices, same order): the row kernel row after row.
[[nodiscard]] inline int hs_bins_rows_neon(const std::uint8_t* px, std::ptrdiff_t stride, int width,
                                           int rows, bool bgr, const std::uint8_t* mask,
                                           std::ptrdiff_t mask_stride, const HsKernelTables& t,
                                           std::uint16_t* out) noexcept {
  int n = 0;
  for (int j = 0; j < rows; ++j) {
    n += hs_bins_row_neon(px + j * stride, width, bgr,
                          mask != nullptr ? mask + j * mask_stride : nullptr, t, out + n);
  }
  return n;
}

#endif  // PFOLLOW_HAVE_NEON_KERNELS

/// Row kernel k (Scalar when this build lacks it). Precondition: k runs on this CPU
/// (kernel_available(KernelFamily::Hs, k)); inputs as hs_bins_row_scalar.
[[nodiscard]] inline int hs_bins_row_with(SimdKernel k, const std::uint8_t* px, int width, bool bgr,
                                          const std::uint8_t* mask, const HsKernelTables& t,
                                          std::uint16_t* out) noexcept {
  switch (k) {
#if defined(PFOLLOW_HS_X86_KERNELS)
    case SimdKernel::Avx512Vbmi:
      return hs_bins_row_avx512(px, width, bgr, mask, t, out);
    case SimdKernel::Avx2:
      return hs_bins_row_avx2(px, width, bgr, mask, t, out);
    case SimdKernel::Sse41:
      return hs_bins_row_sse41(px, width, bgr, mask, t, out);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
    case SimdKernel::Neon:
      return hs_bins_row_neon(px, width, bgr, mask, t, out);
#endif
    default:
      return hs_bins_row_scalar(px, width, bgr, mask, t, out);
  }
}

/// Rows kernel k (Scalar when this build lacks it). Precondition: k runs on this CPU; inputs as
/// hs_bins_rows_scalar.
[[nodiscard]] inline int hs_bins_rows_with(SimdKernel k, const std::uint8_t* px,
                                           std::ptrdiff_t stride, int width, int rows, bool bgr,
                                           const std::uint8_t* mask, std::ptrdiff_t mask_stride,
                                           const HsKernelTables& t, std::uint16_t* out) noexcept {
  switch (k) {
#if defined(PFOLLOW_HS_X86_KERNELS)
    case SimdKernel::Avx512Vbmi:
      return hs_bins_rows_avx512(px, stride, width, rows, bgr, mask, mask_stride, t, out);
    case SimdKernel::Avx2:
      return hs_bins_rows_avx2(px, stride, width, rows, bgr, mask, mask_stride, t, out);
    case SimdKernel::Sse41:
      return hs_bins_rows_sse41(px, stride, width, rows, bgr, mask, mask_stride, t, out);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
    case SimdKernel::Neon:
      return hs_bins_rows_neon(px, stride, width, rows, bgr, mask, mask_stride, t, out);
#endif
    default:
      return hs_bins_rows_scalar(px, stride, width, rows, bgr, mask, mask_stride, t, out);
  }
}

/// The indices of hs_bins_rows_with(k, ...) counted into c (for SimdKernel::Avx2 by
/// hs_count_rows_avx2, else through a buffer). Preconditions as hs_bins_rows_with.
inline void hs_count_rows_with(SimdKernel k, const std::uint8_t* px, std::ptrdiff_t stride,
                               int width, int rows, bool bgr, const std::uint8_t* mask,
                               std::ptrdiff_t mask_stride, const HsKernelTables& t,
                               const HsCounters& c) noexcept {
#if defined(PFOLLOW_HS_X86_KERNELS)
  if (k == SimdKernel::Avx2) {
    hs_count_rows_avx2(px, stride, width, rows, bgr, mask, mask_stride, t, c);
    return;
  }
#endif
  std::array<std::uint16_t, kHsRowBuffer> idx;
  hs_count_indices(
      idx.data(),
      hs_bins_rows_with(k, px, stride, width, rows, bgr, mask, mask_stride, t, idx.data()), c);
}

/// The row kernel the library uses: kernel(KernelFamily::Hs) (see the file comment).
[[nodiscard]] inline int hs_bins_row(const std::uint8_t* px, int width, bool bgr,
                                     const std::uint8_t* mask, const HsKernelTables& t,
                                     std::uint16_t* out) noexcept {
  return hs_bins_row_with(kernel(KernelFamily::Hs), px, width, bgr, mask, t, out);
}

/// The rows kernel the library uses: kernel(KernelFamily::Hs).
[[nodiscard]] inline int hs_bins_rows(const std::uint8_t* px, std::ptrdiff_t stride, int width,
                                      int rows, bool bgr, const std::uint8_t* mask,
                                      std::ptrdiff_t mask_stride, const HsKernelTables& t,
                                      std::uint16_t* out) noexcept {
  return hs_bins_rows_with(kernel(KernelFamily::Hs), px, stride, width, rows, bgr, mask,
                           mask_stride, t, out);
}

/// hs_count_rows_with(kernel(KernelFamily::Hs), ...): the counting the library uses.
inline void hs_count_rows(const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows,
                          bool bgr, const std::uint8_t* mask, std::ptrdiff_t mask_stride,
                          const HsKernelTables& t, const HsCounters& c) noexcept {
  hs_count_rows_with(kernel(KernelFamily::Hs), px, stride, width, rows, bgr, mask, mask_stride, t,
                     c);
}

}  // namespace pfollow::detail
