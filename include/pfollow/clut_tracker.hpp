/// @file
/// Colour-look-up-table (CLUT) blob segmenter and tracker of [P1] Sec. V and Fig. 6: histograms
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
///   centre and grows by lost_growth per frame, in ClutTrackerConfig::paper() until it covers the
///   whole image, so the person is found again wherever they reappear. The paper has no lost state.
///   By default the centre moves on with the predicted velocity, the window grows to at most
///   max_lost_growth times its size, and the most confident of the densest candidate blobs in it
///   is taken back.
/// - Tracking starts at the centre of mass of the learned target pixels in the learning window.
/// - As in the paper, the r and g tables are separable: a pixel whose r8 lies in one colour's
///   interval and whose g8 lies in another's passes too (see the multi-coloured shirt test).
/// - The paper learns the target's colours without looking at the background, so on real video a
///   table of the torso's colours labels most of the surroundings too (greys, skin, floor). The
///   default model (ClutModel::Discriminative) also learns the colours of a ring around the
///   person's box and of the rest of the image, and keeps only the colours where the target
///   clearly outnumbers them (Swain and Ballard's ratio histogram; Collins, Liu and Leordeanu's
///   online feature selection), still as the paper's two separable tables, so the per-pixel
///   kernel and its speed are unchanged. Learning fails (NotDiscriminative) when no such table
///   exists. ClutModel::Paper keeps the paper's table for its figures.
/// - The paper's tracker has no confidence and no size; ClutTracker reports a box that follows the
///   blob's second moments (CamShift), a confidence that falls when the blob grows over the
///   background as well as when it shrinks, and Ambiguous when the search window fills up.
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
#include "pfollow/expected.hpp"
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

/// Errors of ClutLearnConfig::validate() and ClutTrackerConfig::validate().
enum class ClutConfigError : std::uint8_t {
  Ok,
  InvalidBins,               ///< bins outside [2, 256]
  InvalidThresholdFraction,  ///< threshold_fraction outside [0, 1) or NaN
  InvalidMinIntensitySum,    ///< min_intensity_sum outside [0, 765]
  InvalidSearchScale,        ///< search_scale < 1, NaN or infinite
  InvalidMinPixelsFraction,  ///< min_pixels_fraction outside [0, 1] or NaN
  InvalidMinPixelsFloor,     ///< min_pixels_floor < 1
  InvalidLostGrowth,         ///< lost_growth < 1, NaN or infinite, or max_lost_growth < 1 or NaN
  InvalidRingWidth,  ///< ring_width_fraction outside (0, 4] or ring_gap_fraction outside [0, 4]
  InvalidBackgroundWeight,  ///< background_weight / image_background_weight < 0, NaN or infinite,
                            ///< or background_prior_fraction not in [0, 1]
  InvalidShareLimits,       ///< min_window_share / max_ring_share / max_image_share outside [0, 1]
  InvalidModel,             ///< unknown ClutModel, or Discriminative with bins > 64
  InvalidSizeLimits,        ///< max_size_step / min_size_scale / max_size_scale not as documented
  InvalidAmbiguityLimits,   ///< max_excess_fill not in (0, 1], max_count_ratio < 1, min_count_ratio
                            ///< or min_reacquire_confidence not in [0, 1] (or NaN)
  InvalidMeanShift,    ///< mean_shift_iterations not in [0, 10], core_scale < 1, core_sigmas not in
                       ///< [0, 100], reacquire_candidates
                       ///< not in [0, 8], velocity_gain not in [0, 1), max_predicted_frames or
                       ///< reference_frames < 0
  InvalidModelUpdate,  ///< model_update_interval < 0 or model_update_min_confidence not in [0, 1]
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
    case ClutConfigError::InvalidRingWidth:
      return "InvalidRingWidth";
    case ClutConfigError::InvalidBackgroundWeight:
      return "InvalidBackgroundWeight";
    case ClutConfigError::InvalidShareLimits:
      return "InvalidShareLimits";
    case ClutConfigError::InvalidModel:
      return "InvalidModel";
    case ClutConfigError::InvalidSizeLimits:
      return "InvalidSizeLimits";
    case ClutConfigError::InvalidAmbiguityLimits:
      return "InvalidAmbiguityLimits";
    case ClutConfigError::InvalidMeanShift:
      return "InvalidMeanShift";
    case ClutConfigError::InvalidModelUpdate:
      return "InvalidModelUpdate";
  }
  return "Unknown";
}

/// The learned colour model: the two CLUTs of [P1] Sec. V, indexed by r8 and g8 (chroma8()),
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

/// How learn_clut() builds the tables.
enum class ClutModel : std::uint8_t {
  /// [P1] Sec. V: every r (g) bin holding more than threshold_fraction of the learning
  /// window's pixels. Looks at the target only.
  Paper,
  /// The paper's table cut down to the colours that tell the target from its surroundings: the
  /// r runs x g runs (at most two of each) that maximise the sum over their (r, g) cells of
  /// T(cell) - background_weight * B(cell), over bins the paper's 1 % rule selects. T counts the
  /// learning window's pixels; B the ring's around the person's box, plus the rest of the image's
  /// scaled to the ring's pixel count (image_background_weight) and an optional prior count
  /// (background_prior_fraction). A cell is worth taking when its likelihood ratio T / B exceeds
  /// background_weight (Swain and Ballard's ratio histogram); B is in the proportions of the
  /// ring, which is about what the tracker's search window holds around the target, so the
  /// objective is the target pixels gained minus background_weight times the background pixels
  /// let in.
  Discriminative,
};

[[nodiscard]] constexpr const char* to_string(ClutModel m) noexcept {
  switch (m) {
    case ClutModel::Paper:
      return "Paper";
    case ClutModel::Discriminative:
      return "Discriminative";
  }
  return "Unknown";
}

/// Largest bin count of the discriminative model (its (r, g) cell histograms are bins^2 entries).
inline constexpr int kMaxDiscriminativeBins = 64;

/// Learning parameters ([P1] Sec. V: histograms of normalised r and g, "bins in the histogram
/// that have more than 1 % of the learning window size" are selected) and of the discriminative
/// model (ClutModel::Discriminative, the default).
struct ClutLearnConfig {
  int bins = 32;  ///< histogram bins over 0..255; value x falls in bin x * bins / 256
  double threshold_fraction =
      0.01;                    ///< a bin is selected when its count > this * window pixel count
  int min_intensity_sum = 30;  ///< background threshold on R + G + B (0..765), see Clut
  ClutModel model = ClutModel::Discriminative;  ///< Paper: the paper's table as printed
  /// The ring: the inner box grown by this fraction of its width (height) on the left and right
  /// (top and bottom), minus the inner box, clipped to the image. The inner box is the person's
  /// box when learn_clut() is given one...
  double ring_width_fraction = 0.5;
  /// ...else the learning window grown by this fraction of its size on each side: the paper's
  /// operator draws the window inside the target (on the torso), so the target's own margin
  /// around it is no background. 0.5: the search window of search_scale 2.
  double ring_gap_fraction = 0.5;
  /// Discriminative: a colour cell pays off when its target count exceeds this many times its
  /// ring count (likelihood-ratio threshold in the search window's own proportions).
  double background_weight = 2.0;
  /// Discriminative: background the ring cannot show (other people, other places), as a count per
  /// (r, g) cell of this fraction of the learning window's pixel count added to every ring count
  /// (a Laplace prior): a cell pays only when T > background_weight * (B + prior). It keeps
  /// rare colours of the window (shadows, hair, a strap) out of the table.
  double background_prior_fraction = 0;
  /// Discriminative: the whole image outside the inner box as a second background sample (the
  /// other people, signs and cones a small ring misses), scaled to the ring's pixel count and
  /// weighted by this: B = B_ring + weight * B_image * ring pixels / image pixels. 0: the ring
  /// only.
  double image_background_weight = 1.0;
  /// Discriminative: learning also fails when the table labels more than this share of the image
  /// outside the inner box.
  double max_image_share = 0.10;
  /// Discriminative: learning fails (NotDiscriminative) when the table labels less than this share
  /// of the learning window's pixels...
  double min_window_share = 0.15;
  /// ...or more than this share of the ring's pixels.
  double max_ring_share = 0.10;

