/// @file
/// Colour-look-up-table (CLUT) blob segmenter and tracker of paper 1, Sec. V and Fig. 6: histograms
/// of normalised r and g learned in a learning window on the torso, two 0/1 tables (the CLUTs),
/// per-pixel classification in a search window twice the learning window in each direction, and the
/// centre of mass of the target pixels as the person's image position.
///
/// Decisions where the paper is silent (all configurable unless stated):
/// - Normalised chromaticity is quantised to 8 bits exactly as the obvious OpenCV pipeline does it
///   (see chroma8()); the histograms have `bins` bins over those values (default 32).
/// - Dark pixels are background: normalised rgb is undefined for S = R + G + B = 0 and pure noise
///   for small S, so pixels with S < min_intensity_sum (default 30 of 765) are never target pixels
///   and are not counted in the learned histograms.
/// - "More than 1 % of the learning window size": bin count > threshold_fraction * (pixel count of
///   the clipped learning window, background pixels included).
/// - A frame with too few target pixels (min_pixels) is "lost"; the search window then keeps its
///   centre and grows by lost_growth per frame until it covers the whole image, so the person is
///   found again wherever they reappear. The paper has no lost state.
/// - Tracking starts at the centre of mass of the learned target pixels in the learning window.
/// - As in the paper, the r and g tables are separable: a pixel whose r8 lies in one colour's
///   interval and whose g8 lies in another's passes too (see the multi-coloured shirt test).
/// Centroids are in full-image pixel coordinates, pixel centres at integers (image_view.hpp).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "pfollow/detail/assert.hpp"
#include "pfollow/detail/clut_kernel.hpp"
#include "pfollow/detail/mean.hpp"
#include "pfollow/image_view.hpp"

namespace pfollow {

/// 8-bit normalised chromaticity of channel value c (R or G) of a pixel with S = R + G + B:
/// nearest-even rounding of fl(fl(float(c) / float(S)) * 255.0f) in IEEE single precision (default
/// rounding mode), and 0 for S = 0. Bit-identical, for all 2^24 colours, to OpenCV's
/// split -> convertTo(CV_32F) -> cv::divide(c, R + G + B) -> convertTo(CV_8U, 255) (cv::divide
/// gives 0 for x / 0). Precondition: 0 <= c <= S <= 765.
[[nodiscard]] inline std::uint8_t chroma8(int c, int sum) noexcept {
  PFOLLOW_ASSERT(c >= 0 && c <= sum && sum <= 765);
  return static_cast<std::uint8_t>(detail::chroma8_nonzero(c, sum + static_cast<int>(sum == 0)));
}

/// Errors of ClutLearnConfig::validate() and ClutTracker::Config::validate().
enum class ClutConfigError : std::uint8_t {
  Ok,
  InvalidBins,               ///< bins outside [2, 256]
  InvalidThresholdFraction,  ///< threshold_fraction outside [0, 1) or NaN
  InvalidMinIntensitySum,    ///< min_intensity_sum outside [0, 765]
  InvalidSearchScale,        ///< search_scale < 1, NaN or infinite
  InvalidMinPixelsFraction,  ///< min_pixels_fraction outside [0, 1] or NaN
  InvalidMinPixelsFloor,     ///< min_pixels_floor < 1
  InvalidLostGrowth,         ///< lost_growth < 1, NaN or infinite
};

[[nodiscard]] constexpr const char* to_string(ClutConfigError e) noexcept {
  switch (e) {
    case ClutConfigError::Ok:
      return "Ok";
    case ClutConfigError::InvalidBins:
      return "InvalidBins";
    case ClutConfigError::InvalidThresholdFraction:
      return "InvalidThresholdFraction";
    case ClutConfigError::InvalidMinIntensitySum:
      return "InvalidMinIntensitySum";
    case ClutConfigError::InvalidSearchScale:
      return "InvalidSearchScale";
    case ClutConfigError::InvalidMinPixelsFraction:
      return "InvalidMinPixelsFraction";
    case ClutConfigError::InvalidMinPixelsFloor:
      return "InvalidMinPixelsFloor";
    case ClutConfigError::InvalidLostGrowth:
      return "InvalidLostGrowth";
  }
  return "Unknown";
}

/// The learned colour model: the two CLUTs of paper 1, Sec. V, indexed by r8 and g8 (chroma8()),
/// and the background threshold. Plain data, meant to be inspected and serialised.
/// A pixel is a target pixel when S = R + G + B >= max(1, min_intensity_sum) and r[r8] != 0 and
/// g[g8] != 0. learn_clut() writes 0/1 entries.
struct Clut {
  std::array<std::uint8_t, 256> r{};  ///< CLUT over normalised r (8-bit)
  std::array<std::uint8_t, 256> g{};  ///< CLUT over normalised g (8-bit)
  int min_intensity_sum = 30;         ///< pixels with R + G + B below this (or 0) are background

