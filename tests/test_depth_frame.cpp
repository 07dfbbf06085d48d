// Tests for pfollow/depth_frame.hpp: Kinect v1 packed depth ([P2] Sec. 2 and Fig. 2), separate
// depth + body-index frames, per-player masks and statistics, and closest_depth().
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pfollow/depth_frame.hpp"
#include "support/alloc_counter.hpp"

using pfollow::BodyIndexConvention;
using pfollow::ClosestDepth;
using pfollow::ClosestDepthQuery;
using pfollow::ClosestDepthStatus;
using pfollow::DepthConfig;
using pfollow::DepthConfigError;
using pfollow::DepthHistograms;
using pfollow::DepthView;
using pfollow::ImageView;
using pfollow::MutableDepthView;
using pfollow::MutableImageView;
using pfollow::PixelFormat;
using pfollow::PlayerMasks;
using pfollow::PlayerSegmentation;
using pfollow::PlayerSegmentStatus;
using pfollow::PlayerStats;
using pfollow::Rect;

namespace {

constexpr int kPad16 = 5;  // extra uint16 words per row: every frame view is strided
constexpr int kPad8 = 3;   // extra bytes per row of 8-bit images

// A scene: depth in mm and a label 0..7 per pixel (7 = invalid label), row-major, tightly packed.
struct Scene {
  int w = 0;
  int h = 0;
  std::vector<std::uint16_t> depth;
  std::vector<std::uint8_t> label;
  Scene(int width, int height, int background_mm)
      : w(width),
        h(height),
        depth(static_cast<std::size_t>(width * height), static_cast<std::uint16_t>(background_mm)),
        label(static_cast<std::size_t>(width * height), 0) {}
  std::size_t idx(int u, int v) const { return static_cast<std::size_t>(v * w + u); }
  void set(int u, int v, int d, int l) {
    depth[idx(u, v)] = static_cast<std::uint16_t>(d);
    label[idx(u, v)] = static_cast<std::uint8_t>(l);
  }
};

// The scene in all input forms, in strided buffers.
struct Frames {
  int w, h;
  std::vector<std::uint16_t> packed, depth;
  std::vector<std::uint8_t> body_one_based, body_v2;
  explicit Frames(const Scene& s)
      : w(s.w),
        h(s.h),
        packed(static_cast<std::size_t>((s.w + kPad16) * s.h), 0xBEEF),
        depth(packed.size(), 0xBEEF),
        body_one_based(static_cast<std::size_t>((s.w + kPad8) * s.h), 99),
        body_v2(body_one_based.size(), 99) {
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i16 = static_cast<std::size_t>(v * (w + kPad16) + u);
        const std::size_t i8 = static_cast<std::size_t>(v * (w + kPad8) + u);
        const int d = s.depth[s.idx(u, v)];
        const int l = s.label[s.idx(u, v)];
        packed[i16] = static_cast<std::uint16_t>((d << 3) | l);  // Fig. 2 spelled out
        depth[i16] = static_cast<std::uint16_t>(d);
        const bool odd = ((u + v) % 2) != 0;
        body_one_based[i8] = static_cast<std::uint8_t>(l == 7 ? (odd ? 7 : 200) : l);
        body_v2[i8] = static_cast<std::uint8_t>(l == 7 ? (odd ? 6 : 254) : (l == 0 ? 255 : l - 1));
      }
    }
  }
  DepthView packed_view() const {
    return {packed.data(), w, h, static_cast<std::ptrdiff_t>((w + kPad16) * 2)};
  }
  DepthView depth_view() const {
    return {depth.data(), w, h, static_cast<std::ptrdiff_t>((w + kPad16) * 2)};
  }
  ImageView body_view(BodyIndexConvention c) const {
    const auto& b = c == BodyIndexConvention::OneBased ? body_one_based : body_v2;
    return {b.data(), w, h, w + kPad8, PixelFormat::Gray8};
  }
};

// Strided Gray8 output buffers: 6 masks + labels.
struct MaskBuffers {
  int w, h;
  std::vector<std::vector<std::uint8_t>> bufs;
  MaskBuffers(int width, int height)
      : w(width),
        h(height),
        bufs(7, std::vector<std::uint8_t>(static_cast<std::size_t>((width + kPad8) * height), 77)) {
  }
  MutableImageView view(int i) {
    return {bufs[static_cast<std::size_t>(i)].data(), w, h, w + kPad8, PixelFormat::Gray8};
  }
  PlayerMasks masks() {
    PlayerMasks m;
    for (int p = 1; p <= 6; ++p) m.player[static_cast<std::size_t>(p - 1)] = view(p - 1);
    m.labels = view(6);
    return m;
  }
  std::uint8_t mask(int p, int u, int v) const {
    return bufs[static_cast<std::size_t>(p - 1)][static_cast<std::size_t>(v * (w + kPad8) + u)];
  }
  std::uint8_t labels(int u, int v) const {
    return bufs[6][static_cast<std::size_t>(v * (w + kPad8) + u)];
  }
};

// Brute-force reference of one player's statistics (no code shared with the library).
PlayerStats reference_stats(const Scene& s, int p, const DepthConfig& c) {
  PlayerStats r;
  std::vector<int> valid;
  int u0 = s.w, u1 = -1, v0 = s.h, v1 = -1;
  for (int v = 0; v < s.h; ++v) {
    for (int u = 0; u < s.w; ++u) {
      if (s.label[s.idx(u, v)] != p) continue;
      ++r.pixel_count;
      r.sum_u += u;
      r.sum_v += v;
      u0 = std::min(u0, u);
      u1 = std::max(u1, u);
      v0 = std::min(v0, v);
      v1 = std::max(v1, v);
      const int d = s.depth[s.idx(u, v)];
      if (d == 0)
        ++r.no_depth_count;
      else if (d < c.min_depth_mm)
        ++r.too_near_count;
      else if (d > c.max_depth_mm)
        ++r.too_far_count;
      else
        valid.push_back(d);
    }
  }
  if (r.pixel_count > 0) r.bounding_box = {u0, v0, u1 - u0 + 1, v1 - v0 + 1};
  r.valid_depth_count = static_cast<std::int64_t>(valid.size());
  if (!valid.empty()) {
    for (int d : valid) r.sum_depth_mm += d;
    r.min_depth_mm = static_cast<std::uint16_t>(*std::min_element(valid.begin(), valid.end()));
    r.max_depth_mm = static_cast<std::uint16_t>(*std::max_element(valid.begin(), valid.end()));
    const auto k = static_cast<std::ptrdiff_t>((valid.size() - 1) / 2);
    std::nth_element(valid.begin(), valid.begin() + k, valid.end());
    r.median_depth_mm = static_cast<std::uint16_t>(valid[static_cast<std::size_t>(k)]);
  }
  return r;
}

