/// @file
/// SIMD kernels of the packed Kinect v1 depth decode and player segmentation
/// (pfollow/depth_frame.hpp's segment_players_packed()) and of the closest depth in a window
/// (closest_depth_packed()), and their choice. Internal; part of
/// pfollow/depth_frame.hpp, which includes this file after the types the kernels use (including
/// this file alone includes depth_frame.hpp).
///
/// Kernels (KernelFamily::Depth, pfollow/detail/simd.hpp), identical results:
/// - segment_packed_scalar: the one-pixel-at-a-time reference (detail::segment_scan).
/// - segment_packed_avx2 (SimdKernel::Avx2): 32 pixels per step as two vectors of 16; labels,
///   player masks and depth classes by vector compares, zero-padded copies at row ends.
/// - segment_packed_avx512 (SimdKernel::Avx512Bw: AVX-512 F, BW, VL): 32 pixels per instruction,
///   masked loads and stores at row ends.
/// - segment_packed_neon (SimdKernel::Neon, AArch64): 16 pixels per step as two 8-lane vectors,
///   zero-padded copies at row ends.
/// The SIMD kernels turn the compares into one bit per pixel (PackedBlockMasks) and leave counts,
/// coordinate sums and boxes to popcounts (accumulate_block()); depth sums, minima and maxima come
/// from the per-player histograms afterwards (exact, one bin per mm). A vector compare of each
/// lane's histogram slot with its left neighbour's finds runs of equal depths of one player: a
/// block of long runs adds each run once (PendingBin), others count pixel by pixel.
///
/// Speed: at 640 x 480 with 44 % player pixels and depth noise (few runs) the AVX-512 and AVX2
/// kernels are about 23x and 22x the OpenCV form of the same statistics and about 50x a read pass
/// (benchmarks/README.md): what remains is the scalar histogram increment per valid player pixel,
/// which the exact median needs. Flat depths (runs) cost a small part of that.
/// segment_packed() runs kernel(KernelFamily::Depth), chosen at run time from the CPU by default
/// (on AArch64 at compile time: Neon).
///
/// Closest depth (closest_packed(), the same kernel choice; identical results):
/// closest_packed_scalar (detail::closest_scan), closest_packed_avx2 and closest_packed_avx512
/// (vector class masks and a per-row minimum); on AArch64 the scalar reference.

// Included first: depth_frame.hpp defines the types, then includes this file again.
#if !defined(PFOLLOW_DEPTH_FRAME_TYPES_DEFINED)
#include "pfollow/depth_frame.hpp"
#elif !defined(PFOLLOW_DETAIL_DEPTH_KERNEL_HPP)
#define PFOLLOW_DETAIL_DEPTH_KERNEL_HPP

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "pfollow/detail/simd.hpp"

