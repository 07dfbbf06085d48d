/// @file
/// The OpenCV baselines that several benchmarks time against pfollow: the obvious OpenCV code for
/// CLUT segmentation ([P1] Sec. V), the "OpenCV LUT" form: split -> convertTo 32F -> R + G + B
/// -> divide -> convertTo 8U (x 255) -> two cv::LUT -> bitwise_and (and the background test S >=
/// min_intensity_sum) -> cv::moments(mask, true).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pfollow/clut_tracker.hpp"

namespace pfollow::bench {

/// Scratch buffers of the OpenCV CLUT baselines, reused across iterations (OpenCV reallocates
/// only on size changes).
struct OpenCvClutScratch {
  std::vector<cv::Mat> ch;
  cv::Mat bf, gf, rf, sum, rq, gq, r8, g8, mr, mg, mask, bg;
};

/// The CLUT's two 1-D tables as cv::LUT tables: 1 x 256 CV_8U, 255 where selected, else 0.
struct OpenCvClutTables {
  cv::Mat lut_r;
  cv::Mat lut_g;
};

[[nodiscard]] inline OpenCvClutTables opencv_clut_tables(const pfollow::Clut& clut) {
  OpenCvClutTables t{cv::Mat(1, 256, CV_8U), cv::Mat(1, 256, CV_8U)};
  for (int i = 0; i < 256; ++i) {
    t.lut_r.at<std::uint8_t>(i) = clut.r[static_cast<std::size_t>(i)] != 0 ? 255 : 0;
    t.lut_g.at<std::uint8_t>(i) = clut.g[static_cast<std::size_t>(i)] != 0 ? 255 : 0;
  }
  return t;
}

/// The chromaticity step shared by the baselines: s.r8 = 255 R / S, s.g8 = 255 G / S (8U) and the
/// not-background mask s.bg = (S >= max(1, min_intensity_sum)), S = R + G + B, of a BGR roi.
inline void opencv_chroma(const cv::Mat& roi_bgr, OpenCvClutScratch& s, int min_intensity_sum) {
  cv::split(roi_bgr, s.ch);  // BGR
  s.ch[0].convertTo(s.bf, CV_32F);
  s.ch[1].convertTo(s.gf, CV_32F);
  s.ch[2].convertTo(s.rf, CV_32F);
  cv::add(s.rf, s.gf, s.sum);
  cv::add(s.sum, s.bf, s.sum);
  cv::divide(s.rf, s.sum, s.rq);
  cv::divide(s.gf, s.sum, s.gq);
  s.rq.convertTo(s.r8, CV_8U, 255.0);
  s.gq.convertTo(s.g8, CV_8U, 255.0);
  cv::compare(s.sum, static_cast<double>(std::max(1, min_intensity_sum)), s.bg,
              cv::CMP_GE);  // not background
}

/// The OpenCV LUT baseline on a BGR roi: the CLUT mask in s.mask and its binary moments (roi
/// coordinates).
[[nodiscard]] inline cv::Moments opencv_lut_moments(const cv::Mat& roi_bgr,
                                                    const OpenCvClutTables& tables,
                                                    int min_intensity_sum, OpenCvClutScratch& s) {
  opencv_chroma(roi_bgr, s, min_intensity_sum);
  cv::LUT(s.r8, tables.lut_r, s.mr);
  cv::LUT(s.g8, tables.lut_g, s.mg);
  cv::bitwise_and(s.mr, s.mg, s.mask);
  cv::bitwise_and(s.mask, s.bg, s.mask);
  return cv::moments(s.mask, true);
}

}  // namespace pfollow::bench
