/// @file
/// FreenectRgbdSource: a Kinect v1 through libfreenect (Debian `libfreenect-dev`, 0.5.x) as a
/// drivers::RgbdSource, and the same code on libfreenect's replay library fakenect (a drop-in
/// `libfreenect.so` that plays back a folder named by FAKENECT_PATH).
///
/// Streams: RGB 640 x 480 (FREENECT_VIDEO_RGB) and depth 640 x 480, registered to the colour image
/// in millimetres (FREENECT_DEPTH_REGISTERED) when the library offers that mode. fakenect 0.5.3
/// offers only the raw 11-bit disparity (FREENECT_DEPTH_11BIT); the driver then converts raw values
/// to millimetres itself with raw11_to_mm() (depth not re-aligned: the recording's depth and colour
/// are taken as registered). depth_mode() says which.
///
/// Image conventions, and the one the project uses:
/// - The project (RgbdFrame, the simulator, the library): the camera's own view, not mirrored: u
///   grows towards the sensor's right (seen from behind the sensor), v down; colour BGR; depth
///   packed as the Kinect SDK packs it (bits 3-15 mm, bits 0-2 player index); skeletons in the
///   SDK's camera frame (x to the sensor's left, y up, z forward).
/// - libfreenect: not mirrored (the camera's own view), colour R, G, B bytes, depth a plain uint16
///   per pixel (mm, 0 = no reading; or raw 11-bit, 2047 = no reading). The driver swaps R and B and
///   packs the depth (mm << 3, player index 0: libfreenect has no user segmentation); depths beyond
///   8191 mm cannot be packed and become 0 (no reading). No skeletons (skeleton_count 0,
///   has_player_index false).
/// - The Kinect for Windows SDK: its depth and colour images, and the column its skeleton-to-image
///   mapping gives for a larger skeleton x, are mirrored relative to the camera's own view. A
///   source built on the SDK would flip its images left-right (u -> W - 1 - u) to reach the
///   project's convention; its skeleton x is already the project's.
///
/// Timing: an event thread runs freenect_process_events_timeout() (100 ms) and copies each frame in
/// its callback; a depth and a colour frame both arrived since the last pair make the next pair.
/// grab() waits (condition variable, never longer than the timeout) for a pair newer than the one
/// it returned last and returns it (a pair not taken in time is replaced by the next one, as a live
/// sensor drops frames; depth and colour of a pair are never from different pairs). stamp_s is the
/// arrival time of the later of the two on SteadyClock::seconds(); the device's own
/// 32-bit timestamps are depth_timestamp() / colour_timestamp(). The first frame may take
/// start_timeout_s (the Kinect needs about a second). A grab() after the first allocates nothing
/// (buffers swapped, the frame's images reused).
///
/// Accelerometer: read in the event thread every accel_period_s (freenect_update_tilt_state),
/// 819 counts per g (FREENECT_COUNTS_PER_G). Decided axes: the sensor's x to its left, y up, z
/// forward (the SDK's camera frame), a still, level sensor reading +1 g on y. pitch_rad (positive
/// looks down, the repository's tilt convention) = atan2(a_z, a_y); roll_rad (positive: the sensor
/// turned clockwise as seen from behind, its right side down) = atan2(a_x, a_y). A reading whose
/// magnitude is outside [0.5 g, 1.5 g] (all zeros: fakenect's dummy state, or the sensor moving
/// hard) is not valid. `rgbd_follower check` prints the raw counts beside the angles and the rig
/// file's pitch, so a sign can be verified on the real sensor against a known mount.
///
/// Tilt motor: set_tilt(tilt_rad), positive looks down (libfreenect's degrees are positive up),
/// within +-27 deg (the Kinect v1's mechanical range) or OutOfRange (not sent).
///
/// Errors (values, never exceptions, never a hang): open() reports no device, a device index
/// beyond the devices found, a device that cannot be opened (in use, USB permissions) and missing
/// stream modes; grab() returns Timeout when no complete frame came within the timeout,
/// Disconnected when libusb reports an error (unplugged), EndOfStream at the end of a fakenect
/// replay. last_error() says which and why.
///
/// fakenect: it exit()s the process on a missing INDEX.txt, on a file of the index that cannot be
/// opened and on an image without a header line, reads past its buffer on a short image file, and
/// silently substitutes zeros for a short accelerometer dump. open() therefore checks the whole
/// folder first when the library loaded is fakenect (check_fakenect_folder(): FAKENECT_PATH set,
/// INDEX.txt readable, every file listed there present with its header and at least a frame's
/// bytes, every accelerometer dump exactly sizeof(freenect_raw_tilt_state) bytes, no recorded gap
/// longer than the frame timeout) and refuses it with the file and the reason. A file that
/// disappears after open() still ends the process through fakenect's exit(1). fakenect keeps its
/// replay position in globals: one replay per process.
#pragma once