  /// The classification rule above for one pixel (8-bit channel values).
  [[nodiscard]] bool is_target(int red, int green, int blue) const noexcept {
    const int s = red + green + blue;
    if (s == 0 || s < min_intensity_sum) return false;
    return r[chroma8(red, s)] != 0 && g[chroma8(green, s)] != 0;
  }
};

/// Learning parameters (paper 1, Sec. V: histograms of normalised r and g, "bins in the histogram
/// that have more than 1 % of the learning window size" are selected).
struct ClutLearnConfig {
  int bins = 32;  ///< histogram bins over 0..255; value x falls in bin x * bins / 256
  double threshold_fraction =
      0.01;                    ///< a bin is selected when its count > this * window pixel count
  int min_intensity_sum = 30;  ///< background threshold on R + G + B (0..765), see Clut

  [[nodiscard]] constexpr ClutConfigError validate() const noexcept {
    if (bins < 2 || bins > 256) return ClutConfigError::InvalidBins;
    if (!(threshold_fraction >= 0.0 && threshold_fraction < 1.0))
      return ClutConfigError::InvalidThresholdFraction;
    if (min_intensity_sum < 0 || min_intensity_sum > 765)
      return ClutConfigError::InvalidMinIntensitySum;
    return ClutConfigError::Ok;
  }
};

/// Outcome of segment_clut().
enum class ClutSegmentStatus : std::uint8_t {
  Ok,
  InvalidImage,       ///< image view not valid() (null data, empty, bad stride)
  UnsupportedFormat,  ///< Gray8: chromaticity needs a colour image
  EmptyWindow,        ///< the window is empty or lies entirely outside the image
  InvalidMask,  ///< a mask was given that is not a valid Gray8 view of the clipped window's size
};

[[nodiscard]] constexpr const char* to_string(ClutSegmentStatus s) noexcept {
  switch (s) {
    case ClutSegmentStatus::Ok:
      return "Ok";
    case ClutSegmentStatus::InvalidImage:
      return "InvalidImage";
    case ClutSegmentStatus::UnsupportedFormat:
      return "UnsupportedFormat";
    case ClutSegmentStatus::EmptyWindow:
      return "EmptyWindow";
    case ClutSegmentStatus::InvalidMask:
      return "InvalidMask";
  }
  return "Unknown";
}

/// Target pixels of a window: count and the sums of their full-image pixel coordinates and of
/// their squares, from which the centre of mass (paper 1, Sec. V) and the blob's spread follow. All
/// exact integers; all 0 unless ok().
struct ClutSegmentation {
  ClutSegmentStatus status = ClutSegmentStatus::InvalidImage;
  Rect window;  ///< the window actually scanned (clipped to the image; empty unless ok())
  std::int64_t pixel_count = 0;
  std::int64_t sum_u = 0;   ///< sum of the target pixels' columns u (px)
  std::int64_t sum_v = 0;   ///< sum of the target pixels' rows v (px)
  std::int64_t sum_uu = 0;  ///< sum of u^2 (px^2)
  std::int64_t sum_vv = 0;  ///< sum of v^2 (px^2)

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClutSegmentStatus::Ok; }
  /// Centre of mass u = sum_u / pixel_count in full-image pixel coordinates (pixel centres at
  /// integers); NaN when there is no target pixel.
  template <typename Scalar = double>
  [[nodiscard]] Scalar centroid_u() const noexcept {
    return detail::mean_or_nan<Scalar>(sum_u, pixel_count);
  }
  /// Centre of mass v = sum_v / pixel_count (px); NaN when there is no target pixel.
  template <typename Scalar = double>
  [[nodiscard]] Scalar centroid_v() const noexcept {
    return detail::mean_or_nan<Scalar>(sum_v, pixel_count);
  }
  /// Spread of the blob in the image: population standard deviation sqrt(sum (u - u_bar)^2 / n) of
  /// the target pixels' columns (px); NaN when there is no target pixel. Computed from the exact
  /// integer sums (detail::population_sd_or_nan: exact numerator for any window up to a whole
  /// 1920 x 1080 image), so a uniform w-px-wide rectangle gives sqrt((w^2 - 1) / 12) -> w /
  /// sqrt(12) (pixel quantisation). For the planar-target correction of the centre of mass in
  /// triangulation (triangulate_planar_target(), pfollow/triangulation.hpp).
  template <typename Scalar = double>
  [[nodiscard]] Scalar sigma_u() const noexcept {
    return detail::population_sd_or_nan<Scalar>(sum_u, sum_uu, pixel_count);
  }
  /// Population standard deviation of the target pixels' rows v (px); NaN when there is none. See
  /// sigma_u().
  template <typename Scalar = double>
  [[nodiscard]] Scalar sigma_v() const noexcept {
    return detail::population_sd_or_nan<Scalar>(sum_v, sum_vv, pixel_count);
  }
};