  [[nodiscard]] constexpr ClutConfigError validate() const noexcept {
    if (bins < 2 || bins > 256) return ClutConfigError::InvalidBins;
    if (!(threshold_fraction >= 0.0 && threshold_fraction < 1.0))
      return ClutConfigError::InvalidThresholdFraction;
    if (min_intensity_sum < 0 || min_intensity_sum > 765)
      return ClutConfigError::InvalidMinIntensitySum;
    if (model != ClutModel::Paper && model != ClutModel::Discriminative)
      return ClutConfigError::InvalidModel;
    if (model == ClutModel::Discriminative && bins > kMaxDiscriminativeBins)
      return ClutConfigError::InvalidModel;
    if (!(ring_width_fraction > 0.0 && ring_width_fraction <= 4.0) ||
        !(ring_gap_fraction >= 0.0 && ring_gap_fraction <= 4.0))
      return ClutConfigError::InvalidRingWidth;
    if (!(background_weight >= 0.0 && background_weight < 1e12) ||
        !(background_prior_fraction >= 0.0 && background_prior_fraction <= 1.0) ||
        !(image_background_weight >= 0.0 && image_background_weight < 1e12))
      return ClutConfigError::InvalidBackgroundWeight;
    if (!(min_window_share >= 0.0 && min_window_share <= 1.0) ||
        !(max_ring_share >= 0.0 && max_ring_share <= 1.0) ||
        !(max_image_share >= 0.0 && max_image_share <= 1.0))
      return ClutConfigError::InvalidShareLimits;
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

/// Which sums segment_clut() forms.
enum class ClutMoments : std::uint8_t {
  Spread,    ///< count, coordinate sums and sums of squares: centre of mass and spread (default)
  Centroid,  ///< count and coordinate sums only (sum_uu = sum_vv = 0, sigma_u() / sigma_v() NaN):
             ///< for callers that need no spread, e.g. pixel counts; up to ~8 % faster (AVX2)
};

[[nodiscard]] constexpr const char* to_string(ClutMoments m) noexcept {
  switch (m) {
    case ClutMoments::Spread:
      return "Spread";
    case ClutMoments::Centroid:
      return "Centroid";
  }
  return "Unknown";
}

/// Target pixels of a window: count and the sums of their full-image pixel coordinates and of
/// their squares, from which the centre of mass ([P1] Sec. V) and the blob's spread follow. All
/// exact integers; all 0 unless ok(). The sums of squares are formed only when moments is Spread
/// (else 0).
struct ClutSegmentation {
  ClutSegmentStatus status = ClutSegmentStatus::InvalidImage;
  ClutMoments moments = ClutMoments::Spread;  ///< the sums asked for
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
  /// the target pixels' columns (px); NaN when there is no target pixel or when moments is Centroid
  /// (no sums of squares formed). Computed from the exact
  /// integer sums (detail::population_sd_or_nan: exact numerator for any window up to a whole
  /// 1920 x 1080 image), so a uniform w-px-wide rectangle gives sqrt((w^2 - 1) / 12) -> w /
  /// sqrt(12) (pixel quantisation). For the planar-target correction of the centre of mass in
  /// triangulation (triangulate_planar_target(), pfollow/triangulation.hpp).
  template <typename Scalar = double>
  [[nodiscard]] Scalar sigma_u() const noexcept {
    if (moments != ClutMoments::Spread) return std::numeric_limits<Scalar>::quiet_NaN();
    return detail::population_sd_or_nan<Scalar>(sum_u, sum_uu, pixel_count);
  }
  /// Population standard deviation of the target pixels' rows v (px); NaN when there is none or
  /// when moments is Centroid. See sigma_u().
  template <typename Scalar = double>
  [[nodiscard]] Scalar sigma_v() const noexcept {
    if (moments != ClutMoments::Spread) return std::numeric_limits<Scalar>::quiet_NaN();
    return detail::population_sd_or_nan<Scalar>(sum_v, sum_vv, pixel_count);
  }
};

/// Classifies every pixel of `window` clipped to the image ([P1] Sec. V, tracking phase) and
/// returns the target pixel count, coordinate sums and (moments Spread, the default) sums of
/// squared coordinates; moments Centroid skips the latter (result.moments records which; the count,
/// the coordinate sums and the mask are the same). `image` must be Rgb8 or Bgr8 (any stride,
/// e.g. a ROI). When `mask` is a non-null view it must be a Gray8 view of exactly the clipped
/// window's size (result.window); mask pixel (i, j) receives 255 when image pixel (result.window.x
/// + i, result.window.y + j) is a target pixel and 0 otherwise. A default (null) mask means no
/// mask. noexcept, no allocation. Runs detail::clut_segment(): kernel(KernelFamily::Clut), by
/// default the best the CPU runs (AVX-512 / AVX2 threshold kernels, SSE2 divisions, or the
/// portable loop; see pfollow/detail/simd.hpp), all bit-identical to the one-pixel-at-a-time
/// reference loop and to OpenCV's float pipeline.
/// Precondition (asserted): the sums of squares fit int64, i.e. area * max(u)^2 and area * max(v)^2
/// of the clipped window are at most 2^63 - 1; true for every window of images up to 50000 x 50000.
[[nodiscard]] inline ClutSegmentation segment_clut(
    const ImageView& image, const Rect& window, const Clut& clut, const MutableImageView& mask = {},
    ClutMoments moments = ClutMoments::Spread) noexcept {
  ClutSegmentation out;
  out.moments = moments;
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
  const detail::ClutSums s = detail::clut_segment(
      image, w, clut.r.data(), clut.g.data(), std::max(1, clut.min_intensity_sum),
      with_mask ? mask.data : nullptr, mask.stride, moments == ClutMoments::Spread);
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
  /// Discriminative: no table labels at least min_window_share of the learning window and at most
  /// max_ring_share of the ring and max_image_share of the rest of the image (the target's colours
  /// are the surroundings'). The result's table is the best one found, for inspection; it is not
  /// meant for tracking.
  NotDiscriminative,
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
    case ClutLearnStatus::NotDiscriminative:
      return "NotDiscriminative";
  }
  return "Unknown";
}

/// Result of learning ([P1] Sec. V and Fig. 6). The histograms are filled whenever the window
/// could be scanned (also for NoBinSelected / NoTargetPixels / NotDiscriminative); clut is
/// meaningful only when ok().
struct ClutLearnResult {
  ClutLearnStatus status = ClutLearnStatus::InvalidImage;
  Clut clut;                               ///< the learned model
  int bins = 0;                            ///< number of used histogram entries
  std::array<std::int64_t, 256> hist_r{};  ///< counts of the first `bins` bins of normalised r
  std::array<std::int64_t, 256> hist_g{};  ///< counts of the first `bins` bins of normalised g
  Rect window;                             ///< the learning window clipped to the image
  std::int64_t foreground_pixels = 0;   ///< non-background pixels of the window (histogram total)
  double threshold_count = 0;           ///< a bin is selected when its count > this
  ClutSegmentation target;              ///< the learned CLUT applied to the learning window
  ClutModel model = ClutModel::Paper;   ///< the model that built clut
  Rect inner;                           ///< the ring's inner box, clipped (excluded from the ring)
  Rect ring_outer;                      ///< the ring's outer box, clipped
  std::int64_t ring_pixels = 0;         ///< pixels of the ring (ring_outer minus inner)
  std::int64_t ring_target_pixels = 0;  ///< ring pixels the table labels target
  /// How well the table separates (both models): the share of the learning window's pixels and of
  /// the ring's pixels it labels target (0 when the ring is empty, e.g. the window fills the
  /// image). Filled whenever a table was built.
  double window_target_share = 0;
  double ring_target_share = 0;
  /// Share of the image's pixels outside the inner box that the table labels target.
  double image_target_share = 0;

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClutLearnStatus::Ok; }
};

