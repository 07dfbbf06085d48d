// Tests for pfollow/detail/simd.hpp: the compile-time instruction-set choice, the kernel choice of
// each family (run time or compile time) and the bit helpers.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pfollow/detail/simd.hpp"

using pfollow::KernelFamily;
using pfollow::SimdIsa;
using pfollow::SimdKernel;

namespace {

constexpr std::array<KernelFamily, 4> kFamilies = {
    KernelFamily::Clut, KernelFamily::Hs, KernelFamily::Depth, KernelFamily::HsIntersection};

// Kernels of a family from the best to the reference, as the library ranks them (the x86 ones and
// Neon are never in one build).
std::vector<SimdKernel> ranked(KernelFamily f) {
  switch (f) {
    case KernelFamily::Clut:
      return {SimdKernel::Avx512Vnni, SimdKernel::Avx2, SimdKernel::Sse41,
              SimdKernel::Sse2,       SimdKernel::Neon, SimdKernel::Scalar};
    case KernelFamily::Hs:
      return {SimdKernel::Avx512Vbmi, SimdKernel::Avx2, SimdKernel::Sse41, SimdKernel::Neon,
              SimdKernel::Scalar};
    case KernelFamily::Depth:
      return {SimdKernel::Avx512Bw, SimdKernel::Avx2, SimdKernel::Neon, SimdKernel::Scalar};
    case KernelFamily::HsIntersection:
      return {SimdKernel::Avx512Bw, SimdKernel::Avx2, SimdKernel::Sse2, SimdKernel::Scalar};
  }
  return {};
}

}  // namespace

TEST_CASE("simd_isa follows the compiler flags and PFOLLOW_FORCE_SCALAR", "[simd]") {
  constexpr SimdIsa isa = pfollow::simd_isa();  // usable in constant expressions
  INFO("simd_isa " << pfollow::to_string(isa));
#if defined(PFOLLOW_FORCE_SCALAR)
  CHECK(isa == SimdIsa::Scalar);
  CHECK_FALSE(pfollow::simd_compiled(SimdIsa::Sse2));
  CHECK_FALSE(pfollow::simd_compiled(SimdIsa::Avx2));
  CHECK_FALSE(pfollow::simd_compiled(SimdIsa::Avx512));
#elif defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && \
    defined(__AVX512DQ__) && defined(__AVX512VNNI__)
  CHECK(isa == SimdIsa::Avx512);
#elif defined(__AVX2__) && defined(__FMA__)
  CHECK(isa == SimdIsa::Avx2);
#elif defined(__SSE2__) || defined(_M_X64)
  CHECK(isa == SimdIsa::Sse2);
#else
  CHECK(isa == SimdIsa::Scalar);
#endif
  CHECK(pfollow::simd_compiled(isa));
  CHECK(pfollow::simd_compiled(SimdIsa::Scalar));
  CHECK(pfollow::cpu_supports(SimdIsa::Scalar));
  CHECK(pfollow::cpu_supports(isa));  // a binary built for this machine runs its own choice
  // The instruction sets are ordered: a CPU with one has the ones below (x86).
  if (pfollow::cpu_supports(SimdIsa::Avx512)) CHECK(pfollow::cpu_supports(SimdIsa::Avx2));
  if (pfollow::cpu_supports(SimdIsa::Avx2)) CHECK(pfollow::cpu_supports(SimdIsa::Sse2));
}

