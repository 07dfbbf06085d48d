/// @file
/// Minimal plots to PNG with OpenCV drawing, for the examples' outputs: line and scatter plots with
/// axes, ticks, a title, axis labels, optional horizontal reference lines (labels where the line
/// is clear of the data) and a legend that never covers data (a corner of the plot area free of
/// data and labels, else outside on the right); plots stacked into one picture; heat maps with axes
/// and a colour scale.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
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
  bool points = false;  ///< markers (radius 2 + thickness px) instead of a polyline
  int thickness = 2;
  bool dashed = false;  ///< a dashed polyline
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
  /// Axis ranges; NaN = from the data with a margin (y 5 %; x 3 % when a series has markers, so
  /// markers at the ends are not clipped).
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
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < 1e-9 * step ? 0.0 : v);
  return buf;
}

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
inline const cv::Scalar kInk(40, 40, 40), kGrid(225, 225, 225);

inline int text_width(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

/// Axis ranges of a plot: [x0, x1] x [y0, y1].
struct Ranges {
  double x0, x1, y0, y1;
};

inline Ranges ranges(const Plot& p) {
  double dx0 = std::numeric_limits<double>::infinity(), dx1 = -dx0, dy0 = dx0, dy1 = -dx0;
  bool markers = false;
  for (const Series& s : p.series) {
    markers = markers || s.points;
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      dx0 = std::min(dx0, s.x[i]), dx1 = std::max(dx1, s.x[i]);
      dy0 = std::min(dy0, s.y[i]), dy1 = std::max(dy1, s.y[i]);
    }
  }
  for (const HLine& h : p.hlines) dy0 = std::min(dy0, h.y), dy1 = std::max(dy1, h.y);
  if (!(dx1 >= dx0)) dx0 = 0, dx1 = 1;
  if (!(dy1 >= dy0)) dy0 = 0, dy1 = 1;
  if (dx1 == dx0) dx0 -= 0.5, dx1 += 0.5;
  if (dy1 == dy0) dy0 -= 0.5, dy1 += 0.5;
  const double mx = markers ? 0.03 * (dx1 - dx0) : 0.0, my = 0.05 * (dy1 - dy0);
  Ranges r{p.x_min, p.x_max, p.y_min, p.y_max};
  if (!std::isfinite(r.x0)) r.x0 = dx0 - mx;
  if (!std::isfinite(r.x1)) r.x1 = dx1 + mx;
  if (!std::isfinite(r.y0)) r.y0 = dy0 - my;
  if (!std::isfinite(r.y1)) r.y1 = dy1 + my;
  if (!(r.x1 > r.x0)) r.x1 = r.x0 + 1;
  if (!(r.y1 > r.y0)) r.y1 = r.y0 + 1;
  return r;
}

/// Pixel mapping of the plot area.
struct Frame {
  Ranges r;
  cv::Rect area;
  [[nodiscard]] double X(double x) const {
    return area.x + (x - r.x0) / (r.x1 - r.x0) * area.width;
  }
  [[nodiscard]] double Y(double y) const {
    return area.y + area.height - (y - r.y0) / (r.y1 - r.y0) * area.height;
  }
};

/// Consecutive points in the same pixel column reduced to the first, the lowest, the highest and
/// the last of them (in their order).
inline std::vector<cv::Point> column_envelope(const std::vector<cv::Point>& pts) {
  std::vector<cv::Point> out;
  for (std::size_t i = 0; i < pts.size();) {
    std::size_t j = i, lo = i, hi = i;
    for (; j < pts.size() && pts[j].x == pts[i].x; ++j) {
      if (pts[j].y < pts[lo].y) lo = j;
      if (pts[j].y > pts[hi].y) hi = j;
    }
    std::size_t keep[4] = {i, std::min(lo, hi), std::max(lo, hi), j - 1};
    for (std::size_t k = 0; k < 4; ++k)
      if (k == 0 || keep[k] != keep[k - 1]) out.push_back(pts[keep[k]]);
    i = j;
  }
  return out;
}

