/// @file
/// 16-bit depth frames: a non-owning view, Kinect v1 packed depth decoding (player index bits),
/// per-player masks and statistics ([P2] Sec. 2 and Fig. 2), and the closest valid depth in a
/// window for the obstacle rule.
///
/// Two input forms give identical results for the same scene:
/// - packed (Kinect for Windows SDK 1.x): one uint16 per pixel, bits 0-2 the player index
///   (0 = no player, 1-6 = player), bits 3-15 the depth in mm (see Fig. 2 of [P2]);
/// - separate (OpenNI2 / Kinect v2): a uint16 depth image in mm plus an 8-bit body-index image
/// whose
///   numbering is chosen by BodyIndexConvention.
/// Players are always numbered 1..6 in the outputs (Kinect v2 body b becomes player b + 1).
///
/// Decisions where the paper and the SDK are silent:
/// - Player index 7 (packed; the SDK never produces it) and body-index values outside the
/// convention
///   are "invalid labels": the pixel belongs to no player, is counted in
///   PlayerSegmentation::invalid_label_count and is 0 in every mask and label image. Its depth is
///   still a depth reading (closest_depth() considers it). NiTE user ids above 6 must be remapped
///   by the caller.
/// - Depth 0 is "no reading". A non-zero depth outside [min_depth_mm, max_depth_mm] (DepthConfig)
/// is
///   "too near" or "too far": it is never used in a median, minimum, maximum, mean or closest
///   depth, and is counted separately (too_near_count, too_far_count).
/// - A player's silhouette (pixel count, bounding box, centroid, mask) contains all pixels with its
///   label, whatever their depth: holes in the depth of a person still belong to the person.
/// - The median is the lower median, the ((n - 1) / 2)-th smallest (0-based) of the n valid depths:
///   exact and an integer number of mm. It comes from a per-player histogram with one bin per mm
///   (DepthHistograms, caller-provided so that no frame allocates).
/// Pixel coordinates as in image_view.hpp (u right, v down, pixel centres at integers).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <type_traits>

#include "pfollow/detail/assert.hpp"
#include "pfollow/detail/mean.hpp"
#include "pfollow/detail/simd.hpp"
#include "pfollow/expected.hpp"
#include "pfollow/image_view.hpp"

namespace pfollow {

/// Kinect SDK 1.x `NUI_IMAGE_PLAYER_INDEX_SHIFT`: the depth in mm starts at bit 3 ([P2], Fig.
/// 2).
inline constexpr int kKinectPlayerIndexShift = 3;
/// Kinect SDK 1.x `NUI_IMAGE_PLAYER_INDEX_MASK`: bits 0-2 hold the player index.
inline constexpr std::uint16_t kKinectPlayerIndexMask = 7;
/// Players a Kinect segments at once (v1: 6, of which 2 with skeletons; v2: 6 bodies).
inline constexpr int kMaxPlayers = 6;
/// Largest depth a packed pixel can hold (13 bits), mm.
inline constexpr int kMaxPackedDepthMm = 8191;
/// Histogram bins per player, one per mm: the valid range may span at most this many mm.
inline constexpr int kDepthHistogramBins = 8192;

/// Depth in mm of a packed Kinect v1 pixel (bits 3-15).
[[nodiscard]] constexpr std::uint16_t packed_depth_mm(std::uint16_t packed) noexcept {
  return static_cast<std::uint16_t>(packed >> kKinectPlayerIndexShift);
}
/// Player index of a packed Kinect v1 pixel (bits 0-2): 0 = none, 1-6 = player, 7 = invalid label.
[[nodiscard]] constexpr int packed_player_index(std::uint16_t packed) noexcept {
  return packed & kKinectPlayerIndexMask;
}
/// Packs depth (mm) and player index (0..7) into one Kinect v1 pixel. Precondition: depth_mm in
/// [0, 8191], player in [0, 7].
[[nodiscard]] constexpr std::uint16_t pack_kinect_depth(int depth_mm, int player) noexcept {
  PFOLLOW_ASSERT(depth_mm >= 0 && depth_mm <= kMaxPackedDepthMm && player >= 0 && player <= 7);
  return static_cast<std::uint16_t>((depth_mm << kKinectPlayerIndexShift) | player);
}

/// Non-owning view of a 16-bit single-channel image (depth in mm or packed depth), the 16-bit
/// sibling of BasicImageView. `Word` is `const std::uint16_t` (read-only) or `std::uint16_t`
/// (writable). `stride` is the distance between rows in BYTES (as in ImageView and cv::Mat::step),
/// >= 2 * width and even; `data` must be 2-byte aligned.
template <typename Word>
struct BasicDepthView {
  static_assert(std::is_same_v<std::remove_const_t<Word>, std::uint16_t>, "16-bit pixels only");
  using Byte = std::conditional_t<std::is_const_v<Word>, const unsigned char, unsigned char>;

  Word* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  ///< bytes from one row to the next

  /// A tightly packed view (stride = 2 * width bytes).
  [[nodiscard]] static constexpr BasicDepthView packed(Word* d, int w, int h) noexcept {
    return {d, w, h, static_cast<std::ptrdiff_t>(w) * 2};
  }
  /// Non-null data, positive size and an even stride that holds a row.
  [[nodiscard]] constexpr bool valid() const noexcept {
    return data != nullptr && width > 0 && height > 0 &&
           stride >= static_cast<std::ptrdiff_t>(width) * 2 && stride % 2 == 0;
  }
  [[nodiscard]] constexpr bool empty() const noexcept { return !valid(); }
  [[nodiscard]] constexpr Rect bounds() const noexcept { return {0, 0, width, height}; }

