/// @file
/// Recorded RGB-D sessions: RgbdRecorder writes the frames of any drivers::RgbdSource to a folder,
/// RecordedRgbdSource replays such a folder as a drivers::RgbdSource (EndOfStream after the last
/// frame), and ReplayBase is a robot base for replays (it moves nothing and reports the commanded
/// speeds).
///
/// Folder format, version 1 (all text files UTF-8, one record a line, comma-separated, '.'
/// decimal):
/// - `index.csv`: line 1 `pfollow-rgbd-recording,1,<width_px>,<height_px>` (1 to
///   kMaxRecordingSide px each); line 2 the header `frame,stamp_s,skeleton_count`; then one line
///   per frame, frames numbered 0, 1, 2, ... in order, finite stamps that never go backwards, at
///   least one frame.
/// - `colour/<frame:06d>.png`: the BGR colour image, 8-bit 3-channel PNG (lossless).
/// - `depth/<frame:06d>.png`: the packed Kinect v1 depth (bits 0-2 player, 3-15 mm), 16-bit PNG.
/// - `skeletons.csv`: header `frame,slot,tracking_id,joint,state,x_m,y_m,z_m,u_px,v_px`, then 20
///   lines (joints 0-19, Kinect v1 SDK order, each once) per skeleton slot 0..skeleton_count-1 of
///   each frame, the frames in index order; state 0 NotTracked, 1 Inferred, 2 Tracked; positions
///   in the Kinect camera frame (x to the
///   sensor's left, y up, z forward, m), image positions in px, finite or
///   `nan` (a joint without a value, e.g. an untracked hand's pixel). Doubles are written with 17
///   significant digits, denormals included, so a replay gives the recorded values exactly.
/// The recorder writes the images of a frame before its index line and flushes both text files
/// every frame: a recording cut short (Ctrl-C, crash) replays up to its last complete frame.
///
/// The recorder refuses what the reader would refuse (a size beyond kMaxRecordingSide, a
/// non-finite or backward stamp, an infinite joint value) and refuses to record into a folder that
/// is not empty (stale frames of an older recording would replay as this one's).
///
/// Errors: opening checks the whole index and skeleton file (RecordingError with a message naming
/// the file and line), streaming both: memory is one frame's, whatever the recording's length.
/// grab() reads the frames' records again as it goes; it reports a missing, unreadable or
/// mis-sized image as BadReply with last_error() naming the file. Nothing throws out of these
/// classes.
#pragma once

#include <algorithm>
#include <array>
#include <cctype>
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
/// Largest image width and height of a recording (px): beyond every RGB-D sensor's, and it bounds
/// what a corrupt header can make a replay allocate.
inline constexpr int kMaxRecordingSide = 4096;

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

