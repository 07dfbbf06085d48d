/// @file
/// Single-target tracking evaluation as the OTB benchmark defines it (Wu, Lim and Yang, "Online
/// Object Tracking: A Benchmark", CVPR 2013), and the box files it reads. Pure functions, no
/// OpenCV:
/// - centre error: Euclidean distance (px) between the centres of the tracked and the true box;
///   precision at 20 px: the share of frames whose centre error is at most 20 px;
/// - overlap: intersection over union of the two boxes; success at t: the share of frames whose
///   overlap exceeds t; success AUC: the mean of success over t = 0, 0.05, ..., 1 (21 values).
/// A frame without a tracked box counts as infinitely far and overlap 0.
/// Box files: OTB's groundtruth_rect.txt (one "x,y,w,h" per frame, commas, tabs or spaces) and
/// keyframe CSVs ("frame,x,y,w,h" under that header, labelled every few frames, linearly
/// interpolated in between).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <istream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace pfollow::examples {

/// Axis-aligned box: top-left corner (x, y) and size (px), OTB convention (x, y of the top-left
/// pixel, the box covering [x, x + w) x [y, y + h)).
struct EvalBox {
  double x = 0, y = 0, w = 0, h = 0;
  [[nodiscard]] double centre_x() const noexcept { return x + w / 2; }
  [[nodiscard]] double centre_y() const noexcept { return y + h / 2; }
  [[nodiscard]] bool valid() const noexcept {
    return std::isfinite(x) && std::isfinite(y) && std::isfinite(w) && std::isfinite(h) && w > 0 &&
           h > 0;
  }
};

/// Centre distance (px); infinity when either box is invalid.
[[nodiscard]] inline double centre_error(const EvalBox& a, const EvalBox& b) noexcept {
  if (!a.valid() || !b.valid()) return std::numeric_limits<double>::infinity();
  return std::hypot(a.centre_x() - b.centre_x(), a.centre_y() - b.centre_y());
}

/// Intersection over union in [0, 1]; 0 when either box is invalid.
[[nodiscard]] inline double overlap(const EvalBox& a, const EvalBox& b) noexcept {
  if (!a.valid() || !b.valid()) return 0;
  const double iw = std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x);
  const double ih = std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y);
  if (iw <= 0 || ih <= 0) return 0;
  const double inter = iw * ih;
  return inter / (a.w * a.h + b.w * b.h - inter);
}

/// Summary of one tracker on one sequence.
struct TrackingScores {
  std::size_t frames = 0;
  double precision_20px = 0;     ///< share of frames with centre error <= 20 px
  double mean_centre_error = 0;  ///< over frames with a box (px); NaN when none has one
  double success_auc = 0;        ///< mean success over 21 overlap thresholds
  std::size_t frames_without_box = 0;
};

/// Share of `errors` at most `threshold_px` (0 for an empty list).
[[nodiscard]] inline double precision_at(const std::vector<double>& errors,
                                         double threshold_px) noexcept {
  if (errors.empty()) return 0;
  std::size_t n = 0;
  for (double e : errors) n += e <= threshold_px ? 1 : 0;
  return static_cast<double>(n) / static_cast<double>(errors.size());
}

/// OTB success AUC of `overlaps`: mean over t = 0, 0.05, ..., 1 of the share of overlaps > t.
[[nodiscard]] inline double success_auc(const std::vector<double>& overlaps) noexcept {
  if (overlaps.empty()) return 0;
  double sum = 0;
  for (int k = 0; k <= 20; ++k) {
    const double t = k * 0.05;
    std::size_t n = 0;
    for (double o : overlaps) n += o > t ? 1 : 0;
    sum += static_cast<double>(n) / static_cast<double>(overlaps.size());
  }
  return sum / 21.0;
}

/// Scores of `tracked` against `truth`, frame by frame (the shorter length counts).
[[nodiscard]] inline TrackingScores score_tracking(const std::vector<EvalBox>& tracked,
                                                   const std::vector<EvalBox>& truth) {
  TrackingScores s;
  const std::size_t n = std::min(tracked.size(), truth.size());
  std::vector<double> errors, overlaps;
  errors.reserve(n);
  overlaps.reserve(n);
  double sum = 0;
  std::size_t with_box = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = centre_error(tracked[i], truth[i]);
    errors.push_back(e);
    overlaps.push_back(overlap(tracked[i], truth[i]));
    if (std::isfinite(e)) {
      sum += e;
      ++with_box;
    }
  }
  s.frames = n;
  s.frames_without_box = n - with_box;
  s.precision_20px = precision_at(errors, 20.0);
  s.mean_centre_error =
      with_box > 0 ? sum / static_cast<double>(with_box) : std::numeric_limits<double>::quiet_NaN();
  s.success_auc = success_auc(overlaps);
  return s;
}

