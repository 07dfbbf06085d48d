/// @file
/// Command-line scanning shared by the follower binaries: positional arguments, "--" options with
/// an optional value ("--opt value" or "--opt=value"), and --help / -h.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pfollow::examples::cli {

/// Walks argv[1 .. argc) once, left to right. Arguments not starting with "--" are collected as
/// positional; the scan stops at the end or at the first --help / -h (help() is then true).
class ArgScanner {
 public:
  ArgScanner(int argc, char** argv) : argc_(argc), argv_(argv) {}

  /// The next "--" option into `option` (the part before '=' of "--opt=value"); false at the end
  /// of argv or at --help / -h.
  [[nodiscard]] bool next_option(std::string& option) {
    inline_value_.reset();
    while (!help_ && index_ + 1 < argc_) {
      std::string a = argv_[++index_];
      if (a == "--help" || a == "-h") {
        help_ = true;
        return false;
      }
      if (a.rfind("--", 0) != 0) {
        positional_.push_back(std::move(a));
        continue;
      }
      if (const auto eq = a.find('='); eq != std::string::npos) {
        inline_value_ = a.substr(eq + 1);
        a.resize(eq);
      }
      option = std::move(a);
      return true;
    }
    return false;
  }

  /// The current option's value into `value`: the text after '=' of "--opt=value", else the next
  /// argument (whatever it is); false if argv ends first.
  [[nodiscard]] bool take_value(std::string& value) {
    if (inline_value_) {
      value = *inline_value_;
      inline_value_.reset();
      return true;
    }
    if (index_ + 1 >= argc_) return false;
    value = argv_[++index_];
    return true;
  }

  /// True if the current option came as "--opt=value" and take_value() has not consumed it (an
  /// option without a value should reject it).
  [[nodiscard]] bool has_inline_value() const { return inline_value_.has_value(); }
  [[nodiscard]] bool help() const { return help_; }
  [[nodiscard]] const std::vector<std::string>& positional() const { return positional_; }

 private:
  int argc_;
  char** argv_;
  int index_ = 0;
  bool help_ = false;
  std::optional<std::string> inline_value_;
  std::vector<std::string> positional_;
};

}  // namespace pfollow::examples::cli