  /// Pointer to row v. Precondition: 0 <= v < height.
  [[nodiscard]] Word* row(int v) const noexcept {
    PFOLLOW_ASSERT(v >= 0 && v < height);
    return reinterpret_cast<Word*>(reinterpret_cast<Byte*>(data) +
                                   static_cast<std::ptrdiff_t>(v) * stride);
  }
  /// Pointer to pixel (u, v). Precondition: the pixel is inside the view.
  [[nodiscard]] Word* at(int u, int v) const noexcept {
    PFOLLOW_ASSERT(u >= 0 && u < width);
    return row(v) + u;
  }
  /// View of r clipped to this image (an empty view, data == nullptr, when nothing is left).
  [[nodiscard]] BasicDepthView sub(const Rect& r) const noexcept {
    const Rect c = intersect(r, bounds());
    if (c.empty() || !valid()) return {nullptr, 0, 0, stride};
    return {row(c.y) + c.x, c.width, c.height, stride};
  }
  /// Implicit read-only view of a writable one.
  constexpr operator BasicDepthView<const std::uint16_t>() const noexcept {  // NOLINT
    return {data, width, height, stride};
  }
};

using DepthView = BasicDepthView<const std::uint16_t>;  ///< read-only 16-bit view
using MutableDepthView =
    BasicDepthView<std::uint16_t>;  ///< writable 16-bit view (simulators, tests)

/// Numbering of a separate 8-bit body-index (user) image.
enum class BodyIndexConvention : std::uint8_t {
  OneBased,  ///< 0 = no player, 1..6 = players 1..6 (OpenNI2 user map, Kinect v1 SDK player bits)
  KinectV2,  ///< 255 = no body, 0..5 = bodies, reported as players 1..6 (Kinect v2 BodyIndexFrame)
};

[[nodiscard]] constexpr const char* to_string(BodyIndexConvention c) noexcept {
  switch (c) {
    case BodyIndexConvention::OneBased:
      return "OneBased";
    case BodyIndexConvention::KinectV2:
      return "KinectV2";
  }
  return "Unknown";
}

/// Player (1..6), 0 (no player) or 7 (invalid label) of one body-index value.
[[nodiscard]] constexpr int body_index_player(std::uint8_t value, BodyIndexConvention c) noexcept {
  if (c == BodyIndexConvention::KinectV2) {
    if (value == 255) return 0;
    return value < kMaxPlayers ? value + 1 : 7;
  }
  return value <= kMaxPlayers ? value : 7;
}

/// Errors of DepthConfig::validate().
enum class DepthConfigError : std::uint8_t {
  Ok,
  InvalidMinDepth,             ///< min_depth_mm < 1 (0 means "no reading") or > 65535
  InvalidMaxDepth,             ///< max_depth_mm < min_depth_mm or > 65535
  RangeTooWide,                ///< max_depth_mm - min_depth_mm + 1 > kDepthHistogramBins (8192)
  InvalidBodyIndexConvention,  ///< not a BodyIndexConvention value
};

[[nodiscard]] constexpr const char* to_string(DepthConfigError e) noexcept {
  switch (e) {
    case DepthConfigError::Ok:
      return "Ok";
    case DepthConfigError::InvalidMinDepth:
      return "InvalidMinDepth";
    case DepthConfigError::InvalidMaxDepth:
      return "InvalidMaxDepth";
    case DepthConfigError::RangeTooWide:
      return "RangeTooWide";
    case DepthConfigError::InvalidBodyIndexConvention:
      return "InvalidBodyIndexConvention";
  }
  return "Unknown";
}

/// Valid depth range and body-index numbering. A depth d is valid when min_depth_mm <= d <=
/// max_depth_mm (both inclusive). Defaults: Kinect v1 default mode, 800-4000 mm; near_mode() gives
/// 400-3000 mm.
struct DepthConfig {
  int min_depth_mm = 800;   ///< smallest valid depth (inclusive), mm, >= 1
  int max_depth_mm = 4000;  ///< largest valid depth (inclusive), mm
  BodyIndexConvention body_index = BodyIndexConvention::OneBased;  ///< separate form only

  /// Kinect v1 default mode, 800-4000 mm.
  [[nodiscard]] static constexpr DepthConfig default_mode() noexcept { return {}; }
  /// Kinect v1 near mode (Kinect for Windows only), 400-3000 mm.
  [[nodiscard]] static constexpr DepthConfig near_mode() noexcept {
    return {400, 3000, BodyIndexConvention::OneBased};
  }