namespace detail {

/// A run of histogram bins [lo, hi] (inclusive), or none when lo > hi.
struct BinRun {
  int lo = 1;
  int hi = 0;
  [[nodiscard]] constexpr bool none() const noexcept { return lo > hi; }
};

/// Sum of cell weights over bins r in run a and g in run b, from the inclusive 2-D prefix sums
/// p[(r + 1) * stride + (g + 1)].
[[nodiscard]] inline double run_block_sum(const double* p, int stride, BinRun a,
                                          BinRun b) noexcept {
  if (a.none() || b.none()) return 0;
  const auto at = [&](int r, int g) {
    return p[static_cast<std::size_t>(r) * static_cast<std::size_t>(stride) +
             static_cast<std::size_t>(g)];
  };
  return at(a.hi + 1, b.hi + 1) - at(a.lo, b.hi + 1) - at(a.hi + 1, b.lo) + at(a.lo, b.lo);
}

/// Runs of bins inside the allowed runs of `allowed` (every contiguous sub-interval), in `out`;
/// returns how many (at most n (n + 1) / 2 for n bins).
inline int candidate_runs(const std::array<bool, 256>& allowed, int bins, BinRun* out) noexcept {
  int n = 0;
  for (int lo = 0; lo < bins; ++lo) {
    if (!allowed[static_cast<std::size_t>(lo)]) continue;
    for (int hi = lo; hi < bins && allowed[static_cast<std::size_t>(hi)]; ++hi) out[n++] = {lo, hi};
  }
  return n;
}

/// Adds the (r, g) cell of every non-background pixel of window w (clipped) to `cells`
/// (bins x bins, r major), skipping pixels inside `skip` (may be empty). Returns the count added.
template <int RO, int GO, int BO>
inline std::int64_t chroma_cell_histogram(const std::uint8_t* data, std::ptrdiff_t stride,
                                          const Rect& w, const Rect& skip, int min_sum, int bins,
                                          std::int64_t* cells) noexcept {
  std::int64_t n = 0;
  for (int v = w.y; v < w.bottom(); ++v) {
    const std::uint8_t* p =
        data + static_cast<std::ptrdiff_t>(v) * stride + static_cast<std::ptrdiff_t>(w.x) * 3;
    const bool row_skips = v >= skip.y && v < skip.bottom();
    for (int u = w.x; u < w.right(); ++u, p += 3) {
      if (row_skips && u >= skip.x && u < skip.right()) continue;
      const int r = p[RO];
      const int g = p[GO];
      const int s = r + g + p[BO];
      if (s < min_sum) continue;
      const int br = chroma8_nonzero(r, s) * bins / 256;
      const int bg = chroma8_nonzero(g, s) * bins / 256;
      ++cells[static_cast<std::size_t>(br * bins + bg)];
      ++n;
    }
  }
  return n;
}

/// Inner box grown by `fraction` of its size on each side (in 64-bit, then limited to int).
[[nodiscard]] inline Rect grow_box(const Rect& r, double fraction) noexcept {
  const double dx = std::ceil(fraction * r.width);
  const double dy = std::ceil(fraction * r.height);
  const double lim = 1e9;
  const double x0 = std::clamp(r.x - dx, -lim, lim);
  const double y0 = std::clamp(r.y - dy, -lim, lim);
  const double x1 = std::clamp(static_cast<double>(r.x) + r.width + dx, x0, lim);  // no int sum
  const double y1 = std::clamp(static_cast<double>(r.y) + r.height + dy, y0, lim);
  return {static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1 - x0),
          static_cast<int>(y1 - y0)};
}

}  // namespace detail

/// Learns the CLUTs from the pixels of `learning_window` (clipped to the image) of an Rgb8 / Bgr8
/// image; the ring (ClutLearnConfig::ring_width_fraction) lies around `inner_box`, typically the
/// person's whole box (so that the person's arms, head and legs are not counted as background).
/// An empty inner_box (and the overload without it) means the learning window grown by
/// ring_gap_fraction.
///
/// Paper model: histograms of r8 and g8 of the non-background pixels with config.bins bins; bin b
/// is selected when its count > threshold_fraction * (clipped window pixel count), and every r8
/// (g8) value of a selected bin gets CLUT entry 1. Several intervals arise naturally for
/// multi-coloured clothes. Ideally the window holds no background (paper: the operator places it
/// on the torso).
///
/// Discriminative model (default): see ClutModel::Discriminative. The table is a subset of the
/// paper's, with at most two runs per channel (the threshold kernels' fast path). Fails with
/// NotDiscriminative when the best table labels less than min_window_share of the window or more
/// than max_ring_share of the ring. Search: every r run x g run, then every second r and / or g
/// run added to the best, by 2-D prefix sums (about 10^6 additions for 32 bins).
///
/// Both models report window_target_share and ring_target_share. noexcept, no allocation (the cell
/// histograms, 2 x 64 x 64 entries, live on the stack).
[[nodiscard]] inline ClutLearnResult learn_clut(const ImageView& image, const Rect& learning_window,
                                                const Rect& inner_box,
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
  out.model = config.model;
  const int min_sum = std::max(1, config.min_intensity_sum);
  const bool bgr = image.format == PixelFormat::Bgr8;

  std::array<std::int64_t, 256> values_r{};
  std::array<std::int64_t, 256> values_g{};
  out.foreground_pixels = bgr ? detail::chroma_value_histograms<2, 1, 0>(
                                    image.data, image.stride, w, min_sum, values_r, values_g)
                              : detail::chroma_value_histograms<0, 1, 2>(
                                    image.data, image.stride, w, min_sum, values_r, values_g);
  for (std::size_t x = 0; x < 256; ++x) {
    const std::size_t b = x * static_cast<std::size_t>(config.bins) / 256;
    out.hist_r[b] += values_r[x];
    out.hist_g[b] += values_g[x];
  }

  out.threshold_count = config.threshold_fraction * static_cast<double>(w.area());
  std::array<bool, 256> sel_r{};
  std::array<bool, 256> sel_g{};
  bool any_r = false;
  bool any_g = false;
  for (std::size_t b = 0; b < static_cast<std::size_t>(config.bins); ++b) {
    sel_r[b] = static_cast<double>(out.hist_r[b]) > out.threshold_count;
    sel_g[b] = static_cast<double>(out.hist_g[b]) > out.threshold_count;
    any_r = any_r || sel_r[b];
    any_g = any_g || sel_g[b];
  }
  out.clut.min_intensity_sum = config.min_intensity_sum;
  if (!any_r || !any_g) {
    out.status = ClutLearnStatus::NoBinSelected;
    return out;
  }

  // The ring around the inner box.
  const Rect inner_raw =
      inner_box.empty() ? detail::grow_box(learning_window, config.ring_gap_fraction) : inner_box;
  const Rect outer_raw = detail::grow_box(inner_raw, config.ring_width_fraction);
  out.ring_outer = clip(outer_raw, image.width, image.height);
  out.inner = intersect(clip(inner_raw, image.width, image.height), out.ring_outer);
  out.ring_pixels = out.ring_outer.area() - out.inner.area();

  std::array<bool, 256> table_r = sel_r;
  std::array<bool, 256> table_g = sel_g;
  if (config.model == ClutModel::Discriminative) {
    const int nb = config.bins;
    std::array<std::int64_t, kMaxDiscriminativeBins * kMaxDiscriminativeBins> t_cells{};
    std::array<std::int64_t, kMaxDiscriminativeBins * kMaxDiscriminativeBins> b_cells{};
    std::array<std::int64_t, kMaxDiscriminativeBins * kMaxDiscriminativeBins> i_cells{};
    const Rect whole{0, 0, image.width, image.height};
    const bool with_image = config.image_background_weight > 0;
    if (with_image) {
      if (bgr)
        (void)detail::chroma_cell_histogram<2, 1, 0>(image.data, image.stride, whole, out.inner,
                                                     min_sum, nb, i_cells.data());
      else
        (void)detail::chroma_cell_histogram<0, 1, 2>(image.data, image.stride, whole, out.inner,
                                                     min_sum, nb, i_cells.data());
    }
    const std::int64_t image_bg_pixels = whole.area() - out.inner.area();
    const double image_scale = image_bg_pixels > 0 ? config.image_background_weight *
                                                         static_cast<double>(out.ring_pixels) /
                                                         static_cast<double>(image_bg_pixels)
                                                   : 0.0;
    if (bgr) {
      (void)detail::chroma_cell_histogram<2, 1, 0>(image.data, image.stride, w, Rect{}, min_sum, nb,
                                                   t_cells.data());
      (void)detail::chroma_cell_histogram<2, 1, 0>(image.data, image.stride, out.ring_outer,
                                                   out.inner, min_sum, nb, b_cells.data());
    } else {
      (void)detail::chroma_cell_histogram<0, 1, 2>(image.data, image.stride, w, Rect{}, min_sum, nb,
                                                   t_cells.data());
      (void)detail::chroma_cell_histogram<0, 1, 2>(image.data, image.stride, out.ring_outer,
                                                   out.inner, min_sum, nb, b_cells.data());
    }
    // Inclusive prefix sums of T - weight * (B + prior), stride nb + 1.
    const double prior = config.background_prior_fraction * static_cast<double>(w.area());
    constexpr int kStride = kMaxDiscriminativeBins + 1;
    std::array<double, kStride * kStride> prefix{};
    for (int r = 0; r < nb; ++r)
      for (int g = 0; g < nb; ++g) {
        const std::size_t c = static_cast<std::size_t>(r * nb + g);
        const double bg =
            static_cast<double>(b_cells[c]) + image_scale * static_cast<double>(i_cells[c]) + prior;
        const double cell = static_cast<double>(t_cells[c]) - config.background_weight * bg;
        const auto at = [&](int i, int j) -> double& {
          return prefix[static_cast<std::size_t>(i) * kStride + static_cast<std::size_t>(j)];
        };
        at(r + 1, g + 1) = cell + at(r, g + 1) + at(r + 1, g) - at(r, g);
      }
    std::array<detail::BinRun, kMaxDiscriminativeBins*(kMaxDiscriminativeBins + 1) / 2> runs_r{};
    std::array<detail::BinRun, kMaxDiscriminativeBins*(kMaxDiscriminativeBins + 1) / 2> runs_g{};
    const int n_r = detail::candidate_runs(sel_r, nb, runs_r.data());
    const int n_g = detail::candidate_runs(sel_g, nb, runs_g.data());
    const double* p = prefix.data();
    double best = 0;
    detail::BinRun r1, g1, r2, g2;
    for (int i = 0; i < n_r; ++i)
      for (int j = 0; j < n_g; ++j) {
        const double v = detail::run_block_sum(p, kStride, runs_r[static_cast<std::size_t>(i)],
                                               runs_g[static_cast<std::size_t>(j)]);
        if (v > best) {
          best = v;
          r1 = runs_r[static_cast<std::size_t>(i)];
          g1 = runs_g[static_cast<std::size_t>(j)];
        }
      }
    if (!r1.none()) {
      // A second run in r and / or g, disjoint from and not touching the first (else it would be
      // one longer run, already searched).
      const auto apart = [](detail::BinRun a, detail::BinRun b) {
        return b.hi + 1 < a.lo || b.lo > a.hi + 1;
      };
      const double base = best;
      for (int i = -1; i < n_r; ++i) {
        const detail::BinRun a = i < 0 ? detail::BinRun{} : runs_r[static_cast<std::size_t>(i)];
        if (!a.none() && !apart(r1, a)) continue;
        const double ra = detail::run_block_sum(p, kStride, a, g1);
        for (int j = -1; j < n_g; ++j) {
          const detail::BinRun b = j < 0 ? detail::BinRun{} : runs_g[static_cast<std::size_t>(j)];
          if (!b.none() && !apart(g1, b)) continue;
          if (a.none() && b.none()) continue;
          const double v = base + ra + detail::run_block_sum(p, kStride, r1, b) +
                           detail::run_block_sum(p, kStride, a, b);
          if (v > best) {
            best = v;
            r2 = a;
            g2 = b;
          }
        }
      }
    }
    for (int b = 0; b < 256; ++b) {
      const std::size_t u = static_cast<std::size_t>(b);
      table_r[u] = (b >= r1.lo && b <= r1.hi) || (b >= r2.lo && b <= r2.hi);
      table_g[u] = (b >= g1.lo && b <= g1.hi) || (b >= g2.lo && b <= g2.hi);
    }
  }

  for (std::size_t x = 0; x < 256; ++x) {
    const std::size_t b = x * static_cast<std::size_t>(config.bins) / 256;
    out.clut.r[x] = static_cast<std::uint8_t>(table_r[b]);
    out.clut.g[x] = static_cast<std::uint8_t>(table_g[b]);
  }
  out.target = segment_clut(image, w, out.clut);
  const auto count_in = [&image, &out](const Rect& r) {
    return segment_clut(image, r, out.clut, {}, ClutMoments::Centroid).pixel_count;
  };
  const std::int64_t outer_hits = count_in(out.ring_outer);
  const std::int64_t inner_hits = out.inner.empty() ? 0 : count_in(out.inner);
  out.ring_target_pixels = outer_hits - inner_hits;
  out.window_target_share =
      static_cast<double>(out.target.pixel_count) / static_cast<double>(w.area());
  out.ring_target_share = out.ring_pixels > 0 ? static_cast<double>(out.ring_target_pixels) /
                                                    static_cast<double>(out.ring_pixels)
                                              : 0.0;
  {
    const Rect whole{0, 0, image.width, image.height};
    const std::int64_t outside = whole.area() - out.inner.area();
    const std::int64_t hits = count_in(whole) - inner_hits;
    out.image_target_share =
        outside > 0 ? static_cast<double>(hits) / static_cast<double>(outside) : 0.0;
  }
  if (out.target.pixel_count == 0) {
    out.status = config.model == ClutModel::Paper ? ClutLearnStatus::NoTargetPixels
                                                  : ClutLearnStatus::NotDiscriminative;
    return out;
  }
  if (config.model == ClutModel::Discriminative &&
      (out.window_target_share < config.min_window_share ||
       out.ring_target_share > config.max_ring_share ||
       out.image_target_share > config.max_image_share)) {
    out.status = ClutLearnStatus::NotDiscriminative;
    return out;
  }
  out.status = ClutLearnStatus::Ok;
  return out;
}