#include <dlfcn.h>
#include <libfreenect.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/interfaces.hpp"

namespace pfollow::drivers {

/// Frame size of the Kinect v1 modes used (FREENECT_RESOLUTION_MEDIUM).
inline constexpr int kFreenectWidthPx = 640;
inline constexpr int kFreenectHeightPx = 480;
/// The Kinect v1 tilt motor's mechanical range (deg, either side of level).
inline constexpr double kFreenectMaxTiltDeg = 27.0;
/// Raw 11-bit value of "no reading".
inline constexpr std::uint16_t kFreenectRawNoReading = 2047;

/// Raw 11-bit disparity -> depth in mm: z = 1 / (kRawToInvDepthA * raw + kRawToInvDepthB) m, the
/// widely used fit of the Kinect v1's disparity (N. Burrus's calibration, used by ROS's
/// openni_camera). Quantisation: one raw step is |A| z^2 = 3.07 mm at 1 m, 49 mm at 4 m.
inline constexpr double kRawToInvDepthA = -0.0030711016;  ///< 1/m per raw count
inline constexpr double kRawToInvDepthB = 3.3309495161;   ///< 1/m

/// Depth in mm of a raw 11-bit value, rounded; 0 for no reading (2047, or beyond the fit's range,
/// raw >= 1085) and for depths a packed Kinect pixel cannot hold (> 8191 mm).
[[nodiscard]] inline std::uint16_t raw11_to_mm(std::uint16_t raw) noexcept {
  if (raw >= kFreenectRawNoReading) return 0;
  const double inv = kRawToInvDepthA * raw + kRawToInvDepthB;
  if (!(inv > 0)) return 0;
  const long mm = std::lround(1000.0 / inv);
  return mm > 8191 ? 0 : static_cast<std::uint16_t>(mm);
}

/// Which depth stream the device gives.
enum class FreenectDepthMode : std::uint8_t {
  Registered,  ///< FREENECT_DEPTH_REGISTERED: mm, aligned to the colour image by libfreenect
  Raw11Bit,    ///< FREENECT_DEPTH_11BIT, converted by raw11_to_mm() (fakenect 0.5.3)
};
[[nodiscard]] inline const char* to_string(FreenectDepthMode m) noexcept {
  return m == FreenectDepthMode::Registered ? "registered to colour, mm (FREENECT_DEPTH_REGISTERED)"
                                            : "raw 11-bit, converted to mm by the driver";
}

/// Settings of a FreenectRgbdSource.
struct FreenectConfig {
  int device_index = 0;
  double start_timeout_s = 5.0;    ///< wait for the first frame
  double frame_timeout_s = 1.0;    ///< wait for every later frame
  double accel_period_s = 0.1;     ///< accelerometer read period
  double tilt_rad = std::nan("");  ///< tilt motor command at open (NaN: leave the motor alone)
};

/// Empty if usable, else the reason.
[[nodiscard]] inline std::string validate(const FreenectConfig& c) {
  if (c.device_index < 0 || c.device_index > 63) return "device index must be 0 to 63";
  if (!(c.start_timeout_s > 0 && c.start_timeout_s <= 60))
    return "start_timeout_s must be in (0, 60]";
  if (!(c.frame_timeout_s > 0 && c.frame_timeout_s <= 60))
    return "frame_timeout_s must be in (0, 60]";
  if (!(c.accel_period_s > 0 && c.accel_period_s <= 10)) return "accel_period_s must be in (0, 10]";
  if (!std::isnan(c.tilt_rad) && !(std::abs(c.tilt_rad) <= kFreenectMaxTiltDeg * M_PI / 180.0))
    return "tilt_rad must be within +-27 deg";
  return {};
}

/// One accelerometer reading (see the file comment for the axes).
struct FreenectAccel {
  std::array<std::int16_t, 3> raw{};  ///< counts, 819 per g
  double x_mps2 = 0, y_mps2 = 0, z_mps2 = 0;
  double pitch_rad = std::nan("");       ///< positive looks down
  double roll_rad = std::nan("");        ///< positive: right side down
  double tilt_motor_rad = std::nan("");  ///< the motor's own angle, positive looks down
  bool valid = false;                    ///< magnitude within [0.5 g, 1.5 g]
  double stamp_s = 0;                    ///< SteadyClock::seconds() of the read
};

/// An accelerometer reading from raw counts (pure; the tests' oracle is the closed form).
[[nodiscard]] inline FreenectAccel accel_from_raw(std::int16_t x, std::int16_t y, std::int16_t z) {
  constexpr double kG = 9.80665;
  FreenectAccel a;
  a.raw = {x, y, z};
  a.x_mps2 = x * kG / FREENECT_COUNTS_PER_G;
  a.y_mps2 = y * kG / FREENECT_COUNTS_PER_G;
  a.z_mps2 = z * kG / FREENECT_COUNTS_PER_G;
  const double g = std::sqrt(a.x_mps2 * a.x_mps2 + a.y_mps2 * a.y_mps2 + a.z_mps2 * a.z_mps2);
  a.valid = g >= 0.5 * kG && g <= 1.5 * kG;
  if (a.valid) {
    a.pitch_rad = std::atan2(a.z_mps2, a.y_mps2);
    a.roll_rad = std::atan2(a.x_mps2, a.y_mps2);
  }
  return a;
}

namespace freenect_detail {

/// Path of the shared object that provides libfreenect's functions (dladdr).
[[nodiscard]] inline std::string library_path() {
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&freenect_process_events), &info) != 0 &&
      info.dli_fname != nullptr)
    return info.dli_fname;
  return {};
}