namespace pfollow::detail {

/// One-bit-per-pixel masks of a block of up to 32 packed pixels (bit k = pixel u0 + k), built by
/// the SIMD kernels and consumed by accumulate_block().
struct PackedBlockMasks {
  std::array<std::uint32_t, kMaxPlayers> player{};  ///< player[p - 1]: label p
  std::uint32_t zero = 0;                           ///< depth 0
  std::uint32_t valid = 0;                          ///< depth in [lo, hi]
  std::uint32_t far = 0;                            ///< depth > hi
};

/// Histogram slot of lane k of a block: (p - 1) * 8192 + (d - lo) for a valid depth of player p,
/// else the scratch bin kScratchBin0 + k of player 1 (read only when the valid range leaves it
/// unused).
inline constexpr int kScratchBin0 = kDepthHistogramBins - 32;

/// Sum of the set bit positions of a 32-bit mask (one popcount per bit of the position).
[[nodiscard]] inline int bit_index_sum(std::uint32_t m) noexcept {
  return popcount32(m & 0xAAAAAAAAu) + 2 * popcount32(m & 0xCCCCCCCCu) +
         4 * popcount32(m & 0xF0F0F0F0u) + 8 * popcount32(m & 0xFF00FF00u) +
         16 * popcount32(m & 0xFFFF0000u);
}

/// A histogram increment held back in registers: `count` more for slot `slot` (none while
/// count == 0). Consecutive valid pixels of one player often have the same depth (a flat surface,
/// Kinect v1's coarse depth steps far away); adding their run once breaks the chain of
/// load-increment-store on one bin (store-to-load forwarding per pixel).
struct PendingBin {
  std::uint32_t slot = 0;
  std::uint32_t count = 0;
};

/// Adds the held-back run to its bin and empties `pend`.
inline void flush_pending(PendingBin& pend, DepthHistograms& hist) noexcept {
  if (pend.count != 0)
    hist.bins[pend.slot >> 13][pend.slot & (kDepthHistogramBins - 1)] += pend.count;
  pend.count = 0;
}

/// Row statistics of a block scan, once per row: the players seen in row v (their count grew)
/// get v in their row span and v times their new pixels in sum_v.
struct RowSpans {
  std::array<std::int64_t, kMaxPlayers + 1> count_before{};
  void begin(const LabelAccums& acc) noexcept {
    for (int p = 1; p <= kMaxPlayers; ++p)
      count_before[static_cast<std::size_t>(p)] = acc[static_cast<std::size_t>(p)].count;
  }
  void end(LabelAccums& acc, int v) const noexcept {
    for (int p = 1; p <= kMaxPlayers; ++p) {
      LabelAccum& a = acc[static_cast<std::size_t>(p)];
      const std::int64_t added = a.count - count_before[static_cast<std::size_t>(p)];
      if (added == 0) continue;
      a.sum_v += static_cast<std::int64_t>(v) * added;
      a.min_v = std::min(a.min_v, v);
      a.max_v = std::max(a.max_v, v);
    }
  }
};

/// Adds the n (1..32) pixels of one block (columns u0 + k) to the accumulators: counts, column
/// sums, columns of the boxes and depth classes from the masks (rows: RowSpans; too_near: at the
/// end, finish_players_from_histograms); the histogram from the slots (`slot`, one per
/// lane). `same_prev` bit k (k >= 1) may be set only when slot[k] == slot[k - 1]: runs of equal
/// slots of valid player pixels are added once per run (through `pend`, carried from block to
/// block) when the block has few runs; otherwise every lane is counted directly. With `all_lanes`
/// (scratch bins available) blocks with many valid depths count every lane without a
/// data-dependent loop. Depth sums and extremes come from the histograms afterwards
/// (finish_players_from_histograms).
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline void
accumulate_block(const PackedBlockMasks& bm, const std::uint16_t* slot, std::uint32_t same_prev,
                 int n, bool all_lanes, int u0, LabelAccums& acc, DepthHistograms& hist,
                 PendingBin& pend) noexcept {
  std::uint32_t valid_players = 0;
  for (int p = 1; p <= kMaxPlayers; ++p) {
    const std::uint32_t m = bm.player[static_cast<std::size_t>(p - 1)];
    if (m == 0) continue;
    LabelAccum& a = acc[static_cast<std::size_t>(p)];
    const int c = popcount32(m);
    a.count += c;
    a.sum_u += static_cast<std::int64_t>(u0) * c + bit_index_sum(m);
    a.min_u = std::min(a.min_u, u0 + lowest_bit32(m));
    a.max_u = std::max(a.max_u, u0 + highest_bit32(m));
    a.none += popcount32(m & bm.zero);
    a.too_far += popcount32(m & bm.far);
    a.valid += popcount32(m & bm.valid);
    valid_players |= m & bm.valid;
  }
  if (valid_players == 0) return;
  // Lane k continues the run of lane k - 1: both valid player lanes with the same slot.
  const std::uint32_t cont = valid_players & (valid_players << 1) & same_prev;
  std::uint32_t starts = valid_players & ~cont;
  const int runs = popcount32(starts);
  if (4 * runs <= popcount32(valid_players)) {  // runs of 4 lanes or more on average
    for (; starts != 0; starts &= starts - 1) {
      const int k = lowest_bit32(starts);
      // Run length: 1 + the continuing lanes right after k.
      // (k = 31 shifts all 32 bits out: 64-bit shift, then never 0 in 32 bits.)
      const auto after = static_cast<std::uint32_t>(~(std::uint64_t{cont} >> (k + 1)));
      const auto len = static_cast<std::uint32_t>(1 + lowest_bit32(after));
      const std::uint32_t s = slot[k];
      if (s == pend.slot) {
        pend.count += len;
      } else {
        flush_pending(pend, hist);
        pend.slot = s;
        pend.count = len;
      }
    }
    return;
  }
  const auto bump = [&hist](std::uint16_t s) {
    ++hist.bins[s >> 13][s & (kDepthHistogramBins - 1)];
  };
  if (all_lanes && popcount32(valid_players) >= 8) {
    int k = 0;
    for (; k + 4 <= n; k += 4) {  // four slots per load (fewer loads from the just-stored slots)
      std::uint64_t w;
      std::memcpy(&w, slot + k, 8);
      bump(static_cast<std::uint16_t>(w));
      bump(static_cast<std::uint16_t>(w >> 16));
      bump(static_cast<std::uint16_t>(w >> 32));
      bump(static_cast<std::uint16_t>(w >> 48));
    }
    for (; k < n; ++k) bump(slot[k]);
  } else {
    for (; valid_players != 0; valid_players &= valid_players - 1)
      bump(slot[lowest_bit32(valid_players)]);
  }
}

/// finish_players() after a block scan: each player's depth sum, minimum and maximum come from its
/// histogram (exact: one bin per mm), then the median as there. The bins are read 16 at a time
/// (a branch-free OR, vectorised by the compiler) and only non-empty groups bin by bin: a player
/// occupies few of the 3201 bins of the default range.
inline void finish_players_from_histograms(LabelAccums& acc, const DepthHistograms& hist, int lo,
                                           int hi, PlayerSegmentation& out) noexcept {
  constexpr int kGroup = 16;
  const int span = hi - lo + 1;
  for (int p = 1; p <= kMaxPlayers; ++p) {
    LabelAccum& a = acc[static_cast<std::size_t>(p)];
    if (a.valid == 0) continue;
    const std::uint32_t* h = hist.bins[static_cast<std::size_t>(p - 1)].data();
    int first = -1;
    int last = -1;
    std::int64_t sum = 0;
    for (int b0 = 0; b0 < span; b0 += kGroup) {
      const int b1 = std::min(span, b0 + kGroup);
      std::uint32_t any = 0;
      if (b1 - b0 == kGroup) {
        for (int b = 0; b < kGroup; ++b) any |= h[b0 + b];
      } else {
        for (int b = b0; b < b1; ++b) any |= h[b];
      }
      if (any == 0) continue;
      for (int b = b0; b < b1; ++b) {
        const std::uint32_t c = h[b];
        if (c == 0) continue;
        if (first < 0) first = b;
        last = b;
        sum += static_cast<std::int64_t>(c) * (lo + b);
      }
    }
    a.min_d = lo + first;
    a.max_d = lo + last;
    a.sum_d = sum;
  }
  for (int p = 1; p <= kMaxPlayers; ++p) {
    LabelAccum& a = acc[static_cast<std::size_t>(p)];
    a.too_near = a.count - a.none - a.too_far - a.valid;
  }
  finish_players(acc, hist, lo, out);
}

/// Signature of the packed-form kernels (inputs validated, histograms not yet cleared).
using PackedSegmentKernel = PlayerSegmentation (*)(const DepthView&, const DepthConfig&,
                                                   DepthHistograms&, const PlayerMasks&) noexcept;

/// Packed form, one pixel at a time: the reference.
[[nodiscard]] inline PlayerSegmentation segment_packed_scalar(const DepthView& packed,
                                                              const DepthConfig& config,
                                                              DepthHistograms& hist,
                                                              const PlayerMasks& masks) noexcept {
  return segment_scan(PackedDecoder{packed}, packed.width, packed.height, config, hist, masks);
}

#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
/// 16 compare results (16-bit lanes, 0 / 0xFFFF) as 16 bytes 0 / 0xFF.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m128i depth_bytes_avx2(
    __m256i c) noexcept {
  return _mm_packs_epi16(_mm256_castsi256_si128(c), _mm256_extracti128_si256(c, 1));
}
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline std::uint32_t depth_bits_avx2(
    __m256i c) noexcept {
  return static_cast<std::uint32_t>(_mm_movemask_epi8(depth_bytes_avx2(c)));
}

