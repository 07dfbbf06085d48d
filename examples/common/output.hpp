/// @file
/// The example binaries' output folder: created and checked for writing before any work starts,
/// and every file written through it is checked, so that a failed write is reported, never claimed.
#pragma once

#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace pfollow::examples {

/// The output folder of a run.
class OutputDir {
 public:
  /// Creates `dir` (and parents) and writes a probe file; false with `error` set when it cannot.
  [[nodiscard]] bool open(const std::string& dir, std::string& error) {
    dir_ = dir;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      error = dir + ": cannot create the folder: " + ec.message();
      return false;
    }
    const std::string probe = dir + "/.pfollow_write_test";
    std::FILE* f = std::fopen(probe.c_str(), "w");
    if (f == nullptr || std::fputs("x", f) < 0 || std::fclose(f) != 0) {
      error = dir + ": the folder is not writable";
      return false;
    }
    std::filesystem::remove(probe, ec);
    return true;
  }
  [[nodiscard]] std::string path(const std::string& name) const { return dir_ + "/" + name; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  /// Records the outcome of writing `name`; returns ok.
  bool wrote(const std::string& name, bool ok) {
    (ok ? written_ : failed_).push_back(path(name));
    return ok;
  }
  [[nodiscard]] const std::vector<std::string>& written() const { return written_; }
  [[nodiscard]] const std::vector<std::string>& failed() const { return failed_; }
  /// Prints the failed writes to stderr; true when there were none.
  bool report(const char* program) const {
    for (const auto& f : failed_)
      std::fprintf(stderr, "%s: could not write %s\n", program, f.c_str());
    return failed_.empty();
  }

 private:
  std::string dir_;
  std::vector<std::string> written_, failed_;
};

/// A text file written line by line; ok() only if every write and the close succeeded.
class TextFile {
 public:
  TextFile(OutputDir& out, std::string name) : out_(out), name_(std::move(name)) {
    f_ = std::fopen(out.path(name_).c_str(), "w");
    ok_ = f_ != nullptr;
  }
  TextFile(const TextFile&) = delete;
  TextFile& operator=(const TextFile&) = delete;
  ~TextFile() { close(); }
  void printf(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    if (f_ == nullptr) return;
    va_list ap;
    va_start(ap, fmt);
    if (std::vfprintf(f_, fmt, ap) < 0) ok_ = false;
    va_end(ap);
  }
  /// Closes the file and records the outcome in the OutputDir; returns ok.
  bool close() {
    if (closed_) return ok_;
    closed_ = true;
    if (f_ != nullptr && std::fclose(f_) != 0) ok_ = false;
    f_ = nullptr;
    return out_.wrote(name_, ok_);
  }

 private:
  OutputDir& out_;
  std::string name_;
  std::FILE* f_ = nullptr;
  bool ok_ = false, closed_ = false;
};

/// Ctrl-C and SIGTERM (what a service manager sends) set the flag the run loops poll; the loops
/// then stop the base and save what they have.
inline volatile std::sig_atomic_t g_stop_requested = 0;
extern "C" inline void pfollow_on_stop_signal(int) {
  g_stop_requested = 1;
}
inline void install_stop_signals() {
  std::signal(SIGINT, pfollow_on_stop_signal);
  std::signal(SIGTERM, pfollow_on_stop_signal);
}
[[nodiscard]] inline bool stop_requested() {
  return g_stop_requested != 0;
}

}  // namespace pfollow::examples