inline bool parse_index_name(const std::string& name, char& type, double& time_s,
                             unsigned& timestamp) {
  // fakenect reads "%c-%lf-%u-..." from each index line.
  return std::sscanf(name.c_str(), "%c-%lf-%u", &type, &time_s, &timestamp) == 3;
}

}  // namespace freenect_detail

/// True when the libfreenect loaded is fakenect (its path has a `fakenect` folder).
[[nodiscard]] inline bool freenect_is_fakenect() {
  return freenect_detail::library_path().find("/fakenect/") != std::string::npos;
}

/// Checks a fakenect folder (see the file comment): empty if fakenect can replay it safely, else
/// the file (and line of INDEX.txt) and the reason. `max_gap_s`: the longest recorded time between
/// two index lines (fakenect sleeps it).
[[nodiscard]] inline std::string check_fakenect_folder(const std::string& dir, double max_gap_s) {
  namespace fs = std::filesystem;
  const std::string index = (fs::path(dir) / "INDEX.txt").string();
  std::ifstream in(index, std::ios::binary);
  if (!in) return "cannot open " + index + " (fakenect would exit)";
  std::string line;
  std::size_t n = 0, frames = 0;
  double prev_s = 0;
  bool have_prev = false;
  std::error_code ec;
  while (std::getline(in, line)) {
    ++n;
    const std::string at = index + ":" + std::to_string(n) + ": ";
    if (line.empty()) {
      if (in.peek() == std::char_traits<char>::eof()) break;
      return at + "empty line (fakenect ends the replay there)";
    }
    char type = 0;
    double t = 0;
    unsigned ts = 0;
    if (!freenect_detail::parse_index_name(line, type, t, ts) || !std::isfinite(t))
      return at + "'" + line + "' is not <type>-<time_s>-<timestamp>-...";
    if (have_prev && t - prev_s > max_gap_s)
      return at + "recorded gap of " + std::to_string(t - prev_s) + " s after the previous line " +
             "exceeds the frame timeout of " + std::to_string(max_gap_s) + " s";
    prev_s = t, have_prev = true;
    const std::string file = (fs::path(dir) / line).string();
    if (!fs::is_regular_file(file, ec))
      return at + "cannot open " + file + " (fakenect would exit)";
    const auto size = static_cast<std::uintmax_t>(fs::file_size(file, ec));
    if (ec) return at + "cannot read the size of " + file;
    if (type == 'a') {
      if (size != sizeof(freenect_raw_tilt_state))
        return file + ": accelerometer dump of " + std::to_string(size) + " bytes, expected " +
               std::to_string(sizeof(freenect_raw_tilt_state)) +
               " (freenect_raw_tilt_state; fakenect would substitute zeros)";
      continue;
    }
    if (type != 'd' && type != 'r') continue;  // fakenect skips other lines
    std::ifstream f(file, std::ios::binary);
    std::string header;
    char c = 0;
    while (header.size() < 64 && f.get(c) && c != '\n') header += c;
    if (c != '\n')
      return file +
             ": no header line (expected e.g. 'P5 640 480 65535' and a newline; fakenect "
             "would exit)";
    const std::uintmax_t need =
        static_cast<std::uintmax_t>(kFreenectWidthPx) * kFreenectHeightPx * (type == 'd' ? 2 : 3);
    if (size < header.size() + 1 + need)
      return file + ": " + std::to_string(size - header.size() - 1) + " bytes after the header, " +
             "expected " + std::to_string(need) + " (a 640x480 " +
             (type == 'd' ? "16-bit depth" : "RGB") + " frame): truncated";
    ++frames;
  }
  if (n == 0) return index + ": empty (no frame to replay)";
  if (frames == 0) return index + ": lists no depth or colour frame";
  return {};
}