/// learn_clut() with the ring around the learning window itself.
[[nodiscard]] inline ClutLearnResult learn_clut(const ImageView& image, const Rect& learning_window,
                                                const ClutLearnConfig& config = {}) noexcept {
  return learn_clut(image, learning_window, Rect{}, config);
}

/// Fractions of a person's whole box (head to feet, arms included) that make the torso learning
/// window: columns [left, right) and rows [top, bottom) of the box. Defaults: the central half of
/// the width (clear of the arms and of the background beside a walking person) and rows 0.2-0.5
/// of the height (below the head, above the belt; the torso of an upright adult spans about
/// 0.18-0.52 of the stature).
struct TorsoFractions {
  double left = 0.25;
  double right = 0.75;
  double top = 0.20;
  double bottom = 0.50;
};

/// The torso learning window inside `person` (full-image px): the box's columns [x + left w,
/// x + right w) and rows [y + top h, y + bottom h), rounded to whole pixels, at least 1 x 1.
/// Empty for an empty person box or fractions not in 0 <= first < second <= 1.
[[nodiscard]] inline Rect torso_window(const Rect& person, const TorsoFractions& f = {}) noexcept {
  if (person.empty()) return {};
  if (!(f.left >= 0 && f.left < f.right && f.right <= 1 && f.top >= 0 && f.top < f.bottom &&
        f.bottom <= 1))
    return {};
  const auto at = [](int origin, int size, double fraction) {
    return static_cast<int>(std::lround(origin + fraction * size));
  };
  const int x0 = at(person.x, person.width, f.left);
  const int x1 = std::max(x0 + 1, at(person.x, person.width, f.right));
  const int y0 = at(person.y, person.height, f.top);
  const int y1 = std::max(y0 + 1, at(person.y, person.height, f.bottom));
  return {x0, y0, x1 - x0, y1 - y0};
}

/// A box by its centre and size (full-image px, pixel centres at integers). A NaN centre means no
/// box.
template <typename Scalar = double>
struct ClutBox {
  Scalar u = std::numeric_limits<Scalar>::quiet_NaN();  ///< centre column (px)
  Scalar v = std::numeric_limits<Scalar>::quiet_NaN();  ///< centre row (px)
  Scalar width = 0;                                     ///< px
  Scalar height = 0;                                    ///< px

  [[nodiscard]] bool valid() const noexcept {
    return std::isfinite(u) && std::isfinite(v) && std::isfinite(width) && std::isfinite(height) &&
           width > 0 && height > 0;
  }
};

/// The whole-pixel rectangle of a box: size rounded to the nearest integer (at least 1), centred by
/// Rect::centered. Empty for an invalid box or one too large for int.
template <typename Scalar>
[[nodiscard]] Rect to_rect(const ClutBox<Scalar>& b) noexcept {
  if (!b.valid() || b.width > Scalar(1e9) || b.height > Scalar(1e9)) return {};
  const int w = std::max(1, static_cast<int>(std::lround(static_cast<double>(b.width))));
  const int h = std::max(1, static_cast<int>(std::lround(static_cast<double>(b.height))));
  return Rect::centered(b.u, b.v, w, h);
}

/// The box of a rectangle: its centre (x + (w - 1) / 2, y + (h - 1) / 2) and size.
template <typename Scalar = double>
[[nodiscard]] ClutBox<Scalar> box_of(const Rect& r) noexcept {
  if (r.empty()) return {};
  return {static_cast<Scalar>(r.x + (r.width - 1) * 0.5),
          static_cast<Scalar>(r.y + (r.height - 1) * 0.5), static_cast<Scalar>(r.width),
          static_cast<Scalar>(r.height)};
}

/// Outcome of ClutTracker::update().
enum class ClutTrackStatus : std::uint8_t {
  Tracking,      ///< at least min_pixels target pixels: u, v is their centre of mass
  Lost,          ///< too few target pixels; the search window keeps its centre and grows next frame
  NotLearned,    ///< learn() has not succeeded yet
  InvalidImage,  ///< image view not valid()
  UnsupportedFormat,  ///< Gray8 (Rgb8 <-> Bgr8 changes are fine: channels are read by name)
  SizeMismatch,       ///< image size differs from the learning image (windows are in its pixels)
  /// The search window fills up with target pixels (the excess fill, see Config::max_excess_fill,
  /// above max_excess_fill) or holds
  /// far more than the blob's expected count (> max_count_ratio): the colour is on the background
  /// too, the centre of mass is not the person's. The tracker holds its box and window.
  Ambiguous,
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
    case ClutTrackStatus::Ambiguous:
      return "Ambiguous";
  }
  return "Unknown";
}

