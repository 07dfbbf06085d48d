/// @file
/// Recorded RGB-D sessions: RgbdRecorder writes the frames of any drivers::RgbdSource to a folder,
/// RecordedRgbdSource replays such a folder as a drivers::RgbdSource (EndOfStream after the last
/// frame), and ReplayBase is a robot base for replays (it moves nothing and reports the commanded
/// speeds).
///
/// Folder format, version 1 (all text files UTF-8, one record a line, comma-separated, '.'
/// decimal):
/// - `index.csv`: line 1 `pfollow-rgbd-recording,1,<width_px>,<height_px>`; line 2 the header
///   `frame,stamp_s,skeleton_count`; then one line per frame, frames numbered 0, 1, 2, ... in
///   order.
/// - `colour/<frame:06d>.png`: the BGR colour image, 8-bit 3-channel PNG (lossless).
/// - `depth/<frame:06d>.png`: the packed Kinect v1 depth (bits 0-2 player, 3-15 mm), 16-bit PNG.
/// - `skeletons.csv`: header `frame,slot,tracking_id,joint,state,x_m,y_m,z_m,u_px,v_px`, then 20
///   lines (joints 0-19, Kinect v1 SDK order) per skeleton slot 0..skeleton_count-1 of each frame;
///   state 0 NotTracked, 1 Inferred, 2 Tracked; positions in the Kinect camera frame (x to the
///   sensor's left, y up, z forward, m), image positions in px. Doubles are written with 17
///   significant digits, so a replay gives the recorded values exactly.
/// The recorder writes the images of a frame before its index line and flushes both text files
/// every frame: a recording cut short (Ctrl-C, crash) replays up to its last complete frame.
///
/// Errors: opening checks the whole index and skeleton file (RecordingError with a message naming
/// the file and line); grab() reports a missing, unreadable or mis-sized image as BadReply with
/// last_error() naming the file. Nothing throws out of these classes.
#pragma once

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "drivers/interfaces.hpp"

namespace pfollow::drivers {

/// Format version written by RgbdRecorder and the only one RecordedRgbdSource reads.
inline constexpr int kRgbdRecordingVersion = 1;
inline constexpr const char* kRgbdRecordingMagic = "pfollow-rgbd-recording";

/// Why a recording could not be opened (Ok = opened).
enum class RecordingError : std::uint8_t {
  Ok,
  CannotOpen,          ///< the folder or index.csv / skeletons.csv does not exist or cannot be read
  NotARecording,       ///< index.csv does not start with the magic word
  UnsupportedVersion,  ///< a version other than kRgbdRecordingVersion
  Malformed,           ///< a line of index.csv or skeletons.csv does not parse or is inconsistent
  CannotWrite,         ///< recorder: the folder or a file cannot be created / written
};

[[nodiscard]] inline const char* to_string(RecordingError e) noexcept {
  switch (e) {
    case RecordingError::Ok:
      return "ok";
    case RecordingError::CannotOpen:
      return "cannot open";
    case RecordingError::NotARecording:
      return "not a recording";
    case RecordingError::UnsupportedVersion:
      return "unsupported version";
    case RecordingError::Malformed:
      return "malformed";
    case RecordingError::CannotWrite:
      return "cannot write";
  }
  return "unknown";
}

namespace recording_detail {

inline std::string frame_name(std::size_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06zu.png", frame);
  return buf;
}

inline std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

/// Strict number parsing: the whole cell must be consumed, the value finite.
inline bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size() && std::isfinite(out);
}
inline bool parse_u64(const std::string& s, std::uint64_t& out) {
  if (s.empty() || s[0] == '-' || s[0] == '+') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return false;
  out = static_cast<std::uint64_t>(v);
  return true;
}
inline bool parse_int(const std::string& s, long lo, long hi, long& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtol(s.c_str(), &end, 10);
  return errno == 0 && end == s.c_str() + s.size() && out >= lo && out <= hi;
}

}  // namespace recording_detail