/// The Kinect v1 through libfreenect (see the file comment).
class FreenectRgbdSource final : public RgbdSource {
 public:
  /// Opens device config.device_index and starts both streams. nullptr with `status` and
  /// `message` (naming the device and why) on failure: InvalidArgument (config, or a fakenect
  /// folder that fakenect cannot replay safely), Disconnected (no device, cannot open),
  /// NotSupported (no RGB or no usable depth mode).
  [[nodiscard]] static std::unique_ptr<FreenectRgbdSource> open(const FreenectConfig& config,
                                                                DeviceStatus& status,
                                                                std::string& message) {
    std::unique_ptr<FreenectRgbdSource> s(new FreenectRgbdSource(config));
    status = s->start(message);
    if (status != DeviceStatus::Ok) return nullptr;
    return s;
  }

  FreenectRgbdSource(const FreenectRgbdSource&) = delete;
  FreenectRgbdSource& operator=(const FreenectRgbdSource&) = delete;
  ~FreenectRgbdSource() override { shutdown(); }

  [[nodiscard]] std::string name() const override {
    return std::string(fakenect_ ? "fakenect replay" : "Kinect") + " (libfreenect device " +
           std::to_string(config_.device_index) + ")";
  }
  [[nodiscard]] std::string last_error() const override {
    std::lock_guard<std::mutex> l(m_);
    return error_;
  }
  [[nodiscard]] int width_px() const override { return kFreenectWidthPx; }
  [[nodiscard]] int height_px() const override { return kFreenectHeightPx; }