/// Per-frame result of ClutTracker::update(). Only Tracking, Lost and Ambiguous scan the image
/// (and change the tracker's state); the other statuses leave the tracker untouched and report
/// zeros / NaN.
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
  std::int64_t pixel_count = 0;  ///< target pixels found (in the last mean-shift window)
  /// Without blob_confidence (ClutTrackerConfig::paper()): pixel_count / learned target pixel
  /// count, clamped to [0, 1]. Otherwise the weakest of three agreements with the learned blob,
  /// each in [0, 1]: count min(n / n_e, n_e / n) with n_e = reference count * scale^2; spread min
  /// over u and v of min(rho, 1 / rho), rho = sigma / (reference sigma * scale); fill: 1 up to a
  /// quarter of max_excess_fill, falling linearly to 0 at max_excess_fill. The reference is the
  /// learning frame measured as update() measures a frame. Low when the blob shrinks (occlusion)
  /// and when it grows over the background. 0 unless Tracking or Ambiguous.
  Scalar confidence = 0;
  Rect search_window;   ///< the (clipped) search window scanned this frame
  int lost_frames = 0;  ///< consecutive Lost frames including this one (0 when Tracking)
  /// The target's box after this frame: the person box given to learn() (or the learning window)
  /// moved with the blob's centre and scaled with its spread. For Lost and Ambiguous the box held
  /// from the last Tracking frame; invalid (NaN) before learning.
  ClutBox<Scalar> box;
  /// Box size / learned box size (1 without size adaptation).
  Scalar scale = 1;
  /// Target pixels / pixels of the (clipped) search window, first pass; 0 for an empty window.
  Scalar fill_fraction = 0;
  /// This frame relearned the table (Config::model_update_interval).
  bool model_updated = false;

  [[nodiscard]] constexpr bool ok() const noexcept { return status == ClutTrackStatus::Tracking; }
};

/// Configuration of a ClutTracker (learning, search window, and the additions beyond the paper; see
/// ClutTracker).
template <typename Scalar = double>
struct ClutTrackerConfig {
  ClutLearnConfig learning;  ///< model, bins, the 1 % threshold, background threshold, ring
  Scalar search_scale = 2;   ///< search window size / learning window size, per axis (paper: 2)
  Scalar min_pixels_fraction =
      Scalar(0.1);            ///< Lost below this fraction of the learned target pixel count...
  int min_pixels_floor = 10;  ///< ...or below this many pixels (the larger of the two applies)
  Scalar lost_growth = Scalar(1.5);  ///< search window growth per Lost frame (1 = no growth)...
  /// ...up to this many times the tracking window, >= 1 (paper: infinity, i.e. until the window
  /// covers the image). A person does not cross the image in a few frames; a window over the
  /// whole image finds whoever else wears the colour.
  Scalar max_lost_growth = Scalar(3);
  /// Box size follows the blob's spread (false: the learned size throughout, as in the paper).
  bool adapt_size = true;
  Scalar max_size_step = Scalar(0.05);  ///< largest relative size change per frame, in [0, 1)
  Scalar min_size_scale = Scalar(0.5);  ///< size limits relative to the learned box, in
  Scalar max_size_scale = Scalar(2.0);  ///< (0, 1] and [1, 100]
  /// Ambiguous when the excess fill e = (f - f0) / (1 - f0) exceeds this, in (0, 1] (1: never):
  /// f the share of the search window labelled target, f0 that share on the learning frame. e is
  /// the share of what was not target around the blob that now is: the colour has spread over
  /// the background. Relative to f0 because a learning window well inside the target ([P1]:
  /// the operator's window on the torso) fills much of its search window by design.
  Scalar max_excess_fill = Scalar(0.5);
  /// Ambiguous above this many times the expected pixel count, >= 1 (infinity: never).
  Scalar max_count_ratio = Scalar(4);
  /// Lost also when the blob holds fewer than this times its expected pixel count (occlusion, or
  /// the person left and something smaller of the colour remains), in [0, 1] (paper: 0).
  Scalar min_count_ratio = Scalar(0.3);
  /// After Lost frames a blob is taken (Tracking) only at this confidence, in [0, 1] (paper: 0).
  Scalar min_reacquire_confidence = Scalar(0.5);
  /// After Lost frames in a grown window, this many candidate blobs (0..8) are scored and the
  /// most confident taken, instead of the window's centre of mass (paper: 0).
  int reacquire_candidates = 3;
  /// Motion gate of a reacquisition, >= 0 (0: none; paper: 0): a candidate's confidence is
  /// scaled by exp(-d^2 / (2 s^2)), d its distance (px) from the predicted centre and
  /// s = reacquire_gate * box width * sqrt(1 + Lost frames), the prediction's uncertainty growing
  /// as a random walk's. A person does not jump across the image while hidden; a look-alike
  /// elsewhere in the grown window scores lower the farther it is.
  Scalar reacquire_gate = Scalar(0.35);
  /// Constant-velocity prediction of the search centre: gain in [0, 1) of the smoothed
  /// frame-to-frame motion (0: the window stays on the last centre, as in the paper)...
  Scalar velocity_gain = Scalar(0.5);
  int max_predicted_frames = 10;  ///< ...carried on through at most this many Lost frames, >= 0
  /// The reference blob (count, spread, fill) is re-measured on this many first frames with
  /// enough pixels after learn(), >= 0: the learning frame may show only the learning window (a
  /// camera reading a region of interest), or the target may reach beyond the core window.
  int reference_frames = 2;
  int mean_shift_iterations = 2;    ///< core-window re-centrings per frame, 0..10 (paper: 0)
  Scalar core_scale = Scalar(1.5);  ///< core window / learning window, per axis, >= 1...
  /// ...or this many reference spreads (sigma) if more, >= 0 (a flat target larger than its
  /// learning window is then measured whole: its spread feeds triangulate_planar_target()).
  Scalar core_sigmas = Scalar(4);
  /// Slow model update (0: never, the default): after every model_update_interval consecutive
  /// Tracking frames with confidence >= model_update_min_confidence (the guard: a doubtful frame
  /// would teach the background), the tracker relearns (learn_clut(), same config) on the
  /// current frame from its learning window and person box, placed and scaled as the box is,
  /// and takes the new table only when it learns Ok (it still tells the person from the ring
  /// and the image). The reference blob is kept. For slowly changing light.
  int model_update_interval = 0;
  Scalar model_update_min_confidence = Scalar(0.8);  ///< in [0, 1]
  /// Confidence from the blob's agreement with the learned one (ClutTrackResult::confidence);
  /// false: the pixel share min(1, n / learned count).
  bool blob_confidence = true;

  /// [P1] as printed: the paper's table, fixed size, one centre of mass per frame, no
  /// ambiguity, confidence = pixel share.
  [[nodiscard]] static ClutTrackerConfig paper() noexcept {
    ClutTrackerConfig c;
    c.learning.model = ClutModel::Paper;
    c.adapt_size = false;
    c.max_excess_fill = 1;
    c.max_count_ratio = std::numeric_limits<Scalar>::infinity();
    c.mean_shift_iterations = 0;
    c.min_count_ratio = 0;
    c.min_reacquire_confidence = 0;
    c.blob_confidence = false;
    c.reacquire_candidates = 0;
    c.reacquire_gate = 0;
    c.velocity_gain = 0;
    c.max_lost_growth = std::numeric_limits<Scalar>::infinity();
    return c;
  }

