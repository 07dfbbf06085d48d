// A consumer of the OpenCV adapter target.
#include <pfollow/opencv/image_view.hpp>

int main() {
  cv::Mat m(4, 6, CV_8UC3, cv::Scalar(1, 2, 3));
  const auto v = pfollow::opencv::to_view(m, pfollow::PixelFormat::Bgr8);
  return (v && v->width == 6 && v->height == 4 && v->at(5, 3)[2] == 3) ? 0 : 1;
}
