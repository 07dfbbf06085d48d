/// @file
/// One tracking run over a frame sequence for track_video and its test: pfollow's ClutTracker
/// (learned on the torso window of the first frame's person box, against a ring around that box)
/// beside the two OpenCV baselines of common/opencv_trackers.hpp and the first box held still,
/// each giving a box per frame, scored against ground truth with common/tracking_eval.hpp.
#pragma once

#include <cmath>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/opencv_trackers.hpp"
#include "common/tracking_eval.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/opencv/image_view.hpp"

namespace pfollow::examples {

/// pfollow's per-frame output.
struct ClutFrame {
  EvalBox box;  ///< invalid (w = 0) when there is none (learning failed)
  ClutTrackStatus status = ClutTrackStatus::NotLearned;
  double confidence = 0;
  double fill = 0;
};

/// All trackers' boxes, frame by frame (index 0 = the learning frame).
struct SequenceRun {
  ClutLearnResult learned;
  std::vector<ClutFrame> pfollow;
  std::vector<EvalBox> ratio_meanshift, camshift, held;
};

/// A view of a BGR frame (CV_8UC3, any stride).
[[nodiscard]] inline ImageView bgr_view(const cv::Mat& m) {
  return opencv::to_view(m, PixelFormat::Bgr8).value_or(ImageView{});
}

[[nodiscard]] inline EvalBox eval_box(const cv::Rect& r) {
  return {static_cast<double>(r.x), static_cast<double>(r.y), static_cast<double>(r.width),
          static_cast<double>(r.height)};
}

/// The OTB box (top-left, size) of a ClutBox (centre of the pixel-centred box).
[[nodiscard]] inline EvalBox eval_box(const ClutBox<double>& b) {
  if (!b.valid()) return {};
  return {b.u - (b.width - 1) / 2, b.v - (b.height - 1) / 2, b.width, b.height};
}

/// Rounds an OTB box to whole pixels.
[[nodiscard]] inline cv::Rect cv_rect(const EvalBox& b) {
  return {static_cast<int>(std::lround(b.x)), static_cast<int>(std::lround(b.y)),
          static_cast<int>(std::lround(b.w)), static_cast<int>(std::lround(b.h))};
}

/// Runs every tracker over the frames next() returns (BGR, false at the end; at most max_frames
/// of them, the first being the learning frame with person box `init`). `on_frame` (optional)
/// sees each frame and index after all trackers have updated.
inline SequenceRun run_sequence(
    const std::function<bool(cv::Mat&)>& next, const EvalBox& init, std::size_t max_frames,
    const ClutTrackerd::Config& config = {},
    const std::function<void(const cv::Mat&, std::size_t, const SequenceRun&)>& on_frame = {}) {
  SequenceRun run;
  auto tracker = ClutTrackerd::create(config);
  OpenCvRatioMeanShift ratio;
  OpenCvCamShift cam;
  const cv::Rect box0 = cv_rect(init);
  cv::Mat frame;
  bool learned = false;
  for (std::size_t k = 0; k < max_frames && next(frame); ++k) {
    ClutFrame pf;
    if (k == 0) {
      const Rect person{box0.x, box0.y, box0.width, box0.height};
      if (tracker) {
        run.learned = tracker->learn(bgr_view(frame), torso_window(person), person);
        learned = run.learned.ok();
      }
      ratio.init(frame, box0);
      cam.init(frame, box0);
      pf.box = learned ? eval_box(tracker->box()) : EvalBox{};
      pf.status = learned ? ClutTrackStatus::Tracking : ClutTrackStatus::NotLearned;
      pf.confidence = learned ? 1.0 : 0.0;
      run.ratio_meanshift.push_back(init);
      run.camshift.push_back(init);
    } else {
      if (learned) {
        const auto r = tracker->update(bgr_view(frame));
        pf.box = eval_box(r.box);
        pf.status = r.status;
        pf.confidence = r.confidence;
        pf.fill = r.fill_fraction;
      }
      run.ratio_meanshift.push_back(eval_box(ratio.update(frame)));
      run.camshift.push_back(eval_box(cam.update(frame)));
    }
    run.held.push_back(init);
    run.pfollow.push_back(pf);
    if (on_frame) on_frame(frame, k, run);
  }
  return run;
}

/// pfollow's boxes of a run.
[[nodiscard]] inline std::vector<EvalBox> boxes_of(const std::vector<ClutFrame>& f) {
  std::vector<EvalBox> out;
  out.reserve(f.size());
  for (const ClutFrame& x : f) out.push_back(x.box);
  return out;
}

/// Frames where pfollow reports Tracking with confidence >= min_confidence while its centre is
/// more than max_error_px from the truth's (the confident misses).
[[nodiscard]] inline std::size_t confident_misses(const std::vector<ClutFrame>& f,
                                                  const std::vector<EvalBox>& truth,
                                                  double min_confidence, double max_error_px) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < f.size() && i < truth.size(); ++i)
    if (f[i].status == ClutTrackStatus::Tracking && f[i].confidence >= min_confidence &&
        centre_error(f[i].box, truth[i]) > max_error_px)
      ++n;
  return n;
}

}  // namespace pfollow::examples