  [[nodiscard]] constexpr DepthConfigError validate() const noexcept {
    if (min_depth_mm < 1 || min_depth_mm > 65535) return DepthConfigError::InvalidMinDepth;
    if (max_depth_mm < min_depth_mm || max_depth_mm > 65535)
      return DepthConfigError::InvalidMaxDepth;
    if (max_depth_mm - min_depth_mm + 1 > kDepthHistogramBins)
      return DepthConfigError::RangeTooWide;
    if (body_index != BodyIndexConvention::OneBased &&
        body_index != BodyIndexConvention::KinectV2) {
      return DepthConfigError::InvalidBodyIndexConvention;
    }
    return DepthConfigError::Ok;
  }
  /// c when it is valid, else why not (c.validate()).
  [[nodiscard]] static constexpr Expected<DepthConfig, DepthConfigError> create(
      const DepthConfig& c) noexcept {
    if (const DepthConfigError e = c.validate(); e != DepthConfigError::Ok) return unexpected(e);
    return c;
  }
  /// True when d is a valid depth (precondition: validate() == Ok).
  [[nodiscard]] constexpr bool is_valid_depth(int d) const noexcept {
    return d >= min_depth_mm && d <= max_depth_mm;
  }
};

/// Workspace of segment_players(): one histogram per player with one bin per mm of the valid range
/// (6 x 8192 x 4 bytes = 192 KiB). Allocate it once (e.g. std::make_unique) and reuse it for every
/// frame; its content between calls is irrelevant (each call clears the bins it uses).
struct DepthHistograms {
  std::array<std::array<std::uint32_t, kDepthHistogramBins>, kMaxPlayers> bins;
};

/// Statistics of one player's pixels in one frame. Depth fields are 0 when valid_depth_count == 0;
/// the bounding box is empty and the centroid NaN when pixel_count == 0.
struct PlayerStats {
  std::int64_t pixel_count = 0;        ///< pixels labelled with this player, whatever their depth
  std::int64_t valid_depth_count = 0;  ///< of those, depth in [min_depth_mm, max_depth_mm]
  std::int64_t no_depth_count = 0;     ///< of those, depth 0 (no reading)
  std::int64_t too_near_count = 0;     ///< of those, 0 < depth < min_depth_mm
  std::int64_t too_far_count = 0;      ///< of those, depth > max_depth_mm
  std::uint16_t median_depth_mm = 0;   ///< lower median of the valid depths, mm (exact)
  std::uint16_t min_depth_mm = 0;      ///< smallest valid depth, mm
  std::uint16_t max_depth_mm = 0;      ///< largest valid depth, mm
  std::int64_t sum_depth_mm = 0;       ///< sum of the valid depths, mm
  Rect bounding_box;                   ///< of all labelled pixels
  std::int64_t sum_u = 0;              ///< sum of the labelled pixels' columns u (px)
  std::int64_t sum_v = 0;              ///< sum of the labelled pixels' rows v (px)

  [[nodiscard]] constexpr bool present() const noexcept { return pixel_count > 0; }
  /// Mean of the valid depths, mm; NaN when there is none.
  template <typename Scalar = double>
  [[nodiscard]] Scalar mean_depth_mm() const noexcept {
    return detail::mean_or_nan<Scalar>(sum_depth_mm, valid_depth_count);
  }
  /// Centroid column of all labelled pixels (px); NaN when the player is absent.
  template <typename Scalar = double>
  [[nodiscard]] Scalar centroid_u() const noexcept {
    return detail::mean_or_nan<Scalar>(sum_u, pixel_count);
  }
  /// Centroid row of all labelled pixels (px); NaN when the player is absent.
  template <typename Scalar = double>
  [[nodiscard]] Scalar centroid_v() const noexcept {
    return detail::mean_or_nan<Scalar>(sum_v, pixel_count);
  }
};

/// Optional outputs of segment_players(). Every non-null view must be a valid Gray8 view of the
/// depth image's size (any stride); null views (the default) are not written.
struct PlayerMasks {
  std::array<MutableImageView, kMaxPlayers>
      player{};               ///< player[p - 1]: 255 where player p, else 0
  MutableImageView labels{};  ///< player index 1..6, 0 for no player and for invalid labels
};

/// Outcome of segment_players() and segment_players_packed(), checked in this order.
enum class PlayerSegmentStatus : std::uint8_t {
  Ok,
  InvalidConfig,     ///< the DepthConfig does not validate()
  InvalidDepth,      ///< depth view not valid()
  InvalidBodyIndex,  ///< body-index view not a valid Gray8 view of the depth image's size
  InvalidMask,  ///< a non-null mask or label view is not a valid Gray8 view of the depth image's
                ///< size
};

[[nodiscard]] constexpr const char* to_string(PlayerSegmentStatus s) noexcept {
  switch (s) {
    case PlayerSegmentStatus::Ok:
      return "Ok";
    case PlayerSegmentStatus::InvalidConfig:
      return "InvalidConfig";
    case PlayerSegmentStatus::InvalidDepth:
      return "InvalidDepth";
    case PlayerSegmentStatus::InvalidBodyIndex:
      return "InvalidBodyIndex";
    case PlayerSegmentStatus::InvalidMask:
      return "InvalidMask";
  }
  return "Unknown";
}

/// Per-player statistics of one frame ([P2] Sec. 2: "collecting all pixels belonging to the
/// person region"). All counts are 0 and no output is written unless ok().
struct PlayerSegmentation {
  PlayerSegmentStatus status = PlayerSegmentStatus::InvalidDepth;
  std::array<PlayerStats, kMaxPlayers> players{};  ///< players[p - 1] for player p
  std::int64_t background_count = 0;               ///< pixels of no player (label 0)
  std::int64_t invalid_label_count =
      0;  ///< pixels with an invalid label (packed 7, see the file comment)