void check_stats_equal(const PlayerStats& a, const PlayerStats& b) {
  CHECK(a.pixel_count == b.pixel_count);
  CHECK(a.valid_depth_count == b.valid_depth_count);
  CHECK(a.no_depth_count == b.no_depth_count);
  CHECK(a.too_near_count == b.too_near_count);
  CHECK(a.too_far_count == b.too_far_count);
  CHECK(a.median_depth_mm == b.median_depth_mm);
  CHECK(a.min_depth_mm == b.min_depth_mm);
  CHECK(a.max_depth_mm == b.max_depth_mm);
  CHECK(a.sum_depth_mm == b.sum_depth_mm);
  CHECK(a.bounding_box == b.bounding_box);
  CHECK(a.sum_u == b.sum_u);
  CHECK(a.sum_v == b.sum_v);
}

void check_segmentation_equal(const PlayerSegmentation& a, const PlayerSegmentation& b) {
  CHECK(a.status == b.status);
  CHECK(a.background_count == b.background_count);
  CHECK(a.invalid_label_count == b.invalid_label_count);
  for (int p = 1; p <= 6; ++p) {
    INFO("player " << p);
    check_stats_equal(a.player(p), b.player(p));
  }
}

void check_against_reference(const Scene& s, const PlayerSegmentation& seg, const DepthConfig& c) {
  REQUIRE(seg.ok());
  std::int64_t background = 0, invalid = 0;
  for (std::uint8_t l : s.label) {
    background += l == 0;
    invalid += l == 7;
  }
  CHECK(seg.background_count == background);
  CHECK(seg.invalid_label_count == invalid);
  for (int p = 1; p <= 6; ++p) {
    INFO("player " << p);
    check_stats_equal(seg.player(p), reference_stats(s, p, c));
  }
}

// Masks and labels must show exactly the scene's labels (7 -> 0), and the padding must be
// untouched.
void check_masks(const Scene& s, const MaskBuffers& m) {
  int wrong = 0;
  for (int v = 0; v < s.h; ++v) {
    for (int u = 0; u < s.w; ++u) {
      const int l = s.label[s.idx(u, v)];
      for (int p = 1; p <= 6; ++p) wrong += m.mask(p, u, v) != (l == p ? 255 : 0);
      wrong += m.labels(u, v) != (l == 7 ? 0 : l);
    }
    for (int u = s.w; u < s.w + kPad8; ++u) {
      for (int p = 1; p <= 6; ++p) wrong += m.mask(p, u, v) != 77;
      wrong += m.labels(u, v) != 77;
    }
  }
  CHECK(wrong == 0);
}

// Brute-force closest depth (raster-order first on ties).
ClosestDepth reference_closest(const Scene& s, const Rect& win, int exclude, const DepthConfig& c) {
  ClosestDepth r;
  int best = std::numeric_limits<int>::max();
  for (int v = win.y; v < win.bottom(); ++v) {
    for (int u = win.x; u < win.right(); ++u) {
      if (exclude != 0 && s.label[s.idx(u, v)] == exclude) {
        ++r.excluded_count;
        continue;
      }
      const int d = s.depth[s.idx(u, v)];
      if (d == 0)
        ++r.no_depth_count;
      else if (d < c.min_depth_mm)
        ++r.too_near_count;
      else if (d > c.max_depth_mm)
        ++r.too_far_count;
      else {
        ++r.valid_count;
        if (d < best) {
          best = d;
          r.u = u;
          r.v = v;
        }
      }
    }
  }
  r.status = r.valid_count > 0 ? ClosestDepthStatus::Ok : ClosestDepthStatus::NoValidDepth;
  r.depth_mm = r.valid_count > 0 ? static_cast<std::uint16_t>(best) : std::uint16_t{0};
  if (r.valid_count == 0) r.u = r.v = -1;
  return r;
}

void check_closest_equal(const ClosestDepth& a, const ClosestDepth& b) {
  CHECK(a.status == b.status);
  CHECK(a.depth_mm == b.depth_mm);
  CHECK(a.u == b.u);
  CHECK(a.v == b.v);
  CHECK(a.valid_count == b.valid_count);
  CHECK(a.no_depth_count == b.no_depth_count);
  CHECK(a.too_near_count == b.too_near_count);
  CHECK(a.too_far_count == b.too_far_count);
  CHECK(a.excluded_count == b.excluded_count);
}

// Closed-form scene (64 x 48, background 3000 mm):
// - player 1: rectangle [10, 21) x [5, 25), depth 1000 + 10 (u - 10) mm: 11 columns x 20 rows;
// - player 2: ellipse centre (40, 24), semi-axes 8 x 6, 2500 mm, column u = 40 no reading (13 px),
//   row v = 24 at 5000 mm (too far; 16 px besides u = 40);
// - invalid label 7 at (2, 3) with 900 mm; a too-near background pixel (500 mm) at (63, 47).
bool in_ellipse(int u, int v) {
  const double du = (u - 40) / 8.0, dv = (v - 24) / 6.0;
  return du * du + dv * dv <= 1.0;
}
Scene closed_form_scene() {
  Scene s(64, 48, 3000);
  for (int v = 5; v < 25; ++v)
    for (int u = 10; u < 21; ++u) s.set(u, v, 1000 + 10 * (u - 10), 1);
  for (int v = 0; v < 48; ++v) {
    for (int u = 0; u < 64; ++u) {
      if (!in_ellipse(u, v)) continue;
      s.set(u, v, u == 40 ? 0 : (v == 24 ? 5000 : 2500), 2);
    }
  }
  s.set(2, 3, 900, 7);
  s.set(63, 47, 500, 0);
  return s;
}

// Random scene: rectangles and ellipses of random players (including the invalid label 7) with
// depths that include 0, too-near and too-far values and a full-range noise.
Scene random_scene(std::mt19937& rng, int w, int h) {
  Scene s(w, h, 0);
  std::uniform_int_distribution<int> any_depth(0, 8191);
  for (auto& d : s.depth) d = static_cast<std::uint16_t>(any_depth(rng));
  std::uniform_int_distribution<int> shapes(0, 9), player(1, 7), ux(0, w - 1), vy(0, h - 1),
      size(1, 20), base(300, 5000), noise(0, 99), spread(0, 300);
  const int n = shapes(rng);
  for (int k = 0; k < n; ++k) {
    const int p = player(rng), cu = ux(rng), cv = vy(rng), a = size(rng), b = size(rng),
              d0 = base(rng);
    const int sp = spread(rng);
    const bool ellipse = (k % 2) == 0;
    for (int v = std::max(0, cv - b); v <= std::min(h - 1, cv + b); ++v) {
      for (int u = std::max(0, cu - a); u <= std::min(w - 1, cu + a); ++u) {
        if (ellipse) {
          const double du = (u - cu) / static_cast<double>(a),
                       dv = (v - cv) / static_cast<double>(b);
          if (du * du + dv * dv > 1.0) continue;
        }
        const int r = noise(rng);
        const int d =
            r < 8 ? 0 : (r < 12 ? any_depth(rng) : std::clamp(d0 + (r * sp) / 100, 0, 8191));
        s.set(u, v, d, p);
      }
    }
  }
  return s;
}

std::unique_ptr<DepthHistograms> make_histograms() {
  auto h = std::make_unique<DepthHistograms>();
  for (auto& b : h->bins)
    std::fill(b.begin(), b.end(), 0xDEADu);  // results must not depend on old content
  return h;
}

}  // namespace

