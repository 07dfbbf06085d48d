/// @file
/// The follower's commands ([P2]'s voice commands): typed on stdin, read without blocking line by
/// line, or the scripted Get Sample + Follow me.
#pragma once

#include <poll.h>
#include <unistd.h>

#include <cstdio>
#include <deque>
#include <optional>
#include <string>

#include "pfollow/rgbd_follower.hpp"

namespace pfollow::examples {

/// Commands: typed on stdin (non-blocking, line by line) or the scripted Get Sample + Follow me.
class Commands {
 public:
  explicit Commands(bool use_stdin) : stdin_(use_stdin) {
    if (!stdin_) queue_ = {"sample", "follow"};
  }
  /// The next command, when one is due and the follower is not sampling.
  std::optional<std::string> next(RgbdFollowerMode mode) {
    std::string line;
    while (stdin_ && read_line(line)) {
      if (line == "sample" || line == "follow" || line == "stop" || line == "quit" ||
          line == "status")
        queue_.push_back(line);
      else if (!line.empty())
        std::fprintf(stderr, "\n%s: unknown command '%s' (sample, follow, stop, status, quit)\n",
                     "rgbd_follower", line.c_str());
    }
    if (queue_.empty() || (mode == RgbdFollowerMode::Sampling && queue_.front() != "stop" &&
                           queue_.front() != "quit" && queue_.front() != "status"))
      return std::nullopt;
    std::string c = queue_.front();
    queue_.pop_front();
    return c;
  }
  [[nodiscard]] bool interactive() const { return stdin_; }

 private:
  bool read_line(std::string& line) {
    for (;;) {
      if (const auto nl = buffer_.find('\n'); nl != std::string::npos) {
        line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        return true;
      }
      if (eof_) return false;
      pollfd p{0, POLLIN, 0};
      if (poll(&p, 1, 0) <= 0 || (p.revents & (POLLIN | POLLHUP)) == 0) return false;
      char chunk[256];
      const ssize_t n = read(0, chunk, sizeof chunk);
      if (n <= 0) {
        eof_ = true;
        if (!buffer_.empty()) buffer_.push_back('\n');
        continue;
      }
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }
  bool stdin_;
  bool eof_ = false;
  std::string buffer_;
  std::deque<std::string> queue_;
};

}  // namespace pfollow::examples