/// 32 compare results of two vectors (16-bit lanes, 0 / 0xFFFF; c0 the pixels 0..15) as 32 bytes
/// 0 / 0xFF in pixel order.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i depth_bytes32_avx2(
    __m256i c0, __m256i c1) noexcept {
  return _mm256_permute4x64_epi64(_mm256_packs_epi16(c0, c1), 0xD8);
}
/// One bit per pixel of depth_bytes32_avx2(c0, c1).
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline std::uint32_t depth_bits32_avx2(
    __m256i c0, __m256i c1) noexcept {
  return static_cast<std::uint32_t>(_mm256_movemask_epi8(depth_bytes32_avx2(c0, c1)));
}
/// Writes n (1..32) bytes of b to dst.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline void depth_store32_avx2(std::uint8_t* dst,
                                                                                  __m256i b,
                                                                                  int n) noexcept {
  if (n == 32) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), b);
  } else {
    alignas(32) std::uint8_t t[32];
    _mm256_store_si256(reinterpret_cast<__m256i*>(t), b);
    for (int k = 0; k < n; ++k) dst[k] = t[k];
  }
}

/// Packed form, 32 pixels per step as two AVX2 vectors of 16: labels, masks and depth classes by
/// vector compares, then accumulate_block(). Precondition: cpu_supports(SimdKernel::Avx2); inputs
/// as segment_packed_scalar.
[[nodiscard]] PFOLLOW_TARGET_AVX2 inline PlayerSegmentation segment_packed_avx2(
    const DepthView& packed, const DepthConfig& config, DepthHistograms& hist,
    const PlayerMasks& masks) noexcept {
  PlayerSegmentation out;
  const int width = packed.width;
  out.status = check_player_masks(masks, width, packed.height);
  if (out.status != PlayerSegmentStatus::Ok) return out;
  const int lo = config.min_depth_mm;
  const int hi = config.max_depth_mm;
  clear_depth_histograms(hist, lo, hi);
  LabelAccums acc{};
  const __m256i seven = _mm256_set1_epi16(7);
  const __m256i one = _mm256_set1_epi16(1);
  const __m256i five = _mm256_set1_epi16(5);
  const __m256i zero = _mm256_setzero_si256();
  // Unsigned 16-bit d >= lo as max(d, lo) == d; d <= hi as min(d, hi) == d (lo, hi <= 65535).
  const __m256i vlo = _mm256_set1_epi16(static_cast<short>(lo));
  const __m256i vhi = _mm256_set1_epi16(static_cast<short>(std::min(hi, 65535)));
  alignas(32) std::uint16_t tail[32];
  alignas(32) std::uint16_t slots[32];
  const bool all_lanes = hi - lo + 1 <= kScratchBin0;
  PendingBin pend;
  RowSpans rows;
  const __m256i slot_bias = _mm256_set1_epi16(static_cast<short>(lo + kDepthHistogramBins));
  const __m256i scratch_lo =
      _mm256_setr_epi16(kScratchBin0, kScratchBin0 + 1, kScratchBin0 + 2, kScratchBin0 + 3,
                        kScratchBin0 + 4, kScratchBin0 + 5, kScratchBin0 + 6, kScratchBin0 + 7,
                        kScratchBin0 + 8, kScratchBin0 + 9, kScratchBin0 + 10, kScratchBin0 + 11,
                        kScratchBin0 + 12, kScratchBin0 + 13, kScratchBin0 + 14, kScratchBin0 + 15);
  const __m256i scratch[2] = {scratch_lo,  // NOLINT
                              _mm256_add_epi16(scratch_lo, _mm256_set1_epi16(16))};
  for (int v = 0; v < packed.height; ++v) {
    const std::uint16_t* row = packed.row(v);
    std::uint8_t* mask_row[kMaxPlayers];
    for (int p = 0; p < kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p)];
      mask_row[p] = m.data != nullptr ? m.row(v) : nullptr;
    }
    std::uint8_t* label_row = masks.labels.data != nullptr ? masks.labels.row(v) : nullptr;
    rows.begin(acc);
    for (int u0 = 0; u0 < width; u0 += 32) {
      const int n = std::min(32, width - u0);
      const std::uint16_t* src = row + u0;
      if (n < 32) {  // zero-padded copy: the extra lanes are masked off below
        for (int k = 0; k < 32; ++k) tail[k] = k < n ? src[k] : std::uint16_t{0};
        src = tail;
      }
      const std::uint32_t lanes = n == 32 ? 0xFFFFFFFFu : (1u << n) - 1u;
      const __m256i x[2] = {_mm256_loadu_si256(reinterpret_cast<const __m256i*>(src)),  // NOLINT
                            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + 16))};
      const __m256i label[2] = {_mm256_and_si256(x[0], seven),  // NOLINT
                                _mm256_and_si256(x[1], seven)};
      // The 32 labels as bytes in pixel order: one byte compare per player mask.
      const __m256i label8 =
          _mm256_permute4x64_epi64(_mm256_packus_epi16(label[0], label[1]), 0xD8);
      const __m256i seven8 = _mm256_set1_epi8(7);
      const __m256i inv8 = _mm256_cmpeq_epi8(label8, seven8);
      if (label_row != nullptr)
        depth_store32_avx2(label_row + u0, _mm256_andnot_si256(inv8, label8), n);
      const std::uint32_t bg =
          static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi8(label8, zero))) & lanes;
      const std::uint32_t inv = static_cast<std::uint32_t>(_mm256_movemask_epi8(inv8)) & lanes;
      acc[0].count += popcount32(bg);
      acc[7].count += popcount32(inv);
      const bool any_player = (bg | inv) != lanes;
      PackedBlockMasks bm;
      for (int p = 1; p <= kMaxPlayers; ++p) {
        std::uint8_t* mr = mask_row[p - 1];
        if (!any_player) {
          if (mr != nullptr) depth_store32_avx2(mr + u0, zero, n);
          continue;
        }
        const __m256i b = _mm256_cmpeq_epi8(label8, _mm256_set1_epi8(static_cast<char>(p)));
        bm.player[static_cast<std::size_t>(p - 1)] =
            static_cast<std::uint32_t>(_mm256_movemask_epi8(b)) & lanes;
        if (mr != nullptr) depth_store32_avx2(mr + u0, b, n);
      }
      if (!any_player) continue;
      __m256i valid[2];  // NOLINT
      __m256i le_hi[2];  // NOLINT
      __m256i d[2];      // NOLINT
      __m256i sl[2];     // NOLINT
      for (int h = 0; h < 2; ++h) {
        d[h] = _mm256_srli_epi16(x[h], kKinectPlayerIndexShift);
        le_hi[h] = _mm256_cmpeq_epi16(_mm256_min_epu16(d[h], vhi), d[h]);
        valid[h] =
            _mm256_and_si256(_mm256_cmpeq_epi16(_mm256_max_epu16(d[h], vlo), d[h]), le_hi[h]);
        // Slots ((label - 1) << 13) + d - lo (16-bit wrap-around is exact for valid player lanes).
        const __m256i s =
            _mm256_add_epi16(_mm256_slli_epi16(label[h], 13), _mm256_sub_epi16(d[h], slot_bias));
        const __m256i counted =  // valid player lanes: labels 1..6 (label - 1 below 6, unsigned)
            _mm256_and_si256(valid[h], _mm256_cmpeq_epi16(
                                           _mm256_min_epu16(_mm256_sub_epi16(label[h], one), five),
                                           _mm256_sub_epi16(label[h], one)));
        sl[h] = _mm256_blendv_epi8(scratch[h], s, counted);
        _mm256_store_si256(reinterpret_cast<__m256i*>(slots + 16 * h), sl[h]);
      }
      bm.zero = depth_bits32_avx2(_mm256_cmpeq_epi16(d[0], zero), _mm256_cmpeq_epi16(d[1], zero));
      bm.valid = depth_bits32_avx2(valid[0], valid[1]);
      bm.far = ~depth_bits32_avx2(le_hi[0], le_hi[1]);
      // Lane k - 1 beside lane k: [0, s0..s6 | s7, s8..s14] and [s15, s16..s22 | s23, s24..s30].
      const __m256i prev0 =
          _mm256_alignr_epi8(sl[0], _mm256_permute2x128_si256(sl[0], sl[0], 0x08), 14);
      const __m256i prev1 =
          _mm256_alignr_epi8(sl[1], _mm256_permute2x128_si256(sl[0], sl[1], 0x21), 14);
      const std::uint32_t same_prev =
          depth_bits32_avx2(_mm256_cmpeq_epi16(sl[0], prev0), _mm256_cmpeq_epi16(sl[1], prev1));
      accumulate_block(bm, slots, same_prev, n, all_lanes, u0, acc, hist, pend);
    }
    rows.end(acc, v);
  }
  flush_pending(pend, hist);
  finish_players_from_histograms(acc, hist, lo, hi, out);
  return out;
}
#endif  // PFOLLOW_HAVE_AVX2_KERNELS