TEST_CASE("Kinect v1 packed pixel bits (paper 2, Fig. 2)", "[depth_frame]") {
  STATIC_REQUIRE(pfollow::kKinectPlayerIndexShift == 3);
  STATIC_REQUIRE(pfollow::kKinectPlayerIndexMask == 7);
  STATIC_REQUIRE(pfollow::packed_depth_mm(static_cast<std::uint16_t>((2345 << 3) | 5)) == 2345);
  STATIC_REQUIRE(pfollow::packed_player_index(static_cast<std::uint16_t>((2345 << 3) | 5)) == 5);
  int wrong = 0;
  for (int w = 0; w <= 0xFFFF; ++w) {
    const auto word = static_cast<std::uint16_t>(w);
    const int d = pfollow::packed_depth_mm(word);
    const int p = pfollow::packed_player_index(word);
    wrong += d != w / 8 || p != w % 8 || pfollow::pack_kinect_depth(d, p) != word;
  }
  CHECK(wrong == 0);
  CHECK(pfollow::pack_kinect_depth(8191, 7) == 0xFFFF);
}

TEST_CASE("Body-index conventions: OpenNI2 one-based and Kinect v2", "[depth_frame]") {
  using pfollow::body_index_player;
  for (int b = 0; b < 256; ++b) {
    INFO("value " << b);
    const auto x = static_cast<std::uint8_t>(b);
    CHECK(body_index_player(x, BodyIndexConvention::OneBased) == (b <= 6 ? b : 7));
    CHECK(body_index_player(x, BodyIndexConvention::KinectV2) ==
          (b == 255 ? 0 : (b <= 5 ? b + 1 : 7)));
  }
  CHECK(std::string(pfollow::to_string(BodyIndexConvention::OneBased)) == "OneBased");
  CHECK(std::string(pfollow::to_string(BodyIndexConvention::KinectV2)) == "KinectV2");
  CHECK(std::string(pfollow::to_string(static_cast<BodyIndexConvention>(9))) == "Unknown");
}

TEST_CASE("DepthView: validity, strided rows, sub-views", "[depth_frame]") {
  std::vector<std::uint16_t> buf(static_cast<std::size_t>(7 * 4));
  for (std::size_t i = 0; i < buf.size(); ++i) buf[i] = static_cast<std::uint16_t>(i);
  const MutableDepthView m{buf.data(), 5, 4, 14};  // 7 words per row, 5 used
  CHECK(m.valid());
  CHECK(*m.at(3, 2) == 2 * 7 + 3);
  CHECK(m.row(3)[0] == 21);
  const DepthView cv = m;  // implicit read-only
  CHECK(cv.at(4, 1) == buf.data() + 11);
  const DepthView s = cv.sub(Rect{3, 1, 10, 10});
  CHECK(s.width == 2);
  CHECK(s.height == 3);
  CHECK(*s.at(0, 0) == 10);
  CHECK(*s.at(1, 2) == 3 * 7 + 4);
  CHECK(cv.sub(Rect{9, 0, 3, 3}).data == nullptr);
  CHECK(cv.sub(Rect{9, 0, 3, 3}).empty());
  CHECK(DepthView::packed(buf.data(), 5, 4).stride == 10);
  CHECK(cv.bounds() == Rect{0, 0, 5, 4});
  CHECK_FALSE(DepthView{}.valid());
  CHECK_FALSE((DepthView{buf.data(), 5, 4, 9}).valid());   // shorter than a row
  CHECK_FALSE((DepthView{buf.data(), 5, 4, 11}).valid());  // odd stride
  CHECK_FALSE((DepthView{buf.data(), 0, 4, 14}).valid());
  CHECK_FALSE((DepthView{buf.data(), 5, -1, 14}).valid());
  CHECK_FALSE((DepthView{nullptr, 5, 4, 14}).valid());
}

TEST_CASE("DepthConfig: defaults, near mode, validation", "[depth_frame]") {
  constexpr DepthConfig d{};
  STATIC_REQUIRE(d.min_depth_mm == 800);
  STATIC_REQUIRE(d.max_depth_mm == 4000);
  STATIC_REQUIRE(d.validate() == DepthConfigError::Ok);
  STATIC_REQUIRE(DepthConfig::near_mode().min_depth_mm == 400);
  STATIC_REQUIRE(DepthConfig::near_mode().max_depth_mm == 3000);
  CHECK(DepthConfig::default_mode().validate() == DepthConfigError::Ok);
  CHECK(DepthConfig::near_mode().validate() == DepthConfigError::Ok);
  CHECK(d.is_valid_depth(800));
  CHECK(d.is_valid_depth(4000));
  CHECK_FALSE(d.is_valid_depth(799));
  CHECK_FALSE(d.is_valid_depth(4001));

  auto with = [](int lo, int hi) {
    DepthConfig c;
    c.min_depth_mm = lo;
    c.max_depth_mm = hi;
    return c;
  };
  CHECK(with(0, 4000).validate() == DepthConfigError::InvalidMinDepth);
  CHECK(with(-5, 4000).validate() == DepthConfigError::InvalidMinDepth);
  CHECK(with(70000, 70001).validate() == DepthConfigError::InvalidMinDepth);
  CHECK(with(900, 899).validate() == DepthConfigError::InvalidMaxDepth);
  CHECK(with(60000, 65536).validate() == DepthConfigError::InvalidMaxDepth);
  CHECK(with(1, 8192).validate() == DepthConfigError::Ok);  // exactly 8192 bins
  CHECK(with(1, 8193).validate() == DepthConfigError::RangeTooWide);
  CHECK(with(1000, 1000).validate() == DepthConfigError::Ok);
  DepthConfig bad_conv;
  bad_conv.body_index = static_cast<BodyIndexConvention>(5);
  CHECK(bad_conv.validate() == DepthConfigError::InvalidBodyIndexConvention);
  CHECK(DepthConfig::create(d).has_value());
  CHECK_FALSE(DepthConfig::create(with(0, 10)).has_value());

  for (auto e :
       {DepthConfigError::Ok, DepthConfigError::InvalidMinDepth, DepthConfigError::InvalidMaxDepth,
        DepthConfigError::RangeTooWide, DepthConfigError::InvalidBodyIndexConvention}) {
    CHECK(std::string(pfollow::to_string(e)) != "Unknown");
  }
  CHECK(std::string(pfollow::to_string(DepthConfigError::RangeTooWide)) == "RangeTooWide");
  CHECK(std::string(pfollow::to_string(static_cast<DepthConfigError>(77))) == "Unknown");
}

