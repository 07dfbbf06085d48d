// A consumer of the core target: the umbrella header compiles and its components run.
#include <pfollow/pfollow.hpp>

int main() {
  const pfollow::Rect r = pfollow::clip(pfollow::Rect{-5, -5, 20, 20}, 10, 10);
  return (r.width == 10 && r.height == 10) ? 0 : 1;
}
