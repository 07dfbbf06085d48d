// Tests for pfollow/detail/hs_kernel.hpp: every hue-saturation bin kernel (AVX2, AVX-512, Neon;
// the library's choice) against the scalar reference, which test_hs_histogram checks against
// OpenCV. Core test (no OpenCV): it also runs in the cross build under an emulator
// (scripts/cross-test.sh).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cfenv>
#include <cstddef>
#include <cstdint>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pfollow/detail/hs_kernel.hpp"
#include "pfollow/hs_histogram.hpp"
#include "support/hs_kernel_paths.hpp"

using pfollow::HsHistogramConfig;
using pfollow::HsHistogrammer;
using pfollow::HsWeighting;
namespace detail = pfollow::detail;

namespace {

using pfollow::test::kernel_tables;
using NamedKernel = pfollow::test::NamedHsKernel;
using pfollow::test::run_hs_kernel;

using pfollow::test::make_histogrammer;

using RowsKernel = int (*)(const std::uint8_t*, std::ptrdiff_t, int, int, bool, const std::uint8_t*,
                           std::ptrdiff_t, const detail::HsKernelTables&, std::uint16_t*) noexcept;

// Kernel K through hs_bins_rows_with(), the way tests and benchmarks pick a kernel.
template <pfollow::SimdKernel K>
int rows_with(const std::uint8_t* px, std::ptrdiff_t stride, int width, int rows, bool bgr,
              const std::uint8_t* mask, std::ptrdiff_t mask_stride, const detail::HsKernelTables& t,
              std::uint16_t* out) noexcept {
  return detail::hs_bins_rows_with(K, px, stride, width, rows, bgr, mask, mask_stride, t, out);
}

// The SIMD kernels this CPU can run (the scalar reference is not in the list), then the library's
// choice unless the caller leaves it out (it is one of them or the scalar reference: checked in
// "the library runs the best HS kernel available").
std::vector<NamedKernel> simd_kernels(bool with_choice = true) {
  std::vector<NamedKernel> k = pfollow::test::hs_simd_kernels();
  if (with_choice) k.push_back({"hs_bins_row (the library's choice)", &detail::hs_bins_row});
  return k;
}

}  // namespace

TEST_CASE("the library runs the best HS kernel available", "[hs_kernel]") {
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  const SimdKernel k = pfollow::kernel(KernelFamily::Hs);
  INFO("kernel " << pfollow::kernel_name(KernelFamily::Hs));
  CHECK(pfollow::kernel_available(KernelFamily::Hs, k));
  bool listed = k == SimdKernel::Scalar;
  for (const NamedKernel& n : simd_kernels(false))
    listed = listed || std::string(n.name) == pfollow::to_string(k);
  CHECK(listed);
#if defined(PFOLLOW_RUNTIME_DISPATCH)
  if (pfollow::cpu_supports(SimdKernel::Avx512Vbmi)) CHECK(k == SimdKernel::Avx512Vbmi);
  if (!pfollow::cpu_supports(SimdKernel::Avx512Vbmi) && pfollow::cpu_supports(SimdKernel::Avx2))
    CHECK(k == SimdKernel::Avx2);
  if (!pfollow::cpu_supports(SimdKernel::Avx2) && pfollow::cpu_supports(SimdKernel::Sse41))
    CHECK(k == SimdKernel::Sse41);
#endif
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
  CHECK(k == SimdKernel::Neon);
#endif
}