TEMPLATE_TEST_CASE("Closed-form scene: player statistics and masks", "[depth_frame]", float,
                   double) {
  const Scene s = closed_form_scene();
  const Frames f(s);
  auto hist = make_histograms();
  MaskBuffers mb(s.w, s.h);
  const DepthConfig c;
  const PlayerSegmentation seg =
      pfollow::segment_players_packed(f.packed_view(), c, *hist, mb.masks());
  REQUIRE(seg.ok());
  CHECK(seg.player_count() == 2);

  const PlayerStats& p1 = seg.player(1);
  CHECK(p1.pixel_count == 220);
  CHECK(p1.valid_depth_count == 220);
  CHECK(p1.median_depth_mm == 1050);  // rank 109 of 11 columns x 20 rows: column 5
  CHECK(p1.min_depth_mm == 1000);
  CHECK(p1.max_depth_mm == 1100);
  CHECK(p1.bounding_box == Rect{10, 5, 11, 20});
  CHECK(p1.template centroid_u<TestType>() == TestType(15));
  CHECK(p1.template centroid_v<TestType>() == TestType(14.5));
  CHECK(p1.template mean_depth_mm<TestType>() == TestType(1050));

  // Ellipse: count by its closed-form row extents |u - 40| <= floor(8 sqrt(1 - (dv / 6)^2)).
  std::int64_t ellipse_px = 0;
  for (int dv = -6; dv <= 6; ++dv) {
    const int half =
        static_cast<int>(std::floor(8.0 * std::sqrt(1.0 - (dv / 6.0) * (dv / 6.0)) + 1e-12));
    ellipse_px += 2 * half + 1;
  }
  const PlayerStats& p2 = seg.player(2);
  CHECK(p2.pixel_count == ellipse_px);
  CHECK(p2.no_depth_count == 13);
  CHECK(p2.too_far_count == 16);
  CHECK(p2.too_near_count == 0);
  CHECK(p2.valid_depth_count == ellipse_px - 29);
  CHECK(p2.median_depth_mm == 2500);
  CHECK(p2.min_depth_mm == 2500);
  CHECK(p2.max_depth_mm == 2500);  // the 5000 mm row is never averaged in
  CHECK(p2.template mean_depth_mm<TestType>() == TestType(2500));
  CHECK(p2.bounding_box == Rect{32, 18, 17, 13});
  CHECK(p2.template centroid_u<TestType>() == TestType(40));  // symmetric, holes included
  CHECK(p2.template centroid_v<TestType>() == TestType(24));

  for (int p = 3; p <= 6; ++p) {
    const PlayerStats& q = seg.player(p);
    CHECK_FALSE(q.present());
    CHECK(q.bounding_box.empty());
    CHECK(std::isnan(q.template centroid_u<TestType>()));
    CHECK(std::isnan(q.template centroid_v<TestType>()));
    CHECK(std::isnan(q.template mean_depth_mm<TestType>()));
    CHECK(q.median_depth_mm == 0);
  }
  CHECK(seg.invalid_label_count == 1);
  CHECK(seg.background_count == 64 * 48 - 220 - ellipse_px - 1);
  check_masks(s, mb);
  CHECK(mb.mask(1, 10, 5) == 255);
  CHECK(mb.mask(1, 9, 5) == 0);
  CHECK(mb.labels(40, 24) == 2);
  CHECK(mb.labels(2, 3) == 0);  // invalid label -> 0
}

TEST_CASE("Closed-form scene: closest depth with and without the target", "[depth_frame]") {
  const Scene s = closed_form_scene();
  const Frames f(s);
  const DepthConfig c;
  const DepthView pv = f.packed_view();

  // Whole frame: the invalid-label pixel (900 mm) is a depth reading; the 500 mm pixel is too near.
  ClosestDepth all = pfollow::closest_depth_packed(pv, ClosestDepthQuery{}, c);
  REQUIRE(all.ok());
  CHECK(all.depth_mm == 900);
  CHECK(all.u == 2);
  CHECK(all.v == 3);
  CHECK(all.window == Rect{0, 0, 64, 48});
  CHECK(all.too_near_count == 1);
  CHECK(all.no_depth_count == 13);
  CHECK(all.too_far_count == 16);
  // Label 7 is never "the excluded player".
  CHECK(
      pfollow::closest_depth_packed(pv, ClosestDepthQuery{0, 1 << 30, 0, 1 << 30, 1}, c).depth_mm ==
      900);

  // Columns of player 1: its nearest column is u = 10, first row 5 (raster order tie-break).
  ClosestDepth cols = pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(10, 21), c);
  REQUIRE(cols.ok());
  CHECK(cols.depth_mm == 1000);
  CHECK(cols.u == 10);
  CHECK(cols.v == 5);
  CHECK(cols.valid_count == 11 * 48);
  // Excluding player 1 (the target): the background above it at (10, 0).
  ClosestDepth ex = pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(10, 21, 1), c);
  REQUIRE(ex.ok());
  CHECK(ex.depth_mm == 3000);
  CHECK(ex.u == 10);
  CHECK(ex.v == 0);
  CHECK(ex.excluded_count == 220);
  CHECK(ex.valid_count == 11 * 48 - 220);
  // Row range: rows [10, 12) of columns [30, 50) - the ellipse at 2500 mm, first at u = 33 or so.
  ClosestDepth rows = pfollow::closest_depth_packed(pv, ClosestDepthQuery{30, 50, 10, 20, 0}, c);
  REQUIRE(rows.ok());
  CHECK(rows.window == Rect{30, 10, 20, 10});
  CHECK(rows.depth_mm == 2500);
  // Row 18 (dv = -6) holds only u = 40, which has no reading; row 19 (dv = -5) spans
  // |u - 40| <= floor(8 sqrt(11) / 6) = 4, so the first valid pixel is (36, 19).
  CHECK(rows.u == 36);
  CHECK(rows.v == 19);
  CHECK(rows.no_depth_count == 2);
}

TEST_CASE("Random packed frames vs brute force; all input forms agree", "[depth_frame]") {
  const std::uint32_t seed = 20240603u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  auto hist = make_histograms();  // one workspace reused across all frames
  std::uniform_int_distribution<int> dim(1, 70);
  const DepthConfig configs[] = {DepthConfig::default_mode(), DepthConfig::near_mode(),
                                 DepthConfig{1, 8191, {}}};
  std::int64_t players_with_depth = 0, invalid_labels = 0, even_medians = 0;
  for (int trial = 0; trial < 60; ++trial) {
    INFO("trial " << trial);
    const int w = dim(rng), h = dim(rng);
    const Scene s = random_scene(rng, w, h);
    const Frames f(s);
    DepthConfig c = configs[trial % 3];

    MaskBuffers mp(w, h);
    const PlayerSegmentation packed =
        pfollow::segment_players_packed(f.packed_view(), c, *hist, mp.masks());
    check_against_reference(s, packed, c);
    check_masks(s, mp);
    invalid_labels += packed.invalid_label_count;
    for (const PlayerStats& ps : packed.players) {
      players_with_depth +=
          ps.valid_depth_count > 0 && ps.too_near_count + ps.too_far_count + ps.no_depth_count > 0;
      even_medians += ps.valid_depth_count > 0 && ps.valid_depth_count % 2 == 0;
    }

    for (auto conv : {BodyIndexConvention::OneBased, BodyIndexConvention::KinectV2}) {
      INFO("convention " << pfollow::to_string(conv));
      c.body_index = conv;
      MaskBuffers ms(w, h);
      const PlayerSegmentation sep =
          pfollow::segment_players(f.depth_view(), f.body_view(conv), c, *hist, ms.masks());
      check_segmentation_equal(sep, packed);
      CHECK(ms.bufs == mp.bufs);
    }

    // Random windows (some partly outside, some empty) with and without an excluded player.
    std::uniform_int_distribution<int> cu(-10, w + 10), cv(-10, h + 10), ex(0, 6);
    for (int q = 0; q < 10; ++q) {
      int u0 = cu(rng), u1 = cu(rng), v0 = cv(rng), v1 = cv(rng);
      if (u0 > u1) std::swap(u0, u1);
      if (v0 > v1) std::swap(v0, v1);
      const ClosestDepthQuery query = (q % 3 == 0) ? ClosestDepthQuery::columns(u0, u1, ex(rng))
                                                   : ClosestDepthQuery{u0, u1, v0, v1, ex(rng)};
      INFO("query u [" << query.u0 << ", " << query.u1 << ") v [" << query.v0 << ", " << query.v1
                       << ") exclude " << query.exclude_player);
      const Rect win = pfollow::intersect(
          Rect{query.u0, query.v0, query.u1 - query.u0,
               static_cast<int>(std::min<long long>(query.v1, 1 << 20) - query.v0)},
          Rect{0, 0, w, h});
      const ClosestDepth a = pfollow::closest_depth_packed(f.packed_view(), query, c);
      const ClosestDepth b =
          pfollow::closest_depth(f.depth_view(), query, c, f.body_view(c.body_index));
      if (win.empty()) {
        CHECK(a.status == ClosestDepthStatus::EmptyRange);
        CHECK(b.status == ClosestDepthStatus::EmptyRange);
        continue;
      }
      const ClosestDepth r = reference_closest(s, win, query.exclude_player, c);
      check_closest_equal(a, r);
      check_closest_equal(b, r);
      CHECK(a.window == win);
      CHECK(b.window == win);
    }
  }
  // The random scenes exercise what they are meant to (players with mixed depths, label 7, even
  // counts).
  CHECK(players_with_depth >= 30);
  CHECK(invalid_labels > 0);
  CHECK(even_medians >= 10);
}