TEST_CASE("each family's kernels: which exist, which the compiler targets, which the CPU runs",
          "[simd]") {
  for (const KernelFamily f : kFamilies) {
    INFO("family " << pfollow::to_string(f));
    const std::vector<SimdKernel> mine = ranked(f);
    for (int i = 0; i < pfollow::kSimdKernelCount; ++i) {
      const auto k = static_cast<SimdKernel>(i);
      INFO("kernel " << pfollow::to_string(k));
      const bool of_family = std::find(mine.begin(), mine.end(), k) != mine.end();
      if (!of_family) CHECK_FALSE(pfollow::kernel_compiled(f, k));  // no such kernel
      if (pfollow::kernel_available(f, k)) {
        CHECK(pfollow::kernel_compiled(f, k));
        CHECK(pfollow::cpu_supports(k));
      }
#if defined(PFOLLOW_FORCE_SCALAR)
      CHECK(pfollow::kernel_compiled(f, k) == (k == SimdKernel::Scalar));
#elif defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
      // Target attributes: all of them but Neon.
      CHECK(pfollow::kernel_compiled(f, k) == (of_family && k != SimdKernel::Neon));
#elif defined(__aarch64__) && defined(__ARM_NEON)
      CHECK(pfollow::kernel_compiled(f, k) ==
            (k == SimdKernel::Scalar ||
             (k == SimdKernel::Neon && f != KernelFamily::HsIntersection)));
      CHECK(pfollow::kernel_available(f, k) == pfollow::kernel_compiled(f, k));
#endif
    }
    CHECK(pfollow::kernel_compiled(f, SimdKernel::Scalar));
    CHECK(pfollow::kernel_available(f, SimdKernel::Scalar));
    // compile_time_kernel: the best one the compiler flags target.
    constexpr SimdKernel clut_ct = pfollow::compile_time_kernel(KernelFamily::Clut);  // constexpr
    static_cast<void>(clut_ct);
    SimdKernel expect_ct = SimdKernel::Scalar;
    for (const SimdKernel k : mine) {
      if (pfollow::kernel_compiled(f, k) && pfollow::compiler_targets(k)) {
        expect_ct = k;
        break;
      }
    }
    CHECK(pfollow::compile_time_kernel(f) == expect_ct);
  }
#if !defined(PFOLLOW_FORCE_SCALAR) && defined(__AVX2__) && defined(__FMA__)
  CHECK(pfollow::compile_time_kernel(KernelFamily::Depth) != SimdKernel::Scalar);
#endif
#if !defined(PFOLLOW_FORCE_SCALAR) && defined(__aarch64__) && defined(__ARM_NEON)
  for (const KernelFamily f : kFamilies)  // no Neon intersection kernel: the scalar reference
    CHECK(pfollow::compile_time_kernel(f) ==
          (f == KernelFamily::HsIntersection ? SimdKernel::Scalar : SimdKernel::Neon));
#elif defined(__x86_64__) || defined(__i386__)
  CHECK_FALSE(pfollow::cpu_supports(SimdKernel::Neon));  // never on x86
  for (const KernelFamily f : kFamilies) CHECK_FALSE(pfollow::kernel_compiled(f, SimdKernel::Neon));
#endif
  // The CPU's features are nested as the kernels assume (x86).
  if (pfollow::cpu_supports(SimdKernel::Avx512Vnni) ||
      pfollow::cpu_supports(SimdKernel::Avx512Vbmi))
    CHECK(pfollow::cpu_supports(SimdKernel::Avx512Bw));
  if (pfollow::cpu_supports(SimdKernel::Avx512Bw)) CHECK(pfollow::cpu_supports(SimdKernel::Avx2));
  if (pfollow::cpu_supports(SimdKernel::Avx2)) CHECK(pfollow::cpu_supports(SimdKernel::Sse2));
  CHECK(pfollow::cpu_supports(SimdKernel::Avx2) == pfollow::cpu_supports(SimdIsa::Avx2));
  CHECK(pfollow::cpu_supports(SimdKernel::Avx512Vnni) == pfollow::cpu_supports(SimdIsa::Avx512));
}

TEST_CASE("kernel(): the best available kernel (run time) or the compiler's (compile time)",
          "[simd]") {
  for (const KernelFamily f : kFamilies) {
    const SimdKernel k = pfollow::kernel(f);
    INFO("family " << pfollow::to_string(f) << " runs " << pfollow::kernel_name(f));
    CHECK(std::strcmp(pfollow::kernel_name(f), pfollow::to_string(k)) == 0);
    CHECK(pfollow::kernel_available(f, k));
    CHECK(pfollow::kernel(f) == k);  // stable
#if defined(PFOLLOW_FORCE_SCALAR)
    CHECK(k == SimdKernel::Scalar);
    CHECK_FALSE(pfollow::kRuntimeKernelDispatch);
#elif defined(PFOLLOW_RUNTIME_DISPATCH)
    CHECK(pfollow::kRuntimeKernelDispatch);
    // No kernel ranked above the choice runs here; the choice does.
    for (const SimdKernel better : ranked(f)) {
      if (better == k) break;
      CHECK_FALSE(pfollow::kernel_available(f, better));
    }
#else
    CHECK_FALSE(pfollow::kRuntimeKernelDispatch);
    CHECK(k == pfollow::compile_time_kernel(f));
#endif
#if !defined(PFOLLOW_FORCE_SCALAR) && defined(__aarch64__) && defined(__ARM_NEON)
    const SimdKernel best =
        f == KernelFamily::HsIntersection ? SimdKernel::Scalar : SimdKernel::Neon;
    CHECK(k == best);  // the best kernel of every family there
    CHECK(std::string(pfollow::kernel_name(f)) == pfollow::to_string(best));
#endif
  }
}