  [[nodiscard]] ClutConfigError validate() const noexcept {
    const ClutConfigError e = learning.validate();
    if (e != ClutConfigError::Ok) return e;
    if (!(search_scale >= 1 && std::isfinite(search_scale)))
      return ClutConfigError::InvalidSearchScale;
    if (!(min_pixels_fraction >= 0 && min_pixels_fraction <= 1))
      return ClutConfigError::InvalidMinPixelsFraction;
    if (min_pixels_floor < 1) return ClutConfigError::InvalidMinPixelsFloor;
    if (!(lost_growth >= 1 && std::isfinite(lost_growth)) || !(max_lost_growth >= 1))
      return ClutConfigError::InvalidLostGrowth;
    if (!(max_size_step >= 0 && max_size_step < 1) ||
        !(min_size_scale > 0 && min_size_scale <= 1) ||
        !(max_size_scale >= 1 && max_size_scale <= 100))
      return ClutConfigError::InvalidSizeLimits;
    if (!(max_excess_fill > 0 && max_excess_fill <= 1) || !(max_count_ratio >= 1) ||
        !(min_count_ratio >= 0 && min_count_ratio <= 1) ||
        !(min_reacquire_confidence >= 0 && min_reacquire_confidence <= 1))
      return ClutConfigError::InvalidAmbiguityLimits;
    if (mean_shift_iterations < 0 || mean_shift_iterations > 10 ||
        !(core_scale >= 1 && std::isfinite(core_scale)) ||
        !(core_sigmas >= 0 && core_sigmas <= 100) || reacquire_candidates < 0 ||
        reacquire_candidates > 8 || !(reacquire_gate >= 0 && std::isfinite(reacquire_gate)) ||
        !(velocity_gain >= 0 && velocity_gain < 1) || max_predicted_frames < 0 ||
        reference_frames < 0)
      return ClutConfigError::InvalidMeanShift;
    if (model_update_interval < 0 ||
        !(model_update_min_confidence >= 0 && model_update_min_confidence <= 1))
      return ClutConfigError::InvalidModelUpdate;
    return ClutConfigError::Ok;
  }
};
using ClutTrackerConfigd = ClutTrackerConfig<double>;
using ClutTrackerConfigf = ClutTrackerConfig<float>;

/// The CLUT tracker of [P1] Sec. V: learn() on a learning window on the torso, then update()
/// once per frame. The search window is search_scale (paper: 2) times the learning window (times
/// the current scale) in each direction and is centred (Rect::centered) on the last centre of
/// mass; it is clipped at the image borders. When a frame has fewer than min_pixels() target
/// pixels it is Lost: the centre stays and the window grows by lost_growth per frame until it
/// covers the image, after which the whole image is searched.
///
/// Beyond the paper (all off in ClutTrackerConfig::paper()): after the centre of mass of the search
/// window, mean_shift_iterations re-centre a core window (core_scale times the learning window) on
/// the centre of mass of its own target pixels (a flat-kernel mean shift, as cv::meanShift does);
/// the scale follows sqrt(sigma_u sigma_v) of the blob against the learned one, by at most
/// max_size_step per frame, within [min_size_scale, max_size_scale] (CamShift's size from the
/// second moments); Ambiguous when the window fills up; an optional slow model update.
/// update() is noexcept and allocation-free.
template <typename Scalar = double>
class ClutTracker {
 public:
  using Config = ClutTrackerConfig<Scalar>;

  /// A tracker for a valid config, else why not (config.validate()).
  [[nodiscard]] static Expected<ClutTracker, ClutConfigError> create(
      const Config& config) noexcept {
    if (const ClutConfigError e = config.validate(); e != ClutConfigError::Ok) return unexpected(e);
    return ClutTracker(config);
  }

  /// Learns the colour model (learn_clut()) from `learning_window` of `image` and starts tracking
  /// at the centre of mass of the learned target pixels in that window. The search window size is
  /// search_scale times the clipped learning window. On failure the tracker keeps its previous
  /// state (model, position), whatever it was. The reported box is the learning window.
  [[nodiscard]] ClutLearnResult learn(const ImageView& image,
                                      const Rect& learning_window) noexcept {
    return learn(image, learning_window, Rect{});
  }

  /// learn() with the person's whole box: the ring lies around it (learn_clut()), and the reported
  /// box is that box, moved and scaled with the blob. An empty person box: the overload above.
  [[nodiscard]] ClutLearnResult learn(const ImageView& image, const Rect& learning_window,
                                      const Rect& person_box) noexcept {
    ClutLearnResult r = learn_clut(image, learning_window, person_box, config_.learning);
    if (!r.ok()) return r;
    clut_ = r.clut;
    learned_ = true;
    image_width_ = image.width;
    image_height_ = image.height;
    learned_pixels_ = r.target.pixel_count;
    learn_width_ = r.window.width;
    learn_height_ = r.window.height;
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
    scale_ = 1;
    // The reference blob: the learning image measured exactly as update() measures a frame
    // (search window, then the mean-shift core windows), so that count, spread and fill ratios
    // are 1 on the learning frame. Spread floors of half a pixel keep a one-pixel-wide blob's
    // ratios finite.
    ref_sigma_u_ = ref_sigma_v_ = Scalar(0.5);  // the core window by core_scale alone
    const ClutSegmentation first = segment_clut(image, search_window_at(1, 1), clut_);
    const Measurement m = measure(image, first);
    set_reference(m.last, first.window.area() > 0 ? static_cast<Scalar>(first.pixel_count) /
                                                        static_cast<Scalar>(first.window.area())
                                                  : Scalar(1));
    reference_frames_left_ = config_.reference_frames;
    const Rect pb = person_box.empty() ? r.window : person_box;
    const ClutBox<Scalar> b = box_of<Scalar>(pb);
    box_du_ = b.u - m.u;  // the box relative to the blob's centre as update() measures it
    box_dv_ = b.v - m.v;
    box_w_ = b.width;
    box_h_ = b.height;
    has_person_box_ = !person_box.empty();
    const ClutBox<Scalar> wb = box_of<Scalar>(r.window);
    win_du_ = wb.u - m.u;
    win_dv_ = wb.v - m.v;
    update_streak_ = 0;
    scale_ = 1;
    growth_ = 1;
    lost_frames_ = 0;
    prev_u_ = m.u;
    prev_v_ = m.v;
    vel_u_ = 0;
    vel_v_ = 0;
    have_previous_ = false;
    external_centre_ = false;
    return r;
  }

  /// Segments the search window of `image` (same size as the learning image, Rgb8 or Bgr8) and
  /// moves the window to the new centre of mass (Tracking), grows it (Lost) or holds it
  /// (Ambiguous). See ClutTrackStatus.
  [[nodiscard]] ClutTrackResult<Scalar> update(const ImageView& image) noexcept {
    ClutTrackResult<Scalar> out;
    if (!learned_) return out;  // NotLearned
    out.lost_frames = lost_frames_;
    out.box = box();
    out.scale = scale_;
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
    const bool external = external_centre_;
    external_centre_ = false;
    const Rect window = search_window();
    const ClutSegmentation first = segment_clut(image, window, clut_);  // EmptyWindow: 0 pixels
    out.search_window = first.window;
    out.fill_fraction = first.window.area() > 0 ? static_cast<Scalar>(first.pixel_count) /
                                                      static_cast<Scalar>(first.window.area())
                                                : Scalar(0);
    Measurement m;
    bool have = first.pixel_count >= min_pixels_;
    if (have) {
      m = measure(image, first);
      m.fill = out.fill_fraction;
      m.confidence = confidence_of(m);
    }
    // After Lost frames in a grown window: the best of the densest candidate blobs, not the centre
    // of mass of everything the grown window holds.
    if (have && lost_frames_ > 0 && growth_ > 1 && config_.reacquire_candidates > 0) {
      const Measurement c = best_candidate(image, first.window);
      if (c.last.pixel_count >= min_pixels_) {
        m = c;
        out.fill_fraction = c.fill;
      }
    }
    if (!have) {
      out.pixel_count = first.pixel_count;
      out.confidence = config_.blob_confidence ? 0 : paper_confidence(first.pixel_count);
      return lose(out);
    }
    if (reference_frames_left_ > 0 && config_.blob_confidence) {
      // The learning frame may have shown only the learning window (a camera reading a region of
      // interest), or the target may reach beyond the core window: re-measure the reference.
      --reference_frames_left_;
      set_reference(m.last, m.fill);
      m.confidence = confidence_of(m);
    }
    const ClutSegmentation& seg = m.last;
    out.pixel_count = seg.pixel_count;
    out.confidence = m.confidence;
    if ((config_.max_excess_fill < 1 && excess_fill(m.fill) > config_.max_excess_fill) ||
        m.count_ratio > config_.max_count_ratio) {
      out.status = ClutTrackStatus::Ambiguous;
      lost_frames_ = 0;
      growth_ = 1;
      out.lost_frames = 0;
      return out;
    }
    if (m.count_ratio < config_.min_count_ratio ||
        (lost_frames_ > 0 && out.confidence < config_.min_reacquire_confidence))
      return lose(out);  // occluded or gone; or a doubtful candidate after Lost
    out.status = ClutTrackStatus::Tracking;
    out.u = m.u;
    out.v = m.v;
    out.sigma_u = seg.template sigma_u<Scalar>();
    out.sigma_v = seg.template sigma_v<Scalar>();
    // Constant-velocity prediction (alpha filter on the centre's frame-to-frame motion); a centre
    // set from outside (set_search_centre) already holds the motion, and a reacquisition's jump
    // is no velocity: a reacquisition keeps the velocity from before the loss.
    if (config_.velocity_gain > 0) {
      if (!external && lost_frames_ == 0 && have_previous_) {
        // Only a blob trusted as much as a reacquisition moves the prediction: a partly hidden
        // one (low confidence) shifts its centroid toward its visible part, which is no motion.
        if (out.confidence >= config_.min_reacquire_confidence) {
          const Scalar g = config_.velocity_gain;
          vel_u_ = (1 - g) * vel_u_ + g * (m.u - prev_u_);
          vel_v_ = (1 - g) * vel_v_ + g * (m.v - prev_v_);
        }
      } else if (external || !have_previous_) {
        vel_u_ = 0;
        vel_v_ = 0;
      }
    }
    prev_u_ = m.u;
    prev_v_ = m.v;
    have_previous_ = true;
    centre_u_ = m.u + vel_u_;
    centre_v_ = m.v + vel_v_;
    if (config_.adapt_size) {
      const Scalar su = std::max(Scalar(0.5), seg.template sigma_u<Scalar>());
      const Scalar sv = std::max(Scalar(0.5), seg.template sigma_v<Scalar>());
      const Scalar measured = std::sqrt((su * sv) / (ref_sigma_u_ * ref_sigma_v_));
      const Scalar lo = scale_ * (1 - config_.max_size_step);
      const Scalar hi = scale_ * (1 + config_.max_size_step);
      scale_ =
          std::clamp(std::clamp(measured, lo, hi), config_.min_size_scale, config_.max_size_scale);
    }
    growth_ = 1;
    lost_frames_ = 0;
    out.lost_frames = 0;
    out.box = box_at(m.u, m.v);
    out.scale = scale_;
    if (config_.model_update_interval > 0) {
      update_streak_ =
          out.confidence >= config_.model_update_min_confidence ? update_streak_ + 1 : 0;
      if (update_streak_ >= config_.model_update_interval) {
        update_streak_ = 0;
        out.model_updated = update_model(image);
      }
    }
    return out;
  }