  [[nodiscard]] FreenectDepthMode depth_mode() const noexcept { return depth_mode_; }
  /// True when the library loaded is fakenect (a replay).
  [[nodiscard]] bool is_replay() const noexcept { return fakenect_; }
  /// Devices libfreenect found at open().
  [[nodiscard]] int device_count() const noexcept { return device_count_; }
  /// The device's timestamps of the last grab()'s frames.
  [[nodiscard]] std::uint32_t depth_timestamp() const noexcept { return out_depth_ts_; }
  [[nodiscard]] std::uint32_t colour_timestamp() const noexcept { return out_video_ts_; }
  /// Frames delivered by the device so far (including dropped ones).
  [[nodiscard]] std::uint64_t depth_frames_received() const {
    std::lock_guard<std::mutex> l(m_);
    return depth_count_;
  }

  /// The latest accelerometer reading; Timeout before the first read, NotSupported if it is not
  /// valid (see FreenectAccel::valid; `out` still holds it).
  [[nodiscard]] DeviceStatus accelerometer(FreenectAccel& out) const {
    std::lock_guard<std::mutex> l(m_);
    if (!have_accel_) return DeviceStatus::Timeout;
    out = accel_;
    return accel_.valid ? DeviceStatus::Ok : DeviceStatus::NotSupported;
  }

  /// Commands the tilt motor (positive looks down). OutOfRange beyond +-27 deg, InvalidArgument
  /// for NaN (neither sent); else queued for the event thread, Ok.
  [[nodiscard]] DeviceStatus set_tilt(double tilt_rad) {
    if (std::isnan(tilt_rad)) return fail(DeviceStatus::InvalidArgument, "set_tilt: NaN");
    if (!(std::abs(tilt_rad) <= kFreenectMaxTiltDeg * M_PI / 180.0))
      return fail(DeviceStatus::OutOfRange, "set_tilt: beyond +-27 deg");
    std::lock_guard<std::mutex> l(m_);
    tilt_request_deg_ = -tilt_rad * 180.0 / M_PI;
    tilt_pending_ = true;
    return DeviceStatus::Ok;
  }

  /// The next frame (see the file comment).
  [[nodiscard]] DeviceStatus grab(RgbdFrame& out) override {
    const double timeout = grabbed_ ? config_.frame_timeout_s : config_.start_timeout_s;
    std::unique_lock<std::mutex> l(m_);
    (void)cv_.wait_for(l, std::chrono::duration<double>(timeout),
                       [&] { return ready_ || end_ != DeviceStatus::Ok; });
    if (!ready_) {
      if (end_ != DeviceStatus::Ok) return end_;
      error_ = name() + ": no complete frame within " + std::to_string(timeout) + " s (" +
               (depth_new_   ? "depth"
                : video_new_ ? "colour"
                             : "neither depth nor colour") +
               " arrived)";
      return DeviceStatus::Timeout;
    }
    cv::swap(depth_ready_, depth_work_);  // (buffers of one size: nothing is allocated)
    cv::swap(video_ready_, video_work_);
    out_depth_ts_ = ready_depth_ts_;
    out_video_ts_ = ready_video_ts_;
    const double stamp = ready_stamp_s_;
    ready_ = false;
    if (end_ == DeviceStatus::Ok) error_.clear();  // (keeps the end's reason for the next grab)
    l.unlock();
    cv::cvtColor(video_work_, out.bgr, cv::COLOR_RGB2BGR);
    out.depth_packed.create(kFreenectHeightPx, kFreenectWidthPx, CV_16UC1);
    for (int v = 0; v < kFreenectHeightPx; ++v) {
      const auto* d = depth_work_.ptr<std::uint16_t>(v);
      auto* p = out.depth_packed.ptr<std::uint16_t>(v);
      if (depth_mode_ == FreenectDepthMode::Registered)
        for (int u = 0; u < kFreenectWidthPx; ++u)
          p[u] = static_cast<std::uint16_t>(d[u] <= 8191 ? d[u] << 3 : 0);
      else
        for (int u = 0; u < kFreenectWidthPx; ++u)
          p[u] = static_cast<std::uint16_t>(raw_to_mm_[d[u] & 0x7ffU] << 3);
    }
    out.skeleton_count = 0;
    out.skeletons = {};
    out.has_player_index = false;
    out.player_index = {};
    out.stamp_s = stamp;
    grabbed_ = true;
    return DeviceStatus::Ok;
  }

