// Tests for pfollow/opencv/image_view.hpp: cv::Mat <-> ImageView and cv::Rect <-> Rect.
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "pfollow/opencv/image_view.hpp"

using pfollow::ImageView;
using pfollow::PixelFormat;
using pfollow::Rect;

TEST_CASE("OpenCV adapters: cv::Mat <-> view without copies, and type checks") {
  cv::Mat bgr(7, 9, CV_8UC3, cv::Scalar(1, 2, 3));
  bgr.at<cv::Vec3b>(6, 8) = cv::Vec3b(10, 20, 30);
  const auto v = pfollow::opencv::to_view(bgr, PixelFormat::Bgr8);
  REQUIRE(v);
  CHECK(v->data == bgr.data);
  CHECK(v->width == 9);
  CHECK(v->height == 7);
  CHECK(v->stride == static_cast<std::ptrdiff_t>(bgr.step[0]));
  CHECK(v->at(8, 6)[pfollow::channel_offsets(v->format).r] == 30);

  // A ROI keeps the parent's stride.
  cv::Mat roi = bgr(cv::Rect(2, 3, 4, 2));
  const auto vr = pfollow::opencv::to_view(roi, PixelFormat::Rgb8);
  REQUIRE(vr);
  CHECK(vr->stride == 27);
  CHECK(vr->width == 4);

  CHECK_FALSE(pfollow::opencv::to_view(bgr, PixelFormat::Gray8));
  CHECK_FALSE(pfollow::opencv::to_view(cv::Mat(), PixelFormat::Bgr8));
  CHECK_FALSE(pfollow::opencv::to_view(cv::Mat(3, 3, CV_16UC3), PixelFormat::Bgr8));
  cv::Mat gray(4, 4, CV_8UC1, cv::Scalar(7));
  REQUIRE(pfollow::opencv::to_view(gray, PixelFormat::Gray8));

  auto mv = pfollow::opencv::to_mutable_view(gray, PixelFormat::Gray8);
  REQUIRE(mv);
  mv->at(1, 2)[0] = 99;
  CHECK(gray.at<std::uint8_t>(2, 1) == 99);

  const cv::Mat back = pfollow::opencv::to_mat(*vr);
  CHECK(back.data == roi.data);
  CHECK(back.cols == 4);
  CHECK(back.step[0] == 27);
  CHECK(cv::norm(back, roi, cv::NORM_INF) == 0);
  CHECK(pfollow::opencv::to_mat(ImageView{}).empty());
  CHECK(pfollow::opencv::from_cv(cv::Rect(1, 2, 3, 4)) == Rect{1, 2, 3, 4});
}