/// Strict number parsing: the whole cell must be consumed, the value finite (or NaN when
/// allow_nan). Denormals are accepted (strtod reports their underflow as ERANGE); overflow gives
/// inf, which is refused.
inline bool parse_double(const std::string& s, double& out, bool allow_nan = false) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s[0]))) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return false;
  return std::isfinite(out) || (allow_nan && std::isnan(out));
}
/// A value the reader takes back as a joint coordinate: finite or NaN.
inline bool joint_value_ok(double x) {
  return !std::isinf(x);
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
  /// why and nullptr is returned: CannotWrite also when `dir` exists and is not an empty folder,
  /// or the size is not 1 to kMaxRecordingSide px.
  [[nodiscard]] static std::unique_ptr<RgbdRecorder> create(const std::string& dir, int width_px,
                                                            int height_px, RecordingError& error,
                                                            std::string& message) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (width_px < 1 || height_px < 1 || width_px > kMaxRecordingSide ||
        height_px > kMaxRecordingSide) {
      error = RecordingError::CannotWrite;
      message = "cannot record " + std::to_string(width_px) + "x" + std::to_string(height_px) +
                " px frames: width and height must be 1 to " + std::to_string(kMaxRecordingSide);
      return nullptr;
    }
    if (fs::exists(dir, ec) && !(fs::is_directory(dir, ec) && fs::is_empty(dir, ec))) {
      error = RecordingError::CannotWrite;
      message = dir +
                " exists and is not an empty folder: refusing to record into it (its old "
                "frames would replay as this recording's); choose a new folder";
      return nullptr;
    }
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

  /// Appends one frame. False (with last_error()), nothing written, when it does not match the
  /// recording's size and types, its stamp is not finite or before the previous frame's, a joint
  /// value is infinite (NaN is fine), or it cannot be written.
  [[nodiscard]] bool write(const RgbdFrame& f) {
    namespace fs = std::filesystem;
    if (f.bgr.type() != CV_8UC3 || f.depth_packed.type() != CV_16UC1 || f.bgr.cols != width_ ||
        f.bgr.rows != height_ || f.depth_packed.cols != width_ || f.depth_packed.rows != height_ ||
        f.skeleton_count < 0 || f.skeleton_count > kMaxBodies) {
      error_ = "frame " + std::to_string(frames_) +
               " does not match the recording (size, type or skeleton count)";
      return false;
    }
    if (!std::isfinite(f.stamp_s) || (frames_ > 0 && f.stamp_s < last_stamp_s_)) {
      error_ = "frame " + std::to_string(frames_) + ": stamp " + std::to_string(f.stamp_s) +
               " s is not finite or before the previous frame's";
      return false;
    }
    for (int s = 0; s < f.skeleton_count; ++s)
      for (std::size_t j = 0; j < kJointCount; ++j) {
        const SkeletonJointd& jt = f.skeletons[static_cast<std::size_t>(s)].joints[j];
        if (!recording_detail::joint_value_ok(jt.position_m.x()) ||
            !recording_detail::joint_value_ok(jt.position_m.y()) ||
            !recording_detail::joint_value_ok(jt.position_m.z()) ||
            !recording_detail::joint_value_ok(jt.image_px.x()) ||
            !recording_detail::joint_value_ok(jt.image_px.y())) {
          error_ = "frame " + std::to_string(frames_) + " skeleton " + std::to_string(s) +
                   " joint " + std::to_string(j) + ": an infinite value (only finite or NaN)";
          return false;
        }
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
    last_stamp_s_ = f.stamp_s;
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
  double last_stamp_s_ = 0;
  std::string error_;
};

namespace recording_detail {

/// One frame's records: its index line and its skeletons.
struct FrameRecord {
  double stamp_s = 0;
  int skeleton_count = 0;
  std::array<Skeletond, kMaxBodies> skeletons{};
};

/// Streams index.csv and skeletons.csv of a recording, one frame at a time (memory: one frame),
/// checking every record; errors name the file and line.
class FrameStream {
 public:
  enum class Next : std::uint8_t { Frame, End, Error };

  /// Opens both files and checks the headers; width / height are set from line 1.
  RecordingError open(const std::string& dir, int& width, int& height, std::string& message) {
    namespace fs = std::filesystem;
    index_path_ = (fs::path(dir) / "index.csv").string();
    skel_path_ = (fs::path(dir) / "skeletons.csv").string();
    index_.open(index_path_);
    if (!index_) return fail(RecordingError::CannotOpen, "cannot open " + index_path_, message);
    std::string line;
    if (!std::getline(index_, line))
      return fail(RecordingError::NotARecording, index_path_ + ": empty file", message);
    index_line_ = 1;
    std::vector<std::string> c = split(line);
    if (c.empty() || c[0] != kRgbdRecordingMagic)
      return fail(RecordingError::NotARecording,
                  index_path_ + ": line 1 does not start with " + std::string(kRgbdRecordingMagic),
                  message);
    long version = 0, w = 0, h = 0;
    if (c.size() != 4 || !parse_int(c[1], 0, 1000000, version))
      return fail(RecordingError::Malformed,
                  index_path_ + ":1: expected magic,version,width,height", message);
    if (version != kRgbdRecordingVersion)
      return fail(RecordingError::UnsupportedVersion,
                  index_path_ + ":1: version " + c[1] + " (this build reads version 1)", message);
    if (!parse_int(c[2], 1, kMaxRecordingSide, w) || !parse_int(c[3], 1, kMaxRecordingSide, h))
      return fail(RecordingError::Malformed,
                  index_path_ + ":1: bad width or height '" + c[2] + "x" + c[3] + "' (1 to " +
                      std::to_string(kMaxRecordingSide) + " px each)",
                  message);
    width = static_cast<int>(w);
    height = static_cast<int>(h);
    if (!std::getline(index_, line) || line != "frame,stamp_s,skeleton_count")
      return fail(RecordingError::Malformed,
                  index_path_ + ":2: expected the header frame,stamp_s,skeleton_count", message);
    index_line_ = 2;
    skel_.open(skel_path_);
    if (!skel_) return fail(RecordingError::CannotOpen, "cannot open " + skel_path_, message);
    if (!std::getline(skel_, line) ||
        line != "frame,slot,tracking_id,joint,state,x_m,y_m,z_m,u_px,v_px")
      return fail(RecordingError::Malformed, skel_path_ + ":1: expected the header", message);
    skel_line_ = 1;
    return RecordingError::Ok;
  }

  /// The next frame into `out`; End after the last one (and no stray skeleton record); Error with
  /// `message`.
  Next next(FrameRecord& out, std::string& message) {
    std::string line;
    bool got = false;
    while (std::getline(index_, line)) {
      ++index_line_;
      if (!line.empty()) {
        got = true;
        break;
      }
    }
    if (!got) {
      if (!read_pending(message)) return Next::Error;
      if (has_pending_) {
        message = skel_path_ + ":" + std::to_string(pending_line_) + ": frame " +
                  std::to_string(pending_frame_) + " is not in index.csv (" +
                  std::to_string(frames_) + " frames)";
        return Next::Error;
      }
      return Next::End;
    }
    const std::string where = index_path_ + ":" + std::to_string(index_line_) + ": ";
    const std::vector<std::string> c = split(line);
    long frame = 0, count = 0;
    double stamp = 0;
    if (c.size() != 3 || !parse_int(c[0], 0, 1L << 40, frame) || !parse_double(c[1], stamp) ||
        !parse_int(c[2], 0, kMaxBodies, count) || static_cast<std::size_t>(frame) != frames_) {
      message = where + "expected frame " + std::to_string(frames_) +
                ",stamp_s,skeleton_count (0-6), got '" + line + "'";
      return Next::Error;
    }
    if (frames_ > 0 && stamp < last_stamp_s_) {
      message = where + "stamp " + c[1] + " s goes back from the previous frame's";
      return Next::Error;
    }
    last_stamp_s_ = stamp;
    out.stamp_s = stamp;
    out.skeleton_count = static_cast<int>(count);
    out.skeletons = {};
    std::array<std::uint32_t, kMaxBodies> seen{};
    // This frame's joint records: the lines of skeletons.csv up to the next frame's.
    for (;;) {
      if (!read_pending(message)) return Next::Error;
      if (!has_pending_ || pending_frame_ > frames_) break;
      const std::string at = skel_path_ + ":" + std::to_string(pending_line_) + ": ";
      if (pending_frame_ < frames_) {
        message = at + "frame " + std::to_string(pending_frame_) + " after frame " +
                  std::to_string(frames_) + "'s records (out of order)";
        return Next::Error;
      }
      const auto slot = static_cast<std::size_t>(pending_.slot);
      if (pending_.slot >= count) {
        message = at + "slot " + std::to_string(pending_.slot) + " but frame " +
                  std::to_string(frames_) + " has " + std::to_string(count) + " skeletons";
        return Next::Error;
      }
      if ((seen[slot] >> pending_.joint & 1U) != 0) {
        message = at + "joint " + std::to_string(pending_.joint) + " of slot " +
                  std::to_string(pending_.slot) + " repeated";
        return Next::Error;
      }
      seen[slot] |= 1U << pending_.joint;
      Skeletond& s = out.skeletons[slot];
      s.tracking_id = pending_.id;
      s.set(static_cast<Joint>(pending_.joint),
            Eigen::Vector3d(pending_.v[0], pending_.v[1], pending_.v[2]),
            Eigen::Vector2d(pending_.v[3], pending_.v[4]),
            static_cast<TrackingState>(pending_.state));
      has_pending_ = false;
    }
    for (long s = 0; s < count; ++s)
      if (seen[static_cast<std::size_t>(s)] != (1U << kJointCount) - 1U) {
        message = skel_path_ + ":" + std::to_string(skel_line_) + ": frame " +
                  std::to_string(frames_) + " slot " + std::to_string(s) +
                  " lacks joints (20 expected; index.csv:" + std::to_string(index_line_) + ")";
        return Next::Error;
      }
    ++frames_;
    return Next::Frame;
  }

  [[nodiscard]] std::size_t frames() const noexcept { return frames_; }

 private:
  struct JointRecord {
    std::size_t frame = 0;
    long slot = 0, joint = 0, state = 0;
    std::uint64_t id = 0;
    std::array<double, 5> v{};
  };

  static RecordingError fail(RecordingError e, const std::string& m, std::string& message) {
    message = m;
    return e;
  }

  /// Reads the next non-empty skeleton record into pending_ unless one is pending. False on a bad
  /// record (message set); has_pending_ false at the end of the file.
  bool read_pending(std::string& message) {
    if (has_pending_) return true;
    std::string line;
    while (std::getline(skel_, line)) {
      ++skel_line_;
      if (line.empty()) continue;
      const std::vector<std::string> c = split(line);
      long frame = 0;
      JointRecord r;
      bool ok = c.size() == 10 && parse_int(c[0], 0, 1L << 40, frame) &&
                parse_int(c[1], 0, kMaxBodies - 1, r.slot) && parse_u64(c[2], r.id) &&
                parse_int(c[3], 0, static_cast<long>(kJointCount) - 1, r.joint) &&
                parse_int(c[4], 0, 2, r.state);
      for (std::size_t k = 0; ok && k < 5; ++k) ok = parse_double(c[5 + k], r.v[k], true);
      if (!ok) {
        message = skel_path_ + ":" + std::to_string(skel_line_) + ": bad joint record '" + line +
                  "' (frame,slot 0-5,tracking_id,joint 0-19,state 0-2, then 5 finite or nan "
                  "numbers)";
        return false;
      }
      r.frame = static_cast<std::size_t>(frame);
      pending_ = r;
      pending_frame_ = r.frame;
      pending_line_ = skel_line_;
      has_pending_ = true;
      return true;
    }
    return true;
  }

  std::string index_path_, skel_path_;
  std::ifstream index_, skel_;
  std::size_t index_line_ = 0, skel_line_ = 0;
  std::size_t frames_ = 0;
  double last_stamp_s_ = 0;
  JointRecord pending_{};
  bool has_pending_ = false;
  std::size_t pending_frame_ = 0, pending_line_ = 0;
};

}  // namespace recording_detail

/// Replays a recording folder (see the file comment) as an RgbdSource.
class RecordedRgbdSource : public RgbdSource {
 public:
  /// Opens and checks `dir`'s index and skeletons, streaming them (memory: one frame). On failure
  /// `error` / `message` say why (message names the file and line; a recording without a frame is
  /// Malformed) and nullptr is returned.
  [[nodiscard]] static std::unique_ptr<RecordedRgbdSource> open(const std::string& dir,
                                                                RecordingError& error,
                                                                std::string& message) {
    using recording_detail::FrameStream;
    std::unique_ptr<RecordedRgbdSource> src(new RecordedRgbdSource(dir));
    const auto fail = [&](RecordingError e) {
      error = e;
      return std::unique_ptr<RecordedRgbdSource>();
    };
    try {
      FrameStream check;
      int w = 0, h = 0;
      if (const RecordingError e = check.open(dir, w, h, message); e != RecordingError::Ok)
        return fail(e);
      recording_detail::FrameRecord f;
      FrameStream::Next n;
      while ((n = check.next(f, message)) == FrameStream::Next::Frame) {
      }
      if (n == FrameStream::Next::Error) return fail(RecordingError::Malformed);
      if (check.frames() == 0) {
        message = (std::filesystem::path(dir) / "index.csv").string() +
                  ": no frame (a recording holds at least one)";
        return fail(RecordingError::Malformed);
      }
      src->width_ = w;
      src->height_ = h;
      src->frame_count_ = check.frames();
      if (const RecordingError e = src->stream_.open(dir, w, h, message); e != RecordingError::Ok)
        return fail(e);                  // changed since the check
    } catch (const std::exception& e) {  // allocation failure while reading a line
      message = dir + ": " + e.what();
      return fail(RecordingError::CannotOpen);
    }
    error = RecordingError::Ok;
    message.clear();
    return src;
  }

  [[nodiscard]] std::string name() const override { return "recorded RGB-D " + dir_; }
  [[nodiscard]] std::string last_error() const override { return error_; }
  [[nodiscard]] int width_px() const override { return width_; }
  [[nodiscard]] int height_px() const override { return height_; }
  [[nodiscard]] std::size_t frame_count() const noexcept { return frame_count_; }
  [[nodiscard]] std::size_t next_frame() const noexcept { return next_; }

  /// The next frame; EndOfStream after the last one; BadReply when its images are missing, not
  /// PNGs of the right type, or of the wrong size (the frame is skipped: the next grab()
  /// continues), or when the text files changed since open() (then EndOfStream follows).
  [[nodiscard]] DeviceStatus grab(RgbdFrame& out) override {
    namespace fs = std::filesystem;
    using recording_detail::FrameStream;
    if (next_ >= frame_count_) return DeviceStatus::EndOfStream;
    const std::size_t f = next_++;
    FrameStream::Next n = FrameStream::Next::Error;
    try {
      n = stream_.next(record_, error_);
    } catch (const std::exception& ex) {
      error_ = ex.what();
    }
    if (n != FrameStream::Next::Frame) {
      error_ =
          "frame " + std::to_string(f) + ": the recording changed since it was opened: " + error_;
      next_ = frame_count_;
      return DeviceStatus::BadReply;
    }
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
    out.stamp_s = record_.stamp_s;
    out.skeleton_count = record_.skeleton_count;
    out.skeletons = record_.skeletons;
    error_.clear();
    return DeviceStatus::Ok;
  }

 private:
  explicit RecordedRgbdSource(std::string dir) : dir_(std::move(dir)) {}
  std::string dir_;
  int width_ = 0, height_ = 0;
  std::size_t frame_count_ = 0;
  recording_detail::FrameStream stream_;
  recording_detail::FrameRecord record_;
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
