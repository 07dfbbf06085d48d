/// @file
/// SteadyClock: the time base of a run on real devices (drivers::Clock on
/// std::chrono::steady_clock). now_s() is the steady clock's time in seconds since its epoch (the
/// epoch the real drivers stamp their frames with, e.g. FreenectRgbdSource); sleep_until() really
/// sleeps.
#pragma once

#include <chrono>
#include <thread>

#include "drivers/interfaces.hpp"

namespace pfollow::drivers {

/// Seconds on std::chrono::steady_clock since its epoch.
[[nodiscard]] inline double steady_now_s() noexcept {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// The wall-clock (steady) time base of a run on real devices.
class SteadyClock final : public Clock {
 public:
  [[nodiscard]] double now_s() const override { return steady_now_s(); }
  void sleep_until(double t_s) override {
    const double dt = t_s - now_s();
    if (dt > 0) std::this_thread::sleep_for(std::chrono::duration<double>(dt));
  }
};

}  // namespace pfollow::drivers