  /// The window the next update() will scan, clipped to the learning image size (empty before
  /// learning, or when the centre lies far outside the image).
  [[nodiscard]] Rect search_window() const noexcept {
    if (!learned_) return {};
    if (covers_image()) return Rect{0, 0, image_width_, image_height_};
    return search_window_at(growth_, scale_);
  }

  /// The target's box now (see ClutTrackResult::box); invalid before learning.
  [[nodiscard]] ClutBox<Scalar> box() const noexcept {
    if (!learned_) return {};
    return box_at(prev_u_, prev_v_);
  }

  /// Moves the search window centre, e.g. after the pan/tilt unit has turned to bring the person to
  /// the image centre ([P1] Sec. III-IV). Returns false (and changes nothing) for a non-finite
  /// centre or before learning. Does not change the lost state or growth; the centre's predicted
  /// velocity is reset (the caller's centre already holds the motion).
  [[nodiscard]] bool set_search_centre(Scalar u, Scalar v) noexcept {
    if (!learned_ || !std::isfinite(u) || !std::isfinite(v)) return false;
    centre_u_ = u;
    centre_v_ = v;
    vel_u_ = 0;
    vel_v_ = 0;
    external_centre_ = true;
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
  /// Search window centre u (px).
  [[nodiscard]] Scalar centre_u() const noexcept { return centre_u_; }
  /// Search window centre v (px).
  [[nodiscard]] Scalar centre_v() const noexcept { return centre_v_; }
  [[nodiscard]] int lost_frames() const noexcept { return lost_frames_; }
  /// Box size / learned box size.
  [[nodiscard]] Scalar scale() const noexcept { return scale_; }

 private:
  explicit ClutTracker(const Config& config) noexcept : config_(config) {}

  [[nodiscard]] Scalar paper_confidence(std::int64_t n) const noexcept {
    return static_cast<Scalar>(
        std::min(1.0, static_cast<double>(n) / static_cast<double>(learned_pixels_)));
  }

  /// A frame's blob: the last mean-shift pass, its centre, and its agreement with the reference.
  struct Measurement {
    ClutSegmentation last;
    Scalar u = 0;
    Scalar v = 0;
    Scalar fill = 0;         ///< target share of the (normal-size) search window
    Scalar count_ratio = 0;  ///< pixel count / expected count
    Scalar confidence = 0;
  };

  [[nodiscard]] ClutBox<Scalar> box_at(Scalar u, Scalar v) const noexcept {
    return {u + box_du_ * scale_, v + box_dv_ * scale_, box_w_ * scale_, box_h_ * scale_};
  }

  /// Lost: hold (or predict) the centre, grow the window.
  [[nodiscard]] ClutTrackResult<Scalar> lose(ClutTrackResult<Scalar>& out) noexcept {
    out.status = ClutTrackStatus::Lost;
    if (lost_frames_ < config_.max_predicted_frames) {
      centre_u_ += vel_u_;
      centre_v_ += vel_v_;
      prev_u_ += vel_u_;
      prev_v_ += vel_v_;
    }
    if (!covers_image()) growth_ = std::min(growth_ * config_.lost_growth, config_.max_lost_growth);
    if (lost_frames_ < std::numeric_limits<int>::max()) ++lost_frames_;
    out.lost_frames = lost_frames_;
    out.box = box();
    return out;
  }

  void set_reference(const ClutSegmentation& seg, Scalar fill) noexcept {
    ref_count_ = static_cast<Scalar>(std::max<std::int64_t>(1, seg.pixel_count));
    ref_sigma_u_ = std::max(Scalar(0.5), seg.template sigma_u<Scalar>());
    ref_sigma_v_ = std::max(Scalar(0.5), seg.template sigma_v<Scalar>());
    ref_fill_ = fill;
  }

  /// (f - f0) / (1 - f0) for fill f and the reference fill f0 (0 when f <= f0; 1 when f0 = 1).
  [[nodiscard]] Scalar excess_fill(Scalar f) const noexcept {
    if (f <= ref_fill_) return 0;
    if (ref_fill_ >= 1) return 1;
    return (f - ref_fill_) / (1 - ref_fill_);
  }

  /// Sets m.count_ratio and returns the confidence of m (see ClutTrackResult::confidence).
  [[nodiscard]] Scalar confidence_of(Measurement& m) const noexcept {
    const ClutSegmentation& seg = m.last;
    const Scalar expected = ref_count_ * scale_ * scale_;
    m.count_ratio = static_cast<Scalar>(seg.pixel_count) / expected;
    if (!config_.blob_confidence) return paper_confidence(seg.pixel_count);
    if (seg.pixel_count <= 0) return 0;
    const Scalar su = std::max(Scalar(0.5), seg.template sigma_u<Scalar>());
    const Scalar sv = std::max(Scalar(0.5), seg.template sigma_v<Scalar>());
    const Scalar c_count = std::min(m.count_ratio, Scalar(1) / m.count_ratio);
    const Scalar rho_u = su / (ref_sigma_u_ * scale_);
    const Scalar rho_v = sv / (ref_sigma_v_ * scale_);
    const Scalar c_spread =
        std::min(std::min(rho_u, Scalar(1) / rho_u), std::min(rho_v, Scalar(1) / rho_v));
    const Scalar e = excess_fill(m.fill);
    const Scalar e_max = config_.max_excess_fill;
    const Scalar e_ok = e_max / 4;
    const Scalar c_fill = e <= e_ok ? Scalar(1) : std::max(Scalar(0), (e_max - e) / (e_max - e_ok));
    return std::clamp(std::min(c_count, std::min(c_spread, c_fill)), Scalar(0), Scalar(1));
  }

  /// Largest tile grid of the candidate search (counts live on the stack).
  static constexpr int kMaxTiles = 4096;

  /// The most confident of the reacquire_candidates densest core-window-sized blocks of `w`:
  /// target pixels counted in tiles of half the core window, 2 x 2 tiles summed, the densest
  /// blocks (not overlapping one already taken) re-centred by mean shift and scored.
  [[nodiscard]] Measurement best_candidate(const ImageView& image, const Rect& w) const noexcept {
    Measurement best;
    if (w.empty()) return best;
    int tw = std::max(1, core_size(learn_width_, ref_sigma_u_) / 2);
    int th = std::max(1, core_size(learn_height_, ref_sigma_v_) / 2);
    int nx = (w.width + tw - 1) / tw;
    int ny = (w.height + th - 1) / th;
    while (static_cast<std::int64_t>(nx) * ny > kMaxTiles) {
      tw *= 2;
      th *= 2;
      nx = (w.width + tw - 1) / tw;
      ny = (w.height + th - 1) / th;
    }
    std::array<std::int32_t, kMaxTiles> counts{};
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Rect t = intersect(Rect{w.x + i * tw, w.y + j * th, tw, th}, w);
        counts[static_cast<std::size_t>(j * nx + i)] = static_cast<std::int32_t>(
            segment_clut(image, t, clut_, {}, ClutMoments::Centroid).pixel_count);
      }
    const auto at = [&](int i, int j) -> std::int64_t {
      return (i < nx && j < ny) ? counts[static_cast<std::size_t>(j * nx + i)] : 0;
    };
    std::array<int, 8> taken_i{};
    std::array<int, 8> taken_j{};
    const int wanted = std::min(8, config_.reacquire_candidates);
    for (int c = 0; c < wanted; ++c) {
      std::int64_t top = 0;
      int bi = -1;
      int bj = -1;
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          bool clash = false;
          for (int q = 0; q < c; ++q)
            clash = clash || (std::abs(i - taken_i[static_cast<std::size_t>(q)]) < 2 &&
                              std::abs(j - taken_j[static_cast<std::size_t>(q)]) < 2);
          if (clash) continue;
          const std::int64_t n = at(i, j) + at(i + 1, j) + at(i, j + 1) + at(i + 1, j + 1);
          if (n > top) {
            top = n;
            bi = i;
            bj = j;
          }
        }
      if (bi < 0 || top < min_pixels_) break;
      taken_i[static_cast<std::size_t>(c)] = bi;
      taken_j[static_cast<std::size_t>(c)] = bj;
      const Rect block =
          clip(Rect{w.x + bi * tw, w.y + bj * th, 2 * tw, 2 * th}, image_width_, image_height_);
      const ClutSegmentation seed = segment_clut(image, block, clut_);
      if (seed.pixel_count < min_pixels_) continue;
      Measurement m = measure(image, seed);
      const Rect normal =
          clip(Rect::centered(
                   m.u, m.v, static_cast<int>(std::ceil(static_cast<double>(scale_) * base_width_)),
                   static_cast<int>(std::ceil(static_cast<double>(scale_) * base_height_))),
               image_width_, image_height_);
      const ClutSegmentation around = segment_clut(image, normal, clut_, {}, ClutMoments::Centroid);
      m.fill = around.window.area() > 0 ? static_cast<Scalar>(around.pixel_count) /
                                              static_cast<Scalar>(around.window.area())
                                        : Scalar(0);
      m.confidence = confidence_of(m) * motion_weight(m.u, m.v);
      if (best.last.pixel_count == 0 || m.confidence > best.confidence) best = m;
    }
    return best;
  }

  /// The reacquisition's motion gate (ClutTrackerConfig::reacquire_gate) at (u, v), in (0, 1].
  [[nodiscard]] Scalar motion_weight(Scalar u, Scalar v) const noexcept {
    if (!(config_.reacquire_gate > 0)) return 1;
    const double s = static_cast<double>(config_.reacquire_gate) *
                     static_cast<double>(std::max(Scalar(1), box_w_ * scale_)) *
                     std::sqrt(1.0 + static_cast<double>(lost_frames_));
    const double du = static_cast<double>(u - centre_u_), dv = static_cast<double>(v - centre_v_);
    const double w = std::exp(-(du * du + dv * dv) / (2 * s * s));
    return static_cast<Scalar>(std::max(w, 1e-12));
  }

  /// From the search window's segmentation `first` (pixel_count >= 1), mean_shift_iterations
  /// re-centrings of the core window on its own centre of mass, stopping when it moves less than
  /// half a pixel or holds fewer than min_pixels() target pixels.
  [[nodiscard]] Measurement measure(const ImageView& image,
                                    const ClutSegmentation& first) const noexcept {
    Measurement m;
    m.last = first;
    m.u = first.template centroid_u<Scalar>();
    m.v = first.template centroid_v<Scalar>();
    if (first.pixel_count <= 0) return m;
    for (int it = 0; it < config_.mean_shift_iterations; ++it) {
      const Rect core = clip(Rect::centered(m.u, m.v, core_size(learn_width_, ref_sigma_u_),
                                            core_size(learn_height_, ref_sigma_v_)),
                             image_width_, image_height_);
      const ClutSegmentation c = segment_clut(image, core, clut_);
      if (!c.ok() || c.pixel_count < min_pixels_) break;
      const Scalar nu = c.template centroid_u<Scalar>();
      const Scalar nv = c.template centroid_v<Scalar>();
      m.last = c;
      const bool converged = std::abs(nu - m.u) < Scalar(0.5) && std::abs(nv - m.v) < Scalar(0.5);
      m.u = nu;
      m.v = nv;
      if (converged) break;
    }
    return m;
  }

  /// Core window side (px): core_scale times the learning window's side, or core_sigmas times
  /// the reference blob's spread along it if larger (a uniform blob w px wide has sigma
  /// w / sqrt(12), so 4 sigma holds it whole), both times the scale.
  [[nodiscard]] int core_size(int learned, Scalar ref_sigma) const noexcept {
    const double by_window = static_cast<double>(config_.core_scale) * learned;
    const double by_spread =
        static_cast<double>(config_.core_sigmas) * static_cast<double>(ref_sigma);
    const double s = std::ceil(static_cast<double>(scale_) * std::max(by_window, by_spread));
    return static_cast<int>(std::min(s, 1e9));
  }

  [[nodiscard]] Rect search_window_at(Scalar growth, Scalar scale) const noexcept {
    const double k = static_cast<double>(growth) * static_cast<double>(scale);
    const double w = std::min(2.0 * image_width_ + 1.0, std::ceil(k * base_width_));
    const double h = std::min(2.0 * image_height_ + 1.0, std::ceil(k * base_height_));
    return clip(Rect::centered(centre_u_, centre_v_, static_cast<int>(w), static_cast<int>(h)),
                image_width_, image_height_);
  }

  /// True once the grown window is at least the image in both directions: search everything.
  [[nodiscard]] bool covers_image() const noexcept {
    const double k = static_cast<double>(growth_) * static_cast<double>(scale_);
    return k * base_width_ >= image_width_ && k * base_height_ >= image_height_ && growth_ > 1;
  }

  /// Relearns from the current learning window (and person box) and blends the learned blob
  /// statistics; keeps the old table unless the new one learns Ok.
  /// Relearns on `image` from the learning window and person box where the box is now; true
  /// when the new table was taken.
  [[nodiscard]] bool update_model(const ImageView& image) noexcept {
    const int lw =
        std::max(1, static_cast<int>(std::lround(static_cast<double>(scale_) * learn_width_)));
    const int lh =
        std::max(1, static_cast<int>(std::lround(static_cast<double>(scale_) * learn_height_)));
    const Rect window =
        Rect::centered(prev_u_ + win_du_ * scale_, prev_v_ + win_dv_ * scale_, lw, lh);
    const Rect person = has_person_box_ ? to_rect(box()) : Rect{};
    const ClutLearnResult r = learn_clut(image, window, person, config_.learning);
    if (!r.ok()) return false;
    clut_ = r.clut;
    return true;
  }

  Config config_;
  Clut clut_{};
  bool learned_ = false;
  int image_width_ = 0;
  int image_height_ = 0;
  int base_width_ = 0;
  int base_height_ = 0;
  int learn_width_ = 0;
  int learn_height_ = 0;
  std::int64_t learned_pixels_ = 0;
  std::int64_t min_pixels_ = 1;
  Scalar centre_u_ = 0;
  Scalar centre_v_ = 0;
  Scalar growth_ = 1;
  int lost_frames_ = 0;
  Scalar scale_ = 1;
  Scalar ref_count_ = 1;
  Scalar ref_sigma_u_ = 1;
  Scalar ref_sigma_v_ = 1;
  Scalar ref_fill_ = 1;
  Scalar box_du_ = 0;
  Scalar box_dv_ = 0;
  Scalar box_w_ = 0;
  Scalar box_h_ = 0;
  bool has_person_box_ = false;
  Scalar win_du_ = 0;  ///< learning window centre - blob centre at learning (px, scale 1)
  Scalar win_dv_ = 0;
  int update_streak_ = 0;
  Scalar prev_u_ = 0;  ///< last Tracking centre of mass (px), the box's anchor
  Scalar prev_v_ = 0;
  Scalar vel_u_ = 0;  ///< predicted centre motion per frame (px)
  Scalar vel_v_ = 0;
  bool have_previous_ = false;
  bool external_centre_ = false;
  int reference_frames_left_ = 0;
};

using ClutTrackerd = ClutTracker<double>;
using ClutTrackerf = ClutTracker<float>;
using ClutTrackResultd = ClutTrackResult<double>;
using ClutTrackResultf = ClutTrackResult<float>;

}  // namespace pfollow
