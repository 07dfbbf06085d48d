// Tests for examples/common/plot.hpp: the legend goes where no data are (a free corner, else
// outside the plot area), axis ranges leave room for markers, heat maps carry a colour scale.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "common/plot.hpp"

namespace ex = pfollow::examples;

namespace {

/// A line through the plot area at height y for x in [x0, x1].
ex::Series segment(const char* label, double x0, double x1, double y) {
  ex::Series s{label, {}, {}, {200, 80, 30}};
  for (int i = 0; i <= 100; ++i) {
    s.x.push_back(x0 + (x1 - x0) * i / 100.0);
    s.y.push_back(y);
  }
  return s;
}

ex::plot_detail::Frame frame_of(const ex::Plot& p) {
  return {ex::plot_detail::ranges(p), cv::Rect(80, 52, p.width_px - 100, p.height_px - 114)};
}

/// Count of pixels of `img` inside `r` that differ from white.
int inked(const cv::Mat& img, const cv::Rect& r) {
  cv::Mat gray;
  cv::cvtColor(img(r), gray, cv::COLOR_BGR2GRAY);
  return static_cast<int>(r.area()) - cv::countNonZero(gray == 255);
}

}  // namespace

TEST_CASE("plot: the legend takes a corner without data, in the order TR, TL, BR, BL", "[plot]") {
  ex::Plot p;
  p.series = {segment("high on the right", 5, 10, 1.0), segment("low", 0, 10, 0.0)};
  const auto f = frame_of(p);
  const cv::Size box = ex::plot_detail::legend_size(p);
  REQUIRE(box.area() > 0);
  // Top right holds data (y = 1 from x = 5): the legend goes top left.
  const cv::Rect r = ex::plot_detail::free_corner(p, f, box);
  REQUIRE(!r.empty());
  CHECK(r.x < f.area.x + f.area.width / 2);
  CHECK(r.y < f.area.y + f.area.height / 2);
  // The data drawn alone do not touch the chosen box.
  cv::Mat clip(f.area.size(), CV_8UC3, cv::Scalar::all(0));
  ex::plot_detail::draw_series(clip, f, p.series, true);
  cv::Mat gray;
  cv::extractChannel(clip(r - f.area.tl()), gray, 0);
  CHECK(cv::countNonZero(gray) == 0);
}

TEST_CASE("plot: with data in every corner the legend goes outside the plot area", "[plot]") {
  ex::Plot p;
  p.series = {segment("top", 0, 10, 1.0), segment("bottom", 0, 10, 0.0)};
  const auto f = frame_of(p);
  CHECK(ex::plot_detail::free_corner(p, f, ex::plot_detail::legend_size(p)).empty());
  const cv::Mat img = ex::render(p);
  REQUIRE(img.cols == p.width_px);
  // The plot area shrinks: the legend's text is in the rightmost strip, and nothing is cut off
  // (the last column stays white).
  const int legend_w = ex::plot_detail::legend_size(p).width;
  CHECK(inked(img, cv::Rect(img.cols - legend_w, 52, legend_w - 10, 40)) > 50);
  CHECK(inked(img, cv::Rect(img.cols - 1, 0, 1, img.rows)) == 0);
}

TEST_CASE("plot: markers at the ends of the data are inside the axis range", "[plot]") {
  ex::Plot p;
  ex::Series s{"points", {1.0, 2.0, 3.0, 4.0}, {0.0, 1.0, -1.0, 0.5}, {40, 40, 200}, true, 2};
  p.series = {s};
  const auto r = ex::plot_detail::ranges(p);
  const auto f = frame_of(p);
  const double radius_px = 2 + s.thickness;
  CHECK(f.X(1.0) - f.area.x >= radius_px);
  CHECK(f.area.x + f.area.width - f.X(4.0) >= radius_px);
  CHECK(f.Y(1.0) - f.area.y >= radius_px);
  CHECK(f.area.y + f.area.height - f.Y(-1.0) >= radius_px);
  CHECK(r.x0 < 1.0);
  CHECK(r.x1 > 4.0);
  // Lines keep the data's x range (time axes start at the first sample).
  p.series[0].points = false;
  CHECK(ex::plot_detail::ranges(p).x0 == 1.0);
}

TEST_CASE("plot: heat maps have a colour scale from v_min (dark) to v_max (bright)", "[plot]") {
  ex::HeatMaps h;
  h.title = "residual";
  h.value_label = "residual (px)";
  cv::Mat ramp(4, 8, CV_32F);
  for (int c = 0; c < ramp.cols; ++c) ramp.col(c).setTo(static_cast<float>(c * 10.0 / 7.0));
  h.maps = {{"ramp", ramp}};
  h.x_extent = 640, h.y_extent = 480, h.v_max = 10;
  const cv::Mat img = ex::render(h);
  // The colour bar: the column right of the single panel, bright at the top, dark at the bottom.
  const int bar_x = 60 + h.panel_w + 40 + 9;
  const cv::Vec3b top = img.at<cv::Vec3b>(62 + 2, bar_x),
                  bottom = img.at<cv::Vec3b>(62 + h.panel_h - 3, bar_x);
  CHECK(top[0] + top[1] + top[2] > 500);
  CHECK(bottom[0] + bottom[1] + bottom[2] < 60);
  // The panel's left and right cells match the bar's ends (the same colour map).
  const cv::Vec3b left = img.at<cv::Vec3b>(62 + 100, 60 + 5),
                  right = img.at<cv::Vec3b>(62 + 100, 60 + h.panel_w - 5);
  CHECK(left[0] + left[1] + left[2] < 60);
  CHECK(right[0] + right[1] + right[2] > 500);
  // The value label is not cut off: the last column is white.
  CHECK(inked(img, cv::Rect(img.cols - 1, 0, 1, img.rows)) == 0);
}

TEST_CASE("plot: a reference line's label moves along the line to a spot clear of the data",
          "[plot]") {
  ex::Plot p;
  p.series = {segment("left, just above the line", 0, 3, 0.52), segment("low", 0, 10, 0.0),
              segment("high", 0, 10, 1.0)};
  p.hlines = {{0.5, "threshold 0.5"}};
  const auto f = frame_of(p);
  cv::Mat mask = ex::plot_detail::data_mask(p, f);
  const cv::Mat data = mask.clone();
  const auto at = ex::plot_detail::place_hline_labels(p, f, mask);
  REQUIRE(at.size() == 1);
  // Not the default spot (left end, above the line): the data are there; the spot taken is clear.
  const int v = static_cast<int>(std::lround(f.Y(0.5))) - f.area.y;
  CHECK(at[0] != cv::Point(6, v - 5));
  const int w = ex::plot_detail::text_width("threshold 0.5", 0.42) + 4;
  CHECK(cv::countNonZero(data(cv::Rect(at[0].x - 2, at[0].y - 13, w, 16))) == 0);
}
