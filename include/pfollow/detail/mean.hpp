/// @file
/// Small numeric helpers shared by components (pfollow::detail).
#pragma once

#include <cstdint>
#include <limits>

namespace pfollow::detail {

/// sum / count as Scalar (computed in double), or NaN when count is 0: "nothing to average".
template <typename Scalar>
[[nodiscard]] inline Scalar mean_or_nan(std::int64_t sum, std::int64_t count) noexcept {
  return count > 0 ? static_cast<Scalar>(static_cast<double>(sum) / static_cast<double>(count))
                   : std::numeric_limits<Scalar>::quiet_NaN();
}

}  // namespace pfollow::detail