/// Writes RgbdFrames to a recording folder (see the file comment).
class RgbdRecorder {
 public:
  /// Creates `dir` (and colour/, depth/) and writes the headers. On failure `error` / `message` say
  /// why and nullptr is returned. An existing recording in `dir` is overwritten.
  [[nodiscard]] static std::unique_ptr<RgbdRecorder> create(const std::string& dir, int width_px,
                                                            int height_px, RecordingError& error,
                                                            std::string& message) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(fs::path(dir) / "colour", ec);
    if (!ec) fs::create_directories(fs::path(dir) / "depth", ec);
    if (ec) {
      error = RecordingError::CannotWrite;
      message = "cannot create " + dir + ": " + ec.message();
      return nullptr;
    }
    std::unique_ptr<RgbdRecorder> r(new RgbdRecorder(dir, width_px, height_px));
    r->index_.open(fs::path(dir) / "index.csv", std::ios::trunc);
    r->skeletons_.open(fs::path(dir) / "skeletons.csv", std::ios::trunc);
    if (!r->index_ || !r->skeletons_) {
      error = RecordingError::CannotWrite;
      message = "cannot write " + dir + "/index.csv or skeletons.csv";
      return nullptr;
    }
    r->index_ << kRgbdRecordingMagic << ',' << kRgbdRecordingVersion << ',' << width_px << ','
              << height_px << "\nframe,stamp_s,skeleton_count\n";
    r->skeletons_ << "frame,slot,tracking_id,joint,state,x_m,y_m,z_m,u_px,v_px\n";
    r->index_.flush();
    r->skeletons_.flush();
    error = RecordingError::Ok;
    message.clear();
    return r;
  }

  /// Appends one frame. False (with last_error()) when it cannot be written or does not match the
  /// recording's size and types.
  [[nodiscard]] bool write(const RgbdFrame& f) {
    namespace fs = std::filesystem;
    if (f.bgr.type() != CV_8UC3 || f.depth_packed.type() != CV_16UC1 || f.bgr.cols != width_ ||
        f.bgr.rows != height_ || f.depth_packed.cols != width_ || f.depth_packed.rows != height_ ||
        f.skeleton_count < 0 || f.skeleton_count > kMaxBodies) {
      error_ = "frame " + std::to_string(frames_) +
               " does not match the recording (size, type or skeleton count)";
      return false;
    }
    const std::string name = recording_detail::frame_name(frames_);
    const std::vector<int> png{cv::IMWRITE_PNG_COMPRESSION, 1};
    try {
      if (!cv::imwrite((fs::path(dir_) / "colour" / name).string(), f.bgr, png) ||
          !cv::imwrite((fs::path(dir_) / "depth" / name).string(), f.depth_packed, png)) {
        error_ = "cannot write the images of frame " + std::to_string(frames_);
        return false;
      }
    } catch (const cv::Exception& e) {
      error_ = std::string("cannot write the images of frame ") + std::to_string(frames_) + ": " +
               e.what();
      return false;
    }
    char buf[256];
    for (int s = 0; s < f.skeleton_count; ++s) {
      const Skeletond& sk = f.skeletons[static_cast<std::size_t>(s)];
      for (std::size_t j = 0; j < kJointCount; ++j) {
        const SkeletonJointd& jt = sk.joints[j];
        std::snprintf(buf, sizeof buf, "%zu,%d,%llu,%zu,%d,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                      frames_, s, static_cast<unsigned long long>(sk.tracking_id), j,
                      static_cast<int>(jt.state), jt.position_m.x(), jt.position_m.y(),
                      jt.position_m.z(), jt.image_px.x(), jt.image_px.y());
        skeletons_ << buf;
      }
    }
    std::snprintf(buf, sizeof buf, "%zu,%.17g,%d\n", frames_, f.stamp_s, f.skeleton_count);
    index_ << buf;
    skeletons_.flush();
    index_.flush();
    if (!index_ || !skeletons_) {
      error_ = "cannot write the text files of frame " + std::to_string(frames_);
      return false;
    }
    ++frames_;
    return true;
  }

  [[nodiscard]] std::size_t frames() const noexcept { return frames_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return error_; }
  [[nodiscard]] const std::string& dir() const noexcept { return dir_; }

 private:
  RgbdRecorder(std::string dir, int w, int h) : dir_(std::move(dir)), width_(w), height_(h) {}
  std::string dir_;
  int width_, height_;
  std::ofstream index_, skeletons_;
  std::size_t frames_ = 0;
  std::string error_;
};