/// Classifies every pixel of `window` clipped to the image (paper 1, Sec. V, tracking phase) and
/// returns the target pixel count, coordinate sums and sums of squared coordinates. `image` must be
/// Rgb8 or Bgr8 (any stride,
/// e.g. a ROI). When `mask` is a non-null view it must be a Gray8 view of exactly the clipped
/// window's size (result.window); mask pixel (i, j) receives 255 when image pixel (result.window.x
/// + i, result.window.y + j) is a target pixel and 0 otherwise. A default (null) mask means no
/// mask. noexcept, no allocation. Runs detail::clut_segment(): the kernel of simd_isa() (AVX-512 /
/// AVX2 threshold kernels, SSE2 divisions, or the portable loop; see pfollow/detail/simd.hpp), all
/// bit-identical to the one-pixel-at-a-time reference loop and to OpenCV's float pipeline.
/// Precondition (asserted): the sums of squares fit int64, i.e. area * max(u)^2 and area * max(v)^2
/// of the clipped window are at most 2^63 - 1; true for every window of images up to 50000 x 50000.
[[nodiscard]] inline ClutSegmentation segment_clut(const ImageView& image, const Rect& window,
                                                   const Clut& clut,
                                                   const MutableImageView& mask = {}) noexcept {
  ClutSegmentation out;
  if (!image.valid()) return out;
  if (image.format == PixelFormat::Gray8) {
    out.status = ClutSegmentStatus::UnsupportedFormat;
    return out;
  }
  const Rect w = clip(window, image.width, image.height);
  if (w.empty()) {
    out.status = ClutSegmentStatus::EmptyWindow;
    return out;
  }
  const bool with_mask = mask.data != nullptr;
  if (with_mask && (!mask.valid() || mask.format != PixelFormat::Gray8 || mask.width != w.width ||
                    mask.height != w.height)) {
    out.status = ClutSegmentStatus::InvalidMask;
    return out;
  }
  PFOLLOW_ASSERT(detail::clut_sums_fit(w));
  const detail::ClutSums s = detail::clut_segment(image, w, clut.r.data(), clut.g.data(),
                                                  std::max(1, clut.min_intensity_sum),
                                                  with_mask ? mask.data : nullptr, mask.stride);
  out.status = ClutSegmentStatus::Ok;
  out.window = w;
  out.pixel_count = s.count;
  out.sum_u = s.sum_u;
  out.sum_v = s.sum_v;
  out.sum_uu = s.sum_uu;
  out.sum_vv = s.sum_vv;
  return out;
}

/// Outcome of learn_clut() and ClutTracker::learn().
enum class ClutLearnStatus : std::uint8_t {
  Ok,
  InvalidConfig,       ///< the ClutLearnConfig does not validate()
  InvalidImage,        ///< image view not valid()
  UnsupportedFormat,   ///< Gray8
  EmptyWindow,         ///< the learning window has no pixel (width or height <= 0)
  WindowOutsideImage,  ///< the learning window does not overlap the image
  NoBinSelected,   ///< no r or no g bin exceeds the threshold (e.g. the window is all background)
  NoTargetPixels,  ///< bins were selected but no pixel of the window has both r and g selected
};