TEST_CASE("Valid range edges, near mode and depths beyond 13 bits (separate form)",
          "[depth_frame]") {
  // One row, player 1 everywhere: depths 0, 399, 400, 799, 800, 3000, 4000, 4001.
  Scene s(8, 1, 0);
  const int depths[] = {0, 399, 400, 799, 800, 3000, 4000, 4001};
  for (int u = 0; u < 8; ++u) s.set(u, 0, depths[u], 1);
  const Frames f(s);
  auto hist = make_histograms();

  const PlayerStats d =
      pfollow::segment_players_packed(f.packed_view(), DepthConfig{}, *hist).player(1);
  CHECK(d.pixel_count == 8);
  CHECK(d.no_depth_count == 1);
  CHECK(d.too_near_count == 3);
  CHECK(d.too_far_count == 1);
  CHECK(d.valid_depth_count == 3);
  CHECK(d.min_depth_mm == 800);  // inclusive bounds
  CHECK(d.max_depth_mm == 4000);
  CHECK(d.median_depth_mm == 3000);
  CHECK(d.sum_depth_mm == 7800);

  const PlayerStats n =
      pfollow::segment_players_packed(f.packed_view(), DepthConfig::near_mode(), *hist).player(1);
  CHECK(n.too_near_count == 1);
  CHECK(n.too_far_count == 2);
  CHECK(n.valid_depth_count == 4);
  CHECK(n.min_depth_mm == 400);
  CHECK(n.max_depth_mm == 3000);
  CHECK(n.median_depth_mm == 799);  // lower median of {400, 799, 800, 3000}

  CHECK(pfollow::closest_depth_packed(f.packed_view(), {}, DepthConfig{}).depth_mm == 800);
  CHECK(pfollow::closest_depth_packed(f.packed_view(), {}, DepthConfig::near_mode()).depth_mm ==
        400);
  CHECK(pfollow::closest_depth_packed(f.packed_view(), {}, DepthConfig{}).too_near_count == 3);

  // Separate form, depths up to 65535 mm, a range of exactly 8192 bins at the top.
  std::vector<std::uint16_t> depth = {65535, 57344, 57343, 60000, 60000, 0};
  std::vector<std::uint8_t> body = {1, 1, 1, 1, 2, 1};
  const DepthConfig wide{57344, 65535, BodyIndexConvention::OneBased};
  REQUIRE(wide.validate() == DepthConfigError::Ok);
  const PlayerSegmentation seg = pfollow::segment_players(
      DepthView::packed(depth.data(), 6, 1),
      ImageView::packed(body.data(), 6, 1, PixelFormat::Gray8), wide, *hist);
  REQUIRE(seg.ok());
  CHECK(seg.player(1).valid_depth_count == 3);
  CHECK(seg.player(1).too_near_count == 1);
  CHECK(seg.player(1).median_depth_mm == 60000);
  CHECK(seg.player(1).max_depth_mm == 65535);
  CHECK(seg.player(1).min_depth_mm == 57344);
  CHECK(seg.player(2).median_depth_mm == 60000);
}

TEST_CASE("Player with only invalid depths: silhouette kept, depth fields zero", "[depth_frame]") {
  Scene s(6, 4, 2000);
  for (int u = 1; u < 4; ++u) s.set(u, 2, u == 1 ? 0 : 9, 3);  // 0 and too near
  const Frames f(s);
  auto hist = make_histograms();
  const PlayerSegmentation seg =
      pfollow::segment_players_packed(f.packed_view(), DepthConfig{}, *hist);
  const PlayerStats& p = seg.player(3);
  CHECK(p.pixel_count == 3);
  CHECK(p.valid_depth_count == 0);
  CHECK(p.bounding_box == Rect{1, 2, 3, 1});
  CHECK(p.centroid_u() == 2.0);
  CHECK(p.median_depth_mm == 0);
  CHECK(p.min_depth_mm == 0);
  CHECK(p.max_depth_mm == 0);
  CHECK(std::isnan(p.mean_depth_mm()));
  // All pixels of the window excluded or invalid -> NoValidDepth with counts.
  const ClosestDepth r = pfollow::closest_depth_packed(
      f.packed_view(), ClosestDepthQuery{1, 4, 2, 3, 0}, DepthConfig{});
  CHECK(r.status == ClosestDepthStatus::NoValidDepth);
  CHECK(r.u == -1);
  CHECK(r.depth_mm == 0);
  CHECK(r.no_depth_count == 1);
  CHECK(r.too_near_count == 2);
  CHECK(r.window == Rect{1, 2, 3, 1});
  const ClosestDepth e = pfollow::closest_depth_packed(
      f.packed_view(), ClosestDepthQuery{1, 4, 2, 3, 3}, DepthConfig{});
  CHECK(e.status == ClosestDepthStatus::NoValidDepth);
  CHECK(e.excluded_count == 3);
}

