// Tests for pfollow/detail/simd.hpp: the compile-time instruction-set choice and the bit helpers.
#include <catch2/catch.hpp>

#include <cstdint>
#include <random>
#include <string>

#include "pfollow/detail/simd.hpp"

using pfollow::SimdIsa;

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