/// Replays a recording folder (see the file comment) as an RgbdSource.
class RecordedRgbdSource : public RgbdSource {
 public:
  /// Opens and checks `dir`'s index and skeletons. On failure `error` / `message` say why (message
  /// names the file and line) and nullptr is returned.
  [[nodiscard]] static std::unique_ptr<RecordedRgbdSource> open(const std::string& dir,
                                                                RecordingError& error,
                                                                std::string& message) {
    namespace fs = std::filesystem;
    using namespace recording_detail;
    std::unique_ptr<RecordedRgbdSource> src(new RecordedRgbdSource(dir));
    const auto fail = [&](RecordingError e, const std::string& m) {
      error = e;
      message = m;
      return std::unique_ptr<RecordedRgbdSource>();
    };
    const std::string index_path = (fs::path(dir) / "index.csv").string();
    std::ifstream index(index_path);
    if (!index) return fail(RecordingError::CannotOpen, "cannot open " + index_path);
    std::string line;
    if (!std::getline(index, line))
      return fail(RecordingError::NotARecording, index_path + ": empty file");
    std::vector<std::string> c = split(line);
    if (c.empty() || c[0] != kRgbdRecordingMagic)
      return fail(RecordingError::NotARecording,
                  index_path + ": line 1 does not start with " + std::string(kRgbdRecordingMagic));
    long version = 0, w = 0, h = 0;
    if (c.size() != 4 || !parse_int(c[1], 0, 1000000, version))
      return fail(RecordingError::Malformed,
                  index_path + ":1: expected magic,version,width,height");
    if (version != kRgbdRecordingVersion)
      return fail(RecordingError::UnsupportedVersion,
                  index_path + ":1: version " + c[1] + " (this build reads version 1)");
    if (!parse_int(c[2], 1, 100000, w) || !parse_int(c[3], 1, 100000, h))
      return fail(RecordingError::Malformed, index_path + ":1: bad width or height");
    src->width_ = static_cast<int>(w);
    src->height_ = static_cast<int>(h);
    if (!std::getline(index, line) || line != "frame,stamp_s,skeleton_count")
      return fail(RecordingError::Malformed,
                  index_path + ":2: expected the header frame,stamp_s,skeleton_count");
    for (std::size_t ln = 3; std::getline(index, line); ++ln) {
      if (line.empty()) continue;
      c = split(line);
      long frame = 0, count = 0;
      double stamp = 0;
      if (c.size() != 3 || !parse_int(c[0], 0, 1L << 40, frame) || !parse_double(c[1], stamp) ||
          !parse_int(c[2], 0, kMaxBodies, count) ||
          static_cast<std::size_t>(frame) != src->entries_.size())
        return fail(RecordingError::Malformed,
                    index_path + ":" + std::to_string(ln) + ": expected frame " +
                        std::to_string(src->entries_.size()) + ",stamp_s,skeleton_count (0-6)");
      Entry e;
      e.stamp_s = stamp;
      e.skeleton_count = static_cast<int>(count);
      src->entries_.push_back(e);
    }
    const std::string skel_path = (fs::path(dir) / "skeletons.csv").string();
    std::ifstream skel(skel_path);
    if (!skel) return fail(RecordingError::CannotOpen, "cannot open " + skel_path);
    if (!std::getline(skel, line) ||
        line != "frame,slot,tracking_id,joint,state,x_m,y_m,z_m,u_px,v_px")
      return fail(RecordingError::Malformed, skel_path + ":1: expected the header");
    for (std::size_t ln = 2; std::getline(skel, line); ++ln) {
      if (line.empty()) continue;
      c = split(line);
      long frame = 0, slot = 0, joint = 0, state = 0;
      std::uint64_t id = 0;
      std::array<double, 5> v{};
      bool ok = c.size() == 10 && parse_int(c[0], 0, 1L << 40, frame) &&
                parse_int(c[1], 0, kMaxBodies - 1, slot) && parse_u64(c[2], id) &&
                parse_int(c[3], 0, static_cast<long>(kJointCount) - 1, joint) &&
                parse_int(c[4], 0, 2, state);
      for (std::size_t k = 0; ok && k < 5; ++k) ok = parse_double(c[5 + k], v[k]);
      if (ok)
        ok = static_cast<std::size_t>(frame) < src->entries_.size() &&
             slot < src->entries_[static_cast<std::size_t>(frame)].skeleton_count;
      if (!ok)
        return fail(RecordingError::Malformed,
                    skel_path + ":" + std::to_string(ln) +
                        ": bad joint record (or frame / slot not in index.csv)");
      Entry& e = src->entries_[static_cast<std::size_t>(frame)];
      Skeletond& s = e.skeletons[static_cast<std::size_t>(slot)];
      s.tracking_id = id;
      s.set(static_cast<Joint>(joint), Eigen::Vector3d(v[0], v[1], v[2]),
            Eigen::Vector2d(v[3], v[4]), static_cast<TrackingState>(state));
      e.joints_seen[static_cast<std::size_t>(slot)] |= 1U << joint;
    }
    for (std::size_t f = 0; f < src->entries_.size(); ++f) {
      const Entry& e = src->entries_[f];
      for (int s = 0; s < e.skeleton_count; ++s)
        if (e.joints_seen[static_cast<std::size_t>(s)] != (1U << kJointCount) - 1U)
          return fail(RecordingError::Malformed, skel_path + ": frame " + std::to_string(f) +
                                                     " slot " + std::to_string(s) +
                                                     " lacks joints (20 expected)");
    }
    error = RecordingError::Ok;
    message.clear();
    return src;
  }

  [[nodiscard]] std::string name() const override { return "recorded RGB-D " + dir_; }
  [[nodiscard]] std::string last_error() const override { return error_; }
  [[nodiscard]] int width_px() const override { return width_; }
  [[nodiscard]] int height_px() const override { return height_; }
  [[nodiscard]] std::size_t frame_count() const noexcept { return entries_.size(); }
  [[nodiscard]] std::size_t next_frame() const noexcept { return next_; }