#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
PFOLLOW_AVX512_WARNINGS_BEGIN
/// Packed form, 32 pixels per AVX-512 instruction with masked loads and stores at row ends, then
/// accumulate_block(). Precondition: cpu_supports(SimdKernel::Avx512Bw); inputs as
/// segment_packed_scalar.
[[nodiscard]] PFOLLOW_TARGET_AVX512BW inline PlayerSegmentation segment_packed_avx512(
    const DepthView& packed, const DepthConfig& config, DepthHistograms& hist,
    const PlayerMasks& masks) noexcept {
  PlayerSegmentation out;
  const int width = packed.width;
  out.status = check_player_masks(masks, width, packed.height);
  if (out.status != PlayerSegmentStatus::Ok) return out;
  const int lo = config.min_depth_mm;
  const int hi = config.max_depth_mm;
  clear_depth_histograms(hist, lo, hi);
  LabelAccums acc{};
  const __m512i seven = _mm512_set1_epi16(7);
  const __m512i vlo = _mm512_set1_epi16(static_cast<short>(lo));
  const __m512i vhi = _mm512_set1_epi16(static_cast<short>(std::min(hi, 65535)));
  alignas(64) std::uint16_t slots[32];
  const bool all_lanes = hi - lo + 1 <= kScratchBin0;
  PendingBin pend;
  RowSpans rows;
  const __m512i slot_bias = _mm512_set1_epi16(static_cast<short>(lo + kDepthHistogramBins));
  const __m512i scratch =
      _mm512_add_epi16(_mm512_set1_epi16(kScratchBin0),
                       _mm512_set_epi16(31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17,
                                        16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
  // Lane k takes lane k - 1 (lane 0 itself; never a continuation, see accumulate_block).
  const __m512i prev_lane =
      _mm512_set_epi16(30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17, 16, 15, 14, 13, 12,
                       11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0, 0);
  for (int v = 0; v < packed.height; ++v) {
    const std::uint16_t* row = packed.row(v);
    std::uint8_t* mask_row[kMaxPlayers];
    for (int p = 0; p < kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p)];
      mask_row[p] = m.data != nullptr ? m.row(v) : nullptr;
    }
    std::uint8_t* label_row = masks.labels.data != nullptr ? masks.labels.row(v) : nullptr;
    rows.begin(acc);
    for (int u0 = 0; u0 < width; u0 += 32) {
      const int n = std::min(32, width - u0);
      const __mmask32 lanes =
          n == 32 ? __mmask32{0xFFFFFFFFu} : static_cast<__mmask32>((1u << n) - 1u);
      // A plain load for a full step (a masked one is ~4x slower from memory, Zen 4).
      const __m512i x =
          n == 32 ? _mm512_loadu_si512(row + u0) : _mm512_maskz_loadu_epi16(lanes, row + u0);
      const __m512i label = _mm512_and_si512(x, seven);
      const __mmask32 bg = _mm512_mask_testn_epi16_mask(lanes, x, seven);
      const __mmask32 inv = _mm512_mask_cmpeq_epi16_mask(lanes, label, seven);
      if (label_row != nullptr) {
        _mm256_mask_storeu_epi8(
            label_row + u0, lanes,
            _mm512_cvtepi16_epi8(_mm512_maskz_mov_epi16(static_cast<__mmask32>(~inv), label)));
      }
      acc[0].count += popcount32(bg);
      acc[7].count += popcount32(inv);
      const bool any_player = (bg | inv) != lanes;
      PackedBlockMasks bm;
      for (int p = 1; p <= kMaxPlayers; ++p) {
        const __mmask32 k = any_player ? _mm512_mask_cmpeq_epi16_mask(
                                             lanes, label, _mm512_set1_epi16(static_cast<short>(p)))
                                       : 0;
        bm.player[static_cast<std::size_t>(p - 1)] = k;
        if (mask_row[p - 1] != nullptr)
          _mm256_mask_storeu_epi8(mask_row[p - 1] + u0, lanes, _mm256_movm_epi8(k));
      }
      if (!any_player) continue;
      const __m512i d = _mm512_srli_epi16(x, kKinectPlayerIndexShift);
      bm.zero = _mm512_testn_epi16_mask(d, d);
      const __mmask32 le_hi = _mm512_cmple_epu16_mask(d, vhi);
      const __mmask32 valid = _mm512_mask_cmpge_epu16_mask(le_hi, d, vlo);
      bm.valid = valid;
      bm.far = static_cast<std::uint32_t>(~le_hi);
      // Slots ((label - 1) << 13) + d - lo (16-bit wrap-around is exact for valid player lanes).
      const __m512i s =
          _mm512_add_epi16(_mm512_slli_epi16(label, 13), _mm512_sub_epi16(d, slot_bias));
      const __mmask32 counted = valid & static_cast<__mmask32>(~(bg | inv));  // valid player lanes
      const __m512i sl = _mm512_mask_mov_epi16(scratch, counted, s);
      _mm512_store_si512(slots, sl);
      const __mmask32 same_prev =
          _mm512_cmpeq_epi16_mask(sl, _mm512_permutexvar_epi16(prev_lane, sl));
      accumulate_block(bm, slots, same_prev, n, all_lanes, u0, acc, hist, pend);
    }
    rows.end(acc, v);
  }
  flush_pending(pend, hist);
  finish_players_from_histograms(acc, hist, lo, hi, out);
  return out;
}
PFOLLOW_AVX512_WARNINGS_END
#endif  // PFOLLOW_HAVE_AVX512BW_KERNELS

