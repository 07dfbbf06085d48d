/// @file
/// Which SIMD kernels pfollow runs, and the machinery to compile and choose them.
///
/// Four kernel families (KernelFamily) choose their kernel (SimdKernel) independently:
/// - Clut (detail/clut_kernel.hpp): Avx512Vnni, Avx2, Sse41, Sse2, Neon, Scalar;
/// - Hs (detail/hs_kernel.hpp): Avx512Vbmi, Avx2, Sse41, Neon, Scalar;
/// - Depth (detail/depth_kernel.hpp): Avx512Bw, Avx2, Neon, Scalar;
/// - HsIntersection (detail/hs_intersection_kernel.hpp): Avx512Bw, Avx2, Sse2, Scalar.
/// Every kernel of a family gives bit-identical results (the tests compare each with Scalar).
/// Neon kernels (AArch64 Advanced SIMD, which every AArch64 CPU has) are compiled on AArch64 only
/// and are there the best kernel of every family but HsIntersection (which runs its scalar
/// reference there, a loop the compiler vectorises); x86 builds do not contain them.
///
/// Choice (kernel()):
/// - run time, the default, with GCC or Clang on x86: every kernel is compiled in every build with
///   `__attribute__((target(...)))` on its function, and the first call of a family asks the CPU
///   (__builtin_cpu_supports) for the best kernel it runs; the answer is cached in a function-local
///   static (thread-safe initialisation, no allocation). A distribution's baseline `-O2` build thus
///   runs AVX-512 on a CPU that has it. Cost: one load and one switch per frame (per row for Hs).
/// - compile time, with the macro `PFOLLOW_COMPILE_TIME_DISPATCH` (CMake: `-DPFOLLOW_DISPATCH=
///   compile`), on other compilers and on other architectures (AArch64: Neon): the best kernel the
///   compiler flags target (e.g. `-march=native`), fixed at compile time (compile_time_kernel());
///   such a binary needs a CPU with those flags.
/// - `PFOLLOW_FORCE_SCALAR` (a macro, or the CMake option of the same name): Scalar everywhere; no
///   SIMD kernel is compiled.
/// Tests and benchmarks run a given kernel through each family's `*_with(SimdKernel, ...)` function
/// (when kernel_available()).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>

#if !defined(PFOLLOW_FORCE_SCALAR) && \
    (defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2))
#include <emmintrin.h>
#define PFOLLOW_HAVE_SSE2 1
#endif

// AVX2 / AVX-512 kernels: compiled with target attributes on GCC / Clang (x86), or when the
// compiler targets the ISA anyway (e.g. MSVC /arch:AVX512).
#if !defined(PFOLLOW_FORCE_SCALAR) && (defined(__x86_64__) || defined(__i386__)) && \
    defined(__GNUC__)
#include <immintrin.h>
#define PFOLLOW_HAVE_TARGET_ATTRIBUTES 1
#define PFOLLOW_HAVE_AVX2_KERNELS 1
#define PFOLLOW_HAVE_AVX512_KERNELS 1
#define PFOLLOW_HAVE_AVX512BW_KERNELS 1
#define PFOLLOW_HAVE_SSE41_KERNELS 1
#define PFOLLOW_TARGET_SSE41 __attribute__((target("ssse3,sse4.1")))
#define PFOLLOW_TARGET_AVX2 __attribute__((target("avx2,fma,bmi,bmi2,popcnt")))
#define PFOLLOW_TARGET_AVX512                                                   \
  __attribute__((                                                               \
      target("avx512f,avx512bw,avx512vl,avx512dq,avx512vnni,avx2,fma,bmi,bmi2," \
             "popcnt")))
#define PFOLLOW_TARGET_AVX512BW \
  __attribute__((target("avx512f,avx512bw,avx512vl,avx2,fma,bmi,bmi2,popcnt")))
#elif !defined(PFOLLOW_FORCE_SCALAR) && defined(__AVX2__)
#include <immintrin.h>
#define PFOLLOW_HAVE_AVX2_KERNELS 1
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && \
    defined(__AVX512DQ__) && defined(__AVX512VNNI__)
