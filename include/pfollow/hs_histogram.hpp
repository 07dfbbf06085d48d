/// @file
/// Hue-saturation histograms of clothing regions ([P2] Eq. (1), Sec. 3.1) and their weighted
/// histogram intersection ([P2] Eq. (2)).
///
/// Eq. (1): R^k_{h,s} = sum_{i,j} delta^{h,s}_{i,j} * eta * Q_{i,j} over the pixels (i, j) of
/// region k (shirt or trousers), delta = 1 when the pixel is in the region and falls in bin (h, s).
/// Decisions where the paper is vague (all configurable unless stated):
/// - HSV is OpenCV's 8-bit convention (H in [0, 180) = degrees / 2, S in [0, 255],
///   V = max(R, G, B)), bit-identical to cv::cvtColor(COLOR_BGR2HSV), and every pixel lands in the
///   bin cv::calcHist gives it with histSize {h_bins, s_bins} and ranges {0, 180}, {0, 256} (tested
///   for all 2^24 colours).
/// - "In the region" (delta): inside the rectangle clipped to the image, and, when a mask is given,
///   a nonzero mask pixel (e.g. the Kinect player mask), and not gated out (below).
/// - Q (per-pixel weights): HsWeighting::Uniform (Q = 1, default, what calcHist does) or
///   HsWeighting::Epanechnikov, Q = max(0, 1 - r^2) with r^2 = ((u - cu) / (w / 2))^2 +
///   ((v - cv) / (h / 2))^2 over the REQUESTED (unclipped) rectangle of size w x h and centre
///   (cu, cv) = (x + (w - 1) / 2, y + (h - 1) / 2): centre pixels count most, the corners outside
///   the inscribed ellipse not at all (they are the most likely background). The kernel stays
///   anchored to the requested rectangle when it is clipped, so a person half out of the frame
///   keeps their weights.
/// - eta = 1 / sum of Q over the counted pixels, so the bins sum to 1 (total_weight = 1 / eta is
///   kept, so raw(h, s) gives the unnormalised sums back).
/// - Gating (off by default, for OpenCV comparability): pixels with S < s_min or V < v_min are
///   skipped, since their hue is noise. Recommended: s_min = 30, v_min = 32 (kRecommendedSMin/VMin,
///   as in OpenCV's CamShift demo). Gating drops achromatic clothing (white, grey, black) entirely,
///   so a black-trousers region can end with HsHistogramStatus::NoPixels: use it only with a
///   fallback.
/// - Storage: a std::vector<float> of exactly h_bins * s_bins + v_bins bins (the float type of
///   OpenCV's histograms; 3.75 KiB for the default 30 x 32, at most kMaxHsBins = 4096), allocated
///   when a histogram first takes a shape (compute_into() into a default-constructed histogram,
///   HsHistogrammer::make_histogram(), a copy) and reused from then on: compute_into() into a
///   histogram whose storage already holds the shape (any earlier result of the same or a larger
///   shape) never allocates, which is how the per-frame paths use it (the follower and the target
///   identifier allocate theirs once, at creation). Decided over a fixed array of the largest
///   shape (16 KiB whatever the bins, copied and zeroed in full) and over a small-buffer scheme (as
///   large for the common shapes, and a second code path): the vector is the size of its bins and
///   the usual value type. Safety: valid_shape() also requires bins.size() == h * s + v, so a
///   hand-made or inconsistent histogram has bin_count() 0, is InvalidHistogram to
///   histogram_intersection() and is never read out of bounds.
/// - Speed: the per-pixel work (HSV, bins, gating, mask) is one of three kernels of
///   detail/hs_kernel.hpp with identical results (all 2^24 colours and every row length tested):
///   AVX-512 (BW + VBMI: table look-ups in registers, 64 pixels a step) when the CPU has it (Zen 4,
///   Ice Lake and later), else AVX2 (32 pixels a step, OpenCV's division tables rebuilt by exact
///   float division), else the portable scalar reference: kernel(KernelFamily::Hs), chosen once
///   at run time (pfollow/detail/simd.hpp); PFOLLOW_FORCE_SCALAR forces the scalar one. Fully
///   masked steps are skipped. Counting uses four interleaved sub-histograms (the AVX2 kernel
///   counts each step's pixels during the next step); the bins are then float(count) /
///   float(total), bit-identical to float(count / total in double) for totals below 2^24 (double
///   rounding of a quotient is innocuous since 53 >= 2 * 24 + 2), double otherwise.
///
/// Illumination-robust option (off by default; not in the paper):
/// - Achromatic value bins (v_bins > 0, after Perez, Hue, Vermaak, Gangnet, "Color-based
///   probabilistic tracking", ECCV 2002): a pixel with S < s_min or V < v_min is not dropped but
///   counted in value bin (V * v_bins) >> 8, stored after the h_bins x s_bins bins (bin
///   h_bins * s_bins + v). White, grey and black clothes keep a histogram, and a pixel whose hue is
///   noise no longer scatters over the hue bins. Perez et al. use 10 x 10 + 10 bins with S >= 0.1
///   and V >= 0.2: kPerezSMin = 26, kPerezVMin = 51 here.
/// - Brightness normalisation (brightness = HsBrightness::MedianValue): the value bins use V scaled
///   per region so that the median V of its counted pixels becomes 128, V' = min(255, rint(V * g))
///   with g = 128 / median clamped to [1 / max_brightness_gain, max_brightness_gain] (median 0:
///   g = 1). Decided: the gates keep the measured S and V, because whether a hue can be trusted
///   depends on the signal the sensor got, and a per-region gain cannot tell black clothes from dim
///   light (black must stay in the value bins). The price: a black and a white region both land
///   around V' = 128, so it is off in illumination_robust(). Hue and saturation are invariant to a
///   brightness gain already (ratios of the channels); the gain moves the white / grey / black
///   value bins, which is where a brighter camera shows. Measured on real crops (two cameras), see
///   the README.
/// - A person's tone map (HsHistogrammer::tone_map_into(), then compute_into() with it): S and V
///   of every region remapped through one table per person, their histogram equalisation over the
///   whole person box blended with the measured value (tone_strength). Ranks survive a change of
///   camera gain or light; the black-versus-white contrast between one person's regions survives
///   too, since the whole person shares the table. Oracle: cv::equalizeHist of S and V over the
///   box.
/// These use the scalar per-pixel path (no SIMD kernel yet). Oracle: cv::cvtColor + cv::calcHist of
/// H, S with the mask (S >= s_min and V' >= v_min) and of V' with its complement.
///
/// Eq. (2): Pc(I, I^) = sum_k W_k * sum_{h,s} min(R^k, R^k^) / sum_{h,s} R^k. Deviation: the
/// denominator is max(sum R^k, sum R^k^), which makes the score exactly symmetric; for normalised
/// histograms both sums are 1 (up to float rounding), so it is the paper's formula and
/// cv::compareHist(HISTCMP_INTERSECT). W_k are normalised to sum 1 over the regions used; the paper
/// gives no values, the default is W = (0.5, 0.5).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "pfollow/detail/assert.hpp"
#include "pfollow/detail/hs_intersection_kernel.hpp"
#include "pfollow/detail/hs_kernel.hpp"
#include "pfollow/detail/hsv.hpp"
#include "pfollow/expected.hpp"
#include "pfollow/image_view.hpp"