TEST_CASE("kernel_summary names every family's kernel and the kind of choice", "[simd]") {
  const std::string s = pfollow::kernel_summary();
  INFO(s);
  std::size_t at = 0;
  for (const KernelFamily f : kFamilies) {  // in this order, "Family Kernel" each
    const std::string part = std::string(pfollow::to_string(f)) + " " + pfollow::kernel_name(f);
    const std::size_t p = s.find(part, at);
    REQUIRE(p != std::string::npos);
    at = p + part.size();
  }
  const std::string tail =
      pfollow::kRuntimeKernelDispatch ? " (run-time choice)" : " (compile-time choice)";
  REQUIRE(s.size() >= tail.size());
  CHECK(s.compare(s.size() - tail.size(), tail.size(), tail) == 0);
}

TEST_CASE("kernel(): threads asking at once all get the same answer", "[simd]") {
  // The cached choice is a function-local static, whose initialisation is thread-safe. Run alone
  // (-c or a filter) the threads race that first initialisation; otherwise they read the cache.
  std::array<std::array<SimdKernel, kFamilies.size()>, 4> seen{};
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < seen.size(); ++t) {
    threads.emplace_back([&seen, t] {
      for (std::size_t i = 0; i < kFamilies.size(); ++i) seen[t][i] = pfollow::kernel(kFamilies[i]);
    });
  }
  for (auto& th : threads) th.join();
  for (std::size_t i = 0; i < kFamilies.size(); ++i) {
    for (const auto& s : seen) CHECK(s[i] == pfollow::kernel(kFamilies[i]));
  }
}

TEST_CASE("SimdIsa names", "[simd]") {
  CHECK(std::string(pfollow::to_string(SimdIsa::Scalar)) == "Scalar");
  CHECK(std::string(pfollow::to_string(SimdIsa::Sse2)) == "Sse2");
  CHECK(std::string(pfollow::to_string(SimdIsa::Avx2)) == "Avx2");
  CHECK(std::string(pfollow::to_string(SimdIsa::Avx512)) == "Avx512");
  CHECK(std::string(pfollow::to_string(static_cast<SimdIsa>(9))) == "Unknown");
}

TEST_CASE("popcount32, lowest_bit32, highest_bit32 against bit-by-bit loops", "[simd]") {
  const std::uint32_t seed = 5u;
  UNSCOPED_INFO("seed " << seed);
  std::mt19937 rng(seed);
  for (int iter = 0; iter < 20000; ++iter) {
    std::uint32_t m = static_cast<std::uint32_t>(rng());
    if (iter % 3 == 0) m &= static_cast<std::uint32_t>(rng());  // sparser
    if (iter < 32) m = 1u << iter;                              // single bits
    int count = 0;
    int lowest = -1;
    int highest = -1;
    for (int k = 0; k < 32; ++k) {
      if (((m >> k) & 1u) == 0) continue;
      ++count;
      if (lowest < 0) lowest = k;
      highest = k;
    }
    INFO("mask " << m);
    CHECK(pfollow::detail::popcount32(m) == count);
    if (m != 0) {
      CHECK(pfollow::detail::lowest_bit32(m) == lowest);
      CHECK(pfollow::detail::highest_bit32(m) == highest);
    }
  }
  CHECK(pfollow::detail::popcount32(0u) == 0);
  CHECK(pfollow::detail::popcount32(0xFFFFFFFFu) == 32);
}