TEST_CASE("SIMD kernels equal the scalar reference with and without gating on all 2^24 colours",
          "[hs_kernel][all_colours]") {
  std::vector<std::uint8_t> row(3 * 4096);
  const HsHistogrammer plain = make_histogrammer(30, 32);
  const HsHistogrammer gated =
      make_histogrammer(30, 32, HsWeighting::Uniform, HsHistogramConfig::kRecommendedSMin,
                        HsHistogramConfig::kRecommendedVMin);
  const HsHistogrammer odd_bins = make_histogrammer(7, 13, HsWeighting::Uniform, 1, 255);
  for (const NamedKernel& k : simd_kernels(false)) {
    for (const HsHistogrammer* h : {&plain, &gated, &odd_bins}) {
      INFO("kernel " << k.name << " bins " << h->config().h_bins << " x " << h->config().s_bins
                     << " s_min " << h->config().s_min);
      std::int64_t wrong = 0;
      std::int64_t trash = 0;
      for (int y = 0; y < 4096; ++y) {
        for (int x = 0; x < 4096; ++x) {
          const int idx = y * 4096 + x;
          row[static_cast<std::size_t>(3 * x)] = static_cast<std::uint8_t>(idx & 255);
          row[static_cast<std::size_t>(3 * x + 1)] = static_cast<std::uint8_t>((idx >> 8) & 255);
          row[static_cast<std::size_t>(3 * x + 2)] = static_cast<std::uint8_t>(idx >> 16);
        }
        const bool use_bgr = (y & 1) != 0;
        const auto ref = run_hs_kernel(&detail::hs_bins_row_scalar, row.data(), 4096, use_bgr,
                                       nullptr, kernel_tables(*h));
        const auto got = run_hs_kernel(k.fn, row.data(), 4096, use_bgr, nullptr, kernel_tables(*h));
        REQUIRE(got.size() == ref.size());
        for (std::size_t x = 0; x < ref.size(); ++x) {
          wrong += static_cast<int>(got[x] != ref[x]);
          trash += static_cast<int>(ref[x] == kernel_tables(*h).trash);
        }
      }
      CHECK(wrong == 0);
      if (h != &plain) CHECK(trash > 0);  // the gate was exercised
      if (h == &plain) CHECK(trash == 0);
    }
  }
}

TEST_CASE("SIMD kernels equal the scalar reference on every row length, with and without masks",
          "[hs_kernel]") {
  const std::uint32_t seed = 8675309u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  const HsHistogrammer configs[] = {
      make_histogrammer(), make_histogrammer(64, 64, HsWeighting::Uniform, 30, 32),
      make_histogrammer(1, 1), make_histogrammer(45, 60, HsWeighting::Uniform, 100, 0)};
  std::vector<int> lengths;
  for (int n = 1; n <= 200; ++n) lengths.push_back(n);
  for (const int n : {255, 256, 257, 511, 1000, 1023, 1024}) lengths.push_back(n);
  int compared = 0;
  for (const NamedKernel& k : simd_kernels()) {
    for (const int n : lengths) {
      const HsHistogrammer& h = configs[static_cast<std::size_t>(n % 4)];
      // Random colours, some grey or dark (gating), and runs of equal channels (hue cases V == R ==
      // G). 8 spare pixels: the kernel must not read them into the result.
      std::vector<std::uint8_t> px(static_cast<std::size_t>(3 * (n + 8)));
      for (auto& b : px) b = static_cast<std::uint8_t>(byte(rng));
      for (int i = 0; i < n; i += 7) {
        const auto u = static_cast<std::size_t>(3 * i);
        px[u] = px[u + 1] = static_cast<std::uint8_t>(i);
        px[u + 2] = 9;
      }
      std::vector<std::uint8_t> mask(static_cast<std::size_t>(n + 8));
      const int density = n % 5;  // 0: none set, 4: all set, else random
      std::uniform_int_distribution<int> mask_value(0, density);  // P(0) = 1 / (density + 1)
      for (auto& m : mask)
        m = static_cast<std::uint8_t>(density == 0 ? 0 : density == 4 ? 255 : mask_value(rng));
      for (const bool use_bgr : {true, false}) {
        for (const bool use_mask : {false, true}) {
          INFO("kernel " << k.name << " n " << n << " bgr " << use_bgr << " mask " << use_mask);
          const std::uint8_t* m = use_mask ? mask.data() : nullptr;
          const auto ref = run_hs_kernel(&detail::hs_bins_row_scalar, px.data(), n, use_bgr, m,
                                         kernel_tables(h));
          const auto got = run_hs_kernel(k.fn, px.data(), n, use_bgr, m, kernel_tables(h));
          REQUIRE(got == ref);
          if (!use_mask) REQUIRE(static_cast<int>(ref.size()) == n);
          ++compared;
        }
      }
    }
  }
  CHECK(compared >= 4 * 207);
}

