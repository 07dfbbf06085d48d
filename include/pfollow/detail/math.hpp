/// @file
/// Small shared helpers of the numeric components: pi in any floating-point type and the
/// non-deduced-type alias that keeps scalar arguments out of template deduction.
#pragma once

namespace pfollow::detail {

/// pi, pi/2 and 2 pi, rounded once to Scalar.
template <typename Scalar>
inline constexpr Scalar kPi = static_cast<Scalar>(3.14159265358979323846264338327950288L);
template <typename Scalar>
inline constexpr Scalar kHalfPi = static_cast<Scalar>(1.57079632679489661923132169163975144L);
template <typename Scalar>
inline constexpr Scalar kTwoPi = static_cast<Scalar>(6.28318530717958647692528676655900577L);

template <typename T>
struct NonDeduced {
  using type = T;
};
/// T in a parameter that must not take part in deduction (Scalar comes from another argument, e.g.
/// the config), so that `f(config, 0.5)` works for a float config.
template <typename T>
using non_deduced_t = typename NonDeduced<T>::type;

}  // namespace pfollow::detail
