// Tests for pfollow/detail/assert.hpp: PFOLLOW_ASSERT and the replaceable handler.
#define PFOLLOW_ENABLE_ASSERTS  // keep the checks in release builds of this test
#include <catch2/catch.hpp>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include "pfollow/detail/assert.hpp"
#include "pfollow/image_view.hpp"

namespace {
struct AssertFired : std::runtime_error {
  using std::runtime_error::runtime_error;
};
[[noreturn]] void throwing_handler(const char* expression, const char* file, int line) {
  throw AssertFired(std::string(expression) + " at " + file + ":" + std::to_string(line));
}
int checked_half(int x) {
  PFOLLOW_ASSERT(x % 2 == 0);
  return x / 2;
}
}  // namespace

TEST_CASE("PFOLLOW_ASSERT calls the installed handler with the expression, and passes when true") {
  const pfollow::AssertHandler previous = pfollow::set_assert_handler(&throwing_handler);
  CHECK(previous == nullptr);
  CHECK(checked_half(4) == 2);
  try {
    (void)checked_half(3);
    FAIL("no assertion fired");
  } catch (const AssertFired& e) {
    CHECK(std::strstr(e.what(), "x % 2 == 0") != nullptr);
    CHECK(std::strstr(e.what(), "test_assert.cpp") != nullptr);
  }
  CHECK(pfollow::set_assert_handler(nullptr) == &throwing_handler);
}

TEST_CASE("A broken library precondition aborts (default handler), also inside noexcept code") {
  // ImageView::row() is noexcept: a throwing handler would terminate there, so the default aborts.
  unsigned char px[4] = {0, 0, 0, 0};
  const pfollow::ImageView v = pfollow::ImageView::packed(px, 2, 2, pfollow::PixelFormat::Gray8);
  CHECK(v.row(1) == px + 2);
  std::fflush(nullptr);
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    (void)v.row(2);  // out of the view: PFOLLOW_ASSERT -> std::abort()
    _exit(0);
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGABRT);
}