TEST_CASE("multi-row kernels give the scalar reference's indices (as a multiset)", "[hs_kernel]") {
  const std::uint32_t seed = 1618u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  std::vector<std::pair<const char*, RowsKernel>> kernels{
      {"hs_bins_rows (the library's choice)", &detail::hs_bins_rows}};
  if (pfollow::kernel_available(KernelFamily::Hs, SimdKernel::Sse41))
    kernels.emplace_back("Sse41", &rows_with<SimdKernel::Sse41>);
  if (pfollow::kernel_available(KernelFamily::Hs, SimdKernel::Avx2))
    kernels.emplace_back("Avx2", &rows_with<SimdKernel::Avx2>);
  if (pfollow::kernel_available(KernelFamily::Hs, SimdKernel::Avx512Vbmi))
    kernels.emplace_back("Avx512Vbmi", &rows_with<SimdKernel::Avx512Vbmi>);
  if (pfollow::kernel_available(KernelFamily::Hs, SimdKernel::Neon))
    kernels.emplace_back("Neon", &rows_with<SimdKernel::Neon>);
  const HsHistogrammer h = make_histogrammer(30, 32, HsWeighting::Uniform, 20, 20);
  // A 200 x 40 BGR image (stride 600), random but for its first 10 rows of one colour.
  constexpr int kW = 200;
  constexpr int kH = 40;
  constexpr std::ptrdiff_t kStride = 3 * kW;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(kStride * kH));
  for (std::size_t i = 0; i < img.size(); ++i) {
    const std::uint8_t solid[3] = {30, 40, 200};
    img[i] = i < static_cast<std::size_t>(10 * kStride) ? solid[i % 3]
                                                        : static_cast<std::uint8_t>(byte(rng));
  }
  std::vector<std::uint16_t> ref(detail::kHsRowBuffer);
  std::vector<std::uint16_t> got(detail::kHsRowBuffer);
  int compared = 0;
  for (const auto& k : kernels) {
    for (int width = 1; width <= 150; ++width) {
      const int rows = std::min(detail::kHsRowChunk / width, 1 + width % 23);
      const std::ptrdiff_t m_step = width + 3;  // padded stride
      std::vector<std::uint8_t> mask(static_cast<std::size_t>(rows * m_step));
      std::uniform_int_distribution<int> mask_value(0, width % 4);  // width % 4 == 0: all masked
      for (auto& m : mask) m = static_cast<std::uint8_t>(mask_value(rng));
      std::uniform_int_distribution<int> pick_x(0, kW - width);
      std::uniform_int_distribution<int> pick_y(0, kH - rows);
      const int x = pick_x(rng);
      const int y = pick_y(rng);
      for (const bool use_mask : {false, true}) {
        for (const bool use_bgr : {true, false}) {
          INFO("kernel " << k.first << " width " << width << " rows " << rows << " mask "
                         << use_mask);
          const std::uint8_t* px = img.data() + y * kStride + 3 * x;
          const std::uint8_t* m = use_mask ? mask.data() : nullptr;
          const int n_ref = detail::hs_bins_rows_scalar(px, kStride, width, rows, use_bgr, m,
                                                        m_step, kernel_tables(h), ref.data());
          const int n_got =
              k.second(px, kStride, width, rows, use_bgr, m, m_step, kernel_tables(h), got.data());
          REQUIRE(n_got == n_ref);
          std::sort(ref.begin(), ref.begin() + n_ref);
          std::sort(got.begin(), got.begin() + n_got);
          CHECK(std::equal(ref.begin(), ref.begin() + n_ref, got.begin()));
          ++compared;
        }
      }
    }
  }
  CHECK(compared >= 600);
}

TEST_CASE("the hue-bin multiplier reproduces calcHist's hue bins for every hue bin count",
          "[hs_kernel]") {
  for (int h_bins = 1; h_bins <= pfollow::kMaxHsHueBins; ++h_bins) {
    INFO("h_bins " << h_bins);
    const HsHistogrammer h = make_histogrammer(h_bins, 7);
    const detail::HsKernelTables& t = kernel_tables(h);
    REQUIRE(t.h_mul != 0);
    CHECK(t.h_mul == detail::hs_hue_multiplier(t));
    for (int hue = 0; hue < 180; ++hue) {
      const int want = detail::calc_hist_bin_8u(hue, h_bins, 0.0, 180.0);
      REQUIRE(((hue * t.h_mul) >> 16) == want);
    }
  }
}

