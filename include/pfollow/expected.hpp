/// @file
/// Expected<T, E>: a value T or the error enumerator E that says why there is none (C++17 has no
/// std::expected). What every create() returns: `auto x = X::create(c); if (!x) log(to_string(
/// x.error())); x->step(...)`. It keeps std::optional's reading interface (has_value(), explicit
/// bool, *, ->, value(), value_or()) and converts to std::optional<T> where one is stored.
///
/// Convention: E is a pfollow error enum whose value-initialised enumerator E{} is Ok. A failure
/// always carries a reason other than Ok, so has_value() == (error() == E{}).
#pragma once

#include <optional>
#include <type_traits>
#include <utility>

#include "pfollow/detail/assert.hpp"

namespace pfollow {

/// The error tag Expected<T, E> is built from: `return pfollow::unexpected(E::InvalidKp);`.
template <typename E>
struct Unexpected {
  static_assert(std::is_enum_v<E>, "Expected's error is an enum");
  E error;
};

/// Wraps an error enumerator for Expected's failure constructor.
template <typename E>
[[nodiscard]] constexpr Unexpected<E> unexpected(E e) noexcept {
  return Unexpected<E>{e};
}

/// A T, or the reason E (never E{} == Ok) why there is none.
template <typename T, typename E>
class [[nodiscard]] Expected {
  static_assert(std::is_enum_v<E>, "Expected's error is an enum");
  static_assert(!std::is_reference_v<T>, "Expected holds values");

 public:
  using value_type = T;
  using error_type = E;

  /// Success: holds v.
  constexpr Expected(const T& v) : value_(v) {}                                // NOLINT
  constexpr Expected(T&& v) noexcept(std::is_nothrow_move_constructible_v<T>)  // NOLINT
      : value_(std::move(v)) {}
  /// Failure with reason u.error. Precondition: u.error != E{} (Ok is no failure).
  constexpr Expected(Unexpected<E> u) noexcept : error_(u.error) {  // NOLINT
    PFOLLOW_ASSERT(u.error != E{});
  }
  /// Failure with reason e; same as Expected(unexpected(e)).
  [[nodiscard]] static constexpr Expected failure(E e) noexcept {
    return Expected(Unexpected<E>{e});
  }

  [[nodiscard]] constexpr bool has_value() const noexcept { return value_.has_value(); }
  constexpr explicit operator bool() const noexcept { return value_.has_value(); }

  /// The value. Precondition: has_value().
  [[nodiscard]] constexpr T& value() & noexcept {
    PFOLLOW_ASSERT(has_value());
    return *value_;
  }
  [[nodiscard]] constexpr const T& value() const& noexcept {
    PFOLLOW_ASSERT(has_value());
    return *value_;
  }
  [[nodiscard]] constexpr T&& value() && noexcept {
    PFOLLOW_ASSERT(has_value());
    return std::move(*value_);
  }
  [[nodiscard]] constexpr T& operator*() & noexcept { return value(); }
  [[nodiscard]] constexpr const T& operator*() const& noexcept { return value(); }
  [[nodiscard]] constexpr T&& operator*() && noexcept { return std::move(*this).value(); }
  [[nodiscard]] constexpr T* operator->() noexcept { return &value(); }
  [[nodiscard]] constexpr const T* operator->() const noexcept { return &value(); }

  /// The value, or fallback when there is none.
  template <typename U>
  [[nodiscard]] constexpr T value_or(U&& fallback) const& {
    return has_value() ? *value_ : static_cast<T>(std::forward<U>(fallback));
  }
  template <typename U>
  [[nodiscard]] constexpr T value_or(U&& fallback) && {
    return has_value() ? std::move(*value_) : static_cast<T>(std::forward<U>(fallback));
  }

  /// Why there is no value; E{} (Ok) when there is one.
  [[nodiscard]] constexpr E error() const noexcept { return error_; }

  /// The value as a std::optional (nullopt on failure), for code that stores one.
  constexpr operator std::optional<T>() const& { return value_; }         // NOLINT
  constexpr operator std::optional<T>() && { return std::move(value_); }  // NOLINT

 private:
  std::optional<T> value_;
  E error_{};
};

}  // namespace pfollow
