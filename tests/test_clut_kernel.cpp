// Tests for pfollow/detail/clut_kernel.hpp: every CLUT kernel (scalar reference, SSE2 blocked loop,
// AVX2, AVX-512, Neon; the library's choice) against a per-pixel reference of its own. Core test
// (no OpenCV): it also runs in the cross build under an emulator (scripts/cross-test.sh).
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pfollow/detail/clut_kernel.hpp"
#include "pfollow/image_view.hpp"
#include "support/clut_kernel_paths.hpp"

using pfollow::ImageView;
using pfollow::PixelFormat;
using pfollow::Rect;
using pfollow::detail::ClutSums;

namespace {

// An interleaved 3-channel 8-bit image with `pad` spare bytes at the end of every row.
struct Image {
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;
  std::vector<std::uint8_t> bytes;

  Image(int w, int h, int pad = 0)
      : width(w),
        height(h),
        stride(3 * static_cast<std::ptrdiff_t>(w) + pad),
        bytes(static_cast<std::size_t>(stride * h), 0) {}
  std::uint8_t* px(int u, int v) { return bytes.data() + v * stride + 3 * u; }
  const std::uint8_t* px(int u, int v) const { return bytes.data() + v * stride + 3 * u; }
  void set(int u, int v, int c0, int c1, int c2) {
    std::uint8_t* p = px(u, v);
    p[0] = static_cast<std::uint8_t>(c0);
    p[1] = static_cast<std::uint8_t>(c1);
    p[2] = static_cast<std::uint8_t>(c2);
  }
  ImageView view(PixelFormat f) const { return ImageView{bytes.data(), width, height, stride, f}; }
  // The sub-image of w x h pixels at (x, y), sharing this image's bytes and stride.
  ImageView roi(PixelFormat f, int x, int y, int w, int h) const {
    return ImageView{px(x, y), w, h, stride, f};
  }
};

// Reference r8 with the formula spelled out: nearest-even rounding of fl(fl(c / S) * 255).
int reference_chroma8(int c, int s) {
  const float q = static_cast<float>(c) / static_cast<float>(s);
  const float x = q * 255.0f;
  return static_cast<int>(std::nearbyint(x));
}

struct Reference {
  Rect window;  // the window clipped to the image
  ClutSums sums;
  std::vector<std::uint8_t> mask;  // window-sized, 255 for target pixels
};

// Straightforward per-pixel reference (no shared code with the kernels): window w clipped to the
// view, target pixels S >= max(1, min_sum), lut_r[r8] != 0, lut_g[g8] != 0.
Reference reference_scan(const ImageView& img, const Rect& w,
                         const std::array<std::uint8_t, 256>& r,
                         const std::array<std::uint8_t, 256>& g, int min_sum) {
  Reference out;
  const int x0 = std::max(w.x, 0);
  const int y0 = std::max(w.y, 0);
  const int x1 = std::min(w.x + w.width, img.width);
  const int y1 = std::min(w.y + w.height, img.height);
  if (w.width <= 0 || w.height <= 0 || x1 <= x0 || y1 <= y0) return out;
  out.window = Rect{x0, y0, x1 - x0, y1 - y0};
  out.mask.assign(static_cast<std::size_t>(out.window.area()), 0);
  const bool rgb = img.format == PixelFormat::Rgb8;
  for (int v = y0; v < y1; ++v) {
    for (int u = x0; u < x1; ++u) {
      const std::uint8_t* p = img.data + v * img.stride + 3 * u;
      const int red = rgb ? p[0] : p[2];
      const int green = p[1];
      const int blue = rgb ? p[2] : p[0];
      const int s = red + green + blue;
      if (s == 0 || s < min_sum) continue;
      if (r[static_cast<std::size_t>(reference_chroma8(red, s))] == 0 ||
          g[static_cast<std::size_t>(reference_chroma8(green, s))] == 0)
        continue;
      ++out.sums.count;
      out.sums.sum_u += u;
      out.sums.sum_v += v;
      out.sums.sum_uu += static_cast<std::int64_t>(u) * u;
      out.sums.sum_vv += static_cast<std::int64_t>(v) * v;
      out.mask[static_cast<std::size_t>((v - y0) * out.window.width + (u - x0))] = 255;
    }
  }
  return out;
}

void check_sums(const ClutSums& got, const ClutSums& ref) {
  CHECK(got.count == ref.count);
  CHECK(got.sum_u == ref.sum_u);
  CHECK(got.sum_v == ref.sum_v);
  CHECK(got.sum_uu == ref.sum_uu);
  CHECK(got.sum_vv == ref.sum_vv);
}

using KernelPath = pfollow::test::ClutKernelPath;
using pfollow::test::clut_kernel_paths;
std::vector<KernelPath> kernel_paths(bool with_choice = true) {
  return clut_kernel_paths(with_choice);
}

// A CLUT table with the given runs [a, b] (inclusive) set to 1.
std::array<std::uint8_t, 256> table_of(std::initializer_list<std::pair<int, int>> runs_ab) {
  std::array<std::uint8_t, 256> t{};
  for (const auto& ab : runs_ab)
    for (int i = ab.first; i <= ab.second; ++i) t[static_cast<std::size_t>(i)] = 1;
  return t;
}

// A random table with 0, 1, 2 or many runs (entries 1 or 7).
std::array<std::uint8_t, 256> random_table(std::mt19937& rng) {
  std::uniform_int_distribution<int> any(0, 255);
  std::array<std::uint8_t, 256> t{};
  const int kind = static_cast<int>(rng() % 10);
  if (kind == 0) return t;  // no run
  if (kind == 1) {          // many runs
    for (auto& e : t) e = static_cast<std::uint8_t>(rng() % 3 == 0 ? 7 : 0);
    return t;
  }
  const int n = kind < 6 ? 1 : 2;
  for (int k = 0; k < n; ++k) {
    int a = any(rng);
    int b = any(rng);
    if (rng() % 4 == 0) a = 0;
    if (rng() % 4 == 0) b = 255;
    if (a > b) std::swap(a, b);
    for (int i = a; i <= b; ++i)
      t[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(rng() % 8 == 0 ? 7 : 1);
  }
  return t;
}

// One 4096 x 4096 image holding every colour once: pixel k = v * 4096 + u has bytes (k >> 16,
// (k >> 8) & 255, k & 255).
Image all_colours_image() {
  Image all(4096, 4096);
  for (int v = 0; v < all.height; ++v)
    for (int u = 0; u < all.width; ++u) {
      const int k = v * 4096 + u;
      all.set(u, v, k >> 16, (k >> 8) & 255, k & 255);
    }
  return all;
}

}  // namespace

TEST_CASE("the library runs the best CLUT kernel available, and every one is tested",
          "[clut_kernel]") {
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  const SimdKernel k = pfollow::kernel(KernelFamily::Clut);
  INFO("kernel " << pfollow::kernel_name(KernelFamily::Clut) << ", simd_isa "
                 << pfollow::to_string(pfollow::simd_isa()));
  CHECK(pfollow::kernel_available(KernelFamily::Clut, k));
  CHECK(pfollow::simd_compiled(pfollow::simd_isa()));
  const auto paths = kernel_paths(false);
  for (const auto& p : paths) UNSCOPED_INFO("kernel path " << p.name);
  CHECK(paths.size() >= 2);
  // The choice is among the tested kernels (so the 2^24-colour test need not run it again).
  bool listed = k == SimdKernel::Scalar || k == SimdKernel::Sse2;
  for (const auto& p : paths) listed = listed || std::string(p.name) == pfollow::to_string(k);
  CHECK(listed);
#if defined(PFOLLOW_RUNTIME_DISPATCH)
  if (pfollow::cpu_supports(SimdKernel::Avx512Vnni)) CHECK(k == SimdKernel::Avx512Vnni);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
  CHECK(k == SimdKernel::Neon);
#endif
}

TEST_CASE("every kernel equals the scalar reference on all 2^24 colours, 1 and 2 runs and ties",
          "[clut_kernel]") {
  // Every colour once; the scalar kernel is checked against OpenCV in test_clut_tracker. Run
  // boundaries at 128 and 86 make many exact ties (R = S / 2, R = 171 S / 510).
  const Image all = all_colours_image();
  const ImageView view = all.view(PixelFormat::Rgb8);
  const Rect whole{0, 0, all.width, all.height};
  struct Case {
    std::array<std::uint8_t, 256> r, g;
    int min_sum;
  };
  const std::vector<Case> cases = {
      {table_of({{128, 200}}), table_of({{40, 85}}), 30},
      {table_of({{0, 127}}), table_of({{86, 255}}), 1},
      {table_of({{10, 60}, {128, 170}}), table_of({{0, 255}}), 30},
      {table_of({{0, 0}, {255, 255}}), table_of({{43, 43}, {86, 200}}), 2},
      {table_of({{5, 6}, {9, 9}, {100, 140}}), table_of({{60, 90}}),
       30},  // 3 runs: division kernel
  };
  auto paths = kernel_paths(false);
  paths.erase(paths.begin());  // the reference itself
  const std::size_t area = static_cast<std::size_t>(whole.area());
  std::vector<std::uint8_t> ref_mask(area);
  std::vector<std::uint8_t> mask(area);
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    const auto ref = pfollow::detail::clut_segment_scalar(view, whole, k.r.data(), k.g.data(),
                                                          k.min_sum, ref_mask.data(), all.width);
    CHECK(ref.count > 10000);
    for (const auto& p : paths) {
      INFO("case " << c << " kernel " << p.name);
      std::fill(mask.begin(), mask.end(), std::uint8_t{77});
      const auto got = p.fn(view, whole, k.r.data(), k.g.data(), k.min_sum, mask.data(), all.width);
      check_sums(got, ref);
      CHECK(mask == ref_mask);
      const auto no_mask = p.fn(view, whole, k.r.data(), k.g.data(), k.min_sum, nullptr, 0);
      check_sums(no_mask, ref);
    }
  }
}