  [[nodiscard]] constexpr bool ok() const noexcept { return status == PlayerSegmentStatus::Ok; }
  /// Statistics of player p. Precondition: 1 <= p <= 6.
  [[nodiscard]] const PlayerStats& player(int p) const noexcept {
    PFOLLOW_ASSERT(p >= 1 && p <= kMaxPlayers);
    return players[static_cast<std::size_t>(p - 1)];
  }
  /// Number of players with at least one pixel.
  [[nodiscard]] int player_count() const noexcept {
    return static_cast<int>(std::count_if(players.begin(), players.end(),
                                          [](const PlayerStats& s) { return s.present(); }));
  }
};

namespace detail {

/// Decoder of the packed form: (depth mm, label 0..7) of pixel u of the current row.
struct PackedDecoder {
  DepthView packed;
  const std::uint16_t* row_ = nullptr;
  void set_row(int v) noexcept { row_ = packed.row(v); }
  [[nodiscard]] int depth(int u) const noexcept { return packed_depth_mm(row_[u]); }
  [[nodiscard]] int label(int u) const noexcept { return packed_player_index(row_[u]); }
};

/// Decoder of the separate form (depth mm + 8-bit body index, or depth only when body_index is
/// null).
struct SeparateDecoder {
  DepthView depth_mm;
  ImageView body_index;
  BodyIndexConvention convention = BodyIndexConvention::OneBased;
  const std::uint16_t* row_ = nullptr;
  const std::uint8_t* labels_ = nullptr;
  void set_row(int v) noexcept {
    row_ = depth_mm.row(v);
    labels_ = body_index.data != nullptr ? body_index.row(v) : nullptr;
  }
  [[nodiscard]] int depth(int u) const noexcept { return row_[u]; }
  [[nodiscard]] int label(int u) const noexcept {
    return labels_ != nullptr ? body_index_player(labels_[u], convention) : 0;
  }
};

[[nodiscard]] inline bool gray8_of_size(const MutableImageView& m, int width, int height) noexcept {
  return m.valid() && m.format == PixelFormat::Gray8 && m.width == width && m.height == height;
}

/// Running statistics of one label (0..7) during a scan.
struct LabelAccum {
  std::int64_t count = 0, valid = 0, none = 0, too_near = 0, too_far = 0, sum_d = 0, sum_u = 0,
               sum_v = 0;
  int min_d = std::numeric_limits<int>::max(), max_d = -1;
  int min_u = std::numeric_limits<int>::max(), max_u = -1, min_v = std::numeric_limits<int>::max(),
      max_v = -1;
};
using LabelAccums = std::array<LabelAccum, kMaxPlayers + 2>;  ///< index = label 0..7

/// InvalidMask when a non-null mask or label view is not a Gray8 view of width x height, else Ok.
[[nodiscard]] inline PlayerSegmentStatus check_player_masks(const PlayerMasks& masks, int width,
                                                            int height) noexcept {
  if (masks.labels.data != nullptr && !gray8_of_size(masks.labels, width, height)) {
    return PlayerSegmentStatus::InvalidMask;
  }
  for (const MutableImageView& m : masks.player) {
    if (m.data != nullptr && !gray8_of_size(m, width, height))
      return PlayerSegmentStatus::InvalidMask;
  }
  return PlayerSegmentStatus::Ok;
}

/// Clears the histogram bins of the valid range [lo, hi] of every player.
inline void clear_depth_histograms(DepthHistograms& hist, int lo, int hi) noexcept {
  const std::size_t span = static_cast<std::size_t>(hi - lo + 1);
  for (auto& h : hist.bins) std::fill(h.begin(), h.begin() + static_cast<std::ptrdiff_t>(span), 0u);
}

/// Turns the accumulators and histograms of a scan into the result (status Ok).
inline void finish_players(const LabelAccums& acc, const DepthHistograms& hist, int lo,
                           PlayerSegmentation& out) noexcept {
  out.status = PlayerSegmentStatus::Ok;
  out.background_count = acc[0].count;
  out.invalid_label_count = acc[7].count;
  for (int p = 1; p <= kMaxPlayers; ++p) {
    const LabelAccum& a = acc[static_cast<std::size_t>(p)];
    PlayerStats& s = out.players[static_cast<std::size_t>(p - 1)];
    s.pixel_count = a.count;
    if (a.count == 0) continue;
    s.valid_depth_count = a.valid;
    s.no_depth_count = a.none;
    s.too_near_count = a.too_near;
    s.too_far_count = a.too_far;
    s.sum_u = a.sum_u;
    s.sum_v = a.sum_v;
    s.bounding_box = {a.min_u, a.min_v, a.max_u - a.min_u + 1, a.max_v - a.min_v + 1};
    if (a.valid == 0) continue;
    s.sum_depth_mm = a.sum_d;
    s.min_depth_mm = static_cast<std::uint16_t>(a.min_d);
    s.max_depth_mm = static_cast<std::uint16_t>(a.max_d);
    const std::int64_t k = (a.valid - 1) / 2;  // lower median, 0-based rank
    const auto& h = hist.bins[static_cast<std::size_t>(p - 1)];
    std::int64_t seen = 0;
    for (int d = a.min_d; d <= a.max_d; ++d) {
      seen += h[static_cast<std::size_t>(d - lo)];
      if (seen > k) {
        s.median_depth_mm = static_cast<std::uint16_t>(d);
        break;
      }
    }
  }
}

/// The one-pixel-at-a-time scan (the reference), for either input form.
template <typename Decoder>
[[nodiscard]] PlayerSegmentation segment_scan(Decoder dec, int width, int height,
                                              const DepthConfig& config, DepthHistograms& hist,
                                              const PlayerMasks& masks) noexcept {
  PlayerSegmentation out;
  out.status = check_player_masks(masks, width, height);
  if (out.status != PlayerSegmentStatus::Ok) return out;
  const bool with_labels = masks.labels.data != nullptr;
  const int lo = config.min_depth_mm;
  const int hi = config.max_depth_mm;
  clear_depth_histograms(hist, lo, hi);
  LabelAccums acc{};
  std::array<std::uint8_t*, kMaxPlayers + 2> mask_row{};
  for (int v = 0; v < height; ++v) {
    dec.set_row(v);
    for (int p = 1; p <= kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p - 1)];
      mask_row[static_cast<std::size_t>(p)] = m.data != nullptr ? m.row(v) : nullptr;
      if (m.data != nullptr) std::fill(m.row(v), m.row(v) + width, std::uint8_t{0});
    }
    std::uint8_t* label_row = with_labels ? masks.labels.row(v) : nullptr;
    for (int u = 0; u < width; ++u) {
      const int label = dec.label(u);
      const std::size_t li = static_cast<std::size_t>(label);
      LabelAccum& a = acc[li];
      ++a.count;
      if (label == 0 || label > kMaxPlayers) {
        if (label_row != nullptr) label_row[u] = 0;
        continue;
      }
      if (label_row != nullptr) label_row[u] = static_cast<std::uint8_t>(label);
      if (mask_row[li] != nullptr) mask_row[li][u] = 255;
      a.sum_u += u;
      a.sum_v += v;
      a.min_u = std::min(a.min_u, u);
      a.max_u = std::max(a.max_u, u);
      a.min_v = std::min(a.min_v, v);
      a.max_v = std::max(a.max_v, v);
      const int d = dec.depth(u);
      if (d == 0) {
        ++a.none;
      } else if (d < lo) {
        ++a.too_near;
      } else if (d > hi) {
        ++a.too_far;
      } else {
        ++a.valid;
        a.sum_d += d;
        a.min_d = std::min(a.min_d, d);
        a.max_d = std::max(a.max_d, d);
        ++hist.bins[li - 1][static_cast<std::size_t>(d - lo)];
      }
    }
  }
  finish_players(acc, hist, lo, out);
  return out;
}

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