TEST_CASE("the hue-bin multiplier is 0 where no multiply-shift gives the table", "[hs_kernel]") {
  detail::HsKernelTables t = kernel_tables(make_histogrammer(30, 32));
  REQUIRE(detail::hs_hue_multiplier(t) != 0);
  detail::HsKernelTables bumped = t;  // one bin early: no longer floor(30 H / 180)
  bumped.h_bin[5] = 1;
  bumped.h_offset[5] = 32;
  CHECK(detail::hs_hue_multiplier(bumped) == 0);
  detail::HsKernelTables inconsistent = t;  // h_offset disagrees with h_bin * s_bins
  inconsistent.h_offset[100] += 1;
  CHECK(detail::hs_hue_multiplier(inconsistent) == 0);
  detail::HsKernelTables nonzero_start = t;
  nonzero_start.h_bin[0] = 1;
  nonzero_start.h_offset[0] = 32;
  CHECK(detail::hs_hue_multiplier(nonzero_start) == 0);
}

namespace {

// Tables of a histogrammer of h_bins x s_bins with gates, the hue bins replaced by bin_of(H) and
// no multiplier (the AVX2 kernel then reads h_offset).
template <typename BinOf>
detail::HsKernelTables tables_without_multiplier(int h_bins, int s_bins, int s_min, int v_min,
                                                 BinOf bin_of) {
  detail::HsKernelTables t =
      kernel_tables(make_histogrammer(h_bins, s_bins, HsWeighting::Uniform, s_min, v_min));
  for (int hue = 0; hue < 180; ++hue) {
    const int b = bin_of(hue);
    t.h_bin[static_cast<std::size_t>(hue)] = static_cast<std::uint8_t>(b);
    t.h_offset[static_cast<std::size_t>(hue)] = b * s_bins;
  }
  t.h_mul = detail::hs_hue_multiplier(t);
  return t;
}

}  // namespace

TEST_CASE("SIMD kernels equal the scalar reference on hue tables without a multiplier",
          "[hs_kernel]") {
  const std::uint32_t seed = 2718u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<detail::HsKernelTables> tables;
  tables.push_back(tables_without_multiplier(13, 32, 0, 0, [](int hue) { return (hue * 7) % 13; }));
  tables.push_back(
      tables_without_multiplier(30, 32, 30, 32, [](int hue) { return std::min(29, hue / 6 + 1); }));
  for (const detail::HsKernelTables& t : tables) REQUIRE(t.h_mul == 0);
  // The same tables with the multiplier forced off (it exists for these).
  for (const HsHistogrammer& h :
       {make_histogrammer(30, 32), make_histogrammer(7, 13, HsWeighting::Uniform, 1, 255)}) {
    detail::HsKernelTables t = kernel_tables(h);
    REQUIRE(t.h_mul != 0);
    t.h_mul = 0;
    tables.push_back(t);
  }
  // Every colour once, then random rows of every length with and without a mask.
  std::vector<std::uint8_t> all(3 * 4096);
  int compared = 0;
  for (const NamedKernel& k : simd_kernels()) {
    for (std::size_t ti = 0; ti < tables.size(); ++ti) {
      const detail::HsKernelTables& t = tables[ti];
      INFO("kernel " << k.name << " table " << ti);
      std::int64_t wrong = 0;
      for (int y = 0; y < 4096; ++y) {
        for (int x = 0; x < 4096; ++x) {
          const int idx = y * 4096 + x;
          all[static_cast<std::size_t>(3 * x)] = static_cast<std::uint8_t>(idx & 255);
          all[static_cast<std::size_t>(3 * x + 1)] = static_cast<std::uint8_t>((idx >> 8) & 255);
          all[static_cast<std::size_t>(3 * x + 2)] = static_cast<std::uint8_t>(idx >> 16);
        }
        const auto ref =
            run_hs_kernel(&detail::hs_bins_row_scalar, all.data(), 4096, false, nullptr, t);
        const auto got = run_hs_kernel(k.fn, all.data(), 4096, false, nullptr, t);
        REQUIRE(got.size() == ref.size());
        for (std::size_t x = 0; x < ref.size(); ++x) wrong += static_cast<int>(got[x] != ref[x]);
      }
      CHECK(wrong == 0);
      for (int n = 1; n <= 100; ++n) {
        std::vector<std::uint8_t> px(static_cast<std::size_t>(3 * n));
        for (auto& b : px) b = static_cast<std::uint8_t>(byte(rng));
        std::vector<std::uint8_t> mask(static_cast<std::size_t>(n));
        for (auto& m : mask) m = static_cast<std::uint8_t>(byte(rng) < 128 ? 0 : 1);
        for (const bool use_bgr : {true, false}) {
          for (const bool use_mask : {false, true}) {
            INFO("n " << n << " bgr " << use_bgr << " mask " << use_mask);
            const std::uint8_t* m = use_mask ? mask.data() : nullptr;
            const auto ref =
                run_hs_kernel(&detail::hs_bins_row_scalar, px.data(), n, use_bgr, m, t);
            REQUIRE(run_hs_kernel(k.fn, px.data(), n, use_bgr, m, t) == ref);
            ++compared;
          }
        }
      }
    }
  }
  CHECK(compared == static_cast<int>(simd_kernels().size() * tables.size()) * 400);
}

