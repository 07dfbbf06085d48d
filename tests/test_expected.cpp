// Tests for pfollow/expected.hpp: Expected<T, E>, the result of every create().
#define PFOLLOW_ENABLE_ASSERTS  // keep the checks in release builds of this test
#include <catch2/catch.hpp>

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>

#include <sys/wait.h>
#include <unistd.h>

#include "pfollow/expected.hpp"

namespace {
enum class Why : std::uint8_t { Ok, TooSmall, TooLarge };

struct Box {
  int size = 0;
  [[nodiscard]] int twice() const noexcept { return 2 * size; }
};

constexpr pfollow::Expected<Box, Why> make_box(int size) noexcept {
  if (size < 1) return pfollow::unexpected(Why::TooSmall);
  if (size > 9) return pfollow::Expected<Box, Why>::failure(Why::TooLarge);
  return Box{size};
}

// Forks, runs f in the child and reports whether it died of SIGABRT (a failed PFOLLOW_ASSERT).
template <typename F>
bool aborts(F f) {
  std::fflush(nullptr);
  const pid_t child = fork();
  if (child < 0) return false;
  if (child == 0) {
    std::signal(SIGABRT, SIG_DFL);  // die quietly, without Catch's fatal-condition report
    f();
    _exit(0);
  }
  int status = 0;
  if (waitpid(child, &status, 0) != child) return false;
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT;
}
}  // namespace

TEST_CASE("Expected holds the value, reads like std::optional and says Ok") {
  auto b = make_box(3);
  REQUIRE(b.has_value());
  REQUIRE(b);
  CHECK(b->size == 3);
  CHECK((*b).twice() == 6);
  CHECK(b.value().size == 3);
  CHECK(b.error() == Why::Ok);
  CHECK(b.value_or(Box{7}).size == 3);
  b->size = 4;  // mutable access
  CHECK(b->size == 4);
  const std::optional<Box> o = b;
  REQUIRE(o.has_value());
  CHECK(o->size == 4);
}

TEST_CASE("Expected without a value carries the reason from either error tag") {
  const auto small = make_box(0);
  CHECK_FALSE(small.has_value());
  CHECK_FALSE(small);
  CHECK(small.error() == Why::TooSmall);
  CHECK(small.value_or(Box{7}).size == 7);
  const auto large = make_box(10);
  CHECK_FALSE(large);
  CHECK(large.error() == Why::TooLarge);
  const std::optional<Box> o = large;
  CHECK_FALSE(o.has_value());
}

TEST_CASE("Expected works in constant expressions") {
  static_assert(make_box(2).has_value());
  static_assert(make_box(2)->size == 2);
  static_assert(make_box(-1).error() == Why::TooSmall);
  static_assert(make_box(12).value_or(Box{5}).size == 5);
  static_assert(!std::is_convertible_v<pfollow::Expected<Box, Why>, bool>, "explicit bool");
  SUCCEED();
}

TEST_CASE("Expected holds move-only values and moves them out") {
  using E = pfollow::Expected<std::unique_ptr<int>, Why>;
  E e = std::make_unique<int>(5);
  REQUIRE(e);
  CHECK(**e == 5);
  std::unique_ptr<int> p = std::move(e).value();
  REQUIRE(p);
  CHECK(*p == 5);
  E f = pfollow::unexpected(Why::TooLarge);
  CHECK(f.error() == Why::TooLarge);
  std::optional<std::unique_ptr<int>> o = E(std::make_unique<int>(8));
  REQUIRE(o.has_value());
  CHECK(**o == 8);
  std::optional<Box> stored;
  stored = make_box(6);  // assigns into a stored std::optional
  REQUIRE(stored.has_value());
  CHECK(stored->size == 6);
}

TEST_CASE("Expected asserts on reading a missing value and on failing with Ok") {
  CHECK(aborts([] { (void)make_box(0).value(); }));
  CHECK(aborts([] { (void)make_box(0)->size; }));
  CHECK(aborts([] { (void)pfollow::Expected<Box, Why>::failure(Why::Ok); }));
  CHECK_FALSE(aborts([] { (void)make_box(1).value(); }));
}