/// Draws the series into `clip` (the plot area's pixels, origin at its top-left corner); mask: all
/// in white and solid (the pixels the data cover).
inline void draw_series(cv::Mat& clip, const Frame& f, const std::vector<Series>& series,
                        bool mask = false) {
  for (const Series& original : series) {
    Series s;  // the drawing style only (the data are read from `original`)
    s.bgr = mask ? cv::Scalar::all(255) : original.bgr;
    s.points = original.points, s.thickness = original.thickness;
    s.dashed = original.dashed && !mask;
    std::vector<cv::Point> pts;
    const std::vector<double>&x = original.x, &y = original.y;
    const std::size_t n = std::min(x.size(), y.size());
    // Far more samples than pixel columns: per column only the first, lowest, highest and last
    // point of a line, one marker per pixel (the same picture, drawn in O(width) primitives).
    const bool dense = n > 4 * static_cast<std::size_t>(clip.cols);
    cv::Mat marked;
    if (dense && s.points) marked = cv::Mat(clip.size(), CV_8U, cv::Scalar(0));
    const auto flush = [&]() {
      if (dense) pts = column_envelope(pts);
      if (pts.size() >= 2 && !s.points && !s.dashed)
        cv::polylines(clip, pts, false, s.bgr, s.thickness, cv::LINE_AA);
      for (std::size_t i = 1; s.dashed && i < pts.size(); ++i) {
        if ((i / 3) % 2 == 0) cv::line(clip, pts[i - 1], pts[i], s.bgr, s.thickness, cv::LINE_AA);
      }
      pts.clear();
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
        flush();  // a gap in the data is a gap in the line
        continue;
      }
      const cv::Point q(static_cast<int>(std::lround(f.X(x[i]))) - f.area.x,
                        static_cast<int>(std::lround(f.Y(y[i]))) - f.area.y);
      if (s.points) {
        const bool inside = q.x >= 0 && q.y >= 0 && q.x < clip.cols && q.y < clip.rows;
        if (marked.empty() || !inside || marked.at<std::uint8_t>(q) == 0)
          cv::circle(clip, q, 2 + s.thickness, s.bgr, cv::FILLED, cv::LINE_AA);
        if (!marked.empty() && inside) marked.at<std::uint8_t>(q) = 1;
        continue;
      }
      pts.push_back(q);
    }
    flush();
  }
}

/// Axes, grid, ticks, titles and the reference lines, their labels at label_at (text origins in
/// plot-area pixels, from place_hline_labels()).
inline void draw_axes(cv::Mat& img, const Plot& p, const Frame& f,
                      const std::vector<cv::Point>& label_at) {
  const cv::Rect& a = f.area;
  const double xs = nice_step(f.r.x1 - f.r.x0, 8), ys = nice_step(f.r.y1 - f.r.y0, 6);
  for (double t = std::ceil(f.r.x0 / xs) * xs; t <= f.r.x1 + 1e-9 * xs; t += xs) {
    const int u = static_cast<int>(std::lround(f.X(t)));
    cv::line(img, {u, a.y}, {u, a.y + a.height}, kGrid, 1);
    const std::string l = fmt(t, xs);
    cv::putText(img, l, {u - text_width(l, 0.45) / 2, a.y + a.height + 20}, kFont, 0.45, kInk, 1,
                cv::LINE_AA);
  }
  for (double t = std::ceil(f.r.y0 / ys) * ys; t <= f.r.y1 + 1e-9 * ys; t += ys) {
    const int v = static_cast<int>(std::lround(f.Y(t)));
    cv::line(img, {a.x, v}, {a.x + a.width, v}, kGrid, 1);
    const std::string l = fmt(t, ys);
    cv::putText(img, l, {a.x - 8 - text_width(l, 0.45), v + 5}, kFont, 0.45, kInk, 1, cv::LINE_AA);
  }
  cv::rectangle(img, a, kInk, 1);
  for (std::size_t i = 0; i < p.hlines.size(); ++i) {
    const HLine& h = p.hlines[i];
    const int v = static_cast<int>(std::lround(f.Y(h.y)));
    for (int u = a.x; u < a.x + a.width; u += 12)
      cv::line(img, {u, v}, {std::min(u + 6, a.x + a.width), v}, h.bgr, 1, cv::LINE_AA);
    if (!h.label.empty() && i < label_at.size())
      cv::putText(img, h.label, a.tl() + label_at[i], kFont, 0.42, h.bgr, 1, cv::LINE_AA);
  }
  cv::putText(img, p.title, {a.x, 22}, kFont, 0.6, kInk, 1, cv::LINE_AA);
  cv::putText(img, p.x_label,
              {a.x + a.width / 2 - text_width(p.x_label, 0.5) / 2, a.y + a.height + 45}, kFont, 0.5,
              kInk, 1, cv::LINE_AA);
  cv::putText(img, p.y_label, {8, a.y - 10}, kFont, 0.45, kInk, 1, cv::LINE_AA);
}