 private:
  explicit FreenectRgbdSource(const FreenectConfig& c) : config_(c) {
    for (std::uint16_t r = 0; r < 2048; ++r) raw_to_mm_[r] = raw11_to_mm(r);
  }

  DeviceStatus fail(DeviceStatus s, const std::string& why) {
    std::lock_guard<std::mutex> l(m_);
    error_ = name() + ": " + why;
    return s;
  }

  DeviceStatus start(std::string& message) {
    const auto bad = [&](DeviceStatus s, const std::string& why) {
      message = name() + ": " + why;
      shutdown();
      return s;
    };
    if (const std::string why = validate(config_); !why.empty())
      return bad(DeviceStatus::InvalidArgument, "config: " + why);
    fakenect_ = freenect_is_fakenect();
    if (fakenect_) {
      const char* path = std::getenv("FAKENECT_PATH");
      if (path == nullptr || *path == '\0')
        return bad(DeviceStatus::InvalidArgument,
                   "the library loaded is fakenect (" + freenect_detail::library_path() +
                       ") and FAKENECT_PATH is not set: set it to a recorded folder, or load the "
                       "real libfreenect");
      if (const std::string why = check_fakenect_folder(path, config_.frame_timeout_s);
          !why.empty())
        return bad(DeviceStatus::InvalidArgument,
                   "fakenect folder " + std::string(path) + ": " + why);
    }
    if (freenect_init(&ctx_, nullptr) < 0 || ctx_ == nullptr) {
      ctx_ = nullptr;
      return bad(DeviceStatus::Disconnected, "freenect_init failed (libusb could not start)");
    }
    freenect_set_log_level(ctx_, FREENECT_LOG_FATAL);
    freenect_select_subdevices(
        ctx_, static_cast<freenect_device_flags>(FREENECT_DEVICE_MOTOR | FREENECT_DEVICE_CAMERA));
    device_count_ = freenect_num_devices(ctx_);
    if (device_count_ <= 0)
      return bad(DeviceStatus::Disconnected,
                 "no Kinect found (is it plugged in, with its power supply, and may this user open "
                 "its USB device? see the udev rules of libfreenect)");
    if (config_.device_index >= device_count_)
      return bad(DeviceStatus::Disconnected, "no such device: " + std::to_string(device_count_) +
                                                 " Kinect" + (device_count_ == 1 ? "" : "s") +
                                                 " found (devices 0 to " +
                                                 std::to_string(device_count_ - 1) + ")");
    if (freenect_open_device(ctx_, &dev_, config_.device_index) < 0 || dev_ == nullptr) {
      dev_ = nullptr;
      return bad(DeviceStatus::Disconnected,
                 "cannot open it (in use by another program, or no USB permission)");
    }
    if (!choose_modes(message)) return bad(DeviceStatus::NotSupported, message);
    for (cv::Mat* m : {&depth_back_, &depth_ready_, &depth_work_})
      m->create(kFreenectHeightPx, kFreenectWidthPx, CV_16UC1);
    for (cv::Mat* m : {&video_back_, &video_ready_, &video_work_})
      m->create(kFreenectHeightPx, kFreenectWidthPx, CV_8UC3);
    freenect_set_user(dev_, this);
    freenect_set_depth_callback(dev_, &FreenectRgbdSource::on_depth);
    freenect_set_video_callback(dev_, &FreenectRgbdSource::on_video);
    if (freenect_start_depth(dev_) < 0 || freenect_start_video(dev_) < 0)
      return bad(DeviceStatus::Disconnected, "cannot start the depth and colour streams");
    streaming_ = true;
    if (!std::isnan(config_.tilt_rad)) {
      tilt_request_deg_ = -config_.tilt_rad * 180.0 / M_PI;
      tilt_pending_ = true;
    }
    stop_ = false;
    thread_ = std::thread([this] { run(); });
    message.clear();
    return DeviceStatus::Ok;
  }