#if defined(PFOLLOW_HAVE_NEON_KERNELS)
/// One bit per pixel of 16 compare results (16-bit lanes, 0 / 0xFFFF): bit k = pixel k.
[[nodiscard]] inline std::uint32_t depth_bits_neon(uint16x8_t lo, uint16x8_t hi) noexcept {
  alignas(16) static constexpr std::uint16_t kBit[8] = {1, 2, 4, 8, 16, 32, 64, 128};
  const uint16x8_t bit = vld1q_u16(kBit);
  return static_cast<std::uint32_t>(vaddvq_u16(vandq_u16(lo, bit))) |
         static_cast<std::uint32_t>(vaddvq_u16(vandq_u16(hi, bit))) << 8;
}

/// Writes n (1..16) bytes of b to dst.
inline void depth_store_neon(std::uint8_t* dst, uint8x16_t b, int n) noexcept {
  if (n == 16) {
    vst1q_u8(dst, b);
  } else {
    alignas(16) std::uint8_t t[16];
    vst1q_u8(t, b);
    std::copy(t, t + n, dst);
  }
}

/// Packed form, 16 pixels per step with AArch64 Neon (two vectors of 8 16-bit lanes): labels,
/// masks and depth classes by vector compares, zero-padded copies at row ends, then
/// accumulate_block(). Inputs as segment_packed_scalar.
[[nodiscard]] inline PlayerSegmentation segment_packed_neon(const DepthView& packed,
                                                            const DepthConfig& config,
                                                            DepthHistograms& hist,
                                                            const PlayerMasks& masks) noexcept {
  PlayerSegmentation out;
  const int width = packed.width;
  out.status = check_player_masks(masks, width, packed.height);
  if (out.status != PlayerSegmentStatus::Ok) return out;
  const int lo = config.min_depth_mm;
  const int hi = config.max_depth_mm;
  clear_depth_histograms(hist, lo, hi);
  LabelAccums acc{};
  const uint16x8_t seven = vdupq_n_u16(7);
  const uint16x8_t vlo = vdupq_n_u16(static_cast<std::uint16_t>(lo));
  const uint16x8_t vhi = vdupq_n_u16(static_cast<std::uint16_t>(std::min(hi, 65535)));
  alignas(16) std::uint16_t tail[16];
  alignas(16) std::uint16_t slots[16];
  const bool all_lanes = hi - lo + 1 <= kScratchBin0;
  PendingBin pend;
  RowSpans rows;
  const uint16x8_t slot_bias = vdupq_n_u16(static_cast<std::uint16_t>(lo + kDepthHistogramBins));
  alignas(16) static constexpr std::uint16_t kScratch[16] = {
      kScratchBin0,      kScratchBin0 + 1,  kScratchBin0 + 2,  kScratchBin0 + 3,
      kScratchBin0 + 4,  kScratchBin0 + 5,  kScratchBin0 + 6,  kScratchBin0 + 7,
      kScratchBin0 + 8,  kScratchBin0 + 9,  kScratchBin0 + 10, kScratchBin0 + 11,
      kScratchBin0 + 12, kScratchBin0 + 13, kScratchBin0 + 14, kScratchBin0 + 15};
  const uint16x8_t scratch[2] = {vld1q_u16(kScratch), vld1q_u16(kScratch + 8)};  // NOLINT
  for (int v = 0; v < packed.height; ++v) {
    const std::uint16_t* row = packed.row(v);
    std::uint8_t* mask_row[kMaxPlayers];
    for (int p = 0; p < kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p)];
      mask_row[p] = m.data != nullptr ? m.row(v) : nullptr;
    }
    std::uint8_t* label_row = masks.labels.data != nullptr ? masks.labels.row(v) : nullptr;
    rows.begin(acc);
    for (int u0 = 0; u0 < width; u0 += 16) {
      const int n = std::min(16, width - u0);
      const std::uint16_t* src = row + u0;
      if (n < 16) {  // zero-padded copy: the extra lanes are masked off below
        for (int k = 0; k < 16; ++k) tail[k] = k < n ? src[k] : std::uint16_t{0};
        src = tail;
      }
      const std::uint32_t lanes = n == 16 ? 0xFFFFu : (1u << n) - 1u;
      const uint16x8_t x[2] = {vld1q_u16(src), vld1q_u16(src + 8)};                  // NOLINT
      const uint16x8_t label[2] = {vandq_u16(x[0], seven), vandq_u16(x[1], seven)};  // NOLINT
      const uint16x8_t is_bg[2] = {vceqzq_u16(label[0]), vceqzq_u16(label[1])};      // NOLINT
      const uint16x8_t is_inv[2] = {vceqq_u16(label[0], seven),                      // NOLINT
                                    vceqq_u16(label[1], seven)};
      if (label_row != nullptr) {
        depth_store_neon(label_row + u0,
                         vcombine_u8(vmovn_u16(vbicq_u16(label[0], is_inv[0])),
                                     vmovn_u16(vbicq_u16(label[1], is_inv[1]))),
                         n);
      }
      const std::uint32_t bg = depth_bits_neon(is_bg[0], is_bg[1]) & lanes;
      const std::uint32_t inv = depth_bits_neon(is_inv[0], is_inv[1]) & lanes;
      acc[0].count += popcount32(bg);
      acc[7].count += popcount32(inv);
      const bool any_player = (bg | inv) != lanes;
      PackedBlockMasks bm;
      for (int p = 1; p <= kMaxPlayers; ++p) {
        std::uint8_t* mr = mask_row[p - 1];
        if (!any_player) {
          if (mr != nullptr) std::fill(mr + u0, mr + u0 + n, std::uint8_t{0});
          continue;
        }
        const uint16x8_t label_p = vdupq_n_u16(static_cast<std::uint16_t>(p));
        const uint16x8_t is_p[2] = {vceqq_u16(label[0], label_p),  // NOLINT
                                    vceqq_u16(label[1], label_p)};
        bm.player[static_cast<std::size_t>(p - 1)] = depth_bits_neon(is_p[0], is_p[1]) & lanes;
        if (mr != nullptr)
          depth_store_neon(mr + u0, vcombine_u8(vmovn_u16(is_p[0]), vmovn_u16(is_p[1])), n);
      }
      if (!any_player) continue;
      uint16x8_t valid[2];  // NOLINT
      uint16x8_t le_hi[2];  // NOLINT
      uint16x8_t d[2];      // NOLINT
      for (int h = 0; h < 2; ++h) {
        d[h] = vshrq_n_u16(x[h], kKinectPlayerIndexShift);
        le_hi[h] = vcleq_u16(d[h], vhi);
        valid[h] = vandq_u16(vcgeq_u16(d[h], vlo), le_hi[h]);
      }
      bm.zero = depth_bits_neon(vceqzq_u16(d[0]), vceqzq_u16(d[1]));
      bm.valid = depth_bits_neon(valid[0], valid[1]);
      bm.far = depth_bits_neon(le_hi[0], le_hi[1]) ^ 0xFFFFu;
      for (int h = 0; h < 2; ++h) {
        // Slots ((label - 1) << 13) + d - lo (16-bit wrap-around is exact for valid player lanes).
        const uint16x8_t s = vaddq_u16(vshlq_n_u16(label[h], 13), vsubq_u16(d[h], slot_bias));
        const uint16x8_t counted =
            vbicq_u16(valid[h], vorrq_u16(is_bg[h], is_inv[h]));  // valid player lanes
        vst1q_u16(slots + 8 * h, vbslq_u16(counted, s, scratch[h]));
      }
      accumulate_block(bm, slots, 0, n, all_lanes, u0, acc, hist, pend);
    }
    rows.end(acc, v);
  }
  flush_pending(pend, hist);
  finish_players_from_histograms(acc, hist, lo, hi, out);
  return out;
}
#endif  // PFOLLOW_HAVE_NEON_KERNELS

