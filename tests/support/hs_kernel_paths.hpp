// Test fixture: a histogrammer of a given shape and gates, the hue-saturation row kernels of
// pfollow/detail/hs_kernel.hpp as function pointers (each SIMD kernel this CPU runs through
// hs_bins_row_with(), the way tests and benchmarks pick a kernel), and a driver that runs one over
// a row of any length. Core only (pfollow::pfollow); include after catch2/catch.hpp.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pfollow/detail/hs_kernel.hpp"
#include "pfollow/detail/simd.hpp"
#include "pfollow/hs_histogram.hpp"

namespace pfollow::test {

/// A histogrammer of h_bins x s_bins with weighting w and gates s_min, v_min (the config must be
/// valid: REQUIRE).
inline HsHistogrammer make_histogrammer(int h_bins = 30, int s_bins = 32,
                                        HsWeighting w = HsWeighting::Uniform, int s_min = 0,
                                        int v_min = 0) {
  HsHistogramConfig c;
  c.h_bins = h_bins;
  c.s_bins = s_bins;
  c.weighting = w;
  c.s_min = s_min;
  c.v_min = v_min;
  auto h = HsHistogrammer::create(c);
  REQUIRE(h.has_value());
  return *h;
}

/// The histogrammer's per-pixel kernel tables (the detail:: accessor).
inline const detail::HsKernelTables& kernel_tables(const HsHistogrammer& h) noexcept {
  return detail::HsHistogrammerAccess::kernel_tables(h);
}

/// One row kernel of detail/hs_kernel.hpp (signature of detail::hs_bins_row).
using HsRowKernel = int (*)(const std::uint8_t*, int, bool, const std::uint8_t*,
                            const detail::HsKernelTables&, std::uint16_t*) noexcept;
struct NamedHsKernel {
  const char* name;
  HsRowKernel fn;
};

/// Kernel K through hs_bins_row_with().
template <SimdKernel K>
int hs_row_with(const std::uint8_t* px, int width, bool bgr, const std::uint8_t* mask,
                const detail::HsKernelTables& t, std::uint16_t* out) noexcept {
  return detail::hs_bins_row_with(K, px, width, bgr, mask, t, out);
}

/// The SIMD row kernels this CPU can run (the scalar reference is not in the list).
inline std::vector<NamedHsKernel> hs_simd_kernels() {
  std::vector<NamedHsKernel> k;
  if (kernel_available(KernelFamily::Hs, SimdKernel::Sse41))
    k.push_back({"Sse41", &hs_row_with<SimdKernel::Sse41>});
  if (kernel_available(KernelFamily::Hs, SimdKernel::Avx2))
    k.push_back({"Avx2", &hs_row_with<SimdKernel::Avx2>});
  if (kernel_available(KernelFamily::Hs, SimdKernel::Avx512Vbmi))
    k.push_back({"Avx512Vbmi", &hs_row_with<SimdKernel::Avx512Vbmi>});
  if (kernel_available(KernelFamily::Hs, SimdKernel::Neon))
    k.push_back({"Neon", &hs_row_with<SimdKernel::Neon>});
  return k;
}

/// Runs `fn` over a row of any length (in kHsRowChunk pieces); returns the indices written.
inline std::vector<std::uint16_t> run_hs_kernel(HsRowKernel fn, const std::uint8_t* px, int width,
                                                bool bgr, const std::uint8_t* mask,
                                                const detail::HsKernelTables& t) {
  std::vector<std::uint16_t> all;
  std::vector<std::uint16_t> buf(detail::kHsRowBuffer);
  for (int x0 = 0; x0 < width; x0 += detail::kHsRowChunk) {
    const int len = std::min(detail::kHsRowChunk, width - x0);
    const int n = fn(px + 3 * x0, len, bgr, mask != nullptr ? mask + x0 : nullptr, t, buf.data());
    all.insert(all.end(), buf.begin(), buf.begin() + n);
  }
  return all;
}

}  // namespace pfollow::test