/// Adds the n (1..32) pixels of one block (row v, columns u0 + k) to the accumulators: counts,
/// sums, boxes and depth classes from the masks; the histogram from the slots (`slot`, one per
/// lane). With `all_lanes` (scratch bins available) blocks with many valid depths count every lane
/// without a data-dependent loop. Depth sums and extremes come from the histograms afterwards
/// (finish_players_from_histograms).
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline void
accumulate_block(const PackedBlockMasks& bm, const std::uint16_t* slot, int n, bool all_lanes,
                 int u0, int v, LabelAccums& acc, DepthHistograms& hist) noexcept {
  std::uint32_t valid_players = 0;
  for (int p = 1; p <= kMaxPlayers; ++p) {
    const std::uint32_t m = bm.player[static_cast<std::size_t>(p - 1)];
    if (m == 0) continue;
    LabelAccum& a = acc[static_cast<std::size_t>(p)];
    const int c = popcount32(m);
    a.count += c;
    a.sum_u += static_cast<std::int64_t>(u0) * c + bit_index_sum(m);
    a.sum_v += static_cast<std::int64_t>(v) * c;
    a.min_u = std::min(a.min_u, u0 + lowest_bit32(m));
    a.max_u = std::max(a.max_u, u0 + highest_bit32(m));
    a.min_v = std::min(a.min_v, v);
    a.max_v = std::max(a.max_v, v);
    const int none = popcount32(m & bm.zero);
    const int far = popcount32(m & bm.far);
    const int n_valid = popcount32(m & bm.valid);
    a.none += none;
    a.too_far += far;
    a.valid += n_valid;
    a.too_near += c - none - far - n_valid;
    valid_players |= m & bm.valid;
  }
  const auto bump = [&hist](std::uint16_t s) {
    ++hist.bins[s >> 13][s & (kDepthHistogramBins - 1)];
  };
  if (all_lanes && popcount32(valid_players) >= 8) {
    for (int k = 0; k < n; ++k) bump(slot[k]);
  } else {
    for (; valid_players != 0; valid_players &= valid_players - 1)
      bump(slot[lowest_bit32(valid_players)]);
  }
}