/// Size of the legend box: one 18 px row per labelled series.
inline cv::Size legend_size(const Plot& p) {
  int w = 0, rows = 0;
  for (const Series& s : p.series) {
    if (s.label.empty()) continue;
    w = std::max(w, text_width(s.label, 0.45));
    ++rows;
  }
  return rows == 0 ? cv::Size() : cv::Size(w + 48, 18 * rows + 8);
}

inline void draw_legend(cv::Mat& img, const Plot& p, const cv::Rect& box) {
  cv::rectangle(img, box, cv::Scalar::all(255), cv::FILLED);
  cv::rectangle(img, box, kGrid, 1);
  int ly = box.y + 17;
  for (const Series& s : p.series) {
    if (s.label.empty()) continue;
    const int lx = box.x + 8;
    if (s.points) {
      cv::circle(img, {lx + 12, ly - 5}, 2 + s.thickness, s.bgr, cv::FILLED, cv::LINE_AA);
    } else if (s.dashed) {
      cv::line(img, {lx, ly - 5}, {lx + 9, ly - 5}, s.bgr, 2, cv::LINE_AA);
      cv::line(img, {lx + 15, ly - 5}, {lx + 24, ly - 5}, s.bgr, 2, cv::LINE_AA);
    } else {
      cv::line(img, {lx, ly - 5}, {lx + 24, ly - 5}, s.bgr, 3, cv::LINE_AA);
    }
    cv::putText(img, s.label, {lx + 32, ly}, kFont, 0.45, kInk, 1, cv::LINE_AA);
    ly += 18;
  }
}

/// The series' pixels in the plot area (255 on 0, CV_8U).
inline cv::Mat data_mask(const Plot& p, const Frame& f) {
  cv::Mat mask(f.area.size(), CV_8UC3, cv::Scalar::all(0)), gray;
  draw_series(mask, f, p.series, true);
  cv::extractChannel(mask, gray, 0);
  return gray;
}

inline bool is_free(const cv::Mat& mask, const cv::Rect& r) {
  if (r.x < 0 || r.y < 0 || r.br().x > mask.cols || r.br().y > mask.rows) return false;
  return cv::countNonZero(mask(r)) == 0;
}

/// Text origins (plot-area pixels) of the reference lines' labels: along the line, above or below
/// it, the leftmost spot clear of the data and of the labels before (else the least covered).
/// Marks the labels and the lines in `mask`.
inline std::vector<cv::Point> place_hline_labels(const Plot& p, const Frame& f, cv::Mat& mask) {
  std::vector<cv::Point> at;
  for (const HLine& h : p.hlines) {
    const int v = static_cast<int>(std::lround(f.Y(h.y))) - f.area.y;
    const int w = text_width(h.label, 0.42) + 4;
    // Left to right in 16 px steps, above then below the line: the first spot clear of the data,
    // else the one covering the fewest data pixels.
    cv::Point pick(6, v - 5);
    int least = std::numeric_limits<int>::max();
    for (int x = 6; x + w <= mask.cols && least > 0; x += 16) {
      for (const int y : {v - 5, v + 16}) {
        const cv::Rect r(x - 2, y - 13, w, 16);
        if (r.x < 0 || r.y < 0 || r.br().x > mask.cols || r.br().y > mask.rows) continue;
        const int covered = cv::countNonZero(mask(r));
        if (covered < least) least = covered, pick = {x, y};
        if (least == 0) break;
      }
    }
    if (!h.label.empty())
      cv::rectangle(mask, cv::Rect(pick.x - 2, pick.y - 13, w, 16), 255, cv::FILLED);
    cv::line(mask, {0, v}, {mask.cols, v}, 255, 1);
    at.push_back(pick);
  }
  return at;
}

/// A corner of the plot area (plot-area pixels) where a legend box of size `box` covers nothing
/// marked in `mask`, else an empty rectangle. Tries top right, top left, bottom right, bottom left.
inline cv::Rect free_corner(const cv::Mat& mask, cv::Size box) {
  const int m = 6, w = box.width, h = box.height;
  const cv::Point corners[4] = {{mask.cols - w - m, m},
                                {m, m},
                                {mask.cols - w - m, mask.rows - h - m},
                                {m, mask.rows - h - m}};
  for (const cv::Point& c : corners) {
    if (is_free(mask, cv::Rect(c, box))) return cv::Rect(c, box);
  }
  return {};
}