/// The packed-form kernel k (Scalar when this build lacks it). Precondition: k runs on this CPU
/// (kernel_available(KernelFamily::Depth, k)); inputs as segment_packed_scalar.
[[nodiscard]] inline PlayerSegmentation segment_packed_with(SimdKernel k, const DepthView& packed,
                                                            const DepthConfig& config,
                                                            DepthHistograms& hist,
                                                            const PlayerMasks& masks) noexcept {
  switch (k) {
#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
    case SimdKernel::Avx512Bw:
      return segment_packed_avx512(packed, config, hist, masks);
#endif
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
    case SimdKernel::Avx2:
      return segment_packed_avx2(packed, config, hist, masks);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
    case SimdKernel::Neon:
      return segment_packed_neon(packed, config, hist, masks);
#endif
    default:
      return segment_packed_scalar(packed, config, hist, masks);
  }
}

/// The packed-form kernel the library runs: kernel(KernelFamily::Depth).
[[nodiscard]] inline PlayerSegmentation segment_packed(const DepthView& packed,
                                                       const DepthConfig& config,
                                                       DepthHistograms& hist,
                                                       const PlayerMasks& masks) noexcept {
  return segment_packed_with(kernel(KernelFamily::Depth), packed, config, hist, masks);
}

// --- Closest valid depth in a window (closest_depth_packed()) -----------------------------------

/// Signature of the packed-form closest-depth kernels: window w already clipped to the image and
/// non-empty, exclude in 0..6, config validated.
using PackedClosestKernel = ClosestDepth (*)(const DepthView&, const Rect&, int,
                                             const DepthConfig&) noexcept;

/// Packed closest depth, one pixel at a time: the reference (detail::closest_scan).
[[nodiscard]] inline ClosestDepth closest_packed_scalar(const DepthView& packed, const Rect& w,
                                                        int exclude,
                                                        const DepthConfig& config) noexcept {
  return closest_scan(PackedDecoder{packed}, w, exclude, config);
}

/// The result of a vector scan: counts from the class masks, the closest depth from per-row
/// minima (the first pixel of a row whose minimum is smaller than every earlier row's).
struct ClosestCounts {
  std::int64_t valid = 0, none = 0, far = 0, kept = 0, excluded = 0;
  /// Adds one block: `keep` the lanes not excluded, the others as in ClosestDepth.
  void add(std::uint32_t keep, std::uint32_t excl, std::uint32_t zero, std::uint32_t valid_lanes,
           std::uint32_t far_lanes) noexcept {
    kept += popcount32(keep);
    excluded += popcount32(excl);
    none += popcount32(zero);
    valid += popcount32(valid_lanes);
    far += popcount32(far_lanes);
  }
  [[nodiscard]] ClosestDepth result(const Rect& w, int best, int u, int v) const noexcept {
    ClosestDepth out;
    out.window = w;
    out.valid_count = valid;
    out.no_depth_count = none;
    out.too_far_count = far;
    out.too_near_count = kept - valid - none - far;
    out.excluded_count = excluded;
    if (valid == 0) {
      out.status = ClosestDepthStatus::NoValidDepth;
      return out;
    }
    out.status = ClosestDepthStatus::Ok;
    out.depth_mm = static_cast<std::uint16_t>(best);
    out.u = u;
    out.v = v;
    return out;
  }
};