TEST_CASE("every kernel resolves exact ties on a run boundary as the float pipeline does",
          "[clut_kernel]") {
  // R = 100, G = 50, B = 50: x = 255 * 100 / 200 = 127.5 exactly -> r8 = 128 (ties to even);
  // R = 1, G = 1, B = 4: x = 42.5 -> 42. Runs starting at 128 and ending at 42 put both on a
  // boundary.
  for (int width = 1; width <= 40; ++width) {
    Image img(width, 3);
    for (int v = 0; v < 3; ++v)
      for (int u = 0; u < width; ++u) img.set(u, v, 60, 120, 30);  // RGB: r8 = 73, g8 = 146
    for (int v = 0; v < 3; ++v) {
      img.set((v * 7) % width, v, 100, 50, 50);
      img.set((v * 5 + 3) % width, v, 1, 1, 4);
    }
    const auto a_r = table_of({{128, 140}});
    const auto b_r = table_of({{30, 42}});
    const auto all_g = table_of({{0, 255}});
    for (const auto* r : {&a_r, &b_r}) {
      const Rect whole{0, 0, width, 3};
      const Reference ref = reference_scan(img.view(PixelFormat::Rgb8), whole, *r, all_g, 1);
      if (width > 3) CHECK(ref.sums.count == 3);  // one tie pixel per row (coincide at 1 and 3)
      for (const auto& p : kernel_paths()) {
        INFO("width " << width << " kernel " << p.name);
        std::vector<std::uint8_t> mask(static_cast<std::size_t>(3 * width), 77);
        const auto got = p.fn(img.view(PixelFormat::Rgb8), whole, r->data(), all_g.data(), 1,
                              mask.data(), width);
        check_sums(got, ref.sums);
        CHECK(mask == ref.mask);
      }
    }
  }
}