  bool choose_modes(std::string& message) {
    bool have_depth = false;
    const int nd = freenect_get_depth_mode_count();
    for (int i = 0; i < nd; ++i) {
      const freenect_frame_mode m = freenect_get_depth_mode(i);
      if (m.is_valid && m.resolution == FREENECT_RESOLUTION_MEDIUM &&
          m.depth_format == FREENECT_DEPTH_REGISTERED) {
        depth_frame_mode_ = m, depth_mode_ = FreenectDepthMode::Registered, have_depth = true;
        break;
      }
    }
    for (int i = 0; !have_depth && i < nd; ++i) {
      const freenect_frame_mode m = freenect_get_depth_mode(i);
      if (m.is_valid && m.resolution == FREENECT_RESOLUTION_MEDIUM &&
          m.depth_format == FREENECT_DEPTH_11BIT) {
        depth_frame_mode_ = m, depth_mode_ = FreenectDepthMode::Raw11Bit, have_depth = true;
      }
    }
    bool have_video = false;
    const int nv = freenect_get_video_mode_count();
    for (int i = 0; i < nv && !have_video; ++i) {
      const freenect_frame_mode m = freenect_get_video_mode(i);
      if (m.is_valid && m.resolution == FREENECT_RESOLUTION_MEDIUM &&
          m.video_format == FREENECT_VIDEO_RGB)
        video_frame_mode_ = m, have_video = true;
    }
    const auto size_ok = [](const freenect_frame_mode& m, int bytes_per_px) {
      return m.width == kFreenectWidthPx && m.height == kFreenectHeightPx &&
             m.bytes >= kFreenectWidthPx * kFreenectHeightPx * bytes_per_px;
    };
    if (!have_depth || !size_ok(depth_frame_mode_, 2)) {
      message = "no 640x480 registered or 11-bit depth mode";
      return false;
    }
    if (!have_video || !size_ok(video_frame_mode_, 3)) {
      message = "no 640x480 RGB video mode";
      return false;
    }
    if (freenect_set_depth_mode(dev_, depth_frame_mode_) < 0 ||
        freenect_set_video_mode(dev_, video_frame_mode_) < 0) {
      message = "the device refused the depth or video mode";
      return false;
    }
    return true;
  }

  static void on_depth(freenect_device* dev, void* data, std::uint32_t timestamp) {
    auto* self = static_cast<FreenectRgbdSource*>(freenect_get_user(dev));
    if (self == nullptr || data == nullptr) return;
    {
      std::lock_guard<std::mutex> l(self->m_);
      std::memcpy(self->depth_back_.data, data,
                  static_cast<std::size_t>(kFreenectWidthPx) * kFreenectHeightPx * 2);
      self->depth_ts_ = timestamp;
      self->depth_arrival_s_ = SteadyClock::seconds();
      self->depth_new_ = true;
      ++self->depth_count_;
      self->publish_if_complete();
    }
    self->cv_.notify_all();
  }
  static void on_video(freenect_device* dev, void* data, std::uint32_t timestamp) {
    auto* self = static_cast<FreenectRgbdSource*>(freenect_get_user(dev));
    if (self == nullptr || data == nullptr) return;
    {
      std::lock_guard<std::mutex> l(self->m_);
      std::memcpy(self->video_back_.data, data,
                  static_cast<std::size_t>(kFreenectWidthPx) * kFreenectHeightPx * 3);
      self->video_ts_ = timestamp;
      self->video_arrival_s_ = SteadyClock::seconds();
      self->video_new_ = true;
      self->publish_if_complete();
    }
    self->cv_.notify_all();
  }

  /// When a depth and a colour frame have both arrived since the last pair, they become the pair
  /// grab() returns (replacing one not taken yet: the latest pair wins, never a mixed one). Lock
  /// held.
  void publish_if_complete() {
    if (!(depth_new_ && video_new_)) return;
    depth_back_.copyTo(depth_ready_);
    video_back_.copyTo(video_ready_);
    ready_depth_ts_ = depth_ts_;
    ready_video_ts_ = video_ts_;
    ready_stamp_s_ = std::max(depth_arrival_s_, video_arrival_s_);
    depth_new_ = video_new_ = false;
    ready_ = true;
  }