#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
/// The 16 pixels of the step at column u0 of a window [u0_w, u1) of a row: loaded from *base
/// (u0; for a short last step of a window at least 16 wide u1 - 16, the lanes already scanned
/// masked off; in a narrower window a copy zero-padded through `tail`), the window's lanes in
/// *lanes (bit k: pixel *base + k).
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i closest_load_avx2(
    const std::uint16_t* row, int u0, int u0_w, int u1, std::uint16_t* tail, int* base,
    std::uint32_t* lanes) noexcept {
  const int n = std::min(16, u1 - u0);
  *base = u0;
  if (n == 16) {
    *lanes = 0xFFFFu;
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + u0));
  }
  if (u1 - u0_w >= 16) {
    *base = u1 - 16;
    *lanes = (0xFFFFu << (16 - n)) & 0xFFFFu;
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + *base));
  }
  *lanes = (1u << n) - 1u;
  for (int k = 0; k < 16; ++k) tail[k] = k < n ? row[u0 + k] : std::uint16_t{0};
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tail));
}

/// Valid, not excluded depths of x (others 0xFFFF); their lanes (within `lanes`) in *valid_bits.
PFOLLOW_TARGET_AVX2 __attribute__((always_inline)) inline __m256i closest_kept_avx2(
    __m256i x, std::uint32_t lanes, __m256i vex, __m256i vlo, __m256i vhi,
    std::uint32_t* valid_bits) noexcept {
  const __m256i excl = _mm256_cmpeq_epi16(_mm256_and_si256(x, _mm256_set1_epi16(7)), vex);
  const __m256i d = _mm256_srli_epi16(x, kKinectPlayerIndexShift);
  const __m256i ok =
      _mm256_andnot_si256(excl, _mm256_and_si256(_mm256_cmpeq_epi16(_mm256_max_epu16(d, vlo), d),
                                                 _mm256_cmpeq_epi16(_mm256_min_epu16(d, vhi), d)));
  *valid_bits = depth_bits_avx2(ok) & lanes;
  return _mm256_blendv_epi8(_mm256_set1_epi16(-1), d, ok);
}

/// Packed closest depth, 16 pixels per AVX2 instruction: class masks by vector compares, a
/// per-row vector minimum, then the first pixel of the row at that minimum when it improves; the
/// last step of a row overlaps the one before (closest_load_avx2()).
/// Precondition: cpu_supports(SimdKernel::Avx2); inputs as closest_packed_scalar.
[[nodiscard]] PFOLLOW_TARGET_AVX2 inline ClosestDepth closest_packed_avx2(
    const DepthView& packed, const Rect& w, int exclude, const DepthConfig& config) noexcept {
  const __m256i seven = _mm256_set1_epi16(7);
  const __m256i zero = _mm256_setzero_si256();
  const __m256i none = _mm256_set1_epi16(-1);
  const __m256i vlo = _mm256_set1_epi16(static_cast<short>(config.min_depth_mm));
  const __m256i vhi = _mm256_set1_epi16(static_cast<short>(std::min(config.max_depth_mm, 65535)));
  // Label 8 never occurs: no lane is excluded when exclude == 0.
  const __m256i vex = _mm256_set1_epi16(static_cast<short>(exclude != 0 ? exclude : 8));
  alignas(32) std::uint16_t tail[16];
  ClosestCounts cc;
  int best = std::numeric_limits<int>::max();
  int best_u = -1;
  int best_v = -1;
  for (int v = w.y; v < w.bottom(); ++v) {
    const std::uint16_t* row = packed.row(v);
    __m256i row_min = none;
    std::uint32_t row_valid = 0;
    for (int u0 = w.x; u0 < w.right(); u0 += 16) {
      int base = 0;
      std::uint32_t lanes = 0;
      const __m256i x = closest_load_avx2(row, u0, w.x, w.right(), tail, &base, &lanes);
      const __m256i d = _mm256_srli_epi16(x, kKinectPlayerIndexShift);
      const std::uint32_t excl =
          depth_bits_avx2(_mm256_cmpeq_epi16(_mm256_and_si256(x, seven), vex)) & lanes;
      const std::uint32_t keep = lanes & ~excl;
      const std::uint32_t zero_bits = depth_bits_avx2(_mm256_cmpeq_epi16(d, zero)) & keep;
      const __m256i le_hi = _mm256_cmpeq_epi16(_mm256_min_epu16(d, vhi), d);
      const std::uint32_t far_bits = ~depth_bits_avx2(le_hi) & keep;
      std::uint32_t valid_bits = 0;
      const __m256i kd = closest_kept_avx2(x, lanes, vex, vlo, vhi, &valid_bits);
      cc.add(keep, excl, zero_bits, valid_bits, far_bits);
      row_valid |= valid_bits;
      // Lanes outside `lanes` are padding (depth 0: kd 0xFFFF) or window pixels already seen.
      row_min = _mm256_min_epu16(row_min, kd);
    }
    if (row_valid == 0) continue;
    __m128i m =
        _mm_min_epu16(_mm256_castsi256_si128(row_min), _mm256_extracti128_si256(row_min, 1));
    m = _mm_minpos_epu16(m);
    const int rmin = _mm_extract_epi16(m, 0);
    if (rmin >= best) continue;
    best = rmin;
    best_v = v;
    const __m256i target = _mm256_set1_epi16(static_cast<short>(rmin));
    for (int u0 = w.x; u0 < w.right(); u0 += 16) {  // the first pixel at the row minimum
      int base = 0;
      std::uint32_t lanes = 0;
      const __m256i x = closest_load_avx2(row, u0, w.x, w.right(), tail, &base, &lanes);
      std::uint32_t valid_bits = 0;
      const __m256i kd = closest_kept_avx2(x, lanes, vex, vlo, vhi, &valid_bits);
      const std::uint32_t at = depth_bits_avx2(_mm256_cmpeq_epi16(kd, target)) & valid_bits;
      if (at != 0) {
        best_u = base + lowest_bit32(at);
        break;
      }
    }
  }
  return cc.result(w, best, best_u, best_v);
}
#endif  // PFOLLOW_HAVE_AVX2_KERNELS