TEST_CASE(
    "every kernel equals the reference on widths 1..70, 1-pixel and clipped windows, padded "
    "strides, Rgb8 and Bgr8",
    "[clut_kernel]") {
  const std::uint32_t seed = 20261215u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> small(0, 12);
  std::uniform_int_distribution<int> pct(0, 99);
  const auto paths = kernel_paths();
  std::int64_t compared = 0;
  std::int64_t targets = 0;
  int clipped = 0;
  for (int iter = 0; iter < 1400; ++iter) {
    const PixelFormat f = (iter % 2 == 0) ? PixelFormat::Rgb8 : PixelFormat::Bgr8;
    const int w = 1 + (iter / 2) % 70;  // every width 1..70, both formats, 10 times
    const int h = 1 + small(rng) % 5;
    const int pad = small(rng);
    Image big(w + 2, h + 2, 3 * pad);  // the view is a ROI: its stride has padding
    for (int v = 0; v < big.height; ++v)
      for (int u = 0; u < big.width; ++u) {
        const int kind = pct(rng);
        if (kind < 6) {
          big.set(u, v, 0, 0, 0);
        } else if (kind < 15) {  // near the background threshold
          const int c0 = small(rng);
          const int c1 = small(rng);
          const int c2 = small(rng);
          big.set(u, v, c0, c1, c2);
        } else if (kind < 30) {  // R = G + B or G = R + B: ties at r8 or g8 = 127.5
          const int a = byte(rng) / 2;
          const int b = byte(rng) / 2;
          if (kind < 22)
            big.set(u, v, a + b, a, b);
          else
            big.set(u, v, a, a + b, b);
        } else {
          const int c0 = byte(rng);
          const int c1 = byte(rng);
          const int c2 = byte(rng);
          big.set(u, v, c0, c1, c2);
        }
      }
    const ImageView view = big.roi(f, 1, 1, w, h);
    auto lut_r = random_table(rng);
    const auto lut_g = random_table(rng);
    if (iter % 3 == 0) {
      const int b = 128 + byte(rng) % 128;
      lut_r = table_of({{128, b}});  // boundary on the ties
    }
    const int min_sum = (iter % 5 == 0) ? 1 : std::max(1, small(rng) * 3);
    Rect window;
    switch (iter % 4) {
      case 0:
        window = Rect{0, 0, w, h};
        break;
      case 1: {
        const int x = byte(rng) % w;
        const int y = byte(rng) % h;
        window = Rect{x, y, 1, 1};
        break;
      }
      case 2: {
        const int x = -small(rng);
        const int y = -small(rng);
        const int ww = w + small(rng) + 1;
        const int hh = h + small(rng) + 1;
        window = Rect{x, y, ww, hh};
        break;
      }
      default: {
        const int x = byte(rng) % (w + 4) - 2;
        const int y = byte(rng) % (h + 2) - 1;
        const int ww = 1 + byte(rng) % (w + 2);
        const int hh = 1 + byte(rng) % (h + 1);
        window = Rect{x, y, ww, hh};
      }
    }
    const Reference ref = reference_scan(view, window, lut_r, lut_g, min_sum);
    if (ref.window.empty()) continue;
    if (ref.window != window) ++clipped;
    for (const auto& p : paths) {
      INFO("iter " << iter << " kernel " << p.name << " image " << w << "x" << h << " window "
                   << ref.window.x << "," << ref.window.y << " " << ref.window.width << "x"
                   << ref.window.height);
      // The mask is a ROI too: one spare row above and below, 1 + 2 spare columns.
      const int mw = ref.window.width;
      const int mh = ref.window.height;
      const std::ptrdiff_t ms = mw + 3;
      std::vector<std::uint8_t> mask_big(static_cast<std::size_t>((mh + 2) * ms), 77);
      std::uint8_t* mask = mask_big.data() + ms + 1;
      const auto got = p.fn(view, ref.window, lut_r.data(), lut_g.data(), min_sum, mask, ms);
      check_sums(got, ref.sums);
      std::vector<std::uint8_t> inside;
      for (int j = 0; j < mh; ++j) inside.insert(inside.end(), mask + j * ms, mask + j * ms + mw);
      CHECK(inside == ref.mask);
      const auto untouched = std::count(mask_big.begin(), mask_big.end(), std::uint8_t{77});
      CHECK(static_cast<std::int64_t>(mask_big.size()) - untouched <= mw * mh);  // nothing outside
      const auto no_mask = p.fn(view, ref.window, lut_r.data(), lut_g.data(), min_sum, nullptr, 0);
      check_sums(no_mask, ref.sums);
    }
    compared += ref.window.area();
    targets += ref.sums.count;
  }
  CHECK(compared > 20000);
  CHECK(targets > 2000);
  CHECK(clipped > 200);
}