namespace pfollow {

inline constexpr int kMaxHsHueBins = 64;  ///< largest h_bins
inline constexpr int kMaxHsSatBins = 64;  ///< largest s_bins
inline constexpr int kMaxHsBins =
    kMaxHsHueBins * kMaxHsSatBins;          ///< largest h_bins * s_bins + v_bins of an HsHistogram
inline constexpr int kMaxHsValueBins = 64;  ///< largest v_bins (h * s + v <= kMaxHsBins)

/// Brightness normalisation per region (see the file comment).
enum class HsBrightness : std::uint8_t {
  None,         ///< V as measured (the paper)
  MedianValue,  ///< V scaled so that the region's median V is 128
};
[[nodiscard]] constexpr const char* to_string(HsBrightness v) noexcept {
  switch (v) {
    case HsBrightness::None:
      return "None";
    case HsBrightness::MedianValue:
      return "MedianValue";
  }
  return "Unknown";
}

/// Per-pixel weight Q of Eq. (1) (see the file comment).
enum class HsWeighting : std::uint8_t {
  Uniform,       ///< Q = 1 (cv::calcHist)
  Epanechnikov,  ///< Q = max(0, 1 - r^2) over the ellipse inscribed in the requested rectangle
};

[[nodiscard]] constexpr const char* to_string(HsWeighting w) noexcept {
  switch (w) {
    case HsWeighting::Uniform:
      return "Uniform";
    case HsWeighting::Epanechnikov:
      return "Epanechnikov";
  }
  return "Unknown";
}

/// Errors of HsHistogramConfig::validate().
enum class HsConfigError : std::uint8_t {
  Ok,
  InvalidHueBins,         ///< h_bins outside [1, kMaxHsHueBins]
  InvalidSaturationBins,  ///< s_bins outside [1, kMaxHsSatBins]
  InvalidSMin,            ///< s_min outside [0, 255]
  InvalidVMin,            ///< v_min outside [0, 255]
  InvalidWeighting,       ///< not an HsWeighting value
  InvalidValueBins,       ///< v_bins outside [0, kMaxHsValueBins] or h_bins * s_bins + v_bins >
                          ///< kMaxHsBins
  InvalidBrightness,      ///< not an HsBrightness value, or max_brightness_gain not in [1, 256]
  InvalidToneStrength,    ///< tone_strength not in [0, 1] (or not finite)
};

[[nodiscard]] constexpr const char* to_string(HsConfigError e) noexcept {
  switch (e) {
    case HsConfigError::Ok:
      return "Ok";
    case HsConfigError::InvalidHueBins:
      return "InvalidHueBins";
    case HsConfigError::InvalidSaturationBins:
      return "InvalidSaturationBins";
    case HsConfigError::InvalidSMin:
      return "InvalidSMin";
    case HsConfigError::InvalidVMin:
      return "InvalidVMin";
    case HsConfigError::InvalidWeighting:
      return "InvalidWeighting";
    case HsConfigError::InvalidValueBins:
      return "InvalidValueBins";
    case HsConfigError::InvalidBrightness:
      return "InvalidBrightness";
    case HsConfigError::InvalidToneStrength:
      return "InvalidToneStrength";
  }
  return "Unknown";
}

/// Parameters of the HS histogram ([P2] Eq. (1); the paper gives no values, 30 x 32 is the
/// common OpenCV choice).
struct HsHistogramConfig {
  static constexpr int kRecommendedSMin = 30;  ///< recommended s_min when gating (0..255)
  static constexpr int kRecommendedVMin = 32;  ///< recommended v_min when gating (0..255)
  static constexpr int kPerezSMin = 26;        ///< S >= 0.1 of Perez et al. (with v_bins)
  static constexpr int kPerezVMin = 51;        ///< V >= 0.2 of Perez et al. (with v_bins)

  int h_bins = 30;  ///< hue bins over H in [0, 180)
  int s_bins = 32;  ///< saturation bins over S in [0, 256)
  HsWeighting weighting = HsWeighting::Uniform;
  int s_min = 0;   ///< pixels with S < s_min are skipped (0 = no gating)
  int v_min = 0;   ///< pixels with V < v_min are skipped (0 = no gating)
  int v_bins = 0;  ///< > 0: gated pixels go to value bins instead of being skipped (Perez et al.)
  HsBrightness brightness = HsBrightness::None;  ///< per-region brightness normalisation
  /// Bound of the brightness gain: 128 / median V is clamped to [1 / g, g] (covers a 4x change of
  /// light; a region darker still is taken as dark, not as dimly lit).
  double max_brightness_gain = 4.0;
  /// Strength a of the person's tone map (HsHistogrammer::tone_map_into()): the mapped value is
  /// a * equalised + (1 - a) * measured. Decided 0.7: full equalisation (1) ranks best across two
  /// differently lit cameras but loses contrast that tells people apart under one light; 0.7 keeps
  /// both (measured on real crops, see the README).
  double tone_strength = 0.7;

  /// The gain MedianValue applies to V for a region of median V `median` (1 when median is 0).
  [[nodiscard]] double brightness_gain(int median) const noexcept {
    if (median <= 0) return 1.0;
    return std::clamp(128.0 / median, 1.0 / max_brightness_gain, max_brightness_gain);
  }

  /// The illumination-robust configuration: Perez et al.'s 10 x 10 + 10 bins and gates. Decided:
  /// without the brightness normalisation, which maps black and white regions to the same value
  /// bin (a per-region gain cannot tell black clothes from dim light); opt in to it where the light
  /// changes more than the clothes do.
  [[nodiscard]] static constexpr HsHistogramConfig illumination_robust() noexcept {
    HsHistogramConfig c;
    c.h_bins = 10;
    c.s_bins = 10;
    c.v_bins = 10;
    c.s_min = kPerezSMin;
    c.v_min = kPerezVMin;
    return c;
  }

