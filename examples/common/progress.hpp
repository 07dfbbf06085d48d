/// @file
/// Progress of a long run on one line: rewritten in place on a terminal, a line every 10 s in a
/// log.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

namespace pfollow::examples {

struct Progress {
  std::FILE* stream = stdout;
  bool tty = isatty(fileno(stream)) != 0;
  std::chrono::steady_clock::time_point last{};
  bool open = false;
  void operator()(const std::string& line) {
    const auto now = std::chrono::steady_clock::now();
    const double gap = tty ? 0.1 : 10.0;
    if (open && std::chrono::duration<double>(now - last).count() < gap) return;
    last = now;
    if (tty)
      std::fprintf(stream, "\r  %-76s", line.c_str());
    else
      std::fprintf(stream, "  %s\n", line.c_str());
    open = true;
    std::fflush(stream);
  }
  void done() {
    if (tty && open) std::fprintf(stream, "\r%80s\r", "");
    open = false;
    std::fflush(stream);
  }
};

[[nodiscard]] inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace pfollow::examples