/// finish_players() after a block scan: each player's depth sum, minimum and maximum come from its
/// histogram (exact: one bin per mm), then the median as there.
inline void finish_players_from_histograms(LabelAccums& acc, const DepthHistograms& hist, int lo,
                                           int hi, PlayerSegmentation& out) noexcept {
  const int span = hi - lo + 1;
  for (int p = 1; p <= kMaxPlayers; ++p) {
    LabelAccum& a = acc[static_cast<std::size_t>(p)];
    if (a.valid == 0) continue;
    const auto& h = hist.bins[static_cast<std::size_t>(p - 1)];
    int first = -1;
    int last = -1;
    std::int64_t sum = 0;
    for (int b = 0; b < span; ++b) {
      const std::uint32_t c = h[static_cast<std::size_t>(b)];
      if (c == 0) continue;
      if (first < 0) first = b;
      last = b;
      sum += static_cast<std::int64_t>(c) * (lo + b);
    }
    a.min_d = lo + first;
    a.max_d = lo + last;
    a.sum_d = sum;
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

/// Packed form, 16 pixels per AVX2 instruction: labels, masks and depth classes by vector compares,
/// then accumulate_block(). Precondition: cpu_supports(SimdIsa::Avx2); inputs as
/// segment_packed_scalar.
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
  const __m256i zero = _mm256_setzero_si256();
  // Unsigned 16-bit d >= lo as max(d, lo) == d; d <= hi as min(d, hi) == d (lo, hi <= 65535).
  const __m256i vlo = _mm256_set1_epi16(static_cast<short>(lo));
  const __m256i vhi = _mm256_set1_epi16(static_cast<short>(std::min(hi, 65535)));
  __m256i label_of[kMaxPlayers + 1];
  for (int p = 0; p <= kMaxPlayers; ++p) label_of[p] = _mm256_set1_epi16(static_cast<short>(p));
  alignas(32) std::uint16_t tail[16];
  alignas(32) std::uint16_t slots[16];
  const bool all_lanes = hi - lo + 1 <= kScratchBin0;
  const __m256i slot_bias = _mm256_set1_epi16(static_cast<short>(lo + kDepthHistogramBins));
  const __m256i scratch =
      _mm256_setr_epi16(kScratchBin0, kScratchBin0 + 1, kScratchBin0 + 2, kScratchBin0 + 3,
                        kScratchBin0 + 4, kScratchBin0 + 5, kScratchBin0 + 6, kScratchBin0 + 7,
                        kScratchBin0 + 8, kScratchBin0 + 9, kScratchBin0 + 10, kScratchBin0 + 11,
                        kScratchBin0 + 12, kScratchBin0 + 13, kScratchBin0 + 14, kScratchBin0 + 15);
  for (int v = 0; v < packed.height; ++v) {
    const std::uint16_t* row = packed.row(v);
    std::uint8_t* mask_row[kMaxPlayers];
    for (int p = 0; p < kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p)];
      mask_row[p] = m.data != nullptr ? m.row(v) : nullptr;
    }
    std::uint8_t* label_row = masks.labels.data != nullptr ? masks.labels.row(v) : nullptr;
    for (int u0 = 0; u0 < width; u0 += 16) {
      const int n = std::min(16, width - u0);
      const std::uint16_t* src = row + u0;
      if (n < 16) {  // zero-padded copy: the extra lanes are masked off below
        for (int k = 0; k < 16; ++k) tail[k] = k < n ? src[k] : std::uint16_t{0};
        src = tail;
      }
      const std::uint32_t lanes = n == 16 ? 0xFFFFu : (1u << n) - 1u;
      const __m256i x = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(src));
      const __m256i label = _mm256_and_si256(x, seven);
      const __m256i is_bg = _mm256_cmpeq_epi16(label, zero);
      const __m256i is_inv = _mm256_cmpeq_epi16(label, seven);
      if (label_row != nullptr) {
        const __m256i l = _mm256_andnot_si256(is_inv, label);
        const __m128i b =
            _mm_packus_epi16(_mm256_castsi256_si128(l), _mm256_extracti128_si256(l, 1));
        if (n == 16) {
          _mm_storeu_si128(reinterpret_cast<__m128i*>(label_row + u0), b);
        } else {
          alignas(16) std::uint8_t t[16];
          _mm_store_si128(reinterpret_cast<__m128i*>(t), b);
          for (int k = 0; k < n; ++k) label_row[u0 + k] = t[k];
        }
      }
      const std::uint32_t bg = depth_bits_avx2(is_bg) & lanes;
      const std::uint32_t inv = depth_bits_avx2(is_inv) & lanes;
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
        const __m128i b = depth_bytes_avx2(_mm256_cmpeq_epi16(label, label_of[p]));
        bm.player[static_cast<std::size_t>(p - 1)] =
            static_cast<std::uint32_t>(_mm_movemask_epi8(b)) & lanes;
        if (mr == nullptr) continue;
        if (n == 16) {
          _mm_storeu_si128(reinterpret_cast<__m128i*>(mr + u0), b);
        } else {
          alignas(16) std::uint8_t t[16];
          _mm_store_si128(reinterpret_cast<__m128i*>(t), b);
          for (int k = 0; k < n; ++k) mr[u0 + k] = t[k];
        }
      }
      if (!any_player) continue;
      const __m256i d = _mm256_srli_epi16(x, kKinectPlayerIndexShift);
      bm.zero = depth_bits_avx2(_mm256_cmpeq_epi16(d, zero));
      const __m256i ge_lo = _mm256_cmpeq_epi16(_mm256_max_epu16(d, vlo), d);
      const __m256i le_hi = _mm256_cmpeq_epi16(_mm256_min_epu16(d, vhi), d);
      const __m256i valid = _mm256_and_si256(ge_lo, le_hi);
      bm.valid = depth_bits_avx2(valid);
      bm.far = depth_bits_avx2(le_hi) ^ 0xFFFFu;
      // Slots ((label - 1) << 13) + d - lo (16-bit wrap-around is exact for valid player lanes).
      const __m256i s =
          _mm256_add_epi16(_mm256_slli_epi16(label, 13), _mm256_sub_epi16(d, slot_bias));
      const __m256i counted =
          _mm256_andnot_si256(_mm256_or_si256(is_bg, is_inv), valid);  // valid player lanes
      _mm256_store_si256(reinterpret_cast<__m256i*>(slots),
                         _mm256_blendv_epi8(scratch, s, counted));
      accumulate_block(bm, slots, n, all_lanes, u0, v, acc, hist);
    }
  }
  finish_players_from_histograms(acc, hist, lo, hi, out);
  return out;
}
#endif  // PFOLLOW_HAVE_AVX2_KERNELS

#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
PFOLLOW_AVX512_WARNINGS_BEGIN
/// Packed form, 32 pixels per AVX-512 instruction with masked loads and stores at row ends, then
/// accumulate_block(). Precondition: cpu_supports(SimdIsa::Avx512); inputs as
/// segment_packed_scalar.
[[nodiscard]] PFOLLOW_TARGET_AVX512 inline PlayerSegmentation segment_packed_avx512(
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
  const __m512i slot_bias = _mm512_set1_epi16(static_cast<short>(lo + kDepthHistogramBins));
  const __m512i scratch =
      _mm512_add_epi16(_mm512_set1_epi16(kScratchBin0),
                       _mm512_set_epi16(31, 30, 29, 28, 27, 26, 25, 24, 23, 22, 21, 20, 19, 18, 17,
                                        16, 15, 14, 13, 12, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0));
  for (int v = 0; v < packed.height; ++v) {
    const std::uint16_t* row = packed.row(v);
    std::uint8_t* mask_row[kMaxPlayers];
    for (int p = 0; p < kMaxPlayers; ++p) {
      const MutableImageView& m = masks.player[static_cast<std::size_t>(p)];
      mask_row[p] = m.data != nullptr ? m.row(v) : nullptr;
    }
    std::uint8_t* label_row = masks.labels.data != nullptr ? masks.labels.row(v) : nullptr;
    for (int u0 = 0; u0 < width; u0 += 32) {
      const int n = std::min(32, width - u0);
      const __mmask32 lanes =
          n == 32 ? __mmask32{0xFFFFFFFFu} : static_cast<__mmask32>((1u << n) - 1u);
      const __m512i x = _mm512_maskz_loadu_epi16(lanes, row + u0);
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
      _mm512_store_si512(slots, _mm512_mask_mov_epi16(scratch, counted, s));
      accumulate_block(bm, slots, n, all_lanes, u0, v, acc, hist);
    }
  }
  finish_players_from_histograms(acc, hist, lo, hi, out);
  return out;
}
PFOLLOW_AVX512_WARNINGS_END
#endif  // PFOLLOW_HAVE_AVX512_KERNELS