TEST_CASE("SIMD kernels equal the scalar reference in every floating-point rounding mode",
          "[hs_kernel]") {
  const std::uint32_t seed = 31337u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  const HsHistogrammer h = make_histogrammer(30, 32, HsWeighting::Uniform, 20, 20);
  std::vector<std::uint8_t> px(3 * 1000);
  for (auto& b : px) b = static_cast<std::uint8_t>(byte(rng));
  std::vector<std::uint16_t> ref(detail::kHsRowBuffer);
  std::vector<std::uint16_t> got(detail::kHsRowBuffer);
  const int previous = std::fegetround();
  for (const int mode : {FE_TONEAREST, FE_DOWNWARD, FE_UPWARD, FE_TOWARDZERO}) {
    INFO("rounding mode " << mode);
    REQUIRE(std::fesetround(mode) == 0);
    for (const NamedKernel& k : simd_kernels()) {
      INFO("kernel " << k.name);
      CHECK(run_hs_kernel(k.fn, px.data(), 1000, true, nullptr, kernel_tables(h)) ==
            run_hs_kernel(&detail::hs_bins_row_scalar, px.data(), 1000, true, nullptr,
                          kernel_tables(h)));
    }
    // The rows form: 12 rows of 80 pixels (two tails of 16 in one AVX2 step).
    const int n_ref = detail::hs_bins_rows_scalar(px.data(), 240, 80, 12, false, nullptr, 0,
                                                  kernel_tables(h), ref.data());
    const int n_got = detail::hs_bins_rows(px.data(), 240, 80, 12, false, nullptr, 0,
                                           kernel_tables(h), got.data());
    REQUIRE(n_got == n_ref);
    std::sort(ref.begin(), ref.begin() + n_ref);
    std::sort(got.begin(), got.begin() + n_got);
    CHECK(std::equal(ref.begin(), ref.begin() + n_ref, got.begin()));
    // The counting form of the same rows.
    const auto slots = static_cast<std::size_t>(kernel_tables(h).trash + 1);
    std::vector<std::uint32_t> want(slots, 0);
    for (int i = 0; i < n_ref; ++i) ++want[ref[static_cast<std::size_t>(i)]];
    for (const pfollow::SimdKernel k :
         {pfollow::SimdKernel::Sse41, pfollow::SimdKernel::Avx2, pfollow::SimdKernel::Avx512Vbmi,
          pfollow::SimdKernel::Neon}) {
      if (!pfollow::kernel_available(pfollow::KernelFamily::Hs, k)) continue;
      INFO("counting with " << pfollow::to_string(k));
      std::vector<std::uint32_t> counted(slots, 0);
      const detail::HsCounters one{
          {counted.data(), counted.data(), counted.data(), counted.data()}};
      detail::hs_count_rows_with(k, px.data(), 240, 80, 12, false, nullptr, 0, kernel_tables(h),
                                 one);
      CHECK(counted == want);
    }
  }
  std::fesetround(previous);
}