TEST_CASE("Bad inputs give their documented statuses and write nothing", "[depth_frame]") {
  const Scene s = closed_form_scene();
  const Frames f(s);
  auto hist = make_histograms();
  const DepthConfig c;
  DepthConfig bad_config;
  bad_config.min_depth_mm = 0;

  CHECK(pfollow::segment_players_packed(f.packed_view(), bad_config, *hist).status ==
        PlayerSegmentStatus::InvalidConfig);
  CHECK(pfollow::segment_players_packed(DepthView{}, c, *hist).status ==
        PlayerSegmentStatus::InvalidDepth);
  CHECK(pfollow::segment_players_packed(DepthView{}, bad_config, *hist).status ==
        PlayerSegmentStatus::InvalidConfig);
  const ImageView body = f.body_view(BodyIndexConvention::OneBased);
  CHECK(pfollow::segment_players(DepthView{}, body, c, *hist).status ==
        PlayerSegmentStatus::InvalidDepth);
  CHECK(pfollow::segment_players(f.depth_view(), ImageView{}, c, *hist).status ==
        PlayerSegmentStatus::InvalidBodyIndex);
  ImageView small = body;
  small.width -= 1;
  CHECK(pfollow::segment_players(f.depth_view(), small, c, *hist).status ==
        PlayerSegmentStatus::InvalidBodyIndex);
  std::vector<std::uint8_t> rgb(static_cast<std::size_t>(64 * 48 * 3));
  CHECK(pfollow::segment_players(f.depth_view(),
                                 ImageView::packed(rgb.data(), 64, 48, PixelFormat::Rgb8), c, *hist)
            .status == PlayerSegmentStatus::InvalidBodyIndex);

  // Masks: a wrong size or format in any slot -> InvalidMask, and no buffer is touched.
  MaskBuffers mb(64, 48);
  PlayerMasks m = mb.masks();
  m.player[4].height = 47;
  const PlayerSegmentation bad_mask = pfollow::segment_players_packed(f.packed_view(), c, *hist, m);
  CHECK(bad_mask.status == PlayerSegmentStatus::InvalidMask);
  CHECK_FALSE(bad_mask.ok());
  CHECK(bad_mask.player(1).pixel_count == 0);
  m = mb.masks();
  m.labels.format = PixelFormat::Bgr8;
  CHECK(pfollow::segment_players_packed(f.packed_view(), c, *hist, m).status ==
        PlayerSegmentStatus::InvalidMask);
  m = mb.masks();
  m.player[0].stride = 10;  // shorter than a row
  CHECK(pfollow::segment_players(f.depth_view(), body, c, *hist, m).status ==
        PlayerSegmentStatus::InvalidMask);
  bool untouched = true;
  for (const auto& b : mb.bufs)
    untouched =
        untouched && std::all_of(b.begin(), b.end(), [](std::uint8_t x) { return x == 77; });
  CHECK(untouched);
  // Only some masks requested: the others stay untouched.
  PlayerMasks only2;
  only2.player[1] = mb.view(1);
  REQUIRE(pfollow::segment_players_packed(f.packed_view(), c, *hist, only2).ok());
  CHECK(std::count(mb.bufs[1].begin(), mb.bufs[1].end(), 255) ==
        s.label.end() - s.label.begin() -
            std::count_if(s.label.begin(), s.label.end(), [](std::uint8_t l) { return l != 2; }));
  CHECK(std::all_of(mb.bufs[0].begin(), mb.bufs[0].end(), [](std::uint8_t x) { return x == 77; }));

  // closest_depth statuses, in their documented order.
  const DepthView pv = f.packed_view();
  CHECK(pfollow::closest_depth_packed(pv, {}, bad_config).status ==
        ClosestDepthStatus::InvalidConfig);
  CHECK(pfollow::closest_depth_packed(DepthView{}, {}, c).status ==
        ClosestDepthStatus::InvalidView);
  CHECK(pfollow::closest_depth_packed(DepthView{pv.data, 64, 48, 127}, {}, c).status ==
        ClosestDepthStatus::InvalidView);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(0, 10, 7), c).status ==
        ClosestDepthStatus::InvalidQuery);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(0, 10, -1), c).status ==
        ClosestDepthStatus::InvalidQuery);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(5, 5), c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(6, 5), c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(64, 100), c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(-9, 0), c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery{0, 10, 48, 60, 0}, c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery{0, 10, 3, 3, 0}, c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::rect(Rect{3, 3, 0, 5}), c).status ==
        ClosestDepthStatus::EmptyRange);
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::rect(Rect{3, 3, 2, 2}), c).window ==
        Rect{3, 3, 2, 2});
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::columns(5, 5), c).window.empty());
  // Rectangles at the int range's ends: no overflow in rect() (x + width = 2147483700).
  CHECK(pfollow::closest_depth_packed(pv, ClosestDepthQuery::rect(Rect{2147483600, 0, 100, 4}), c)
            .status == ClosestDepthStatus::EmptyRange);
  CHECK(
      pfollow::closest_depth_packed(
          pv, ClosestDepthQuery::rect(Rect{-2147483600, 0, std::numeric_limits<int>::max(), 4}), c)
          .window == Rect{0, 0, 47, 4});
  CHECK(pfollow::closest_depth_packed(
            pv, ClosestDepthQuery::rect(Rect{std::numeric_limits<int>::min(), 0, -1, 4}), c)
            .status == ClosestDepthStatus::EmptyRange);
  // Separate form: a body index is needed only to exclude a player.
  const DepthView dv = f.depth_view();
  CHECK(pfollow::closest_depth(dv, ClosestDepthQuery::columns(10, 21, 1), c).status ==
        ClosestDepthStatus::InvalidBodyIndex);
  CHECK(pfollow::closest_depth(dv, ClosestDepthQuery::columns(10, 21, 1), c, small).status ==
        ClosestDepthStatus::InvalidBodyIndex);
  CHECK(pfollow::closest_depth(dv, ClosestDepthQuery::columns(5, 5, 1), c).status ==
        ClosestDepthStatus::InvalidBodyIndex);
  const ClosestDepth no_labels = pfollow::closest_depth(dv, ClosestDepthQuery::columns(10, 21), c);
  REQUIRE(no_labels.ok());
  CHECK(no_labels.depth_mm == 1000);
  CHECK(pfollow::closest_depth(dv, ClosestDepthQuery::columns(10, 21, 1), c, body).depth_mm ==
        3000);
  // All zero depth -> NoValidDepth.
  std::vector<std::uint16_t> zeros(16, 0);
  const ClosestDepth z = pfollow::closest_depth(DepthView::packed(zeros.data(), 4, 4), {}, c);
  CHECK(z.status == ClosestDepthStatus::NoValidDepth);
  CHECK(z.no_depth_count == 16);
  CHECK(z.window == Rect{0, 0, 4, 4});

  for (auto st : {PlayerSegmentStatus::Ok, PlayerSegmentStatus::InvalidConfig,
                  PlayerSegmentStatus::InvalidDepth, PlayerSegmentStatus::InvalidBodyIndex,
                  PlayerSegmentStatus::InvalidMask}) {
    CHECK(std::string(pfollow::to_string(st)) != "Unknown");
  }
  for (auto st :
       {ClosestDepthStatus::Ok, ClosestDepthStatus::InvalidConfig, ClosestDepthStatus::InvalidView,
        ClosestDepthStatus::InvalidBodyIndex, ClosestDepthStatus::InvalidQuery,
        ClosestDepthStatus::EmptyRange, ClosestDepthStatus::NoValidDepth}) {
    CHECK(std::string(pfollow::to_string(st)) != "Unknown");
  }
  CHECK(std::string(pfollow::to_string(ClosestDepthStatus::NoValidDepth)) == "NoValidDepth");
  CHECK(std::string(pfollow::to_string(static_cast<PlayerSegmentStatus>(50))) == "Unknown");
  CHECK(std::string(pfollow::to_string(static_cast<ClosestDepthStatus>(50))) == "Unknown");
}

