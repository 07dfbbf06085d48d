/// @file
/// The obvious OpenCV colour trackers, as baselines beside pfollow's ClutTracker on real video:
/// - ratio mean shift: a hue-saturation histogram of the person's box divided by that of a ring
///   around it (Swain and Ballard's ratio histogram, min(1, fg / bg)), cv::calcBackProject, then
///   cv::meanShift on the box-sized window (10 iterations or 1 px);
/// - CamShift: OpenCV's camshift sample: a hue histogram of the box's pixels with S >= 30 and
///   V in [10, 256), cv::calcBackProject masked the same way, cv::CamShift; the box is the rotated
///   rectangle's bounding box.
/// Both are initialised from the first frame's person box and report a box every frame.
#pragma once

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace pfollow::examples {

/// Hue-saturation ratio back-projection + cv::meanShift.
class OpenCvRatioMeanShift {
 public:
  /// `ring_fraction`: the ring is the box grown by this fraction of its size on each side.
  void init(const cv::Mat& bgr, const cv::Rect& box, double ring_fraction = 0.5) {
    const cv::Rect img(0, 0, bgr.cols, bgr.rows);
    window_ = box & img;
    cv::cvtColor(bgr, hsv_, cv::COLOR_BGR2HSV);
    cv::Mat fg_mask(bgr.size(), CV_8U, cv::Scalar(0));
    fg_mask(window_).setTo(255);
    const int dx = static_cast<int>(std::ceil(ring_fraction * box.width));
    const int dy = static_cast<int>(std::ceil(ring_fraction * box.height));
    const cv::Rect outer =
        cv::Rect(box.x - dx, box.y - dy, box.width + 2 * dx, box.height + 2 * dy) & img;
    cv::Mat bg_mask(bgr.size(), CV_8U, cv::Scalar(0));
    bg_mask(outer).setTo(255);
    bg_mask(window_).setTo(0);
    cv::Mat fg, bg;
    hist(hsv_, fg_mask, fg);
    hist(hsv_, bg_mask, bg);
    const double nf = std::max(1.0, cv::sum(fg)[0]);
    const double nb = std::max(1.0, cv::sum(bg)[0]);
    ratio_ = cv::Mat(fg.size(), CV_32F);
    for (int i = 0; i < fg.rows; ++i)
      for (int j = 0; j < fg.cols; ++j) {
        const double pf = fg.at<float>(i, j) / nf;
        const double pb = bg.at<float>(i, j) / nb;
        ratio_.at<float>(i, j) =
            pf > 0 ? static_cast<float>(255.0 * std::min(1.0, pf / std::max(pb, 1e-12))) : 0.f;
      }
  }

  /// The window after this frame.
  cv::Rect update(const cv::Mat& bgr) {
    cv::cvtColor(bgr, hsv_, cv::COLOR_BGR2HSV);
    const int channels[] = {0, 1};
    const float h_range[] = {0, 180};
    const float s_range[] = {0, 256};
    const float* ranges[] = {h_range, s_range};
    cv::calcBackProject(&hsv_, 1, channels, ratio_, back_, ranges);
    if (window_.area() > 0)
      cv::meanShift(back_, window_,
                    cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 10, 1));
    return window_;
  }

 private:
  static void hist(const cv::Mat& hsv, const cv::Mat& mask, cv::Mat& out) {
    const int channels[] = {0, 1};
    const int sizes[] = {30, 32};
    const float h_range[] = {0, 180};
    const float s_range[] = {0, 256};
    const float* ranges[] = {h_range, s_range};
    cv::calcHist(&hsv, 1, channels, mask, out, 2, sizes, ranges);
  }

  cv::Mat hsv_, ratio_, back_;
  cv::Rect window_;
};

/// OpenCV's camshift sample (hue histogram, S / V mask, cv::CamShift).
class OpenCvCamShift {
 public:
  void init(const cv::Mat& bgr, const cv::Rect& box) {
    window_ = box & cv::Rect(0, 0, bgr.cols, bgr.rows);
    prepare(bgr);
    const int channels[] = {0};
    const int sizes[] = {16};
    const float h_range[] = {0, 180};
    const float* ranges[] = {h_range};
    cv::Mat roi = hsv_(window_), roi_mask = mask_(window_);
    cv::calcHist(&roi, 1, channels, roi_mask, hist_, 1, sizes, ranges);
    cv::normalize(hist_, hist_, 0, 255, cv::NORM_MINMAX);
  }

  /// The box after this frame: the bounding box of CamShift's rotated rectangle, clipped.
  cv::Rect update(const cv::Mat& bgr) {
    prepare(bgr);
    const int channels[] = {0};
    const float h_range[] = {0, 180};
    const float* ranges[] = {h_range};
    cv::calcBackProject(&hsv_, 1, channels, hist_, back_, ranges);
    back_ &= mask_;
    const cv::Rect img(0, 0, bgr.cols, bgr.rows);
    if (window_.area() <= 0) window_ = img;  // CamShift lost everything: search everywhere
    const cv::RotatedRect r = cv::CamShift(
        back_, window_, cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 10, 1));
    box_ = r.boundingRect() & img;
    return box_.area() > 0 ? box_ : window_;
  }

 private:
  void prepare(const cv::Mat& bgr) {
    cv::cvtColor(bgr, hsv_, cv::COLOR_BGR2HSV);
    cv::inRange(hsv_, cv::Scalar(0, 30, 10), cv::Scalar(180, 256, 256), mask_);
  }

  cv::Mat hsv_, mask_, hist_, back_;
  cv::Rect window_, box_;
};

}  // namespace pfollow::examples