/// free_corner() for a plot (its data, reference lines and their labels), in image pixels.
inline cv::Rect free_corner(const Plot& p, const Frame& f, cv::Size box) {
  cv::Mat mask = data_mask(p, f);
  (void)place_hline_labels(p, f, mask);
  const cv::Rect r = free_corner(mask, box);
  return r.empty() ? r : r + f.area.tl();
}
}  // namespace plot_detail

/// Renders `p` into a BGR image of width_px x height_px.
[[nodiscard]] inline cv::Mat render(const Plot& p) {
  using namespace plot_detail;
  cv::Mat img(p.height_px, p.width_px, CV_8UC3, cv::Scalar::all(255));
  const Ranges r = ranges(p);
  const int left = 80, right = 20, top = 52, bottom = 62;
  Frame f{r, cv::Rect(left, top, p.width_px - left - right, p.height_px - top - bottom)};
  const cv::Size box = legend_size(p);
  cv::Mat mask = data_mask(p, f);
  std::vector<cv::Point> labels = place_hline_labels(p, f, mask);
  cv::Rect legend;
  if (box.area() > 0) {
    legend = free_corner(mask, box);
    if (!legend.empty()) {
      legend += f.area.tl();
    } else {  // no free corner: the legend goes right of the plot area
      f.area.width = std::max(100, p.width_px - left - box.width - 16);
      legend = cv::Rect(f.area.x + f.area.width + 8, top, box.width, box.height);
      mask = data_mask(p, f);
      labels = place_hline_labels(p, f, mask);
    }
  }
  draw_axes(img, p, f, labels);
  cv::Mat clip = img(f.area);
  draw_series(clip, f, p.series);
  if (box.area() > 0) draw_legend(img, p, legend);
  return img;
}

/// Plots stacked top to bottom into one picture (each at its own size; the width is the widest).
[[nodiscard]] inline cv::Mat render(const std::vector<Plot>& plots) {
  std::vector<cv::Mat> parts;
  int width = 0;
  for (const Plot& p : plots)
    parts.push_back(render(p)), width = std::max(width, parts.back().cols);
  for (cv::Mat& m : parts) {
    if (m.cols < width)
      cv::copyMakeBorder(m, m, 0, 0, 0, width - m.cols, cv::BORDER_CONSTANT, cv::Scalar::all(255));
  }
  cv::Mat out;
  if (!parts.empty()) cv::vconcat(parts, out);
  return out;
}

/// Heat maps side by side with axes (the map's extent, e.g. image pixels u right, v down) and one
/// colour scale (COLORMAP_INFERNO from v_min to v_max; values beyond clamp, labelled "v_max+").
struct HeatMaps {
  struct Map {
    std::string title;
    cv::Mat values;  ///< CV_32F, one value per cell; row 0 at the top
  };
  std::string title;
  std::string x_label, y_label;  ///< of each map's axes
  std::string value_label;       ///< of the colour scale
  std::vector<Map> maps;
  double x_extent = 1, y_extent = 1;  ///< axis ranges: [0, x_extent] right, [0, y_extent] down
  double v_min = 0, v_max = 1;
  int panel_w = 300, panel_h = 225;
};

