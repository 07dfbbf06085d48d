/// @file
/// Per-step timing of the example loops: wall time and this thread's CPU time (the library's own
/// cost, whatever else the machine does), in microseconds.
#pragma once

#include <chrono>
#include <ctime>

namespace pfollow::examples {

[[nodiscard]] inline double thread_cpu_us() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

/// Started at construction; wall_us() / cpu_us() since then.
class StepTimer {
 public:
  [[nodiscard]] double wall_us() const noexcept {
    return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - wall0_)
        .count();
  }
  [[nodiscard]] double cpu_us() const noexcept { return thread_cpu_us() - cpu0_; }

 private:
  std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
  double cpu0_ = thread_cpu_us();
};

}  // namespace pfollow::examples