TEST_CASE("Sub-views: statistics in sub-view coordinates", "[depth_frame]") {
  const Scene s = closed_form_scene();
  const Frames f(s);
  auto hist = make_histograms();
  const DepthView sub = f.packed_view().sub(Rect{8, 4, 20, 30});
  const PlayerSegmentation seg = pfollow::segment_players_packed(sub, DepthConfig{}, *hist);
  REQUIRE(seg.ok());
  CHECK(seg.player(1).bounding_box == Rect{2, 1, 11, 20});
  CHECK(seg.player(1).median_depth_mm == 1050);
  CHECK(seg.player_count() == 1);
  const ClosestDepth c = pfollow::closest_depth_packed(sub, {}, DepthConfig{});
  CHECK(c.depth_mm == 1000);
  CHECK(c.u == 2);
  CHECK(c.v == 1);
}

TEST_CASE("No allocation per frame", "[depth_frame]") {
  std::mt19937 rng(7u);
  UNSCOPED_INFO("seed 7");
  const Scene s = random_scene(rng, 64, 48);
  const Frames f(s);
  auto hist = make_histograms();
  MaskBuffers mb(64, 48);
  const PlayerMasks masks = mb.masks();
  DepthConfig c;
  c.body_index = BodyIndexConvention::OneBased;
  const ImageView body = f.body_view(c.body_index);
  pfollow::test::AllocationCounter counter;
  std::int64_t sink = 0;
  for (int i = 0; i < 3; ++i) {
    sink += pfollow::segment_players_packed(f.packed_view(), c, *hist, masks).background_count;
    sink += pfollow::segment_players(f.depth_view(), body, c, *hist, masks).invalid_label_count;
    sink += pfollow::closest_depth_packed(f.packed_view(), ClosestDepthQuery::columns(5, 40, 1), c)
                .valid_count;
    sink += pfollow::closest_depth(f.depth_view(), ClosestDepthQuery::columns(5, 40, 2), c, body)
                .valid_count;
  }
  CHECK(counter.allocations() == 0);
  CHECK(sink > 0);
}

// ---- every SIMD path of the packed decode against the reference
// -----------------------------------

namespace {

struct PackedKernel {
  const char* name;
  pfollow::detail::PackedSegmentKernel fn;
};

// Kernel K through segment_packed_with(), the way tests and benchmarks pick a kernel.
template <pfollow::SimdKernel K>
pfollow::PlayerSegmentation packed_with(const pfollow::DepthView& packed, const DepthConfig& c,
                                        pfollow::DepthHistograms& hist,
                                        const PlayerMasks& masks) noexcept {
  return pfollow::detail::segment_packed_with(K, packed, c, hist, masks);
}

// Every packed-form kernel this build compiled and this CPU runs, the reference first, then the
// library's choice.
std::vector<PackedKernel> packed_kernels() {
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  std::vector<PackedKernel> k{{"Scalar", &pfollow::detail::segment_packed_scalar}};
  if (pfollow::kernel_available(KernelFamily::Depth, SimdKernel::Avx2))
    k.push_back({"Avx2", &packed_with<SimdKernel::Avx2>});
  if (pfollow::kernel_available(KernelFamily::Depth, SimdKernel::Avx512Bw))
    k.push_back({"Avx512Bw", &packed_with<SimdKernel::Avx512Bw>});
  if (pfollow::kernel_available(KernelFamily::Depth, SimdKernel::Neon))
    k.push_back({"Neon", &packed_with<SimdKernel::Neon>});
  k.push_back({"segment_packed (the library's choice)", &pfollow::detail::segment_packed});
  return k;
}

}  // namespace

TEST_CASE(
    "Packed decode: every SIMD path equals the brute force on widths 1..70, padded strides, all "
    "masks",
    "[depth_frame]") {
  const std::uint32_t seed = 20261215u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  auto hist = make_histograms();
  const auto kernels = packed_kernels();
  for (const auto& k : kernels) UNSCOPED_INFO("kernel " << k.name);
  CHECK(kernels.size() >= 2);
  std::uniform_int_distribution<int> height(1, 5), pick(0, 9);
  const DepthConfig configs[] = {DepthConfig::default_mode(), DepthConfig::near_mode(),
                                 DepthConfig{1, 8191, {}}, DepthConfig{7000, 15191, {}},
                                 DepthConfig{1000, 1000, {}}};
  std::int64_t player_pixels = 0;
  for (int trial = 0; trial < 420; ++trial) {
    const int w = 1 + trial % 70;  // every width 1..70, six times
    const int h = height(rng);
    Scene s = random_scene(rng, w, h);
    if (trial % 3 == 0) {  // dense: every pixel a random label, so every block has players
      std::uniform_int_distribution<int> label(0, 7);
      for (auto& l : s.label) l = static_cast<std::uint8_t>(label(rng));
    }
    const Frames f(s);
    const DepthConfig c = configs[trial % 5];
    REQUIRE(c.validate() == DepthConfigError::Ok);  // the kernels take validated configs
    INFO("trial " << trial << " size " << w << "x" << h << " depth range " << c.min_depth_mm << "-"
                  << c.max_depth_mm);
    for (const auto& k : kernels) {
      INFO("kernel " << k.name);
      MaskBuffers mb(w, h);
      PlayerMasks masks = mb.masks();
      if (pick(rng) < 3)
        masks.player[static_cast<std::size_t>(pick(rng) % 6)] = {};  // some masks absent
      if (pick(rng) < 3) masks.labels = {};
      const PlayerSegmentation seg = k.fn(f.packed_view(), c, *hist, masks);
      REQUIRE(seg.ok());
      check_against_reference(s, seg, c);
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) {
          const int l = s.label[s.idx(u, v)];
          for (int p = 1; p <= 6; ++p) {
            if (masks.player[static_cast<std::size_t>(p - 1)].data == nullptr) continue;
            CHECK(mb.mask(p, u, v) == (l == p ? 255 : 0));
          }
          if (masks.labels.data != nullptr) CHECK(mb.labels(u, v) == (l == 7 ? 0 : l));
        }
        // Padding bytes after each row stay untouched.
        for (int i = 0; i < 7; ++i)
          for (int pad = 0; pad < kPad8; ++pad)
            CHECK(mb.bufs[static_cast<std::size_t>(i)]
                         [static_cast<std::size_t>(v * (w + kPad8) + w + pad)] == 77);
      }
      if (k.fn == kernels.front().fn)
        for (const PlayerStats& ps : seg.players) player_pixels += ps.pixel_count;
    }
  }
  CHECK(player_pixels > 10000);
}