/// Boxes parsed from a file, or an error naming the line.
struct BoxFile {
  std::vector<EvalBox> boxes;  ///< OTB: one per line; keyframes: one per frame first..last
  int first_frame = 0;         ///< frame index of boxes[0] (keyframes: the first labelled frame)
  std::string error;
  [[nodiscard]] bool ok() const noexcept { return error.empty(); }
};

namespace detail {
/// Numbers of a line separated by commas, tabs or spaces; nullopt when a field is not a number.
[[nodiscard]] inline std::optional<std::vector<double>> numbers_of(std::string line) {
  for (char& c : line)
    if (c == ',' || c == '\t' || c == '\r') c = ' ';
  std::istringstream in(line);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') return std::nullopt;
    out.push_back(v);
  }
  return out;
}
[[nodiscard]] inline bool blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}
}  // namespace detail

/// OTB groundtruth_rect.txt: "x,y,w,h" per line (commas, tabs or spaces), blank lines skipped.
[[nodiscard]] inline BoxFile read_otb_boxes(std::istream& in) {
  BoxFile f;
  std::string line;
  std::size_t no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (detail::blank(line)) continue;
    const auto v = detail::numbers_of(line);
    if (!v || v->size() != 4) {
      f.error = "line " + std::to_string(no) + ": expected 4 numbers x,y,w,h";
      return f;
    }
    f.boxes.push_back({(*v)[0], (*v)[1], (*v)[2], (*v)[3]});
  }
  if (f.boxes.empty()) f.error = "no box";
  return f;
}

/// Keyframe CSV: header "frame,x,y,w,h", then one labelled frame per line in increasing frame
/// order ('#' lines and blank lines skipped). Returns one box per frame from the first to the last
/// keyframe, linearly interpolated between keyframes.
[[nodiscard]] inline BoxFile read_keyframe_boxes(std::istream& in) {
  BoxFile f;
  std::map<int, EvalBox> key;
  std::string line;
  std::size_t no = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++no;
    if (detail::blank(line) || line[0] == '#') continue;
    if (!header) {
      if (line.rfind("frame,x,y,w,h", 0) != 0) {
        f.error = "line " + std::to_string(no) + ": expected the header frame,x,y,w,h";
        return f;
      }
      header = true;
      continue;
    }
    const auto v = detail::numbers_of(line);
    if (!v || v->size() != 5 || (*v)[0] != std::floor((*v)[0]) || (*v)[0] < 0 || (*v)[0] > 1e8) {
      f.error = "line " + std::to_string(no) + ": expected frame,x,y,w,h";
      return f;
    }
    const int frame = static_cast<int>((*v)[0]);
    if (!key.empty() && frame <= key.rbegin()->first) {
      f.error = "line " + std::to_string(no) + ": frames must increase";
      return f;
    }
    const EvalBox b{(*v)[1], (*v)[2], (*v)[3], (*v)[4]};
    if (!b.valid()) {
      f.error = "line " + std::to_string(no) + ": not a box (w, h must be > 0)";
      return f;
    }
    key[frame] = b;
  }
  if (key.empty()) {
    f.error = "no keyframe";
    return f;
  }
  f.first_frame = key.begin()->first;
  for (auto it = key.begin(); it != key.end(); ++it) {
    const auto next = std::next(it);
    if (next == key.end()) {
      f.boxes.push_back(it->second);
      break;
    }
    const int span = next->first - it->first;
    for (int k = 0; k < span; ++k) {
      const double t = static_cast<double>(k) / span;
      const EvalBox& a = it->second;
      const EvalBox& b = next->second;
      f.boxes.push_back({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.w + t * (b.w - a.w),
                         a.h + t * (b.h - a.h)});
    }
  }
  return f;
}

}  // namespace pfollow::examples