[[nodiscard]] constexpr const char* to_string(ClutLearnStatus s) noexcept {
  switch (s) {
    case ClutLearnStatus::Ok:
      return "Ok";
    case ClutLearnStatus::InvalidConfig:
      return "InvalidConfig";
    case ClutLearnStatus::InvalidImage:
      return "InvalidImage";
    case ClutLearnStatus::UnsupportedFormat:
      return "UnsupportedFormat";
    case ClutLearnStatus::EmptyWindow:
      return "EmptyWindow";
    case ClutLearnStatus::WindowOutsideImage:
      return "WindowOutsideImage";
    case ClutLearnStatus::NoBinSelected:
      return "NoBinSelected";
    case ClutLearnStatus::NoTargetPixels:
      return "NoTargetPixels";
  }
  return "Unknown";
}

/// Result of learning (paper 1, Sec. V and Fig. 6). The histograms are filled whenever the window
/// could be scanned (also for NoBinSelected / NoTargetPixels); clut is meaningful only when ok().
struct ClutLearnResult {
  ClutLearnStatus status = ClutLearnStatus::InvalidImage;
  Clut clut;                               ///< the learned model
  int bins = 0;                            ///< number of used histogram entries
  std::array<std::int64_t, 256> hist_r{};  ///< counts of the first `bins` bins of normalised r
  std::array<std::int64_t, 256> hist_g{};  ///< counts of the first `bins` bins of normalised g
  Rect window;                             ///< the learning window clipped to the image
  std::int64_t foreground_pixels = 0;  ///< non-background pixels of the window (histogram total)
  double threshold_count = 0;          ///< a bin is selected when its count > this
  ClutSegmentation target;             ///< the learned CLUT applied to the learning window

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClutLearnStatus::Ok; }
};

/// Learns the CLUTs from the pixels of `learning_window` (clipped to the image) of an Rgb8 / Bgr8
/// image: histograms of r8 and g8 of the non-background pixels with config.bins bins; bin b is
/// selected when its count > threshold_fraction * (clipped window pixel count), and every r8 (g8)
/// value of a selected bin gets CLUT entry 1. Several intervals arise naturally for multi-coloured
/// clothes. Ideally the window holds no background (paper: the operator places it on the torso).
/// noexcept, no allocation.
[[nodiscard]] inline ClutLearnResult learn_clut(const ImageView& image, const Rect& learning_window,
                                                const ClutLearnConfig& config = {}) noexcept {
  ClutLearnResult out;
  if (config.validate() != ClutConfigError::Ok) {
    out.status = ClutLearnStatus::InvalidConfig;
    return out;
  }
  if (!image.valid()) return out;  // InvalidImage
  if (image.format == PixelFormat::Gray8) {
    out.status = ClutLearnStatus::UnsupportedFormat;
    return out;
  }
  if (learning_window.empty()) {
    out.status = ClutLearnStatus::EmptyWindow;
    return out;
  }
  const Rect w = clip(learning_window, image.width, image.height);
  if (w.empty()) {
    out.status = ClutLearnStatus::WindowOutsideImage;
    return out;
  }
  out.window = w;
  out.bins = config.bins;
  const int min_sum = std::max(1, config.min_intensity_sum);

  std::array<std::int64_t, 256> values_r{};
  std::array<std::int64_t, 256> values_g{};
  out.foreground_pixels = image.format == PixelFormat::Bgr8
                              ? detail::chroma_value_histograms<2, 1, 0>(
                                    image.data, image.stride, w, min_sum, values_r, values_g)
                              : detail::chroma_value_histograms<0, 1, 2>(
                                    image.data, image.stride, w, min_sum, values_r, values_g);
  for (std::size_t x = 0; x < 256; ++x) {
    const std::size_t b = x * static_cast<std::size_t>(config.bins) / 256;
    out.hist_r[b] += values_r[x];
    out.hist_g[b] += values_g[x];
  }

  out.threshold_count = config.threshold_fraction * static_cast<double>(w.area());
  bool any_r = false;
  bool any_g = false;
  out.clut.min_intensity_sum = config.min_intensity_sum;
  for (std::size_t x = 0; x < 256; ++x) {
    const std::size_t b = x * static_cast<std::size_t>(config.bins) / 256;
    const bool sel_r = static_cast<double>(out.hist_r[b]) > out.threshold_count;
    const bool sel_g = static_cast<double>(out.hist_g[b]) > out.threshold_count;
    out.clut.r[x] = static_cast<std::uint8_t>(sel_r);
    out.clut.g[x] = static_cast<std::uint8_t>(sel_g);
    any_r = any_r || sel_r;
    any_g = any_g || sel_g;
  }
  if (!any_r || !any_g) {
    out.status = ClutLearnStatus::NoBinSelected;
    return out;
  }
  out.target = segment_clut(image, w, out.clut);
  out.status = out.target.pixel_count > 0 ? ClutLearnStatus::Ok : ClutLearnStatus::NoTargetPixels;
  return out;
}