TEST_CASE("Packed decode: every SIMD path rejects bad masks like the reference", "[depth_frame]") {
  Scene s(20, 3, 1500);
  s.set(4, 1, 1200, 2);
  const Frames f(s);
  auto hist = make_histograms();
  std::vector<std::uint8_t> small(10 * 3, 0);
  PlayerMasks bad;
  bad.player[3] = MutableImageView{small.data(), 10, 3, 10, PixelFormat::Gray8};
  for (const auto& k : packed_kernels()) {
    INFO("kernel " << k.name);
    CHECK(k.fn(f.packed_view(), DepthConfig{}, *hist, bad).status ==
          PlayerSegmentStatus::InvalidMask);
    const PlayerSegmentation ok = k.fn(f.packed_view(), DepthConfig{}, *hist, PlayerMasks{});
    REQUIRE(ok.ok());
    CHECK(ok.player(2).pixel_count == 1);
    CHECK(ok.player(2).median_depth_mm == 1200);
    CHECK(ok.background_count == 59);
  }
}

// Scenes made of runs: each row a sequence of segments (1..90 pixels) of one label and one depth
// drawn from a few values at and beside the range limits, so that runs of equal depths cross
// block and row boundaries, switch player at the same depth and are cut by invalid depths.
Scene run_scene(std::mt19937& rng, int w, int h, const DepthConfig& c) {
  Scene s(w, h, 0);
  const int lo = c.min_depth_mm, hi = std::min(c.max_depth_mm, 8191);
  const int depths[] = {
      0,  std::max(lo - 1, 0),    lo,  std::min(lo + 1, 8191), (lo + hi) / 2, hi - 1,
      hi, std::min(hi + 1, 8191), 8191};
  std::uniform_int_distribution<int> seg_len(1, 90), label(0, 7), depth_pick(0, 8), keep(0, 3);
  int l = 1, d = lo;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w;) {
      const int n = seg_len(rng);
      const int k = keep(rng);  // 0: new label and depth, 1: new label, 2: new depth, 3: both kept
      if (k == 0 || k == 1) l = label(rng);
      if (k == 0 || k == 2) d = depths[depth_pick(rng)];
      for (int i = 0; i < n && u < w; ++i, ++u) s.set(u, v, d, l);
    }
  }
  return s;
}

TEST_CASE(
    "Packed decode: runs of equal depths (long runs, every player, range limits) in every kernel",
    "[depth_frame]") {
  const std::uint32_t seed = 20261225u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  auto hist = make_histograms();
  const auto kernels = packed_kernels();
  const DepthConfig configs[] = {DepthConfig::default_mode(), DepthConfig{1, 8191, {}},
                                 DepthConfig{1000, 1000, {}}, DepthConfig{7000, 15191, {}}};
  std::uniform_int_distribution<int> width(1, 200), height(1, 6);
  for (int trial = 0; trial < 240; ++trial) {
    const DepthConfig c = configs[trial % 4];
    const int w = width(rng);
    const int h = height(rng);
    const Scene s = run_scene(rng, w, h, c);
    const Frames f(s);
    INFO("trial " << trial << " size " << w << "x" << h << " depth range " << c.min_depth_mm << "-"
                  << c.max_depth_mm);
    for (const auto& k : kernels) {
      INFO("kernel " << k.name);
      check_against_reference(s, k.fn(f.packed_view(), c, *hist, PlayerMasks{}), c);
    }
  }
  // One depth everywhere: one player over the whole frame, then all six players side by side
  // (the same depth, six bins), at both range limits.
  for (const int d : {800, 4000, 2345}) {
    Scene one(173, 9, d);
    for (auto& l : one.label) l = 3;
    Scene six(173, 9, d);
    for (int v = 0; v < six.h; ++v)
      for (int u = 0; u < six.w; ++u)
        six.label[six.idx(u, v)] = static_cast<std::uint8_t>(1 + (u * 6) / six.w);
    for (const Scene* s : {&one, &six}) {
      const Frames f(*s);
      for (const auto& k : kernels) {
        INFO("kernel " << k.name << " depth " << d);
        const PlayerSegmentation seg = k.fn(f.packed_view(), DepthConfig{}, *hist, PlayerMasks{});
        check_against_reference(*s, seg, DepthConfig{});
        CHECK(seg.player(s == &one ? 3 : 6).median_depth_mm == d);
      }
    }
  }
}

namespace {

struct ClosestKernel {
  const char* name;
  pfollow::detail::PackedClosestKernel fn;
};

template <pfollow::SimdKernel K>
ClosestDepth closest_with(const pfollow::DepthView& packed, const Rect& w, int exclude,
                          const DepthConfig& c) noexcept {
  return pfollow::detail::closest_packed_with(K, packed, w, exclude, c);
}

// Every packed closest-depth kernel this build compiled and this CPU runs, the reference first.
std::vector<ClosestKernel> closest_kernels() {
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  std::vector<ClosestKernel> k{{"Scalar", &pfollow::detail::closest_packed_scalar}};
  if (pfollow::kernel_available(KernelFamily::Depth, SimdKernel::Avx2))
    k.push_back({"Avx2", &closest_with<SimdKernel::Avx2>});
  if (pfollow::kernel_available(KernelFamily::Depth, SimdKernel::Avx512Bw))
    k.push_back({"Avx512Bw", &closest_with<SimdKernel::Avx512Bw>});
  k.push_back({"closest_packed (the library's choice)", &pfollow::detail::closest_packed});
  return k;
}

}  // namespace

TEST_CASE(
    "Packed closest depth: every SIMD path equals the brute force (any window, ties, exclusion)",
    "[depth_frame]") {
  const std::uint32_t seed = 20261226u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  const auto kernels = closest_kernels();
  for (const auto& k : kernels) UNSCOPED_INFO("kernel " << k.name);
  CHECK(kernels.size() >= 2);
  const DepthConfig configs[] = {DepthConfig::default_mode(), DepthConfig{1, 8191, {}},
                                 DepthConfig{1000, 1000, {}}, DepthConfig{7000, 15191, {}}};
  std::uniform_int_distribution<int> width(1, 150), height(1, 6), ex(0, 6);
  int found = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const DepthConfig c = configs[trial % 4];
    const int w = width(rng);
    const int h = height(rng);
    // Run scenes have many equal depths (ties: the first in raster order wins).
    const Scene s = trial % 2 == 0 ? random_scene(rng, w, h) : run_scene(rng, w, h, c);
    const Frames f(s);
    std::uniform_int_distribution<int> cu(0, w - 1), cv(0, h - 1);
    for (int q = 0; q < 6; ++q) {
      int u0 = cu(rng), u1 = cu(rng), v0 = cv(rng), v1 = cv(rng);
      if (u0 > u1) std::swap(u0, u1);
      if (v0 > v1) std::swap(v0, v1);
      const Rect win = q == 0 ? Rect{0, 0, w, h} : Rect{u0, v0, u1 - u0 + 1, v1 - v0 + 1};
      const int exclude = ex(rng);
      INFO("trial " << trial << " size " << w << "x" << h << " window " << win.x << "," << win.y
                    << " " << win.width << "x" << win.height << " exclude " << exclude);
      const ClosestDepth r = reference_closest(s, win, exclude, c);
      found += r.ok();
      for (const auto& k : kernels) {
        INFO("kernel " << k.name);
        const ClosestDepth a = k.fn(f.packed_view(), win, exclude, c);
        check_closest_equal(a, r);
        CHECK(a.window == win);
      }
    }
  }
  CHECK(found > 300);
}