  [[nodiscard]] constexpr HsConfigError validate() const noexcept {
    if (h_bins < 1 || h_bins > kMaxHsHueBins) return HsConfigError::InvalidHueBins;
    if (s_bins < 1 || s_bins > kMaxHsSatBins) return HsConfigError::InvalidSaturationBins;
    if (s_min < 0 || s_min > 255) return HsConfigError::InvalidSMin;
    if (v_min < 0 || v_min > 255) return HsConfigError::InvalidVMin;
    if (weighting != HsWeighting::Uniform && weighting != HsWeighting::Epanechnikov) {
      return HsConfigError::InvalidWeighting;
    }
    if (v_bins < 0 || v_bins > kMaxHsValueBins || h_bins * s_bins + v_bins > kMaxHsBins)
      return HsConfigError::InvalidValueBins;
    if (brightness != HsBrightness::None && brightness != HsBrightness::MedianValue)
      return HsConfigError::InvalidBrightness;
    if (!(max_brightness_gain >= 1.0 && max_brightness_gain <= 256.0))
      return HsConfigError::InvalidBrightness;
    if (!(tone_strength >= 0.0 && tone_strength <= 1.0)) return HsConfigError::InvalidToneStrength;
    return HsConfigError::Ok;
  }
};

/// Outcome of HsHistogrammer::compute().
enum class HsHistogramStatus : std::uint8_t {
  Ok,
  InvalidImage,       ///< image view not valid() (null data, empty, bad stride)
  UnsupportedFormat,  ///< Gray8: hue needs a colour image
  EmptyRegion,        ///< the rectangle is empty or lies entirely outside the image
  InvalidMask,  ///< a mask was given that is not a valid Gray8 view of the clipped rectangle's
                ///< size or of the image's size
  NoPixels,     ///< no pixel counted: all masked out, gated out, or of zero kernel weight
};

[[nodiscard]] constexpr const char* to_string(HsHistogramStatus s) noexcept {
  switch (s) {
    case HsHistogramStatus::Ok:
      return "Ok";
    case HsHistogramStatus::InvalidImage:
      return "InvalidImage";
    case HsHistogramStatus::UnsupportedFormat:
      return "UnsupportedFormat";
    case HsHistogramStatus::EmptyRegion:
      return "EmptyRegion";
    case HsHistogramStatus::InvalidMask:
      return "InvalidMask";
    case HsHistogramStatus::NoPixels:
      return "NoPixels";
  }
  return "Unknown";
}

/// R^k of Eq. (1): a normalised h_bins x s_bins hue-saturation histogram. Bin (h, s) is
/// bins[h * s_bins + s] (row-major like OpenCV's 2-D calcHist output with channels {H, S}), then
/// v_bins achromatic value bins (0 unless configured). Unless ok(), every bin is 0 and
/// pixel_count, total_weight are 0. A hand-made histogram whose shape is out of range or does not
/// match its storage (valid_shape() false) has bin_count() 0 and is InvalidHistogram to
/// histogram_intersection(). Storage: see the file comment (sized to the bins, reused).
struct HsHistogram {
  HsHistogramStatus status = HsHistogramStatus::InvalidImage;
  Rect region;     ///< the rectangle actually scanned (clipped); empty on EmptyRegion etc.
  int h_bins = 0;  ///< hue bins (config)
  int s_bins = 0;  ///< saturation bins (config)
  int v_bins =
      0;  ///< achromatic value bins after the h x s ones (config; 0 = the paper's histogram)
  std::int64_t pixel_count = 0;  ///< pixels counted (in the mask, not gated, kernel weight > 0)
  double total_weight =
      0.0;                  ///< sum of Q over the counted pixels = 1 / eta (pixel_count if Uniform)
  std::vector<float> bins;  ///< the h_bins * s_bins + v_bins normalised bins (sum 1 when ok())

  [[nodiscard]] constexpr bool ok() const noexcept { return status == HsHistogramStatus::Ok; }
  /// The shape is in range (1 <= h_bins <= kMaxHsHueBins, 1 <= s_bins <= kMaxHsSatBins,
  /// 0 <= v_bins <= kMaxHsValueBins, h * s + v <= kMaxHsBins; checked before multiplying: no
  /// overflow for any int values) and `bins` holds exactly h * s + v bins.
  [[nodiscard]] bool valid_shape() const noexcept {
    return h_bins >= 1 && h_bins <= kMaxHsHueBins && s_bins >= 1 && s_bins <= kMaxHsSatBins &&
           v_bins >= 0 && v_bins <= kMaxHsValueBins && h_bins * s_bins + v_bins <= kMaxHsBins &&
           bins.size() == static_cast<std::size_t>(h_bins * s_bins + v_bins);
  }
  /// Bins in use (h_bins * s_bins + v_bins = bins.size()), 0 when !valid_shape().
  [[nodiscard]] int bin_count() const noexcept {
    return valid_shape() ? h_bins * s_bins + v_bins : 0;
  }
  /// The empty (not ok(): status InvalidImage, no region, nothing counted) histogram of shape
  /// h x s + v with every bin 0. Allocates only when the storage is smaller than the shape (its
  /// capacity is kept); noexcept: an allocation failure terminates. An out-of-range shape keeps
  /// no bins (valid_shape() false).
  void reset(int h, int s, int v = 0) noexcept {
    status = HsHistogramStatus::InvalidImage;
    region = {};
    h_bins = h;
    s_bins = s;
    v_bins = v;
    pixel_count = 0;
    total_weight = 0.0;
    const bool in_range = h >= 1 && h <= kMaxHsHueBins && s >= 1 && s <= kMaxHsSatBins && v >= 0 &&
                          v <= kMaxHsValueBins && h * s + v <= kMaxHsBins;
    bins.assign(in_range ? static_cast<std::size_t>(h * s + v) : 0u, 0.0f);
  }
  /// Normalised value of achromatic bin v. Precondition: 0 <= v < v_bins.
  [[nodiscard]] float value_bin(int v) const noexcept {
    PFOLLOW_ASSERT(valid_shape() && v >= 0 && v < v_bins);
    return bins[static_cast<std::size_t>(h_bins * s_bins + v)];
  }
  /// Normalised value of bin (h, s). Precondition: 0 <= h < h_bins, 0 <= s < s_bins.
  [[nodiscard]] float at(int h, int s) const noexcept {
    PFOLLOW_ASSERT(valid_shape() && h >= 0 && h < h_bins && s >= 0 && s < s_bins);
    return bins[static_cast<std::size_t>(h * s_bins + s)];
  }
  /// Unnormalised value at(h, s) * total_weight (sum of Q in the bin). For Uniform weighting and
  /// pixel_count < 2^23, std::lround(raw(h, s)) is the exact pixel count of the bin.
  [[nodiscard]] double raw(int h, int s) const noexcept {
    return static_cast<double>(at(h, s)) * total_weight;
  }
  /// The normalisation constant eta of Eq. (1) (0 when nothing was counted).
  [[nodiscard]] double eta() const noexcept {
    return total_weight > 0.0 ? 1.0 / total_weight : 0.0;
  }
};

/// A person's tone map: S' = s[S], V' = v[V] (8-bit, monotone), made by
/// HsHistogrammer::tone_map_into() from the person's whole box and applied to each of its clothing
/// regions by compute_into(). Unless ok(), both tables are the identity.
struct HsToneMap {
  HsHistogramStatus status = HsHistogramStatus::InvalidImage;
  std::int64_t pixel_count = 0;       ///< pixels of the person the tables were made from
  std::array<std::uint8_t, 256> s{};  ///< saturation table
  std::array<std::uint8_t, 256> v{};  ///< value table