#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
PFOLLOW_AVX512_WARNINGS_BEGIN
/// closest_load_avx2() with 32 lanes: a short last step of a window at least 32 wide is a plain
/// load of the last 32 pixels (a masked load is slower from memory, Zen 4), else a masked load.
PFOLLOW_TARGET_AVX512BW __attribute__((always_inline)) inline __m512i closest_load_avx512(
    const std::uint16_t* row, int u0, int u0_w, int u1, int* base, __mmask32* lanes) noexcept {
  const int n = std::min(32, u1 - u0);
  *base = u0;
  if (n == 32) {
    *lanes = 0xFFFFFFFFu;
    return _mm512_loadu_si512(row + u0);
  }
  if (u1 - u0_w >= 32) {
    *base = u1 - 32;
    *lanes = static_cast<__mmask32>(0xFFFFFFFFu << (32 - n));
    return _mm512_loadu_si512(row + *base);
  }
  *lanes = static_cast<__mmask32>((1u << n) - 1u);
  return _mm512_maskz_loadu_epi16(*lanes, row + u0);
}

/// Packed closest depth, 32 pixels per AVX-512 instruction (closest_load_avx512() at the window's
/// right edge), otherwise as closest_packed_avx2. Precondition: cpu_supports(SimdKernel::Avx512Bw);
/// inputs as closest_packed_scalar.
[[nodiscard]] PFOLLOW_TARGET_AVX512BW inline ClosestDepth closest_packed_avx512(
    const DepthView& packed, const Rect& w, int exclude, const DepthConfig& config) noexcept {
  const __m512i seven = _mm512_set1_epi16(7);
  const __m512i none = _mm512_set1_epi16(-1);
  const __m512i vlo = _mm512_set1_epi16(static_cast<short>(config.min_depth_mm));
  const __m512i vhi = _mm512_set1_epi16(static_cast<short>(std::min(config.max_depth_mm, 65535)));
  const __m512i vex = _mm512_set1_epi16(static_cast<short>(exclude != 0 ? exclude : 8));
  ClosestCounts cc;
  int best = std::numeric_limits<int>::max();
  int best_u = -1;
  int best_v = -1;
  for (int v = w.y; v < w.bottom(); ++v) {
    const std::uint16_t* row = packed.row(v);
    __m512i row_min = none;
    std::uint32_t row_valid = 0;
    for (int u0 = w.x; u0 < w.right(); u0 += 32) {
      int base = 0;
      __mmask32 lanes = 0;
      const __m512i x = closest_load_avx512(row, u0, w.x, w.right(), &base, &lanes);
      const __mmask32 excl = _mm512_mask_cmpeq_epi16_mask(lanes, _mm512_and_si512(x, seven), vex);
      const __mmask32 keep = lanes & static_cast<__mmask32>(~excl);
      const __m512i d = _mm512_srli_epi16(x, kKinectPlayerIndexShift);
      const __mmask32 zero_bits = _mm512_mask_testn_epi16_mask(keep, d, d);
      const __mmask32 le_hi = _mm512_mask_cmple_epu16_mask(keep, d, vhi);
      const __mmask32 valid_bits = _mm512_mask_cmpge_epu16_mask(le_hi, d, vlo);
      cc.add(keep, excl, zero_bits, valid_bits, keep & static_cast<__mmask32>(~le_hi));
      row_valid |= valid_bits;
      row_min = _mm512_mask_min_epu16(row_min, valid_bits, row_min, d);
    }
    if (row_valid == 0) continue;
    const __m256i m256 =
        _mm256_min_epu16(_mm512_castsi512_si256(row_min), _mm512_extracti64x4_epi64(row_min, 1));
    const __m128i m = _mm_minpos_epu16(
        _mm_min_epu16(_mm256_castsi256_si128(m256), _mm256_extracti128_si256(m256, 1)));
    const int rmin = _mm_extract_epi16(m, 0);
    if (rmin >= best) continue;
    best = rmin;
    best_v = v;
    const __m512i target = _mm512_set1_epi16(static_cast<short>(rmin));
    for (int u0 = w.x; u0 < w.right(); u0 += 32) {  // the first pixel at the row minimum
      int base = 0;
      __mmask32 lanes = 0;
      const __m512i x = closest_load_avx512(row, u0, w.x, w.right(), &base, &lanes);
      const __mmask32 excl = _mm512_mask_cmpeq_epi16_mask(lanes, _mm512_and_si512(x, seven), vex);
      // rmin is a valid depth: equal lanes that are not excluded are valid.
      const __mmask32 at =
          _mm512_mask_cmpeq_epi16_mask(lanes & static_cast<__mmask32>(~excl),
                                       _mm512_srli_epi16(x, kKinectPlayerIndexShift), target);
      if (at != 0) {
        best_u = base + lowest_bit32(at);
        break;
      }
    }
  }
  return cc.result(w, best, best_u, best_v);
}
PFOLLOW_AVX512_WARNINGS_END
#endif  // PFOLLOW_HAVE_AVX512BW_KERNELS

/// The packed closest-depth kernel k (Scalar when this build lacks it, and for Neon).
/// Precondition: k runs on this CPU; inputs as closest_packed_scalar.
[[nodiscard]] inline ClosestDepth closest_packed_with(SimdKernel k, const DepthView& packed,
                                                      const Rect& w, int exclude,
                                                      const DepthConfig& config) noexcept {
  switch (k) {
#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
    case SimdKernel::Avx512Bw:
      return closest_packed_avx512(packed, w, exclude, config);
#endif
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
    case SimdKernel::Avx2:
      return closest_packed_avx2(packed, w, exclude, config);
#endif
    default:
      return closest_packed_scalar(packed, w, exclude, config);
  }
}

/// The packed closest-depth kernel the library runs: kernel(KernelFamily::Depth).
[[nodiscard]] inline ClosestDepth closest_packed(const DepthView& packed, const Rect& w,
                                                 int exclude, const DepthConfig& config) noexcept {
  return closest_packed_with(kernel(KernelFamily::Depth), packed, w, exclude, config);
}

}  // namespace pfollow::detail

#endif  // PFOLLOW_DETAIL_DEPTH_KERNEL_HPP