  /// The next frame; EndOfStream after the last one; BadReply when its images are missing, not
  /// PNGs of the right type, or of the wrong size (the frame is skipped: the next grab()
  /// continues).
  [[nodiscard]] DeviceStatus grab(RgbdFrame& out) override {
    namespace fs = std::filesystem;
    if (next_ >= entries_.size()) return DeviceStatus::EndOfStream;
    const std::size_t f = next_++;
    const Entry& e = entries_[f];
    const std::string name = recording_detail::frame_name(f);
    const std::string cpath = (fs::path(dir_) / "colour" / name).string();
    const std::string dpath = (fs::path(dir_) / "depth" / name).string();
    cv::Mat bgr, depth;
    std::error_code ec;
    try {  // (existence checked first: OpenCV would print a warning of its own)
      if (fs::is_regular_file(cpath, ec)) bgr = cv::imread(cpath, cv::IMREAD_UNCHANGED);
      if (fs::is_regular_file(dpath, ec)) depth = cv::imread(dpath, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& ex) {
      error_ = "frame " + std::to_string(f) + ": " + ex.what();
      return DeviceStatus::BadReply;
    }
    if (bgr.empty() || bgr.type() != CV_8UC3 || bgr.cols != width_ || bgr.rows != height_) {
      error_ = "frame " + std::to_string(f) + ": " + cpath + " is missing, unreadable or not a " +
               std::to_string(width_) + "x" + std::to_string(height_) + " 8-bit colour PNG";
      return DeviceStatus::BadReply;
    }
    if (depth.empty() || depth.type() != CV_16UC1 || depth.cols != width_ ||
        depth.rows != height_) {
      error_ = "frame " + std::to_string(f) + ": " + dpath + " is missing, unreadable or not a " +
               std::to_string(width_) + "x" + std::to_string(height_) + " 16-bit depth PNG";
      return DeviceStatus::BadReply;
    }
    out.bgr = bgr;
    out.depth_packed = depth;
    out.stamp_s = e.stamp_s;
    out.skeleton_count = e.skeleton_count;
    out.skeletons = e.skeletons;
    error_.clear();
    return DeviceStatus::Ok;
  }

 private:
  struct Entry {
    double stamp_s = 0;
    int skeleton_count = 0;
    std::array<Skeletond, kMaxBodies> skeletons{};
    std::array<std::uint32_t, kMaxBodies> joints_seen{};
  };
  explicit RecordedRgbdSource(std::string dir) : dir_(std::move(dir)) {}
  std::string dir_;
  int width_ = 0, height_ = 0;
  std::vector<Entry> entries_;
  std::size_t next_ = 0;
  std::string error_;
};

/// Clock of a replay: time jumps to whatever sleep_until() asks (no waiting).
class ReplayClock : public Clock {
 public:
  [[nodiscard]] double now_s() const override { return now_s_; }
  void sleep_until(double t_s) override {
    if (t_s > now_s_) now_s_ = t_s;
  }

 private:
  double now_s_ = 0;
};

/// Robot base of a replay: nothing moves; wheel_speeds() reports duty x nominal gain (so a wheel
/// speed loop on it settles), every command is counted.
class ReplayBase : public RobotBase {
 public:
  explicit ReplayBase(double track_width_m = 0.40, double gain_mps_per_duty = 1.2)
      : track_width_m_(track_width_m), gain_(gain_mps_per_duty) {}
  [[nodiscard]] std::string name() const override { return "replay base (no motion)"; }
  [[nodiscard]] double track_width_m() const override { return track_width_m_; }
  [[nodiscard]] DeviceStatus drive_duty(double left, double right) override {
    if (!std::isfinite(left) || !std::isfinite(right)) return DeviceStatus::InvalidArgument;
    left_ = std::clamp(left, -1.0, 1.0);
    right_ = std::clamp(right, -1.0, 1.0);
    ++commands_;
    return DeviceStatus::Ok;
  }
  [[nodiscard]] DeviceStatus wheel_speeds(WheelSpeeds& out) override {
    out.left_mps = left_ * gain_;
    out.right_mps = right_ * gain_;
    return DeviceStatus::Ok;
  }
  DeviceStatus stop() override {
    left_ = right_ = 0;
    ++stops_;
    return DeviceStatus::Ok;
  }
  [[nodiscard]] std::size_t stops() const noexcept { return stops_; }

 private:
  double track_width_m_, gain_;
  double left_ = 0, right_ = 0;
  std::size_t commands_ = 0, stops_ = 0;
};

}  // namespace pfollow::drivers
