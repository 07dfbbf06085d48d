/// @file
/// Minimal line and scatter plots to PNG with OpenCV drawing, for the examples' outputs: axes with
/// ticks, a title, axis labels, a legend, optional horizontal reference lines.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace pfollow::examples {

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  cv::Scalar bgr{200, 80, 30};
  bool points = false;  ///< markers instead of a polyline
  int thickness = 2;
};

struct HLine {
  double y = 0;
  std::string label;
  cv::Scalar bgr{120, 120, 120};
};

struct Plot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<Series> series;
  std::vector<HLine> hlines;
  /// Axis ranges; NaN = from the data (with 5 % margin).
  double x_min = std::numeric_limits<double>::quiet_NaN(),
         x_max = std::numeric_limits<double>::quiet_NaN();
  double y_min = std::numeric_limits<double>::quiet_NaN(),
         y_max = std::numeric_limits<double>::quiet_NaN();
  int width_px = 900, height_px = 500;
};

namespace plot_detail {
/// A "nice" tick step (1, 2 or 5 times a power of ten) for about n ticks over span.
inline double nice_step(double span, int n) {
  if (!(span > 0)) return 1.0;
  const double raw = span / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}
inline std::string fmt(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}
}  // namespace plot_detail

/// Renders `p` into a BGR image.
[[nodiscard]] inline cv::Mat render(const Plot& p) {
  using plot_detail::fmt;
  using plot_detail::nice_step;
  cv::Mat img(p.height_px, p.width_px, CV_8UC3, cv::Scalar::all(255));
  double x0 = p.x_min, x1 = p.x_max, y0 = p.y_min, y1 = p.y_max;
  double dx0 = std::numeric_limits<double>::infinity(), dx1 = -dx0, dy0 = dx0, dy1 = -dx0;
  for (const Series& s : p.series) {
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      dx0 = std::min(dx0, s.x[i]);
      dx1 = std::max(dx1, s.x[i]);
      dy0 = std::min(dy0, s.y[i]);
      dy1 = std::max(dy1, s.y[i]);
    }
  }
  for (const HLine& h : p.hlines) {
    dy0 = std::min(dy0, h.y);
    dy1 = std::max(dy1, h.y);
  }
  if (!(dx1 >= dx0)) dx0 = 0, dx1 = 1;
  if (!(dy1 >= dy0)) dy0 = 0, dy1 = 1;
  if (dx1 == dx0) dx0 -= 0.5, dx1 += 0.5;
  if (dy1 == dy0) dy0 -= 0.5, dy1 += 0.5;
  if (!std::isfinite(x0)) x0 = dx0;
  if (!std::isfinite(x1)) x1 = dx1;
  if (!std::isfinite(y0)) y0 = dy0 - 0.05 * (dy1 - dy0);
  if (!std::isfinite(y1)) y1 = dy1 + 0.05 * (dy1 - dy0);
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;

  const int left = 80, right = 20, top = 52, bottom = 60;
  const cv::Rect area(left, top, p.width_px - left - right, p.height_px - top - bottom);
  auto X = [&](double x) { return area.x + (x - x0) / (x1 - x0) * area.width; };
  auto Y = [&](double y) { return area.y + area.height - (y - y0) / (y1 - y0) * area.height; };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  const cv::Scalar ink(40, 40, 40), grid(225, 225, 225);

  const double xs = nice_step(x1 - x0, 8), ys = nice_step(y1 - y0, 6);
  for (double t = std::ceil(x0 / xs) * xs; t <= x1 + 1e-9 * xs; t += xs) {
    const int u = static_cast<int>(std::lround(X(t)));
    cv::line(img, {u, area.y}, {u, area.y + area.height}, grid, 1);
    cv::putText(img, fmt(t, xs), {u - 12, area.y + area.height + 20}, font, 0.45, ink, 1,
                cv::LINE_AA);
  }
  for (double t = std::ceil(y0 / ys) * ys; t <= y1 + 1e-9 * ys; t += ys) {
    const int v = static_cast<int>(std::lround(Y(t)));
    cv::line(img, {area.x, v}, {area.x + area.width, v}, grid, 1);
    cv::putText(img, fmt(t, ys), {8, v + 5}, font, 0.45, ink, 1, cv::LINE_AA);
  }
  cv::rectangle(img, area, ink, 1);
  for (const HLine& h : p.hlines) {
    const int v = static_cast<int>(std::lround(Y(h.y)));
    for (int u = area.x; u < area.x + area.width; u += 12)
      cv::line(img, {u, v}, {u + 6, v}, h.bgr, 1, cv::LINE_AA);
    if (!h.label.empty())
      cv::putText(img, h.label, {area.x + 6, v - 5}, font, 0.42, h.bgr, 1, cv::LINE_AA);
  }
  cv::Mat clip = img(area);
  for (const Series& s : p.series) {
    std::vector<cv::Point> pts;
    const auto flush = [&]() {
      if (pts.size() >= 2 && !s.points)
        cv::polylines(clip, pts, false, s.bgr, s.thickness, cv::LINE_AA);
      pts.clear();
    };
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        flush();  // a gap in the data is a gap in the line
        continue;
      }
      const cv::Point q(static_cast<int>(std::lround(X(s.x[i]))) - area.x,
                        static_cast<int>(std::lround(Y(s.y[i]))) - area.y);
      if (s.points) cv::circle(clip, q, 2, s.bgr, cv::FILLED, cv::LINE_AA);
      pts.push_back(q);
    }
    flush();
  }
  cv::putText(img, p.title, {left, 22}, font, 0.6, ink, 1, cv::LINE_AA);
  cv::putText(img, p.x_label, {area.x + area.width / 2 - 40, p.height_px - 15}, font, 0.5, ink, 1,
              cv::LINE_AA);
  cv::putText(img, p.y_label, {8, top - 8}, font, 0.45, ink, 1, cv::LINE_AA);
  int ly = area.y + 18;
  for (const Series& s : p.series) {
    if (s.label.empty()) continue;
    const int lx = area.x + area.width - 230;
    cv::line(img, {lx, ly - 4}, {lx + 24, ly - 4}, s.bgr, 3, cv::LINE_AA);
    cv::putText(img, s.label, {lx + 30, ly}, font, 0.45, ink, 1, cv::LINE_AA);
    ly += 18;
  }
  return img;
}

/// Renders and writes `p` to `path` (PNG). False if the file cannot be written.
inline bool write_png(const Plot& p, const std::string& path) {
  try {
    return cv::imwrite(path, render(p));
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace pfollow::examples