TEST_CASE("every kernel on wide rows (several AVX-512 chunks), tall windows, all-target rows",
          "[clut_kernel]") {
  const std::uint32_t seed = 77u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  const auto random_image = [&rng, &byte](int w, int h) {
    Image img(w, h);
    for (auto& b : img.bytes) b = static_cast<std::uint8_t>(byte(rng));
    return img;
  };
  const auto lut_r = table_of({{60, 120}});
  const auto lut_g = table_of({{30, 90}, {150, 160}});
  const Image img = random_image(9001, 2);
  const Rect wide{0, 0, img.width, 2};
  const Reference ref = reference_scan(img.view(PixelFormat::Bgr8), wide, lut_r, lut_g, 30);
  CHECK(ref.sums.count > 1000);
  for (const auto& p : kernel_paths()) {
    INFO("kernel " << p.name);
    check_sums(p.fn(img.view(PixelFormat::Bgr8), wide, lut_r.data(), lut_g.data(), 30, nullptr, 0),
               ref.sums);
  }
  // Windows of many rows: the AVX-512 kernel reduces its lane sums once per group of rows (11 rows
  // of 2048 px, 380 rows of 640 px), here with groups ending inside the window.
  for (const auto& size : {std::pair<int, int>{2048, 30}, {640, 800}, {33, 3000}}) {
    const Image tall = random_image(size.first, size.second);
    for (const Rect window :
         {Rect{0, 0, size.first, size.second}, Rect{5, 3, size.first - 9, size.second - 4}}) {
      const Reference r = reference_scan(tall.view(PixelFormat::Rgb8), window, lut_r, lut_g, 30);
      CHECK(r.sums.count > 1000);
      for (const auto& p : kernel_paths()) {
        INFO("image " << size.first << "x" << size.second << " window x " << window.x << " kernel "
                      << p.name);
        check_sums(p.fn(tall.view(PixelFormat::Rgb8), r.window, lut_r.data(), lut_g.data(), 30,
                        nullptr, 0),
                   r.sums);
      }
    }
  }
  // Rows where every pixel is a target pixel: per-lane partials reach their bounds (AVX-512: 4096-
  // pixel chunks full), checked against the closed form sum of u^2.
  for (const int width : {4096, 4097, 8192, 9001}) {
    Image full(width, 3);
    for (int v = 0; v < 3; ++v)
      for (int u = 0; u < width; ++u) full.set(u, v, 40, 50, 190);  // BGR: the shirt colour
    std::array<std::uint8_t, 256> c_r{};
    std::array<std::uint8_t, 256> c_g{};
    c_r[static_cast<std::size_t>(reference_chroma8(190, 280))] = 1;
    c_g[static_cast<std::size_t>(reference_chroma8(50, 280))] = 1;
    const std::int64_t n = width;
    const std::int64_t sum_u = n * (n - 1) / 2;
    const std::int64_t sum_uu = (n - 1) * n * (2 * n - 1) / 6;
    for (const auto& p : kernel_paths()) {
      INFO("all-target rows, width " << width << " kernel " << p.name);
      const auto got = p.fn(full.view(PixelFormat::Bgr8), Rect{0, 0, width, 3}, c_r.data(),
                            c_g.data(), 30, nullptr, 0);
      CHECK(got.count == 3 * n);
      CHECK(got.sum_u == 3 * sum_u);
      CHECK(got.sum_uu == 3 * sum_uu);
      CHECK(got.sum_v == (0 + 1 + 2) * n);
      CHECK(got.sum_vv == (0 + 1 + 4) * n);
    }
  }
}