/// Outcome of ClutTracker::update().
enum class ClutTrackStatus : std::uint8_t {
  Tracking,      ///< at least min_pixels target pixels: u, v is their centre of mass
  Lost,          ///< too few target pixels; the search window keeps its centre and grows next frame
  NotLearned,    ///< learn() has not succeeded yet
  InvalidImage,  ///< image view not valid()
  UnsupportedFormat,  ///< Gray8 (Rgb8 <-> Bgr8 changes are fine: channels are read by name)
  SizeMismatch,       ///< image size differs from the learning image (windows are in its pixels)
};

[[nodiscard]] constexpr const char* to_string(ClutTrackStatus s) noexcept {
  switch (s) {
    case ClutTrackStatus::Tracking:
      return "Tracking";
    case ClutTrackStatus::Lost:
      return "Lost";
    case ClutTrackStatus::NotLearned:
      return "NotLearned";
    case ClutTrackStatus::InvalidImage:
      return "InvalidImage";
    case ClutTrackStatus::UnsupportedFormat:
      return "UnsupportedFormat";
    case ClutTrackStatus::SizeMismatch:
      return "SizeMismatch";
  }
  return "Unknown";
}

/// Per-frame result of ClutTracker::update(). Only Tracking and Lost scan the image (and change the
/// tracker's state); the other statuses leave the tracker untouched and report zeros / NaN.
template <typename Scalar = double>
struct ClutTrackResult {
  ClutTrackStatus status = ClutTrackStatus::NotLearned;
  Scalar u = std::numeric_limits<Scalar>::quiet_NaN();  ///< centre of mass column (px); NaN unless
                                                        ///< Tracking
  Scalar v =
      std::numeric_limits<Scalar>::quiet_NaN();  ///< centre of mass row (px); NaN unless Tracking
  /// Blob spread: population standard deviation of the target pixels' columns about u (px), NaN
  /// unless Tracking (ClutSegmentation::sigma_u(); a uniform w-px-wide blob gives about
  /// w / sqrt(12)). Input to the planar-target correction of triangulate_planar_target().
  Scalar sigma_u = std::numeric_limits<Scalar>::quiet_NaN();
  /// Population standard deviation of the target pixels' rows about v (px); NaN unless Tracking.
  Scalar sigma_v = std::numeric_limits<Scalar>::quiet_NaN();
  std::int64_t pixel_count = 0;  ///< target pixels found in the search window
  Scalar confidence = 0;         ///< pixel_count / learned target pixel count, clamped to [0, 1]
  Rect search_window;            ///< the (clipped) search window scanned this frame
  int lost_frames = 0;           ///< consecutive Lost frames including this one (0 when Tracking)

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClutTrackStatus::Tracking; }
};

/// The CLUT tracker of paper 1, Sec. V: learn() on a learning window on the torso, then update()
/// once per frame. The search window is search_scale (paper: 2) times the learning window in each
/// direction and is centred (Rect::centered) on the last centre of mass; it is clipped at the image
/// borders. When a frame has fewer than min_pixels() target pixels it is Lost: the centre stays and
/// the window grows by lost_growth per frame until it covers the image, after which the whole image
/// is searched. update() is noexcept and allocation-free.
template <typename Scalar = double>
class ClutTracker {
 public:
  struct Config {
    ClutLearnConfig learning;  ///< histogram bins, the 1 % threshold, background threshold
    Scalar search_scale = 2;   ///< search window size / learning window size, per axis (paper: 2)
    Scalar min_pixels_fraction =
        Scalar(0.1);            ///< Lost below this fraction of the learned target pixel count...
    int min_pixels_floor = 10;  ///< ...or below this many pixels (the larger of the two applies)
    Scalar lost_growth = Scalar(1.5);  ///< search window growth per Lost frame (1 = no growth)

