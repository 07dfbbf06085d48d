// Test fixture: the CLUT segmentation kernels of pfollow/detail/clut_kernel.hpp as function
// pointers: the scalar reference, the portable blocked loop, each SIMD kernel this CPU runs
// (through clut_segment_with(), the way tests and benchmarks pick a kernel) and, optionally, the
// library's choice. Core only (pfollow::pfollow).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pfollow/clut_tracker.hpp"
#include "pfollow/detail/clut_kernel.hpp"
#include "pfollow/detail/simd.hpp"

namespace pfollow::test {

using ClutKernelFn = detail::ClutSums (*)(const ImageView&, const Rect&, const std::uint8_t*,
                                          const std::uint8_t*, int, std::uint8_t*,
                                          std::ptrdiff_t) noexcept;
struct ClutKernelPath {
  const char* name;
  ClutKernelFn fn;
};

/// Kernel K through clut_segment_with().
template <SimdKernel K>
detail::ClutSums clut_with(const ImageView& image, const Rect& w, const std::uint8_t* lut_r,
                           const std::uint8_t* lut_g, int min_sum, std::uint8_t* mask,
                           std::ptrdiff_t mask_stride) noexcept {
  return detail::clut_segment_with(K, image, w, lut_r, lut_g, min_sum, mask, mask_stride);
}

/// Every kernel this build compiled and this CPU runs, the scalar reference first (the blocked
/// loop of the Sse2 kernel is portable: always there), then the library's choice unless
/// with_choice is false (it is one of the others: test_clut_kernel checks that).
inline std::vector<ClutKernelPath> clut_kernel_paths(bool with_choice = true) {
  std::vector<ClutKernelPath> k{{"Scalar", &detail::clut_segment_scalar},
                                {"Sse2 (blocked loop)", &detail::clut_segment_sse2}};
  if (kernel_available(KernelFamily::Clut, SimdKernel::Sse41))
    k.push_back({"Sse41", &clut_with<SimdKernel::Sse41>});
  if (kernel_available(KernelFamily::Clut, SimdKernel::Avx2))
    k.push_back({"Avx2", &clut_with<SimdKernel::Avx2>});
  if (kernel_available(KernelFamily::Clut, SimdKernel::Avx512Vnni))
    k.push_back({"Avx512Vnni", &clut_with<SimdKernel::Avx512Vnni>});
  if (kernel_available(KernelFamily::Clut, SimdKernel::Neon))
    k.push_back({"Neon", &clut_with<SimdKernel::Neon>});
  if (with_choice) k.push_back({"clut_segment (the library's choice)", &detail::clut_segment});
  return k;
}

}  // namespace pfollow::test