  HsToneMap() noexcept { set_identity(); }
  [[nodiscard]] constexpr bool ok() const noexcept { return status == HsHistogramStatus::Ok; }
  void set_identity() noexcept {
    for (int i = 0; i < 256; ++i) {
      s[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
      v[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
    }
  }
};

/// Hue and saturation bin of one colour.
struct HsBin {
  int h = 0;  ///< hue bin, 0..h_bins-1
  int s = 0;  ///< saturation bin, 0..s_bins-1
  friend constexpr bool operator==(const HsBin& a, const HsBin& b) noexcept {
    return a.h == b.h && a.s == b.s;
  }
};

class HsHistogrammer;

namespace detail {
/// The look-up tables a histogrammer hands its per-pixel kernels, for tests and benchmarks that
/// call detail::hs_bins_row_* directly.
struct HsHistogrammerAccess {
  [[nodiscard]] static const HsKernelTables& kernel_tables(const HsHistogrammer& h) noexcept;
};
}  // namespace detail

/// Computes Eq. (1) histograms for one configuration (holds the bin look-up tables, ~2 KiB).
class HsHistogrammer {
 public:
  using Config = HsHistogramConfig;

  /// A histogrammer for a valid config, else why not (config.validate()).
  [[nodiscard]] static Expected<HsHistogrammer, HsConfigError> create(
      const Config& config) noexcept {
    if (const HsConfigError e = config.validate(); e != HsConfigError::Ok) return unexpected(e);
    return HsHistogrammer(config);
  }

  [[nodiscard]] const Config& config() const noexcept { return config_; }

  /// (hue bin, saturation bin) of an 8-bit colour, as cvtColor(BGR2HSV) + calcHist would bin it.
  /// Ignores gating (see gated()). h is never -1 (H < 180 always), but would be for H outside [0,
  /// 180).
  [[nodiscard]] HsBin bin_of(std::uint8_t r, std::uint8_t g, std::uint8_t b) const noexcept {
    const detail::Hsv8 hsv = detail::rgb_to_hsv8(r, g, b);
    return {h_bin_[hsv.h], s_bin_[hsv.s]};
  }
  /// True when gating skips this colour (S < s_min or V < v_min).
  [[nodiscard]] bool gated(std::uint8_t r, std::uint8_t g, std::uint8_t b) const noexcept {
    const detail::Hsv8 hsv = detail::rgb_to_hsv8(r, g, b);
    return hsv.s < config_.s_min || hsv.v < config_.v_min;
  }

  /// An empty (not ok()) histogram of this configuration's shape, its storage allocated:
  /// compute_into() into it never allocates. For per-frame buffers made at start-up.
  [[nodiscard]] HsHistogram make_histogram() const {
    HsHistogram h;
    h.reset(config_.h_bins, config_.s_bins, config_.v_bins);
    return h;
  }

  /// Eq. (1) over `rect` clipped to `image` (Rgb8 or Bgr8, any stride, e.g. a ROI), written to
  /// `out` (all of it is overwritten; out.bins is resized to this configuration's bin count, which
  /// allocates only when its storage is smaller: reuse one `out` per region, or start from
  /// make_histogram(); an allocation failure terminates, noexcept). `mask` is optional
  /// (a default, null view = no mask); when given it must be a Gray8 view either of the clipped
  /// rectangle's size (pixel (i, j) <-> image pixel (out.region.x + i, out.region.y + j)) or of the
  /// whole image's size (then the clipped rectangle of it is used, e.g. a full-frame player mask);
  /// nonzero = in the region. Returns out.status. noexcept; no allocation into a histogram that
  /// already has the storage (uses ~35 KiB of stack).
  /// The per-pixel work is detail::hs_bins_row (detail/hs_kernel.hpp): AVX-512, AVX2 or scalar as
  /// kernel(KernelFamily::Hs) says, identical results (PFOLLOW_FORCE_SCALAR forces the scalar one).
  HsHistogramStatus compute_into(const ImageView& image, const Rect& rect, HsHistogram& out,
                                 const ImageView& mask = {}) const noexcept {
    return compute_scan(image, rect, out, mask, nullptr);
  }

  /// compute_into() with a person's tone map (tone_map_into()): every counted pixel's S and V go
  /// through `tone` before the gates and the bins (hue is kept). Decided: the gates see the mapped
  /// S and V, since the map is what makes two lights comparable. A tone map that is not ok() is the
  /// identity. Uses the scalar per-pixel path (like the value bins).
  HsHistogramStatus compute_into(const ImageView& image, const Rect& rect, HsHistogram& out,
                                 const ImageView& mask, const HsToneMap& tone) const noexcept {
    return compute_scan(image, rect, out, mask, tone.ok() ? &tone : nullptr);
  }

  /// The tone map of a person (`person`: the whole box, clipped to `image`; `mask` as for
  /// compute_into()), written to `out`: for S and for V, the table
  /// t(x) = rint(x + a * (e(x) - x)), a = config().tone_strength, where e is
  /// cv::equalizeHist's table over the person's pixels (x0 the smallest value present, n its
  /// count, N all: e(x) = 0 for x <= x0, else rint(float(count of values in (x0, x]) *
  /// float(255 / (N - n))); the identity when one value covers all). A monotone remapping of S and
  /// V to their ranks in the person: two cameras that see the same clothes under different gain,
  /// exposure or light spread their values alike, while a black shirt stays darker than the same
  /// person's grey trousers (the whole person shares one table, unlike HsBrightness, which scales
  /// each region on its own). Not in the paper. Returns out.status (the statuses of
  /// compute_into(); on failure the tables are the identity). noexcept, no allocation.
  HsHistogramStatus tone_map_into(const ImageView& image, const Rect& person, HsToneMap& out,
                                  const ImageView& mask = {}) const noexcept {
    out.set_identity();
    out.pixel_count = 0;
    Rect w{};
    out.status = check(image, person, mask, w);
    if (out.status != HsHistogramStatus::Ok) return out.status;
    const std::uint8_t* mask_data = nullptr;
    if (mask.data != nullptr)
      mask_data = mask.width == w.width && mask.height == w.height
                      ? mask.data
                      : mask.data + static_cast<std::ptrdiff_t>(w.y) * mask.stride + w.x;
    std::array<std::int64_t, 256> sh{};
    std::array<std::int64_t, 256> vh{};
    std::int64_t total = 0;
    const bool bgr = image.format == PixelFormat::Bgr8;
    for (int j = 0; j < w.height; ++j) {
      const std::uint8_t* row = image.data + static_cast<std::ptrdiff_t>(w.y + j) * image.stride +
                                static_cast<std::ptrdiff_t>(w.x) * 3;
      const std::uint8_t* m =
          mask_data != nullptr ? mask_data + static_cast<std::ptrdiff_t>(j) * mask.stride : nullptr;
      for (int i = 0; i < w.width; ++i) {
        if (m != nullptr && m[i] == 0) continue;
        const std::uint8_t* p = row + 3 * i;
        const detail::Hsv8 hsv =
            bgr ? detail::rgb_to_hsv8(p[2], p[1], p[0]) : detail::rgb_to_hsv8(p[0], p[1], p[2]);
        ++sh[hsv.s];
        ++vh[hsv.v];
        ++total;
      }
    }
    if (total == 0) {  // all masked out: the identity, NoPixels
      out.status = HsHistogramStatus::NoPixels;
      return out.status;
    }
    equalising_table(sh, total, config_.tone_strength, out.s);
    equalising_table(vh, total, config_.tone_strength, out.v);
    out.pixel_count = total;
    return out.status;
  }

  /// compute_into() returning the histogram by value: allocates its bins (per frame, prefer
  /// compute_into() into a reused histogram).
  [[nodiscard]] HsHistogram compute(const ImageView& image, const Rect& rect,
                                    const ImageView& mask = {}) const noexcept {
    HsHistogram out;
    static_cast<void>(compute_into(image, rect, out, mask));
    return out;
  }

 private:
  friend struct detail::HsHistogrammerAccess;

  explicit HsHistogrammer(const Config& c) noexcept : config_(c) {
    const int n = c.h_bins * c.s_bins;
    tables_.s_bins = c.s_bins;
    tables_.trash = n;
    tables_.s_min = c.s_min;
    tables_.v_min = c.v_min;
    for (int j = 0; j < 256; ++j) {
      const auto k = static_cast<std::size_t>(j);
      // H never reaches 180 (see detail/hsv.hpp); calcHist would not count it, nor do we (trash).
      const int hb = detail::calc_hist_bin_8u(j, c.h_bins, 0.0, 180.0);
      // calcHist's saturation bin is exactly (S * s_bins) >> 8: t = s_bins / 256 is exact in
      // double.
      const int sb = detail::calc_hist_bin_8u(j, c.s_bins, 0.0, 256.0);
      PFOLLOW_ASSERT(sb == (j * c.s_bins) >> 8);
      h_bin_[k] = static_cast<std::int8_t>(hb);
      s_bin_[k] = static_cast<std::uint8_t>(sb);
      tables_.h_bin[k] = static_cast<std::uint8_t>(hb < 0 ? 0 : hb);
      tables_.h_offset[k] = hb < 0 ? n : hb * c.s_bins;
      tables_.s_bin[k] = static_cast<std::uint8_t>(sb);
    }
    tables_.h_mul = detail::hs_hue_multiplier(tables_);
  }

  // cv::equalizeHist's table of a 256-bin histogram (sum total > 0), blended with the identity.
  static void equalising_table(const std::array<std::int64_t, 256>& h, std::int64_t total,
                               double strength, std::array<std::uint8_t, 256>& out) noexcept {
    int x0 = 0;
    while (h[static_cast<std::size_t>(x0)] == 0) ++x0;  // total > 0: some bin is nonzero
    std::array<int, 256> e{};
    if (h[static_cast<std::size_t>(x0)] == total) {
      for (int x = 0; x < 256; ++x) e[static_cast<std::size_t>(x)] = x;  // one value: identity
    } else {
      const float scale = 255.0f / static_cast<float>(total - h[static_cast<std::size_t>(x0)]);
      std::int64_t sum = 0;
      for (int x = x0 + 1; x < 256; ++x) {
        sum += h[static_cast<std::size_t>(x)];
        const long r = std::lrint(static_cast<float>(sum) * scale);
        e[static_cast<std::size_t>(x)] = static_cast<int>(std::clamp(r, 0L, 255L));
      }
    }
    for (int x = 0; x < 256; ++x) {
      const double t = x + strength * (e[static_cast<std::size_t>(x)] - x);
      out[static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>(std::clamp(std::lrint(t), 0L, 255L));
    }
  }

  HsHistogramStatus compute_scan(const ImageView& image, const Rect& rect, HsHistogram& out,
                                 const ImageView& mask, const HsToneMap* tone) const noexcept {
    out.reset(config_.h_bins, config_.s_bins, config_.v_bins);  // all bins 0
    out.status = check(image, rect, mask, out.region);
    if (out.status != HsHistogramStatus::Ok) return out.status;
    const Rect& w = out.region;
    const std::uint8_t* mask_data = nullptr;
    std::ptrdiff_t mask_stride = 0;
    if (mask.data != nullptr) {
      mask_stride = mask.stride;
      mask_data = mask.width == w.width && mask.height == w.height
                      ? mask.data
                      : mask.data + static_cast<std::ptrdiff_t>(w.y) * mask.stride + w.x;
    }
    const Scan scan{image.data,
                    image.stride,
                    w,
                    rect,
                    mask_data,
                    mask_stride,
                    image.format == PixelFormat::Bgr8,
                    tone};
    if (config_.v_bins > 0 || config_.brightness != HsBrightness::None || tone != nullptr)
      accumulate_achromatic(scan, out);
    else if (config_.weighting == HsWeighting::Epanechnikov)
      accumulate_weighted(scan, out);
    else
      accumulate_counts(scan, out);
    if (!(out.total_weight > 0.0)) {
      std::fill(out.bins.begin(), out.bins.end(), 0.0f);
      out.pixel_count = 0;
      out.total_weight = 0.0;
      out.status = HsHistogramStatus::NoPixels;
    }
    return out.status;
  }

  struct Scan {
    const std::uint8_t* data;
    std::ptrdiff_t stride;
    Rect w;                    // clipped rectangle
    Rect requested;            // kernel support
    const std::uint8_t* mask;  // row 0 of the mask over w, or null
    std::ptrdiff_t mask_stride;
    bool bgr;
    const HsToneMap* tone;  // S and V tables, or null

    [[nodiscard]] const std::uint8_t* row(int j) const noexcept {
      return data + static_cast<std::ptrdiff_t>(w.y + j) * stride +
             static_cast<std::ptrdiff_t>(w.x) * 3;
    }
    [[nodiscard]] const std::uint8_t* mask_row(int j) const noexcept {
      return mask != nullptr ? mask + static_cast<std::ptrdiff_t>(j) * mask_stride : nullptr;
    }
  };

  HsHistogramStatus check(const ImageView& image, const Rect& rect, const ImageView& mask,
                          Rect& clipped) const noexcept {
    if (!image.valid()) return HsHistogramStatus::InvalidImage;
    if (image.format == PixelFormat::Gray8) return HsHistogramStatus::UnsupportedFormat;
    clipped = clip(rect, image.width, image.height);
    if (clipped.empty()) {
      clipped = {};
      return HsHistogramStatus::EmptyRegion;
    }
    if (mask.data != nullptr) {
      const bool region_sized = mask.width == clipped.width && mask.height == clipped.height;
      const bool image_sized = mask.width == image.width && mask.height == image.height;
      if (!mask.valid() || mask.format != PixelFormat::Gray8 || !(region_sized || image_sized)) {
        clipped = {};
        return HsHistogramStatus::InvalidMask;
      }
    }
    return HsHistogramStatus::Ok;
  }

  // Uniform Q: counts in four interleaved sub-histograms (so that runs of one bin do not wait on
  // store-to-load forwarding), each with a trash slot at index n for gated pixels.
  void accumulate_counts(const Scan& sc, HsHistogram& out) const noexcept {
    constexpr int kSlots = kMaxHsBins + kMaxHsSatBins;
    std::array<std::uint32_t, kSlots> counts;
    const int n = config_.h_bins * config_.s_bins;
    const int stride = n + 1;
    const std::ptrdiff_t step = 4 * stride <= kSlots ? stride : 0;  // 0: one histogram (n > 1039)
    std::fill(counts.begin(), counts.begin() + (step != 0 ? 4 * stride : stride), 0u);
    std::uint32_t* c0 = counts.data();
    const detail::HsCounters sub{{c0, c0 + step, c0 + 2 * step, c0 + 3 * step}};
    if (sc.w.width <= detail::kHsRowChunk) {
      // Several short rows per kernel call (the AVX-512 kernel packs their tails together; the
      // AVX2 one counts each step's indices during the next step).
      const int batch = detail::kHsRowChunk / sc.w.width;
      for (int j = 0; j < sc.w.height; j += batch) {
        const int rows = std::min(batch, sc.w.height - j);
        detail::hs_count_rows(sc.row(j), sc.stride, sc.w.width, rows, sc.bgr, sc.mask_row(j),
                              sc.mask_stride, tables_, sub);
      }
    } else {
      std::array<std::uint16_t, detail::kHsRowBuffer> idx;
      for (int j = 0; j < sc.w.height; ++j) {
        const std::uint8_t* p = sc.row(j);
        const std::uint8_t* m = sc.mask_row(j);
        for (int x0 = 0; x0 < sc.w.width; x0 += detail::kHsRowChunk) {
          const int len = std::min(detail::kHsRowChunk, sc.w.width - x0);
          detail::hs_count_indices(
              idx.data(),
              detail::hs_bins_row(p + static_cast<std::ptrdiff_t>(x0) * 3, len, sc.bgr,
                                  m != nullptr ? m + x0 : nullptr, tables_, idx.data()),
              sub);
        }
      }
    }
    std::int64_t total = 0;
    for (int k = 0; k < n; ++k) {
      if (step != 0) c0[k] += c0[k + step] + c0[k + 2 * step] + c0[k + 3 * step];
      total += c0[k];
    }
    out.pixel_count = total;
    out.total_weight = static_cast<double>(total);
    if (total == 0) return;
    if (total < (std::int64_t{1} << 24)) {
      // Counts and total are exact in float, and float(c / t in double) == c / t in float (double
      // rounding is innocuous for a quotient when 53 >= 2 * 24 + 2): the same bins, 16 lanes a
      // step.
      const float t = static_cast<float>(total);
      for (int k = 0; k < n; ++k)
        out.bins[static_cast<std::size_t>(k)] = static_cast<float>(c0[k]) / t;
    } else {
      const double t = static_cast<double>(total);
      for (int k = 0; k < n; ++k)
        out.bins[static_cast<std::size_t>(k)] = static_cast<float>(c0[k] / t);
    }
  }

  void accumulate_weighted(const Scan& sc, HsHistogram& out) const noexcept {
    std::array<double, kMaxHsBins> acc;
    std::array<std::uint16_t, detail::kHsRowBuffer> idx;
    const int n = config_.h_bins * config_.s_bins;
    std::fill(acc.begin(), acc.begin() + n, 0.0);
    const Rect& q = sc.requested;
    const double cu = q.x + (q.width - 1) * 0.5;
    const double cv = q.y + (q.height - 1) * 0.5;
    const double inv_au = 2.0 / q.width;
    const double inv_av = 2.0 / q.height;
    std::int64_t count = 0;
    for (int j = 0; j < sc.w.height; ++j) {
      const std::uint8_t* p = sc.row(j);
      const std::uint8_t* m = sc.mask_row(j);
      const double dv = (sc.w.y + j - cv) * inv_av;
      const double row_weight = 1.0 - dv * dv;
      for (int x0 = 0; x0 < sc.w.width; x0 += detail::kHsRowChunk) {
        const int len = std::min(detail::kHsRowChunk, sc.w.width - x0);
        static_cast<void>(detail::hs_bins_row(p + static_cast<std::ptrdiff_t>(x0) * 3, len, sc.bgr,
                                              nullptr, tables_, idx.data()));
        for (int i = 0; i < len; ++i) {
          const double du = (sc.w.x + x0 + i - cu) * inv_au;
          const double q_ij = row_weight - du * du;
          const int bin = idx[static_cast<std::size_t>(i)];
          if (bin < n && q_ij > 0.0 && (m == nullptr || m[x0 + i] != 0)) {
            acc[static_cast<std::size_t>(bin)] += q_ij;
            ++count;
          }
        }
      }
    }
    double total = 0.0;
    for (int k = 0; k < n; ++k) total += acc[static_cast<std::size_t>(k)];
    out.pixel_count = count;
    out.total_weight = total;
    if (!(total > 0.0)) return;
    for (int k = 0; k < n; ++k)
      out.bins[static_cast<std::size_t>(k)] =
          static_cast<float>(acc[static_cast<std::size_t>(k)] / total);
  }

  // The illumination-robust path (v_bins, brightness): scalar, both weightings. Two passes when
  // normalising brightness: the median V of the counted pixels, then the bins.
  void accumulate_achromatic(const Scan& sc, HsHistogram& out) const noexcept {
    std::array<double, kMaxHsBins> acc;
    const int nhs = config_.h_bins * config_.s_bins;
    const int n = nhs + config_.v_bins;
    std::fill(acc.begin(), acc.begin() + n, 0.0);
    const Rect& q = sc.requested;
    const double cu = q.x + (q.width - 1) * 0.5;
    const double cv = q.y + (q.height - 1) * 0.5;
    const double inv_au = 2.0 / q.width;
    const double inv_av = 2.0 / q.height;
    const bool kernel = config_.weighting == HsWeighting::Epanechnikov;
    auto weight_at = [&](int j, int i) noexcept {
      if (!kernel) return 1.0;
      const double dv = (sc.w.y + j - cv) * inv_av;
      const double du = (sc.w.x + i - cu) * inv_au;
      return 1.0 - dv * dv - du * du;
    };
    auto pixel = [&](const std::uint8_t* p) noexcept {
      detail::Hsv8 hsv =
          sc.bgr ? detail::rgb_to_hsv8(p[2], p[1], p[0]) : detail::rgb_to_hsv8(p[0], p[1], p[2]);
      if (sc.tone != nullptr) {
        hsv.s = sc.tone->s[hsv.s];
        hsv.v = sc.tone->v[hsv.v];
      }
      return hsv;
    };
    // Pass 1 (MedianValue): histogram of V over the pixels that will be counted.
    int lut_v[256];
    for (int v = 0; v < 256; ++v) lut_v[v] = v;
    if (config_.brightness == HsBrightness::MedianValue) {
      std::array<std::int64_t, 256> vh{};
      std::int64_t total = 0;
      for (int j = 0; j < sc.w.height; ++j) {
        const std::uint8_t* row = sc.row(j);
        const std::uint8_t* m = sc.mask_row(j);
        for (int i = 0; i < sc.w.width; ++i) {
          if ((m != nullptr && m[i] == 0) || !(weight_at(j, i) > 0.0)) continue;
          ++vh[pixel(row + 3 * i).v];
          ++total;
        }
      }
      // Lower median: the smallest V with at least half of the pixels at or below it.
      std::int64_t below = 0;
      int median = 0;
      for (; median < 255; ++median) {
        below += vh[static_cast<std::size_t>(median)];
        if (2 * below >= total) break;
      }
      if (total > 0)
        for (int v = 0; v < 256; ++v)
          lut_v[v] = static_cast<int>(
              std::min(255.0, std::nearbyint(v * config_.brightness_gain(median))));
    }
    std::int64_t count = 0;
    for (int j = 0; j < sc.w.height; ++j) {
      const std::uint8_t* row = sc.row(j);
      const std::uint8_t* m = sc.mask_row(j);
      for (int i = 0; i < sc.w.width; ++i) {
        if (m != nullptr && m[i] == 0) continue;
        const double q_ij = weight_at(j, i);
        if (!(q_ij > 0.0)) continue;
        const detail::Hsv8 hsv = pixel(row + 3 * i);
        int bin;
        if (hsv.s >= config_.s_min && hsv.v >= config_.v_min) {  // measured (or tone-mapped) S, V
          const int hb = h_bin_[hsv.h];
          if (hb < 0) continue;
          bin = hb * config_.s_bins + s_bin_[hsv.s];
        } else if (config_.v_bins > 0) {
          bin = nhs + ((lut_v[hsv.v] * config_.v_bins) >> 8);  // normalised V
        } else {
          continue;  // gated, no value bins: skipped as without normalisation
        }
        acc[static_cast<std::size_t>(bin)] += q_ij;
        ++count;
      }
    }
    double total = 0.0;
    for (int k = 0; k < n; ++k) total += acc[static_cast<std::size_t>(k)];
    out.pixel_count = count;
    out.total_weight = total;
    if (!(total > 0.0)) return;
    for (int k = 0; k < n; ++k)
      out.bins[static_cast<std::size_t>(k)] =
          static_cast<float>(acc[static_cast<std::size_t>(k)] / total);
  }

  Config config_;
  detail::HsKernelTables tables_{};       // per-pixel kernel tables (h_offset, h_bin, s_bin, gates)
  std::array<std::int8_t, 256> h_bin_{};  // hue bin per H value (-1 = not counted)
  std::array<std::uint8_t, 256> s_bin_{};  // saturation bin per S value
};

inline const detail::HsKernelTables& detail::HsHistogrammerAccess::kernel_tables(
    const HsHistogrammer& h) noexcept {
  return h.tables_;
}

// ---------------------------------------------------------------------------------------------
// Histogram intersection, [P2] Eq. (2).

/// Outcome of histogram_intersection().
enum class HsIntersectionStatus : std::uint8_t {
  Ok,
  EmptyHistogram,    ///< a histogram is not ok() (nothing counted): no similarity can be measured
  BinMismatch,       ///< the two histograms have different h_bins or s_bins
  InvalidHistogram,  ///< a bin is negative, NaN or infinite, or the shape is out of range
                     ///< (valid_shape() false; a histogram not made by HsHistogrammer)
};

[[nodiscard]] constexpr const char* to_string(HsIntersectionStatus s) noexcept {
  switch (s) {
    case HsIntersectionStatus::Ok:
      return "Ok";
    case HsIntersectionStatus::EmptyHistogram:
      return "EmptyHistogram";
    case HsIntersectionStatus::BinMismatch:
      return "BinMismatch";
    case HsIntersectionStatus::InvalidHistogram:
      return "InvalidHistogram";
  }
  return "Unknown";
}

/// One region's term of Eq. (2). value is in [0, 1] when ok(), else 0 (never NaN).
struct HsIntersection {
  HsIntersectionStatus status = HsIntersectionStatus::EmptyHistogram;
  double value = 0.0;
  [[nodiscard]] constexpr bool ok() const noexcept { return status == HsIntersectionStatus::Ok; }
};

/// sum_{h,s} min(a, b) / max(sum a, sum b) ([P2] Eq. (2) for one region, with the symmetric
/// denominator described in the file comment), summed in double. Symmetric; exactly 1 for identical
/// histograms, 0 for disjoint supports; equal to cv::compareHist(a, b, HISTCMP_INTERSECT) up to
/// float rounding of the normalisation (~1e-6). The sums are one of the kernels of
/// detail/hs_intersection_kernel.hpp (AVX-512, AVX2, SSE2 or scalar as
/// kernel(KernelFamily::HsIntersection) says), which add in one fixed order (16 lanes, then a
/// tree), so every kernel gives the same value bit for bit. A negative, NaN or infinite bin makes
/// it InvalidHistogram (no per-bin branch: a negative bin shows as a negative min(a, b), a NaN or
/// an infinity in the sums, which finite float bins cannot overflow). noexcept, no allocation.
[[nodiscard]] inline HsIntersection histogram_intersection(const HsHistogram& a,
                                                           const HsHistogram& b) noexcept {
  HsIntersection out;
  if (a.h_bins != b.h_bins || a.s_bins != b.s_bins || a.v_bins != b.v_bins) {
    out.status = HsIntersectionStatus::BinMismatch;
    return out;
  }
  if (!a.ok() || !b.ok()) return out;
  if (!a.valid_shape() || !b.valid_shape()) {  // hand-made: the bins would not be the shape's
    out.status = HsIntersectionStatus::InvalidHistogram;
    return out;
  }
  const detail::HsIntersectionSums s =
      detail::hs_intersection_sums(a.bins.data(), b.bins.data(), a.bin_count());
  if (s.negative || !std::isfinite(s.sum_a) || !std::isfinite(s.sum_b)) {
    out.status = HsIntersectionStatus::InvalidHistogram;
    return out;
  }
  const double denom = std::max(s.sum_a, s.sum_b);
  if (!(denom > 0.0)) return out;  // an ok() histogram always has mass; defensive
  out.status = HsIntersectionStatus::Ok;
  out.value = std::min(1.0, s.sum_min / denom);
  return out;
}

/// A region k of Eq. (2): the candidate's histogram R^k, the target's R^k^ and the weight W_k (>=
/// 0).
struct HsRegionPair {
  const HsHistogram* candidate = nullptr;
  const HsHistogram* target = nullptr;
  double weight = 1.0;
};

/// Outcome of clothing_similarity().
enum class ClothingSimilarityStatus : std::uint8_t {
  Ok,           ///< every region had two non-empty histograms
  Partial,      ///< some regions were empty (e.g. occluded legs) and skipped; weights renormalised
  NoRegions,    ///< no region had two non-empty histograms (or count <= 0): value 0
  BinMismatch,  ///< a pair has different bin counts (a configuration bug)
  InvalidWeights,  ///< a weight is negative or not finite, or all are 0, or a pair holds a null
                   ///< pointer
};

[[nodiscard]] constexpr const char* to_string(ClothingSimilarityStatus s) noexcept {
  switch (s) {
    case ClothingSimilarityStatus::Ok:
      return "Ok";
    case ClothingSimilarityStatus::Partial:
      return "Partial";
    case ClothingSimilarityStatus::NoRegions:
      return "NoRegions";
    case ClothingSimilarityStatus::BinMismatch:
      return "BinMismatch";
    case ClothingSimilarityStatus::InvalidWeights:
      return "InvalidWeights";
  }
  return "Unknown";
}

/// Pc(I, I^) of Eq. (2). value in [0, 1] when ok() (Ok or Partial), else 0.
struct ClothingSimilarity {
  ClothingSimilarityStatus status = ClothingSimilarityStatus::NoRegions;
  double value = 0.0;
  int regions_used = 0;  ///< regions that entered the weighted sum
  [[nodiscard]] constexpr bool ok() const noexcept {
    return status == ClothingSimilarityStatus::Ok || status == ClothingSimilarityStatus::Partial;
  }
};

/// Eq. (2) over `count` regions: sum_k W'_k * histogram_intersection(candidate_k, target_k), where
/// W'_k = W_k / (sum of W over the regions used). A region is used when both of its histograms are
/// ok() and its weight is > 0; the others are skipped (Partial). An all-empty input gives NoRegions
/// and value 0, never NaN. noexcept, no allocation.
[[nodiscard]] inline ClothingSimilarity clothing_similarity(const HsRegionPair* pairs,
                                                            int count) noexcept {
  ClothingSimilarity out;
  if (pairs == nullptr || count <= 0) return out;
  double weight_sum = 0.0;
  for (int k = 0; k < count; ++k) {
    const HsRegionPair& p = pairs[k];
    if (p.candidate == nullptr || p.target == nullptr || !std::isfinite(p.weight) ||
        p.weight < 0.0) {
      out.status = ClothingSimilarityStatus::InvalidWeights;
      return out;
    }
    if (p.candidate->h_bins != p.target->h_bins || p.candidate->s_bins != p.target->s_bins ||
        p.candidate->v_bins != p.target->v_bins) {
      out.status = ClothingSimilarityStatus::BinMismatch;
      return out;
    }
    weight_sum += p.weight;
  }
  if (!(weight_sum > 0.0) || !std::isfinite(weight_sum)) {
    out.status = ClothingSimilarityStatus::InvalidWeights;
    return out;
  }
  double used_weight = 0.0;
  double score = 0.0;
  int skipped = 0;
  for (int k = 0; k < count; ++k) {
    const HsRegionPair& p = pairs[k];
    const HsIntersection r = histogram_intersection(*p.candidate, *p.target);
    if (!r.ok() || !(p.weight > 0.0)) {
      skipped += static_cast<int>(!r.ok());
      continue;
    }
    used_weight += p.weight;
    score += p.weight * r.value;
    ++out.regions_used;
  }
  if (out.regions_used == 0) return out;  // NoRegions
  out.status = skipped > 0 ? ClothingSimilarityStatus::Partial : ClothingSimilarityStatus::Ok;
  out.value = std::clamp(score / used_weight, 0.0, 1.0);
  return out;
}

/// Eq. (2) for the paper's two regions, shirt (k = 1) and trousers (k = 2).
[[nodiscard]] inline ClothingSimilarity clothing_similarity(const HsHistogram& shirt,
                                                            const HsHistogram& shirt_target,
                                                            const HsHistogram& trousers,
                                                            const HsHistogram& trousers_target,
                                                            double shirt_weight = 0.5,
                                                            double trousers_weight = 0.5) noexcept {
  const std::array<HsRegionPair, 2> pairs{
      {{&shirt, &shirt_target, shirt_weight}, {&trousers, &trousers_target, trousers_weight}}};
  return clothing_similarity(pairs.data(), 2);
}

}  // namespace pfollow
