/// @file
/// OpenCvCamera: a drivers::FrameSource over cv::VideoCapture (a V4L2 device, a video file) or an
/// image-sequence folder (cv::imread of its image files in sorted name order).
///
/// Camera specs (parse_camera_spec): `0` or `/dev/videoN` (V4L2), `file:PATH` (a video file),
/// `folder:PATH` (an image folder); a plain existing path is a file or a folder by what it is.
///
/// Behaviour:
/// - open(): devices get the requested size and frame rate and are then read back: a device that
///   gives another size is refused (NotSupported, naming both sizes), a different frame rate is
///   only reported (description()). No such device / file / folder, or a folder without images:
///   Disconnected. Files and folders keep their own size.
/// - grab(): frames are CV_8UC3 BGR (grey and BGRA frames are converted). Stamps: devices the
///   steady clock at the grab's return (SteadyClock::seconds()), files and folders frame index /
///   fps (the file's own rate, or the configured one where the file has none; folders the
///   configured one). A device read runs on a grab thread: one that has not returned within
///   timeout_s is Timeout (its frame, if it comes, is the next grab's); the caller is never held
///   longer. The end of a file or folder: EndOfStream (sticky); a device that stops giving frames:
///   Disconnected; an unreadable image or one of another size inside a folder: BadReply, naming the
///   file.
/// - Decided: a file's reads run on the grab thread too (a file on a stalled network mount is no
///   different from a stalled device); folders read on the caller's thread.
#pragma once

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "drivers/interfaces.hpp"

namespace pfollow::drivers {

/// Where frames come from.
enum class CameraKind : std::uint8_t { Device, File, Folder };

[[nodiscard]] inline const char* to_string(CameraKind k) noexcept {
  switch (k) {
    case CameraKind::Device:
      return "V4L2 device";
    case CameraKind::File:
      return "video file";
    case CameraKind::Folder:
      return "image folder";
  }
  return "unknown";
}

/// A parsed camera spec.
struct CameraSpec {
  CameraKind kind = CameraKind::Device;
  std::string path;  ///< device path, file or folder
  int index = -1;    ///< device index (`0`), -1 when given by path
};

/// Parses `0`, `/dev/videoN`, `file:PATH`, `folder:PATH` or an existing file / folder path.
/// nullopt (with `error`) for an empty spec or an empty PATH.
[[nodiscard]] inline std::optional<CameraSpec> parse_camera_spec(const std::string& text,
                                                                 std::string& error) {
  CameraSpec s;
  const auto prefixed = [&](const char* p) {
    const std::string pre(p);
    if (text.compare(0, pre.size(), pre) != 0) return false;
    s.path = text.substr(pre.size());
    return true;
  };
  if (prefixed("file:")) {
    s.kind = CameraKind::File;
  } else if (prefixed("folder:")) {
    s.kind = CameraKind::Folder;
  } else if (!text.empty() && text.size() <= 3 &&
             std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    s.kind = CameraKind::Device;
    s.index = std::stoi(text);
    s.path = "/dev/video" + text;
  } else {
    s.path = text;
    std::error_code ec;
    if (text.rfind("/dev/", 0) == 0)
      s.kind = CameraKind::Device;
    else if (std::filesystem::is_directory(text, ec))
      s.kind = CameraKind::Folder;
    else
      s.kind = CameraKind::File;
  }
  if (s.path.empty()) {
    error = "camera spec '" + text +
            "': empty path (expected 0, /dev/videoN, file:PATH or folder:PATH)";
    return std::nullopt;
  }
  return s;
}

/// Settings of an OpenCvCamera.
struct OpenCvCameraConfig {
  std::string name = "camera";
  std::string spec = "0";  ///< see parse_camera_spec
  int width_px = 640;      ///< requested of a device (files and folders keep their own)
  int height_px = 480;
  double fps = 30.0;       ///< requested of a device; the rate of folders and of files without one
  double timeout_s = 1.0;  ///< a grab that takes longer is Timeout
};

/// Empty if `c` is usable, else the reason.
[[nodiscard]] inline std::string validate(const OpenCvCameraConfig& c) {
  if (c.width_px < 1 || c.height_px < 1 || c.width_px > 10000 || c.height_px > 10000)
    return "width_px and height_px must be in 1..10000";
  if (!(c.fps > 0 && c.fps <= 1000)) return "fps must be in (0, 1000]";
  if (!(c.timeout_s > 0 && c.timeout_s <= 60)) return "timeout_s must be in (0, 60]";
  return {};
}

/// A camera over cv::VideoCapture or an image folder (see the file comment).
class OpenCvCamera final : public FrameSource {
 public:
  /// Reads the next frame; false at the end or on a failure (the grab thread calls it).
  using Reader = std::function<bool(cv::Mat& out)>;