#define PFOLLOW_HAVE_AVX512_KERNELS 1
#endif
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define PFOLLOW_HAVE_AVX512BW_KERNELS 1
#endif
#define PFOLLOW_HAVE_SSE41_KERNELS 1
#define PFOLLOW_TARGET_SSE41
#define PFOLLOW_TARGET_AVX2
#define PFOLLOW_TARGET_AVX512
#define PFOLLOW_TARGET_AVX512BW
#endif

// Neon kernels: AArch64 only (Advanced SIMD is part of the AArch64 baseline).
#if !defined(PFOLLOW_FORCE_SCALAR) && defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#define PFOLLOW_HAVE_NEON_KERNELS 1
#endif

// Run-time choice: the default where the kernels carry target attributes.
#if defined(PFOLLOW_HAVE_TARGET_ATTRIBUTES) && !defined(PFOLLOW_COMPILE_TIME_DISPATCH)
#define PFOLLOW_RUNTIME_DISPATCH 1
#endif

// GCC 12's AVX-512 intrinsics start from _mm512_undefined_*() and trip -W(maybe-)uninitialized when
// inlined (GCC bug 105593): AVX-512 kernels sit between these two.
#if defined(__GNUC__) && !defined(__clang__)
#define PFOLLOW_AVX512_WARNINGS_BEGIN                                                  \
  _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wuninitialized\"") \
      _Pragma("GCC diagnostic ignored \"-Wmaybe-uninitialized\"")
#define PFOLLOW_AVX512_WARNINGS_END _Pragma("GCC diagnostic pop")
#else
#define PFOLLOW_AVX512_WARNINGS_BEGIN
#define PFOLLOW_AVX512_WARNINGS_END
#endif

// What the compiler flags target (the compile-time choice).
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && \
    defined(__AVX512DQ__) && defined(__AVX512VNNI__)
#define PFOLLOW_TARGETS_AVX512VNNI 1
#endif
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define PFOLLOW_TARGETS_AVX512BW 1
#endif
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VBMI__)
#define PFOLLOW_TARGETS_AVX512VBMI 1
#endif
#if defined(__AVX2__) && (defined(__FMA__) || defined(_MSC_VER))
#define PFOLLOW_TARGETS_AVX2 1
#endif
#if (defined(__SSSE3__) && defined(__SSE4_1__)) || defined(PFOLLOW_TARGETS_AVX2)
#define PFOLLOW_TARGETS_SSE41 1
#endif

// The compile-time choice of the CLUT family (simd_isa()).
#if defined(PFOLLOW_HAVE_AVX512_KERNELS) && defined(PFOLLOW_TARGETS_AVX512VNNI)
#define PFOLLOW_USE_AVX512 1
#elif defined(PFOLLOW_HAVE_AVX2_KERNELS) && defined(PFOLLOW_TARGETS_AVX2)
#define PFOLLOW_USE_AVX2 1
#endif