TEST_CASE(
    "every kernel without second moments: the same count, coordinate sums and mask, sum_uu = "
    "sum_vv = 0",
    "[clut_kernel]") {
  const std::uint32_t seed = 20261225u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  using pfollow::SimdKernel;
  std::vector<SimdKernel> kernels;
  for (const SimdKernel k : {SimdKernel::Scalar, SimdKernel::Sse2, SimdKernel::Sse41,
                             SimdKernel::Avx2, SimdKernel::Avx512Vnni, SimdKernel::Neon})
    if (pfollow::kernel_available(pfollow::KernelFamily::Clut, k)) kernels.push_back(k);
  // 0 runs, 1 and 2 runs (threshold kernels), many runs (their division fallback).
  std::array<std::uint8_t, 256> many{};
  for (std::size_t i = 0; i < 256; i += 3) many[i] = 1;
  const std::array<std::uint8_t, 256> tables_r[] = {table_of({}), table_of({{60, 120}}),
                                                    table_of({{60, 120}, {150, 170}}), many};
  const std::array<std::uint8_t, 256> tables_g[] = {table_of({{30, 90}}), table_of({{30, 90}}),
                                                    table_of({{30, 90}, {150, 160}}), many};
  std::int64_t targets = 0;
  for (const auto& size :
       {std::pair<int, int>{1, 3}, {9, 4}, {17, 5}, {37, 3}, {160, 24}, {913, 2}, {2100, 2}}) {
    Image img(size.first, size.second, 5);
    for (auto& b : img.bytes) b = static_cast<std::uint8_t>(byte(rng));
    const Rect all{0, 0, size.first, size.second};
    for (std::size_t t = 0; t < 4; ++t) {
      for (const PixelFormat f : {PixelFormat::Rgb8, PixelFormat::Bgr8}) {
        const ImageView view = img.view(f);
        for (const SimdKernel k : kernels) {
          INFO("image " << size.first << "x" << size.second << " tables " << t << " kernel "
                        << pfollow::to_string(k));
          std::vector<std::uint8_t> ref_mask(static_cast<std::size_t>(all.area()), 77);
          std::vector<std::uint8_t> mask(static_cast<std::size_t>(all.area()), 77);
          const ClutSums ref = pfollow::detail::clut_segment_with(
              k, view, all, tables_r[t].data(), tables_g[t].data(), 30, ref_mask.data(), all.width);
          const ClutSums got = pfollow::detail::clut_segment_with(k, view, all, tables_r[t].data(),
                                                                  tables_g[t].data(), 30,
                                                                  mask.data(), all.width, false);
          const ClutSums no_mask = pfollow::detail::clut_segment_with(
              k, view, all, tables_r[t].data(), tables_g[t].data(), 30, nullptr, 0, false);
          for (const ClutSums& s : {got, no_mask}) {
            CHECK(s.count == ref.count);
            CHECK(s.sum_u == ref.sum_u);
            CHECK(s.sum_v == ref.sum_v);
            CHECK(s.sum_uu == 0);
            CHECK(s.sum_vv == 0);
          }
          CHECK(mask == ref_mask);
          targets += ref.count;
        }
      }
    }
  }
  CHECK(targets > 1000);
}

