// Fuzz target: depth decoding (pfollow/depth_frame.hpp): player segmentation of packed and
// separate frames and the closest-depth queries with windows anywhere in the int range.
// Invariants: an Ok closest depth lies in the valid range, inside the window, inside the image;
// the library's packed segmentation and closest depth (its SIMD kernel) equal the scalar
// references.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "fuzz/fuzz_input.hpp"
#include "pfollow/depth_frame.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pfollow;
  using fuzz::require;
  fuzz::FuzzInput in(data, size);
  const int w = in.int_in(1, 64), h = in.int_in(1, 32);
  const int pad = in.int_in(0, 3);
  const std::size_t stride_words = static_cast<std::size_t>(w + pad);
  std::vector<std::uint16_t> depth(stride_words * static_cast<std::size_t>(h));
  std::vector<std::uint8_t> body(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (std::size_t k = 0; k < depth.size(); ++k) depth[k] = in.bits<std::uint16_t>();
  for (std::size_t k = 0; k < body.size(); ++k) body[k] = in.byte();
  const DepthView dv{depth.data(), w, h, static_cast<std::ptrdiff_t>(stride_words * 2)};
  const ImageView bv{body.data(), w, h, w, PixelFormat::Gray8};
  DepthConfig cfg;
  if (in.byte() % 2) {
    cfg.min_depth_mm = in.int_in(-5, 70000);
    cfg.max_depth_mm = in.int_in(-5, 70000);
    cfg.body_index = static_cast<BodyIndexConvention>(in.byte() % 3);
  }
  static std::unique_ptr<DepthHistograms> hist = std::make_unique<DepthHistograms>();
  std::vector<std::uint8_t> labels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  PlayerMasks masks;
  if (in.byte() % 2)
    masks.labels = MutableImageView::packed(labels.data(), w, h, PixelFormat::Gray8);
  const PlayerSegmentation p = segment_players_packed(dv, cfg, *hist, masks);
  if (p.ok()) {
    static std::unique_ptr<DepthHistograms> ref_hist = std::make_unique<DepthHistograms>();
    const PlayerSegmentation r = detail::segment_packed_scalar(dv, cfg, *ref_hist, PlayerMasks{});
    require(r.ok() && r.background_count == p.background_count &&
                r.invalid_label_count == p.invalid_label_count,
            "packed kernel: label counts as the reference");
    for (int k = 1; k <= kMaxPlayers; ++k) {
      const PlayerStats& a = p.player(k);
      const PlayerStats& b = r.player(k);
      require(a.pixel_count == b.pixel_count && a.valid_depth_count == b.valid_depth_count &&
                  a.no_depth_count == b.no_depth_count && a.too_near_count == b.too_near_count &&
                  a.too_far_count == b.too_far_count && a.median_depth_mm == b.median_depth_mm &&
                  a.min_depth_mm == b.min_depth_mm && a.max_depth_mm == b.max_depth_mm &&
                  a.sum_depth_mm == b.sum_depth_mm && a.bounding_box == b.bounding_box &&
                  a.sum_u == b.sum_u && a.sum_v == b.sum_v,
              "packed kernel: player statistics as the reference");
    }
  }
  const PlayerSegmentation s = segment_players(dv, bv, cfg, *hist);
  (void)s;
  for (int q = 0; q < 4 && !in.empty(); ++q) {
    ClosestDepthQuery query;
    if (in.byte() % 2)
      query = ClosestDepthQuery::rect(Rect{in.any_int(), in.any_int(), in.any_int(), in.any_int()},
                                      in.int_in(-1, 8));
    else
      query = ClosestDepthQuery{in.any_int(), in.any_int(), in.any_int(), in.any_int(),
                                in.int_in(-1, 8)};
    const ClosestDepth cp = closest_depth_packed(dv, query, cfg);
    if (cp.ok() || cp.status == ClosestDepthStatus::NoValidDepth) {
      const ClosestDepth r =
          detail::closest_packed_scalar(dv, cp.window, query.exclude_player, cfg);
      require(r.status == cp.status && r.depth_mm == cp.depth_mm && r.u == cp.u && r.v == cp.v &&
                  r.valid_count == cp.valid_count && r.no_depth_count == cp.no_depth_count &&
                  r.too_near_count == cp.too_near_count && r.too_far_count == cp.too_far_count &&
                  r.excluded_count == cp.excluded_count,
              "packed closest-depth kernel as the reference");
    }
    for (const ClosestDepth& c : {cp, closest_depth(dv, query, cfg, bv)}) {
      if (!c.ok()) continue;
      require(c.window.x >= 0 && c.window.y >= 0 && c.window.right() <= w && c.window.bottom() <= h,
              "window inside the image");
      require(c.depth_mm >= cfg.min_depth_mm && c.depth_mm <= cfg.max_depth_mm, "depth in range");
      require(c.window.contains(c.u, c.v), "closest pixel inside the window");
    }
  }
  return 0;
}