namespace plot_detail {
inline void draw_heat_panel(cv::Mat& img, const HeatMaps& h, const HeatMaps::Map& m, cv::Rect a) {
  cv::Mat scaled, coloured, big;
  m.values.convertTo(scaled, CV_8U, 255.0 / (h.v_max - h.v_min),
                     -255.0 * h.v_min / (h.v_max - h.v_min));
  cv::applyColorMap(scaled, coloured, cv::COLORMAP_INFERNO);
  cv::resize(coloured, big, a.size(), 0, 0, cv::INTER_NEAREST);
  big.copyTo(img(a));
  cv::rectangle(img, a, kInk, 1);
  cv::putText(img, m.title, {a.x, a.y - 8}, kFont, 0.5, kInk, 1, cv::LINE_AA);
  const double xs = nice_step(h.x_extent, 4), ys = nice_step(h.y_extent, 4);
  for (double t = 0; t <= h.x_extent + 1e-9 * xs; t += xs) {
    const int u = a.x + static_cast<int>(std::lround(t / h.x_extent * a.width));
    cv::line(img, {u, a.y + a.height}, {u, a.y + a.height + 4}, kInk, 1);
    const std::string l = fmt(t, xs);
    cv::putText(img, l, {u - text_width(l, 0.4) / 2, a.y + a.height + 18}, kFont, 0.4, kInk, 1,
                cv::LINE_AA);
  }
  for (double t = 0; t <= h.y_extent + 1e-9 * ys; t += ys) {
    const int v = a.y + static_cast<int>(std::lround(t / h.y_extent * a.height));
    cv::line(img, {a.x - 4, v}, {a.x, v}, kInk, 1);
    const std::string l = fmt(t, ys);
    cv::putText(img, l, {a.x - 7 - text_width(l, 0.4), v + 4}, kFont, 0.4, kInk, 1, cv::LINE_AA);
  }
  cv::putText(img, h.x_label,
              {a.x + a.width / 2 - text_width(h.x_label, 0.45) / 2, a.y + a.height + 38}, kFont,
              0.45, kInk, 1, cv::LINE_AA);
}

inline void draw_colour_bar(cv::Mat& img, const HeatMaps& h, cv::Rect bar) {
  for (int v = 0; v < bar.height; ++v) {
    cv::Mat level(1, 1, CV_8U, cv::Scalar(255.0 * (bar.height - 1 - v) / (bar.height - 1))), c;
    cv::applyColorMap(level, c, cv::COLORMAP_INFERNO);
    const cv::Vec3b px = c.at<cv::Vec3b>(0, 0);
    cv::line(img, {bar.x, bar.y + v}, {bar.x + bar.width - 1, bar.y + v},
             cv::Scalar(px[0], px[1], px[2]));
  }
  cv::rectangle(img, bar, kInk, 1);
  const double step = nice_step(h.v_max - h.v_min, 5);
  for (double t = std::ceil(h.v_min / step) * step; t <= h.v_max + 1e-9 * step; t += step) {
    const int v = bar.y + bar.height -
                  static_cast<int>(std::lround((t - h.v_min) / (h.v_max - h.v_min) * bar.height));
    cv::line(img, {bar.x + bar.width, v}, {bar.x + bar.width + 4, v}, kInk, 1);
    std::string l = fmt(t, step);
    if (t >= h.v_max - 1e-9 * step) l += "+";
    cv::putText(img, l, {bar.x + bar.width + 7, v + 4}, kFont, 0.4, kInk, 1, cv::LINE_AA);
  }
  cv::putText(img, h.value_label, {bar.x - 10, bar.y - 16}, kFont, 0.45, kInk, 1, cv::LINE_AA);
}
}  // namespace plot_detail

/// Renders the heat maps: the title, the panels left to right (y_label on the first), the colour
/// scale on the right.
[[nodiscard]] inline cv::Mat render(const HeatMaps& h) {
  using namespace plot_detail;
  const int left = 60, top = 62, gap = 50, bar_w = 18;
  const int n = static_cast<int>(h.maps.size());
  const int width = left + n * h.panel_w + (n - 1) * gap + 40 + bar_w +
                    std::max(60, text_width(h.value_label, 0.45) - 6);
  const int height = top + h.panel_h + 50;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar::all(255));
  cv::putText(img, h.title, {left, 22}, kFont, 0.55, kInk, 1, cv::LINE_AA);
  for (int i = 0; i < n; ++i) {
    const cv::Rect a(left + i * (h.panel_w + gap), top, h.panel_w, h.panel_h);
    draw_heat_panel(img, h, h.maps[static_cast<std::size_t>(i)], a);
  }
  cv::putText(img, h.y_label, {4, top - 26}, kFont, 0.45, kInk, 1, cv::LINE_AA);
  draw_colour_bar(img, h,
                  cv::Rect(left + n * h.panel_w + (n - 1) * gap + 40, top, bar_w, h.panel_h));
  return img;
}

/// Renders and writes a picture (a Plot, stacked Plots or HeatMaps) to `path` (PNG). False if the
/// file cannot be written.
template <typename Picture>
inline bool write_png(const Picture& p, const std::string& path) {
  try {
    return cv::imwrite(path, render(p));
  } catch (const cv::Exception&) {
    return false;
  }
}

}  // namespace pfollow::examples