    [[nodiscard]] ClutConfigError validate() const noexcept {
      const ClutConfigError e = learning.validate();
      if (e != ClutConfigError::Ok) return e;
      if (!(search_scale >= 1 && std::isfinite(search_scale)))
        return ClutConfigError::InvalidSearchScale;
      if (!(min_pixels_fraction >= 0 && min_pixels_fraction <= 1))
        return ClutConfigError::InvalidMinPixelsFraction;
      if (min_pixels_floor < 1) return ClutConfigError::InvalidMinPixelsFloor;
      if (!(lost_growth >= 1 && std::isfinite(lost_growth)))
        return ClutConfigError::InvalidLostGrowth;
      return ClutConfigError::Ok;
    }
  };

  /// A tracker for a valid config, nullopt otherwise.
  [[nodiscard]] static std::optional<ClutTracker> create(const Config& config) noexcept {
    if (config.validate() != ClutConfigError::Ok) return std::nullopt;
    return ClutTracker(config);
  }

  /// Learns the colour model (learn_clut()) from `learning_window` of `image` and starts tracking
  /// at the centre of mass of the learned target pixels in that window. The search window size is
  /// search_scale times the clipped learning window. On failure the tracker keeps its previous
  /// state (model, position), whatever it was.
  [[nodiscard]] ClutLearnResult learn(const ImageView& image,
                                      const Rect& learning_window) noexcept {
    ClutLearnResult r = learn_clut(image, learning_window, config_.learning);
    if (!r.ok()) return r;
    clut_ = r.clut;
    learned_ = true;
    image_width_ = image.width;
    image_height_ = image.height;
    learned_pixels_ = r.target.pixel_count;
    const double limit_w = 2.0 * image.width + 1.0;
    const double limit_h = 2.0 * image.height + 1.0;
    base_width_ = static_cast<int>(
        std::min(limit_w, std::round(static_cast<double>(config_.search_scale) * r.window.width)));
    base_height_ = static_cast<int>(
        std::min(limit_h, std::round(static_cast<double>(config_.search_scale) * r.window.height)));
    const std::int64_t by_fraction = static_cast<std::int64_t>(std::ceil(
        static_cast<double>(config_.min_pixels_fraction) * static_cast<double>(learned_pixels_)));
    min_pixels_ =
        std::min(learned_pixels_, std::max<std::int64_t>(config_.min_pixels_floor, by_fraction));
    centre_u_ = r.target.template centroid_u<Scalar>();
    centre_v_ = r.target.template centroid_v<Scalar>();
    growth_ = 1;
    lost_frames_ = 0;
    return r;
  }

  /// Segments the search window of `image` (same size as the learning image, Rgb8 or Bgr8) and
  /// moves the window to the new centre of mass (Tracking), or grows it (Lost). See
  /// ClutTrackStatus.
  [[nodiscard]] ClutTrackResult<Scalar> update(const ImageView& image) noexcept {
    ClutTrackResult<Scalar> out;
    if (!learned_) return out;  // NotLearned
    out.lost_frames = lost_frames_;
    if (!image.valid()) {
      out.status = ClutTrackStatus::InvalidImage;
      return out;
    }
    if (image.format == PixelFormat::Gray8) {
      out.status = ClutTrackStatus::UnsupportedFormat;
      return out;
    }
    if (image.width != image_width_ || image.height != image_height_) {
      out.status = ClutTrackStatus::SizeMismatch;
      return out;
    }
    const Rect window = search_window();
    const ClutSegmentation seg =
        segment_clut(image, window, clut_);  // EmptyWindow counts as 0 pixels
    out.search_window = seg.window;
    out.pixel_count = seg.pixel_count;
    out.confidence = static_cast<Scalar>(
        std::min(1.0, static_cast<double>(seg.pixel_count) / static_cast<double>(learned_pixels_)));
    if (seg.pixel_count >= min_pixels_) {
      out.status = ClutTrackStatus::Tracking;
      out.u = seg.template centroid_u<Scalar>();
      out.v = seg.template centroid_v<Scalar>();
      out.sigma_u = seg.template sigma_u<Scalar>();
      out.sigma_v = seg.template sigma_v<Scalar>();
      centre_u_ = out.u;
      centre_v_ = out.v;
      growth_ = 1;
      lost_frames_ = 0;
    } else {
      out.status = ClutTrackStatus::Lost;
      if (!covers_image()) growth_ *= config_.lost_growth;
      if (lost_frames_ < std::numeric_limits<int>::max()) ++lost_frames_;
    }
    out.lost_frames = lost_frames_;
    return out;
  }