TEST_CASE("counting forms count the scalar reference's indices", "[hs_kernel]") {
  const std::uint32_t seed = 4242u;
  INFO("seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  using pfollow::KernelFamily;
  using pfollow::SimdKernel;
  std::vector<SimdKernel> kernels{SimdKernel::Scalar};
  for (const SimdKernel k :
       {SimdKernel::Sse41, SimdKernel::Avx2, SimdKernel::Avx512Vbmi, SimdKernel::Neon})
    if (pfollow::kernel_available(KernelFamily::Hs, k)) kernels.push_back(k);
  std::vector<detail::HsKernelTables> tables{
      kernel_tables(make_histogrammer(30, 32)),
      kernel_tables(make_histogrammer(64, 64, HsWeighting::Uniform, 30, 32)),
      tables_without_multiplier(13, 32, 10, 0, [](int hue) { return (hue * 7) % 13; })};
  constexpr int kW = 200;
  constexpr int kH = 40;
  constexpr std::ptrdiff_t kStride = 3 * kW;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(kStride * kH));
  for (auto& b : img) b = static_cast<std::uint8_t>(byte(rng));
  std::vector<std::uint16_t> idx(detail::kHsRowBuffer);
  int compared = 0;
  for (const SimdKernel k : kernels) {
    for (std::size_t ti = 0; ti < tables.size(); ++ti) {
      const detail::HsKernelTables& t = tables[ti];
      const auto slots = static_cast<std::size_t>(t.trash + 1);
      for (int width = 1; width <= 120; ++width) {
        const int rows = std::min(detail::kHsRowChunk / width, 1 + width % 13);
        const std::ptrdiff_t m_step = width + 5;
        std::vector<std::uint8_t> mask(static_cast<std::size_t>(rows * m_step));
        std::uniform_int_distribution<int> mask_value(0, width % 3);  // width % 3 == 0: none
        for (auto& m : mask) m = static_cast<std::uint8_t>(mask_value(rng));
        std::uniform_int_distribution<int> pick_x(0, kW - width);
        std::uniform_int_distribution<int> pick_y(0, kH - rows);
        const int x = pick_x(rng);
        const int y = pick_y(rng);
        const std::uint8_t* px = img.data() + y * kStride + 3 * x;
        const bool bgr = width % 2 == 0;
        for (const bool use_mask : {false, true}) {
          for (const bool shared : {false, true}) {  // shared: all four sub-histograms one array
            INFO("kernel " << pfollow::to_string(k) << " table " << ti << " width " << width
                           << " rows " << rows << " mask " << use_mask << " shared " << shared);
            const std::uint8_t* m = use_mask ? mask.data() : nullptr;
            std::vector<std::uint32_t> want(slots, 0);
            const int n = detail::hs_bins_rows_scalar(px, kStride, width, rows, bgr, m, m_step, t,
                                                      idx.data());
            for (int i = 0; i < n; ++i) ++want[idx[static_cast<std::size_t>(i)]];
            std::vector<std::uint32_t> got(4 * slots, 0);
            const std::size_t step = shared ? 0 : slots;
            const detail::HsCounters sub{
                {got.data(), got.data() + step, got.data() + 2 * step, got.data() + 3 * step}};
            detail::hs_count_rows_with(k, px, kStride, width, rows, bgr, m, m_step, t, sub);
            for (std::size_t b = 0; b < slots; ++b)
              got[b] += shared ? 0 : got[b + slots] + got[b + 2 * slots] + got[b + 3 * slots];
            REQUIRE(std::equal(want.begin(), want.end(), got.begin()));
            ++compared;
          }
        }
      }
    }
  }
  CHECK(compared == static_cast<int>(kernels.size() * tables.size()) * 120 * 4);
}