/// The packed-form kernel of this build's simd_isa() (SSE2 and scalar builds: the reference).
[[nodiscard]] inline PlayerSegmentation segment_packed(const DepthView& packed,
                                                       const DepthConfig& config,
                                                       DepthHistograms& hist,
                                                       const PlayerMasks& masks) noexcept {
#if defined(PFOLLOW_USE_AVX512)
  return segment_packed_avx512(packed, config, hist, masks);
#elif defined(PFOLLOW_USE_AVX2)
  return segment_packed_avx2(packed, config, hist, masks);
#else
  return segment_packed_scalar(packed, config, hist, masks);
#endif
}

}  // namespace detail

/// Segments the players of a packed Kinect v1 depth frame ([P2] Sec. 2 and Fig. 2: player index
/// = pixel AND 0b111, depth = pixel >> 3) and computes their statistics; optionally writes masks
/// ([P2], Fig. 3) and a label image. noexcept, no allocation; `histograms` is scratch space.
/// Runs detail::segment_packed(): AVX-512 or AVX2 compares of 32 / 16 pixels at a time when the
/// build targets them (pfollow/detail/simd.hpp), else the one-pixel-at-a-time loop; identical
/// results.
[[nodiscard]] inline PlayerSegmentation segment_players_packed(
    const DepthView& packed, const DepthConfig& config, DepthHistograms& histograms,
    const PlayerMasks& masks = {}) noexcept {
  PlayerSegmentation out;
  if (config.validate() != DepthConfigError::Ok) {
    out.status = PlayerSegmentStatus::InvalidConfig;
    return out;
  }
  if (!packed.valid()) return out;  // InvalidDepth
  return detail::segment_packed(packed, config, histograms, masks);
}

/// Same as segment_players_packed() for the separate form: a depth image in mm and an 8-bit
/// body-index image of the same size numbered by config.body_index. Results equal those of the
/// packed form of the same scene.
[[nodiscard]] inline PlayerSegmentation segment_players(const DepthView& depth_mm,
                                                        const ImageView& body_index,
                                                        const DepthConfig& config,
                                                        DepthHistograms& histograms,
                                                        const PlayerMasks& masks = {}) noexcept {
  PlayerSegmentation out;
  if (config.validate() != DepthConfigError::Ok) {
    out.status = PlayerSegmentStatus::InvalidConfig;
    return out;
  }
  if (!depth_mm.valid()) return out;  // InvalidDepth
  if (!body_index.valid() || body_index.format != PixelFormat::Gray8 ||
      body_index.width != depth_mm.width || body_index.height != depth_mm.height) {
    out.status = PlayerSegmentStatus::InvalidBodyIndex;
    return out;
  }
  return detail::segment_scan(detail::SeparateDecoder{depth_mm, body_index, config.body_index},
                              depth_mm.width, depth_mm.height, config, histograms, masks);
}

/// Window and exclusion of closest_depth(). The window is the columns [u0, u1) and rows [v0, v1)
/// clipped to the image; the default rows are all rows. With exclude_player = p in 1..6, pixels of
/// player p are skipped (so the followed person is not their own obstacle); 0 excludes nothing.
struct ClosestDepthQuery {
  int u0 = 0;                                ///< first column
  int u1 = std::numeric_limits<int>::max();  ///< one past the last column
  int v0 = 0;                                ///< first row
  int v1 = std::numeric_limits<int>::max();  ///< one past the last row
  int exclude_player = 0;                    ///< player 1..6 to skip, 0 = none

  /// Columns [u0, u1), all rows.
  [[nodiscard]] static constexpr ClosestDepthQuery columns(int col0, int col1,
                                                           int exclude = 0) noexcept {
    return {col0, col1, 0, std::numeric_limits<int>::max(), exclude};
  }
  /// The pixels of rectangle r (any ints: right() / bottom() saturate, never overflow).
  [[nodiscard]] static constexpr ClosestDepthQuery rect(const Rect& r, int exclude = 0) noexcept {
    return {r.x, r.width > 0 ? r.right() : r.x, r.y, r.height > 0 ? r.bottom() : r.y, exclude};
  }
};

/// Outcome of closest_depth() and closest_depth_packed(), checked in this order.
enum class ClosestDepthStatus : std::uint8_t {
  Ok,
  InvalidConfig,     ///< the DepthConfig does not validate()
  InvalidView,       ///< depth view not valid()
  InvalidBodyIndex,  ///< separate form with exclude_player != 0: body index not a valid Gray8 view
                     ///< of the depth size
  InvalidQuery,      ///< exclude_player outside [0, 6]
  EmptyRange,        ///< u0 >= u1 or v0 >= v1, or the window lies outside the image
  NoValidDepth,      ///< no pixel of the window (after exclusion) has a valid depth
};

[[nodiscard]] constexpr const char* to_string(ClosestDepthStatus s) noexcept {
  switch (s) {
    case ClosestDepthStatus::Ok:
      return "Ok";
    case ClosestDepthStatus::InvalidConfig:
      return "InvalidConfig";
    case ClosestDepthStatus::InvalidView:
      return "InvalidView";
    case ClosestDepthStatus::InvalidBodyIndex:
      return "InvalidBodyIndex";
    case ClosestDepthStatus::InvalidQuery:
      return "InvalidQuery";
    case ClosestDepthStatus::EmptyRange:
      return "EmptyRange";
    case ClosestDepthStatus::NoValidDepth:
      return "NoValidDepth";
  }
  return "Unknown";
}