  /// The window the next update() will scan, clipped to the learning image size (empty before
  /// learning, or when the centre lies far outside the image).
  [[nodiscard]] Rect search_window() const noexcept {
    if (!learned_) return {};
    if (covers_image()) return Rect{0, 0, image_width_, image_height_};
    const double w =
        std::min(2.0 * image_width_ + 1.0, std::ceil(static_cast<double>(growth_) * base_width_));
    const double h =
        std::min(2.0 * image_height_ + 1.0, std::ceil(static_cast<double>(growth_) * base_height_));
    return clip(Rect::centered(centre_u_, centre_v_, static_cast<int>(w), static_cast<int>(h)),
                image_width_, image_height_);
  }

  /// Moves the search window centre, e.g. after the pan/tilt unit has turned to bring the person to
  /// the image centre (paper 1, Sec. III-IV). Returns false (and changes nothing) for a non-finite
  /// centre or before learning. Does not change the lost state or growth.
  [[nodiscard]] bool set_search_centre(Scalar u, Scalar v) noexcept {
    if (!learned_ || !std::isfinite(u) || !std::isfinite(v)) return false;
    centre_u_ = u;
    centre_v_ = v;
    return true;
  }

  /// Forgets the learned model (update() returns NotLearned until the next successful learn()).
  void reset() noexcept { *this = ClutTracker(config_); }

  [[nodiscard]] bool learned() const noexcept { return learned_; }
  [[nodiscard]] const Clut& clut() const noexcept { return clut_; }
  [[nodiscard]] const Config& config() const noexcept { return config_; }
  /// Target pixels of the learning window under the learned CLUT (denominator of confidence).
  [[nodiscard]] std::int64_t learned_pixel_count() const noexcept { return learned_pixels_; }
  /// Lost threshold: min(learned, max(min_pixels_floor, ceil(min_pixels_fraction * learned))),
  /// computed in double (a frame is Lost when pixel_count < min_pixels()).
  [[nodiscard]] std::int64_t min_pixels() const noexcept { return min_pixels_; }
  [[nodiscard]] Scalar centre_u() const noexcept {
    return centre_u_;
  }  ///< search window centre (px)
  [[nodiscard]] Scalar centre_v() const noexcept {
    return centre_v_;
  }  ///< search window centre (px)
  [[nodiscard]] int lost_frames() const noexcept { return lost_frames_; }

 private:
  explicit ClutTracker(const Config& config) noexcept : config_(config) {}

  /// True once the grown window is at least the image in both directions: search everything.
  [[nodiscard]] bool covers_image() const noexcept {
    return static_cast<double>(growth_) * base_width_ >= image_width_ &&
           static_cast<double>(growth_) * base_height_ >= image_height_ && growth_ > 1;
  }

  Config config_;
  Clut clut_{};
  bool learned_ = false;
  int image_width_ = 0;
  int image_height_ = 0;
  int base_width_ = 0;
  int base_height_ = 0;
  std::int64_t learned_pixels_ = 0;
  std::int64_t min_pixels_ = 1;
  Scalar centre_u_ = 0;
  Scalar centre_v_ = 0;
  Scalar growth_ = 1;
  int lost_frames_ = 0;
};

using ClutTrackerd = ClutTracker<double>;
using ClutTrackerf = ClutTracker<float>;
using ClutTrackResultd = ClutTrackResult<double>;
using ClutTrackResultf = ClutTrackResult<float>;

}  // namespace pfollow