TEST_CASE(
    "every kernel on tall all-target windows: partial sums at their bounds across groups of rows",
    "[clut_kernel]") {
  // One all-target row seen as every row of a tall view (stride 0). 912 px: the AVX2 kernel's
  // longest int16 segment (57 steps of 16 px), 913 px: two segments; 70000 rows: its int32 row
  // groups (33029 rows at 912 px) end twice inside the window. Closed forms.
  std::array<std::uint8_t, 256> c_r{};
  std::array<std::uint8_t, 256> c_g{};
  c_r[static_cast<std::size_t>(reference_chroma8(190, 280))] = 1;
  c_g[static_cast<std::size_t>(reference_chroma8(50, 280))] = 1;
  for (const int width : {912, 913}) {
    Image row(width, 1);
    for (int u = 0; u < width; ++u) row.set(u, 0, 40, 50, 190);  // BGR: the shirt colour
    const int height = 70000;
    const ImageView tall{row.bytes.data(), width, height, 0, PixelFormat::Bgr8};
    const std::int64_t n = width;
    const std::int64_t h = height;
    for (const auto& p : kernel_paths()) {
      INFO("width " << width << " kernel " << p.name);
      const auto got =
          p.fn(tall, Rect{0, 0, width, height}, c_r.data(), c_g.data(), 30, nullptr, 0);
      CHECK(got.count == n * h);
      CHECK(got.sum_u == h * (n * (n - 1) / 2));
      CHECK(got.sum_uu == h * ((n - 1) * n * (2 * n - 1) / 6));
      CHECK(got.sum_v == n * (h * (h - 1) / 2));
      CHECK(got.sum_vv == n * ((h - 1) * h * (2 * h - 1) / 6));
    }
  }
}

TEST_CASE(
    "chroma8 rounds every exact half-integer 255 R / S half to even (the threshold kernels rely on "
    "it)",
    "[clut_kernel]") {
  // x = 255 R / S is a half-integer k + 0.5 exactly when 510 R = (2k + 1) S. Enumerates all of
  // them.
  int ties = 0;
  for (int s = 1; s <= 765; ++s) {
    for (int r = 0; r <= std::min(255, s); ++r) {
      if ((510 * r) % s != 0 || ((510 * r) / s) % 2 == 0) continue;
      const int k = (510 * r) / s / 2;
      const int even = (k % 2 == 0) ? k : k + 1;
      CHECK(pfollow::detail::chroma8_nonzero(r, s) == even);
      CHECK(reference_chroma8(r, s) == even);
      ++ties;
    }
  }
  CHECK(ties == 1417);
}