  /// The event thread: every libfreenect call after start() happens here.
  void run() {
    // libusb's transient results (a signal interrupted the wait, nothing happened in time).
    constexpr int kLibusbErrorTimeout = -7, kLibusbErrorInterrupted = -10;
    double next_accel_s = 0;
    while (!stop_) {
      timeval tv{0, 100000};
      const int r = freenect_process_events_timeout(ctx_, &tv);
      if (r < 0 && r != kLibusbErrorTimeout && r != kLibusbErrorInterrupted) {
        {
          std::lock_guard<std::mutex> l(m_);
          end_ = fakenect_ ? DeviceStatus::EndOfStream : DeviceStatus::Disconnected;
          error_ = name() + (fakenect_ ? ": end of the fakenect recording"
                                       : ": USB error " + std::to_string(r) +
                                             " (unplugged, or the power supply lost)");
        }
        cv_.notify_all();
        return;
      }
      double tilt_deg = 0;
      bool tilt = false;
      {
        std::lock_guard<std::mutex> l(m_);
        if (tilt_pending_) tilt = true, tilt_deg = tilt_request_deg_, tilt_pending_ = false;
      }
      if (tilt && freenect_set_tilt_degs(dev_, tilt_deg) < 0) {
        std::lock_guard<std::mutex> l(m_);
        error_ = name() + ": the tilt motor refused the command";
      }
      const double now = SteadyClock::seconds();
      if (now >= next_accel_s && freenect_update_tilt_state(dev_) >= 0) {
        next_accel_s = now + config_.accel_period_s;
        if (freenect_raw_tilt_state* st = freenect_get_tilt_state(dev_)) {
          FreenectAccel a =
              accel_from_raw(st->accelerometer_x, st->accelerometer_y, st->accelerometer_z);
          a.tilt_motor_rad = -freenect_get_tilt_degs(st) * M_PI / 180.0;
          a.stamp_s = now;
          std::lock_guard<std::mutex> l(m_);
          accel_ = a;
          have_accel_ = true;
        }
      }
    }
  }

  void shutdown() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (dev_ != nullptr) {
      if (streaming_) {
        freenect_stop_depth(dev_);
        freenect_stop_video(dev_);
        streaming_ = false;
      }
      freenect_close_device(dev_);
      dev_ = nullptr;
    }
    if (ctx_ != nullptr) {
      freenect_shutdown(ctx_);
      ctx_ = nullptr;
    }
  }

  FreenectConfig config_;
  freenect_context* ctx_ = nullptr;
  freenect_device* dev_ = nullptr;
  freenect_frame_mode depth_frame_mode_{}, video_frame_mode_{};
  FreenectDepthMode depth_mode_ = FreenectDepthMode::Registered;
  bool fakenect_ = false, streaming_ = false, grabbed_ = false;
  int device_count_ = 0;
  std::array<std::uint16_t, 2048> raw_to_mm_{};
  std::thread thread_;
  std::atomic<bool> stop_{false};

  mutable std::mutex m_;  // guards everything below
  std::condition_variable cv_;
  cv::Mat depth_back_, video_back_;
  std::uint32_t depth_ts_ = 0, video_ts_ = 0;
  double depth_arrival_s_ = 0, video_arrival_s_ = 0;
  bool depth_new_ = false, video_new_ = false;
  cv::Mat depth_ready_, video_ready_;  // the pair for grab()
  std::uint32_t ready_depth_ts_ = 0, ready_video_ts_ = 0;
  double ready_stamp_s_ = 0;
  bool ready_ = false;
  std::uint64_t depth_count_ = 0;
  DeviceStatus end_ = DeviceStatus::Ok;
  FreenectAccel accel_{};
  bool have_accel_ = false;
  double tilt_request_deg_ = 0;
  bool tilt_pending_ = false;
  std::string error_;

  // grab()'s side (its thread only)
  cv::Mat depth_work_, video_work_;
  std::uint32_t out_depth_ts_ = 0, out_video_ts_ = 0;
};

}  // namespace pfollow::drivers