/// Closest valid depth of a window. The counts are filled for Ok and NoValidDepth; depth_mm, u and
/// v only for Ok. Ties go to the first pixel in raster order (smallest v, then smallest u).
struct ClosestDepth {
  ClosestDepthStatus status = ClosestDepthStatus::InvalidView;
  std::uint16_t depth_mm = 0;  ///< closest valid depth, mm
  int u = -1;                  ///< its column (full-image px)
  int v = -1;                  ///< its row (full-image px)
  Rect window;  ///< the window actually scanned (clipped; empty for EmptyRange and earlier errors)
  std::int64_t valid_count = 0;     ///< pixels with a valid depth (not excluded)
  std::int64_t no_depth_count = 0;  ///< pixels with depth 0 (not excluded)
  std::int64_t too_near_count =
      0;  ///< pixels with 0 < depth < min_depth_mm (not excluded): never the answer
  std::int64_t too_far_count = 0;   ///< pixels with depth > max_depth_mm (not excluded)
  std::int64_t excluded_count = 0;  ///< pixels of the excluded player, whatever their depth

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClosestDepthStatus::Ok; }
};

namespace detail {

[[nodiscard]] inline ClosestDepthStatus closest_window(const ClosestDepthQuery& q,
                                                       const DepthConfig& config, bool view_valid,
                                                       bool labels_valid, int width, int height,
                                                       Rect& w) noexcept {
  if (config.validate() != DepthConfigError::Ok) return ClosestDepthStatus::InvalidConfig;
  if (!view_valid) return ClosestDepthStatus::InvalidView;
  if (q.exclude_player < 0 || q.exclude_player > kMaxPlayers)
    return ClosestDepthStatus::InvalidQuery;
  if (!labels_valid) return ClosestDepthStatus::InvalidBodyIndex;
  if (q.u0 >= q.u1 || q.v0 >= q.v1) return ClosestDepthStatus::EmptyRange;
  const int u0 = std::max(q.u0, 0);
  const int v0 = std::max(q.v0, 0);
  const int u1 = std::min(q.u1, width);
  const int v1 = std::min(q.v1, height);
  if (u0 >= u1 || v0 >= v1) return ClosestDepthStatus::EmptyRange;
  w = {u0, v0, u1 - u0, v1 - v0};
  return ClosestDepthStatus::Ok;
}

template <typename Decoder>
[[nodiscard]] ClosestDepth closest_scan(Decoder dec, const Rect& w, int exclude,
                                        const DepthConfig& config) noexcept {
  ClosestDepth out;
  out.window = w;
  const int lo = config.min_depth_mm;
  const int hi = config.max_depth_mm;
  int best = std::numeric_limits<int>::max();
  for (int v = w.y; v < w.bottom(); ++v) {
    dec.set_row(v);
    for (int u = w.x; u < w.right(); ++u) {
      if (exclude != 0 && dec.label(u) == exclude) {
        ++out.excluded_count;
        continue;
      }
      const int d = dec.depth(u);
      if (d == 0) {
        ++out.no_depth_count;
      } else if (d < lo) {
        ++out.too_near_count;
      } else if (d > hi) {
        ++out.too_far_count;
      } else {
        ++out.valid_count;
        if (d < best) {
          best = d;
          out.u = u;
          out.v = v;
        }
      }
    }
  }
  if (out.valid_count == 0) {
    out.status = ClosestDepthStatus::NoValidDepth;
    out.u = out.v = -1;
    return out;
  }
  out.status = ClosestDepthStatus::Ok;
  out.depth_mm = static_cast<std::uint16_t>(best);
  return out;
}

}  // namespace detail

/// Closest valid depth (mm) in a window of a packed Kinect v1 frame, and where it is, optionally
/// skipping one player's pixels (the obstacle rule: anything nearer than the target in the robot's
/// path). Pixels with invalid label 7 are never excluded. noexcept, no allocation.
[[nodiscard]] inline ClosestDepth closest_depth_packed(const DepthView& packed,
                                                       const ClosestDepthQuery& query,
                                                       const DepthConfig& config = {}) noexcept {
  Rect w;
  const ClosestDepthStatus s =
      detail::closest_window(query, config, packed.valid(), true, packed.width, packed.height, w);
  if (s != ClosestDepthStatus::Ok) {
    ClosestDepth out;
    out.status = s;
    return out;
  }
  return detail::closest_scan(detail::PackedDecoder{packed}, w, query.exclude_player, config);
}

/// Closest valid depth in a window of a depth image in mm (separate form). `body_index` (numbered
/// by config.body_index) is needed only when query.exclude_player != 0 and is ignored otherwise.
[[nodiscard]] inline ClosestDepth closest_depth(const DepthView& depth_mm,
                                                const ClosestDepthQuery& query,
                                                const DepthConfig& config = {},
                                                const ImageView& body_index = {}) noexcept {
  const bool labels_valid =
      query.exclude_player == 0 ||
      (body_index.valid() && body_index.format == PixelFormat::Gray8 &&
       body_index.width == depth_mm.width && body_index.height == depth_mm.height);
  Rect w;
  const ClosestDepthStatus s = detail::closest_window(query, config, depth_mm.valid(), labels_valid,
                                                      depth_mm.width, depth_mm.height, w);
  if (s != ClosestDepthStatus::Ok) {
    ClosestDepth out;
    out.status = s;
    return out;
  }
  const ImageView labels = query.exclude_player != 0 ? body_index : ImageView{};
  return detail::closest_scan(detail::SeparateDecoder{depth_mm, labels, config.body_index}, w,
                              query.exclude_player, config);
}

}  // namespace pfollow