  explicit OpenCvCamera(OpenCvCameraConfig config) : config_(std::move(config)) {}
  OpenCvCamera(const OpenCvCamera&) = delete;
  OpenCvCamera& operator=(const OpenCvCamera&) = delete;
  ~OpenCvCamera() override { close(); }

  /// A camera on an arbitrary frame reader run on the grab thread (kind Device: steady-clock
  /// stamps, `timeout_s` applies); for devices OpenCV cannot open and for tests.
  [[nodiscard]] static std::unique_ptr<OpenCvCamera> from_reader(OpenCvCameraConfig config,
                                                                 Reader reader) {
    auto c = std::make_unique<OpenCvCamera>(std::move(config));
    c->spec_.kind = CameraKind::Device;
    c->spec_.path = "reader";
    c->width_ = c->config_.width_px;
    c->height_ = c->config_.height_px;
    c->start_worker(std::move(reader));
    c->open_ = true;
    return c;
  }

  [[nodiscard]] std::string name() const override { return config_.name; }
  [[nodiscard]] std::string last_error() const override { return last_error_; }
  [[nodiscard]] int width_px() const override { return width_; }
  [[nodiscard]] int height_px() const override { return height_; }
  [[nodiscard]] CameraKind kind() const noexcept { return spec_.kind; }
  /// Frames per second of the stamps (files, folders) or as the device reports it.
  [[nodiscard]] double fps() const noexcept { return fps_; }
  /// Frames in a file (as the container says; -1 unknown) or a folder.
  [[nodiscard]] long frame_count() const noexcept { return frame_count_; }
  [[nodiscard]] long frames_read() const noexcept { return index_; }
  /// What was found, one line ("V4L2 device /dev/video0: 640 x 480 at 30 fps").
  [[nodiscard]] const std::string& description() const noexcept { return description_; }

