/// @file
/// 16-bit depth frames: a non-owning view, Kinect v1 packed depth decoding (player index bits),
/// per-player masks and statistics ([P2] Sec. 2 and Fig. 2), and the closest valid depth in a
/// window for the obstacle rule.
///
/// Two input forms give identical results for the same scene:
/// - packed (Kinect for Windows SDK 1.x): one uint16 per pixel, bits 0-2 the player index
///   (0 = no player, 1-6 = player), bits 3-15 the depth in mm (see Fig. 2 of [P2]);
/// - separate (OpenNI2 / Kinect v2): a uint16 depth image in mm plus an 8-bit body-index image
///   whose numbering is chosen by BodyIndexConvention.
/// Players are always numbered 1..6 in the outputs (Kinect v2 body b becomes player b + 1).
///
/// Decisions where the paper and the SDK are silent:
/// - Player index 7 (packed; the SDK never produces it) and body-index values outside the
///   convention are "invalid labels": the pixel belongs to no player, is counted in
///   PlayerSegmentation::invalid_label_count and is 0 in every mask and label image. Its depth is
///   still a depth reading (closest_depth() considers it). NiTE user ids above 6 must be remapped
///   by the caller.
/// - Depth 0 is "no reading". A non-zero depth outside [min_depth_mm, max_depth_mm] (DepthConfig)
///   is "too near" or "too far": it is never used in a median, minimum, maximum, mean or closest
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

}  // namespace detail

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
}  // namespace pfollow

// The SIMD kernels of the packed form and their run-time choice (they use the types above).
#define PFOLLOW_DEPTH_FRAME_TYPES_DEFINED 1
#include "pfollow/detail/depth_kernel.hpp"

namespace pfollow {

/// Segments the players of a packed Kinect v1 depth frame ([P2] Sec. 2 and Fig. 2: player index
/// = pixel AND 0b111, depth = pixel >> 3) and computes their statistics; optionally writes masks
/// ([P2], Fig. 3) and a label image. noexcept, no allocation; `histograms` is scratch space.
/// Runs kernel(KernelFamily::Depth) of detail/depth_kernel.hpp (AVX-512, AVX2 or the scalar
/// reference, chosen from the CPU at run time by default; identical results).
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

/// Closest valid depth (mm) in a window of a packed Kinect v1 frame, and where it is, optionally
/// skipping one player's pixels (the obstacle rule: anything nearer than the target in the robot's
/// path). Pixels with invalid label 7 are never excluded. noexcept, no allocation. Runs
/// kernel(KernelFamily::Depth) of detail/depth_kernel.hpp (identical results).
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
  return detail::closest_packed(packed, w, query.exclude_player, config);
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
