/// @file
/// First-order-plus-dead-time (FOPDT) plant model G(s) = K e^(-θ s) / (T s + 1): the model that
/// motor identification fits and PID tuning rules take ([P2] Sec. 4.2: the wheel motor's
/// transfer function, identified from 200 velocity samples).
///
/// simulate_zoh() is the exact sampled response of G(s) to a piecewise-constant (zero-order hold)
/// input with any delay, fractional delays included (the modified z-transform): with a = exp(-Ts /
/// T), θ = (d + f) Ts (d integer, 0 <= f < 1) and g = a^(1 - f),
///   x[k+1] = a x[k] + K (1 - g) u[k-d] + K (g - a) u[k-d-1],   y[k] = x[k] + offset,
/// where u[k] is held on [k Ts, (k+1) Ts) and y[k] is sampled at k Ts. The plant starts at rest:
/// u[j] = u[0] for j < 0 and x[0] = K u[0].
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "pfollow/expected.hpp"

namespace pfollow {

/// Errors of FopdtModel::validate().
enum class FopdtError : std::uint8_t {
  Ok,
  NonFinite,        ///< a field is NaN or infinite
  ZeroGain,         ///< gain == 0: the input does not move the output
  BadTimeConstant,  ///< time_constant_s <= 0
  NegativeDelay,    ///< delay_s < 0
};

[[nodiscard]] constexpr const char* to_string(FopdtError e) noexcept {
  switch (e) {
    case FopdtError::Ok:
      return "Ok";
    case FopdtError::NonFinite:
      return "NonFinite";
    case FopdtError::ZeroGain:
      return "ZeroGain";
    case FopdtError::BadTimeConstant:
      return "BadTimeConstant";
    case FopdtError::NegativeDelay:
      return "NegativeDelay";
  }
  return "Unknown";
}

/// FOPDT model: y(t) = gain * (1 - exp(-(t - delay_s) / time_constant_s)) for a unit input step at
/// t = 0 (and t >= delay_s; 0 before). Units: gain in output units per input unit, times in
/// seconds.
template <typename Scalar = double>
struct FopdtModel {
  Scalar gain = Scalar(1);             ///< K, steady-state output per unit input
  Scalar time_constant_s = Scalar(1);  ///< T > 0 [s]
  Scalar delay_s = Scalar(0);          ///< θ >= 0 [s]

  [[nodiscard]] FopdtError validate() const noexcept {
    if (!std::isfinite(gain) || !std::isfinite(time_constant_s) || !std::isfinite(delay_s)) {
      return FopdtError::NonFinite;
    }
    if (gain == Scalar(0)) return FopdtError::ZeroGain;
    if (!(time_constant_s > Scalar(0))) return FopdtError::BadTimeConstant;
    if (delay_s < Scalar(0)) return FopdtError::NegativeDelay;
    return FopdtError::Ok;
  }

  /// The model if validate() passes, else why not.
  [[nodiscard]] static Expected<FopdtModel, FopdtError> create(Scalar gain, Scalar time_constant_s,
                                                               Scalar delay_s) noexcept {
    const FopdtModel m{gain, time_constant_s, delay_s};
    if (const FopdtError e = m.validate(); e != FopdtError::Ok) return unexpected(e);
    return m;
  }

  /// Response at time t_s [s] to a step of size step_size applied at t = 0 from rest.
  [[nodiscard]] Scalar step_response(Scalar t_s, Scalar step_size = Scalar(1)) const noexcept {
    if (t_s <= delay_s) return Scalar(0);
    return gain * step_size * (Scalar(1) - std::exp(-(t_s - delay_s) / time_constant_s));
  }
};

using FopdtModeld = FopdtModel<double>;
using FopdtModelf = FopdtModel<float>;

/// Exact sampled response of `model` to the zero-order-hold input u[0..n) with sample time
/// sample_time_s [s], from rest at u[0] (see the file comment), plus a constant output_offset (the
/// output at u = 0 in steady state, output units). Writes y_out[0..n); u and y_out may not overlap.
/// Preconditions: model.validate() == Ok, sample_time_s > 0. Computed in double for float models.
template <typename Scalar>
void simulate_zoh(const FopdtModel<Scalar>& model, Scalar sample_time_s, const Scalar* u,
                  std::size_t n, Scalar* y_out, Scalar output_offset = Scalar(0)) noexcept {
  if (n == 0) return;
  const double ts = static_cast<double>(sample_time_s);
  const double k_gain = static_cast<double>(model.gain);
  const double tc = static_cast<double>(model.time_constant_s);
  const double delay_samples = static_cast<double>(model.delay_s) / ts;
  const double d_floor = std::floor(delay_samples);
  const double f = delay_samples - d_floor;
  const double a = std::exp(-ts / tc);
  const double g = std::exp(-(1.0 - f) * ts / tc);
  const double b0 = k_gain * (1.0 - g);
  const double b1 = k_gain * (g - a);
  // Delays beyond the record only ever see u[0]; clamp before converting to an index.
  const std::size_t d = d_floor >= static_cast<double>(n) ? n : static_cast<std::size_t>(d_floor);
  const auto u_at = [&](std::size_t k, std::size_t lag) -> double {
    return static_cast<double>(k >= lag ? u[k - lag] : u[0]);
  };
  double x = k_gain * static_cast<double>(u[0]);
  const double offset = static_cast<double>(output_offset);
  y_out[0] = static_cast<Scalar>(x + offset);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    x = a * x + b0 * u_at(k, d) + b1 * u_at(k, d + 1);
    y_out[k + 1] = static_cast<Scalar>(x + offset);
  }
}

}  // namespace pfollow