  /// Opens the source (see the file comment).
  [[nodiscard]] DeviceStatus open() {
    close();
    if (const std::string why = validate(config_); !why.empty())
      return fail(DeviceStatus::InvalidArgument, "config: " + why);
    std::string error;
    const auto spec = parse_camera_spec(config_.spec, error);
    if (!spec) return fail(DeviceStatus::InvalidArgument, error);
    spec_ = *spec;
    index_ = 0;
    ended_ = false;
    std::error_code ec;
    switch (spec_.kind) {
      case CameraKind::Folder:
        return open_folder();
      case CameraKind::File: {
        if (!std::filesystem::is_regular_file(spec_.path, ec))
          return fail(DeviceStatus::Disconnected, "no such video file: " + spec_.path);
        auto cap = std::make_shared<cv::VideoCapture>();
        // FFmpeg, else OpenCV's own MJPEG reader (not every backend: a file is not a pipeline).
        if (!(cap->open(spec_.path, cv::CAP_FFMPEG) && cap->isOpened()) &&
            !(cap->open(spec_.path, cv::CAP_OPENCV_MJPEG) && cap->isOpened()))
          return fail(DeviceStatus::Disconnected,
                      "cannot decode " + spec_.path + " (not a video OpenCV can read)");
        width_ = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_WIDTH));
        height_ = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_HEIGHT));
        const double f = cap->get(cv::CAP_PROP_FPS);
        fps_ = f > 0 && f < 1000 ? f : config_.fps;
        frame_count_ = static_cast<long>(cap->get(cv::CAP_PROP_FRAME_COUNT));
        if (frame_count_ <= 0) frame_count_ = -1;
        start_worker([cap](cv::Mat& m) { return cap->read(m); });
        describe(std::to_string(frame_count_) + " frames");
        break;
      }
      case CameraKind::Device: {
        if (spec_.index < 0 && !std::filesystem::exists(spec_.path, ec))
          return fail(DeviceStatus::Disconnected, "no such device: " + spec_.path);
        auto cap = std::make_shared<cv::VideoCapture>();
        const bool ok = spec_.index >= 0 ? cap->open(spec_.index, cv::CAP_V4L2)
                                         : cap->open(spec_.path, cv::CAP_V4L2);
        if (!ok || !cap->isOpened())
          return fail(DeviceStatus::Disconnected,
                      "cannot open " + spec_.path + " as a V4L2 camera");
        (void)cap->set(cv::CAP_PROP_FRAME_WIDTH, config_.width_px);
        (void)cap->set(cv::CAP_PROP_FRAME_HEIGHT, config_.height_px);
        (void)cap->set(cv::CAP_PROP_FPS, config_.fps);
        width_ = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_WIDTH));
        height_ = static_cast<int>(cap->get(cv::CAP_PROP_FRAME_HEIGHT));
        fps_ = cap->get(cv::CAP_PROP_FPS);
        if (width_ != config_.width_px || height_ != config_.height_px)
          return fail(DeviceStatus::NotSupported,
                      spec_.path + ": asked " + size_text(config_.width_px, config_.height_px) +
                          ", the device gives " + size_text(width_, height_));
        start_worker([cap](cv::Mat& m) { return cap->read(m); });
        describe("asked " + size_text(config_.width_px, config_.height_px) + " at " +
                 number(config_.fps) + " fps");
        break;
      }
    }
    open_ = true;
    return DeviceStatus::Ok;
  }

  /// Ends the grab thread (a read still blocked in the driver is left to finish on its own).
  void close() {
    open_ = false;
    folder_.clear();
    if (!worker_) return;
    std::shared_ptr<Worker> w = std::move(worker_);
    bool busy = false;
    {
      std::unique_lock<std::mutex> l(w->m);
      w->quit = true;
      busy = w->busy;
    }
    w->cv.notify_all();
    if (busy)
      w->thread.detach();  // it owns what it reads through `w`, and ends after its read
    else
      w->thread.join();
  }

  [[nodiscard]] DeviceStatus grab(ColourFrame& out) override {
    if (!open_) return fail(DeviceStatus::Disconnected, "grab: not open");
    if (ended_)
      return fail(DeviceStatus::EndOfStream,
                  "grab: stream ended after " + std::to_string(index_) + " frames");
    cv::Mat raw;
    if (spec_.kind == CameraKind::Folder) {
      if (static_cast<std::size_t>(index_) >= folder_.size()) return end();
      const std::string& file = folder_[static_cast<std::size_t>(index_)];
      raw = cv::imread(file, cv::IMREAD_COLOR);
      if (raw.empty()) return fail(DeviceStatus::BadReply, "grab: cannot read image " + file);
      if (raw.cols != width_ || raw.rows != height_)
        return fail(DeviceStatus::BadReply,
                    "grab: " + file + " is " + size_text(raw.cols, raw.rows) +
                        ", the folder's first image " + size_text(width_, height_));
    } else {
      const DeviceStatus s = read_worker(raw);
      if (s != DeviceStatus::Ok) return s;
      if (raw.empty())
        return spec_.kind == CameraKind::File
                   ? end()
                   : fail(DeviceStatus::Disconnected, "grab: " + spec_.path + " gave no frame");
    }
    if (!to_bgr(raw, out.bgr))
      return fail(DeviceStatus::BadReply,
                  "grab: frame of unsupported type " + cv::typeToString(raw.type()));
    out.stamp_s = spec_.kind == CameraKind::Device ? SteadyClock::seconds()
                                                   : static_cast<double>(index_) / fps_;
    ++index_;
    return DeviceStatus::Ok;
  }

 private:
  struct Worker {
    std::mutex m;
    std::condition_variable cv;
    Reader reader;
    bool request = false, busy = false, ready = false, ok = false, quit = false;
    cv::Mat frame;
    std::thread thread;
  };

  static std::string size_text(int w, int h) {
    return std::to_string(w) + " x " + std::to_string(h);
  }
  static std::string number(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return b;
  }
  void describe(const std::string& extra) {
    description_ = std::string(to_string(spec_.kind)) + " " + spec_.path + ": " +
                   size_text(width_, height_) + " at " + number(fps_) + " fps" +
                   (extra.empty() ? "" : " (" + extra + ")");
  }

  static bool to_bgr(const cv::Mat& in, cv::Mat& out) {
    if (in.depth() != CV_8U) return false;
    switch (in.channels()) {
      case 3:
        out = in;
        return true;
      case 1:
        cv::cvtColor(in, out, cv::COLOR_GRAY2BGR);
        return true;
      case 4:
        cv::cvtColor(in, out, cv::COLOR_BGRA2BGR);
        return true;
      default:
        return false;
    }
  }

  DeviceStatus open_folder() {
    std::error_code ec;
    if (!std::filesystem::is_directory(spec_.path, ec))
      return fail(DeviceStatus::Disconnected, "no such image folder: " + spec_.path);
    static const char* const kExt[] = {".png", ".jpg", ".jpeg", ".bmp",
                                       ".ppm", ".pgm", ".tif",  ".tiff"};
    for (const auto& e : std::filesystem::directory_iterator(spec_.path, ec)) {
      if (!e.is_regular_file(ec)) continue;
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (std::find(std::begin(kExt), std::end(kExt), ext) != std::end(kExt))
        folder_.push_back(e.path().string());
    }
    std::sort(folder_.begin(), folder_.end());
    if (folder_.empty())
      return fail(DeviceStatus::Disconnected,
                  "no images (png, jpg, bmp, ppm, pgm, tif) in " + spec_.path);
    const cv::Mat first = cv::imread(folder_.front(), cv::IMREAD_COLOR);
    if (first.empty()) return fail(DeviceStatus::BadReply, "cannot read image " + folder_.front());
    width_ = first.cols;
    height_ = first.rows;
    fps_ = config_.fps;
    frame_count_ = static_cast<long>(folder_.size());
    describe(std::to_string(frame_count_) + " images");
    open_ = true;
    return DeviceStatus::Ok;
  }

  void start_worker(Reader reader) {
    auto w = std::make_shared<Worker>();
    w->reader = std::move(reader);
    Worker* raw = w.get();
    // The thread holds its own reference: a detached thread keeps the reader alive until it ends.
    w->thread = std::thread([keep = w, raw] {
      std::unique_lock<std::mutex> l(raw->m);
      for (;;) {
        raw->cv.wait(l, [raw] { return raw->quit || raw->request; });
        if (raw->quit) return;
        raw->request = false;
        raw->busy = true;
        l.unlock();
        cv::Mat m;
        const bool ok = raw->reader(m);
        l.lock();
        raw->busy = false;
        raw->frame = std::move(m);
        raw->ok = ok;
        raw->ready = true;
        raw->cv.notify_all();
      }
    });
    worker_ = std::move(w);
  }

  /// Asks the grab thread for a frame (unless one is already being read) and waits up to
  /// timeout_s.
  DeviceStatus read_worker(cv::Mat& out) {
    Worker& w = *worker_;
    std::unique_lock<std::mutex> l(w.m);
    if (!w.busy && !w.ready) {
      w.request = true;
      w.cv.notify_all();
    }
    const auto limit = std::chrono::duration<double>(config_.timeout_s);
    if (!w.cv.wait_for(l, limit, [&w] { return w.ready; }))
      return fail(DeviceStatus::Timeout,
                  "grab: no frame within " +
                      std::to_string(static_cast<int>(std::lround(config_.timeout_s * 1000))) +
                      " ms from " + spec_.path);
    w.ready = false;
    if (!w.ok) {
      out.release();
      return DeviceStatus::Ok;  // the caller decides: end of a file, a device gone
    }
    out = std::move(w.frame);
    return DeviceStatus::Ok;
  }

  DeviceStatus end() {
    ended_ = true;
    return fail(DeviceStatus::EndOfStream,
                "grab: stream ended after " + std::to_string(index_) + " frames");
  }
  DeviceStatus fail(DeviceStatus s, std::string what) {
    last_error_ = std::move(what);
    return s;
  }

  OpenCvCameraConfig config_;
  CameraSpec spec_;
  std::shared_ptr<Worker> worker_;
  std::vector<std::string> folder_;
  bool open_ = false, ended_ = false;
  int width_ = 0, height_ = 0;
  double fps_ = 0;
  long frame_count_ = -1, index_ = 0;
  std::string description_, last_error_;
};

}  // namespace pfollow::drivers