namespace pfollow {

/// x86 instruction sets of pfollow's CLUT kernels, in increasing order (Scalar elsewhere, e.g. on
/// AArch64, whose Neon kernels SimdKernel names).
enum class SimdIsa : std::uint8_t {
  Scalar,  ///< portable C++ (the reference)
  Sse2,    ///< SSE2 (x86-64 baseline)
  Avx2,    ///< AVX2 + FMA
  Avx512,  ///< AVX-512 F, BW, VL, DQ, VNNI (Ice Lake, Zen 4 and later)
};

[[nodiscard]] constexpr const char* to_string(SimdIsa isa) noexcept {
  switch (isa) {
    case SimdIsa::Scalar:
      return "Scalar";
    case SimdIsa::Sse2:
      return "Sse2";
    case SimdIsa::Avx2:
      return "Avx2";
    case SimdIsa::Avx512:
      return "Avx512";
  }
  return "Unknown";
}

/// The instruction set the compiler flags target, as the CLUT family sees it (its compile-time
/// kernel). With run-time dispatch (the default) the kernels actually run are kernel()'s.
[[nodiscard]] constexpr SimdIsa simd_isa() noexcept {
#if defined(PFOLLOW_USE_AVX512)
  return SimdIsa::Avx512;
#elif defined(PFOLLOW_USE_AVX2)
  return SimdIsa::Avx2;
#elif defined(PFOLLOW_HAVE_SSE2)
  return SimdIsa::Sse2;
#else
  return SimdIsa::Scalar;
#endif
}

/// True when this build contains CLUT kernels for `isa` (callable only if cpu_supports(isa) too).
[[nodiscard]] constexpr bool simd_compiled(SimdIsa isa) noexcept {
  switch (isa) {
    case SimdIsa::Scalar:
      return true;
    case SimdIsa::Sse2:
#if defined(PFOLLOW_HAVE_SSE2)
      return true;
#else
      return false;
#endif
    case SimdIsa::Avx2:
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
      return true;
#else
      return false;
#endif
    case SimdIsa::Avx512:
#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
      return true;
#else
      return false;
#endif
  }
  return false;
}

/// True when the running CPU executes `isa` (run-time query, for tests and benchmarks; GCC / Clang
/// on x86 ask the CPU, other compilers answer for the compile-time choice only).
[[nodiscard]] inline bool cpu_supports(SimdIsa isa) noexcept {
  switch (isa) {
    case SimdIsa::Scalar:
      return true;
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
    case SimdIsa::Sse2:
      return __builtin_cpu_supports("sse2");
    case SimdIsa::Avx2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case SimdIsa::Avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vnni");
#else
    case SimdIsa::Sse2:
    case SimdIsa::Avx2:
    case SimdIsa::Avx512:
      return static_cast<int>(isa) <= static_cast<int>(simd_isa());
#endif
  }
  return false;
}

/// The kernel families, each with its own choice of kernel.
enum class KernelFamily : std::uint8_t {
  Clut,            ///< CLUT segmentation of [P1] (clut_tracker.hpp, detail/clut_kernel.hpp)
  Hs,              ///< hue-saturation bin indices of [P2] (hs_histogram.hpp, detail/hs_kernel.hpp)
  Depth,           ///< packed Kinect v1 segmentation and closest depth (depth_frame.hpp,
                   ///< detail/depth_kernel.hpp)
  HsIntersection,  ///< histogram intersection sums of [P2] Eq. (2) (hs_histogram.hpp,
                   ///< detail/hs_intersection_kernel.hpp)
};

[[nodiscard]] constexpr const char* to_string(KernelFamily f) noexcept {
  switch (f) {
    case KernelFamily::Clut:
      return "Clut";
    case KernelFamily::Hs:
      return "Hs";
    case KernelFamily::Depth:
      return "Depth";
    case KernelFamily::HsIntersection:
      return "HsIntersection";
  }
  return "Unknown";
}

/// The kernels, named by the instructions they need (on x86 the AVX ones also need AVX2, FMA,
/// BMI1, BMI2 and POPCNT, which every CPU with AVX2 has; Neon is AArch64's Advanced SIMD).
enum class SimdKernel : std::uint8_t {
  Scalar,      ///< portable C++: the reference of every family
  Sse2,        ///< SSE2, the x86-64 baseline (Clut, HsIntersection)
  Avx2,        ///< AVX2 (every family)
  Avx512Bw,    ///< AVX-512 F, BW, VL: Skylake-SP and later, Zen 4 (Depth, HsIntersection)
  Avx512Vnni,  ///< AVX-512 F, BW, VL, DQ, VNNI: Cascade Lake, Ice Lake and later, Zen 4 (Clut)
  Avx512Vbmi,  ///< AVX-512 F, BW, VBMI: Ice Lake and later, Zen 4 (Hs)
  Neon,        ///< AArch64 Advanced SIMD, every AArch64 CPU (Clut, Hs, Depth; AArch64 builds only)
  Sse41,  ///< SSSE3 + SSE4.1, no AVX: e.g. Atom / Celeron / Pentium of the Goldmont family (Clut,
          ///< Hs)
};

[[nodiscard]] constexpr const char* to_string(SimdKernel k) noexcept {
  switch (k) {
    case SimdKernel::Scalar:
      return "Scalar";
    case SimdKernel::Sse2:
      return "Sse2";
    case SimdKernel::Avx2:
      return "Avx2";
    case SimdKernel::Avx512Bw:
      return "Avx512Bw";
    case SimdKernel::Avx512Vnni:
      return "Avx512Vnni";
    case SimdKernel::Avx512Vbmi:
      return "Avx512Vbmi";
    case SimdKernel::Neon:
      return "Neon";
    case SimdKernel::Sse41:
      return "Sse41";
  }
  return "Unknown";
}

/// Number of SimdKernel values (for loops over all of them).
inline constexpr int kSimdKernelCount = 8;

/// True when the kernels are chosen at run time from the CPU (the default on GCC / Clang for x86),
/// false when they are fixed at compile time (PFOLLOW_COMPILE_TIME_DISPATCH, PFOLLOW_FORCE_SCALAR,
/// other compilers, other architectures).
inline constexpr bool kRuntimeKernelDispatch =
#if defined(PFOLLOW_RUNTIME_DISPATCH)
    true;
#else
    false;
#endif

/// True when this build contains kernel k of family f.
[[nodiscard]] constexpr bool kernel_compiled(KernelFamily f, SimdKernel k) noexcept {
  if (k == SimdKernel::Scalar) return true;
#if defined(PFOLLOW_HAVE_NEON_KERNELS)
  if (k == SimdKernel::Neon) return f != KernelFamily::HsIntersection;  // every other family
#endif
  switch (f) {
    case KernelFamily::Clut:
#if defined(PFOLLOW_HAVE_SSE2)
      if (k == SimdKernel::Sse2) return true;
#endif
#if defined(PFOLLOW_HAVE_SSE41_KERNELS)
      if (k == SimdKernel::Sse41) return true;
#endif
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
      if (k == SimdKernel::Avx2) return true;
#endif
#if defined(PFOLLOW_HAVE_AVX512_KERNELS)
      if (k == SimdKernel::Avx512Vnni) return true;
#endif
      return false;
    case KernelFamily::Hs:
#if defined(PFOLLOW_HAVE_TARGET_ATTRIBUTES)
      return k == SimdKernel::Sse41 || k == SimdKernel::Avx2 || k == SimdKernel::Avx512Vbmi;
#else
      return false;
#endif
    case KernelFamily::Depth:
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
      if (k == SimdKernel::Avx2) return true;
#endif
#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
      if (k == SimdKernel::Avx512Bw) return true;
#endif
      return false;
    case KernelFamily::HsIntersection:
#if defined(PFOLLOW_HAVE_SSE2)
      if (k == SimdKernel::Sse2) return true;
#endif
#if defined(PFOLLOW_HAVE_AVX2_KERNELS)
      if (k == SimdKernel::Avx2) return true;
#endif
#if defined(PFOLLOW_HAVE_AVX512BW_KERNELS)
      if (k == SimdKernel::Avx512Bw) return true;
#endif
      return false;
  }
  return false;
}

/// True when the compiler flags target kernel k's instructions (e.g. `-march=native`).
[[nodiscard]] constexpr bool compiler_targets(SimdKernel k) noexcept {
  switch (k) {
    case SimdKernel::Scalar:
      return true;
    case SimdKernel::Sse2:
#if defined(__SSE2__) || defined(_M_X64) || (defined(_M_IX86_FP) && _M_IX86_FP >= 2)
      return true;
#else
      return false;
#endif
    case SimdKernel::Sse41:
#if defined(PFOLLOW_TARGETS_SSE41)
      return true;
#else
      return false;
#endif
    case SimdKernel::Avx2:
#if defined(PFOLLOW_TARGETS_AVX2)
      return true;
#else
      return false;
#endif
    case SimdKernel::Avx512Bw:
#if defined(PFOLLOW_TARGETS_AVX512BW)
      return true;
#else
      return false;
#endif
    case SimdKernel::Avx512Vnni:
#if defined(PFOLLOW_TARGETS_AVX512VNNI)
      return true;
#else
      return false;
#endif
    case SimdKernel::Avx512Vbmi:
#if defined(PFOLLOW_TARGETS_AVX512VBMI)
      return true;
#else
      return false;
#endif
    case SimdKernel::Neon:
#if defined(__aarch64__) && defined(__ARM_NEON)
      return true;
#else
      return false;
#endif
  }
  return false;
}

/// True when the running CPU executes kernel k's instructions (GCC / Clang on x86 ask the CPU;
/// other compilers and architectures answer compiler_targets(k): on AArch64 Neon is always there).
[[nodiscard]] inline bool cpu_supports(SimdKernel k) noexcept {
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
  __builtin_cpu_init();  // idempotent; needed only before the constructors of libgcc have run
  const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                    __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") &&
                    __builtin_cpu_supports("popcnt");
  const bool avx512bw = avx2 && __builtin_cpu_supports("avx512f") &&
                        __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl");
  switch (k) {
    case SimdKernel::Scalar:
      return true;
    case SimdKernel::Sse2:
      return __builtin_cpu_supports("sse2");
    case SimdKernel::Sse41:
      return __builtin_cpu_supports("ssse3") && __builtin_cpu_supports("sse4.1");
    case SimdKernel::Avx2:
      return avx2;
    case SimdKernel::Avx512Bw:
      return avx512bw;
    case SimdKernel::Avx512Vnni:
      return avx512bw && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vnni");
    case SimdKernel::Avx512Vbmi:
      return avx512bw && __builtin_cpu_supports("avx512vbmi");
    case SimdKernel::Neon:
      return false;
  }
  return false;
#else
  return compiler_targets(k);
#endif
}

/// True when kernel k of family f is in this build and runs on this CPU.
[[nodiscard]] inline bool kernel_available(KernelFamily f, SimdKernel k) noexcept {
  return kernel_compiled(f, k) && cpu_supports(k);
}

/// The kernel of family f that the compiler flags select: the best one compiled and targeted.
[[nodiscard]] constexpr SimdKernel compile_time_kernel(KernelFamily f) noexcept {
  const auto pick = [f](SimdKernel a, SimdKernel b, SimdKernel c, SimdKernel d,
                        SimdKernel e = SimdKernel::Scalar) {
    for (const SimdKernel k : {a, b, c, d, e})
      if (kernel_compiled(f, k) && compiler_targets(k)) return k;
    return SimdKernel::Scalar;
  };
  switch (f) {
    case KernelFamily::Clut:
      return pick(SimdKernel::Avx512Vnni, SimdKernel::Avx2, SimdKernel::Sse41, SimdKernel::Sse2,
                  SimdKernel::Neon);
    case KernelFamily::Hs:
      return pick(SimdKernel::Avx512Vbmi, SimdKernel::Avx2, SimdKernel::Sse41, SimdKernel::Neon);
    case KernelFamily::Depth:
      return pick(SimdKernel::Avx512Bw, SimdKernel::Avx2, SimdKernel::Neon, SimdKernel::Scalar);
    case KernelFamily::HsIntersection:
      return pick(SimdKernel::Avx512Bw, SimdKernel::Avx2, SimdKernel::Sse2, SimdKernel::Scalar);
  }
  return SimdKernel::Scalar;
}

namespace detail {

/// The best kernel of family f that this CPU runs (asks the CPU: call once and cache).
[[nodiscard]] inline SimdKernel best_available_kernel(KernelFamily f) noexcept {
  // Best first; Neon (AArch64) and the x86 kernels are never in one build.
  SimdKernel order[5] = {SimdKernel::Neon, SimdKernel::Neon, SimdKernel::Neon, SimdKernel::Neon,
                         SimdKernel::Neon};
  switch (f) {
    case KernelFamily::Clut:
      order[0] = SimdKernel::Avx512Vnni;
      order[1] = SimdKernel::Avx2;
      order[2] = SimdKernel::Sse41;
      order[3] = SimdKernel::Sse2;
      break;
    case KernelFamily::Hs:
      order[0] = SimdKernel::Avx512Vbmi;
      order[1] = SimdKernel::Avx2;
      order[2] = SimdKernel::Sse41;
      break;
    case KernelFamily::Depth:
      order[0] = SimdKernel::Avx512Bw;
      order[1] = SimdKernel::Avx2;
      break;
    case KernelFamily::HsIntersection:
      order[0] = SimdKernel::Avx512Bw;
      order[1] = SimdKernel::Avx2;
      order[2] = SimdKernel::Sse2;
      break;
  }
  for (const SimdKernel k : order)
    if (kernel_available(f, k)) return k;
  return SimdKernel::Scalar;
}

/// best_available_kernel(F), asked once per process (thread-safe static initialisation).
template <KernelFamily F>
[[nodiscard]] inline SimdKernel cached_kernel() noexcept {
  static const SimdKernel k = best_available_kernel(F);
  return k;
}

}  // namespace detail

/// The kernel family f runs in this process: the best the CPU executes (run-time dispatch) or
/// compile_time_kernel(f) (compile-time dispatch). Never changes during a run.
[[nodiscard]] inline SimdKernel kernel(KernelFamily f) noexcept {
#if defined(PFOLLOW_RUNTIME_DISPATCH)
  switch (f) {
    case KernelFamily::Clut:
      return detail::cached_kernel<KernelFamily::Clut>();
    case KernelFamily::Hs:
      return detail::cached_kernel<KernelFamily::Hs>();
    case KernelFamily::Depth:
      return detail::cached_kernel<KernelFamily::Depth>();
    case KernelFamily::HsIntersection:
      return detail::cached_kernel<KernelFamily::HsIntersection>();
  }
  return SimdKernel::Scalar;
#else
  return compile_time_kernel(f);
#endif
}

/// Name of the kernel family f runs: to_string(kernel(f)), e.g. "Avx512Vnni".
[[nodiscard]] inline const char* kernel_name(KernelFamily f) noexcept {
  return to_string(kernel(f));
}

/// Every family's kernel in one line, for logs and benchmark headers: "Clut Avx512Vnni, Hs
/// Avx512Vbmi, Depth Avx512Bw, HsIntersection Avx512Bw (run-time choice)". Allocates (a string).
[[nodiscard]] inline std::string kernel_summary() {
  std::string s;
  for (const KernelFamily f :
       {KernelFamily::Clut, KernelFamily::Hs, KernelFamily::Depth, KernelFamily::HsIntersection}) {
    if (!s.empty()) s += ", ";
    s += to_string(f);
    s += ' ';
    s += kernel_name(f);
  }
  return s + (kRuntimeKernelDispatch ? " (run-time choice)" : " (compile-time choice)");
}

namespace detail {

/// Number of set bits of m.
[[nodiscard]] inline int popcount32(std::uint32_t m) noexcept {
#if defined(__GNUC__)
  return __builtin_popcount(m);
#else
  int n = 0;
  for (; m != 0; m &= m - 1) ++n;
  return n;
#endif
}

/// Index of the lowest set bit. Precondition: m != 0.
[[nodiscard]] inline int lowest_bit32(std::uint32_t m) noexcept {
#if defined(__GNUC__)
  return __builtin_ctz(m);
#else
  int i = 0;
  while (((m >> i) & 1u) == 0) ++i;
  return i;
#endif
}

/// Index of the highest set bit. Precondition: m != 0.
[[nodiscard]] inline int highest_bit32(std::uint32_t m) noexcept {
#if defined(__GNUC__)
  return 31 - __builtin_clz(m);
#else
  int i = 31;
  while (((m >> i) & 1u) == 0) --i;
  return i;
#endif
}

}  // namespace detail
}  // namespace pfollow
