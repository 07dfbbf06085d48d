// Fuzz target: the paper-1 duty + encoder base's line protocol (examples/drivers/duty_base.hpp).
// Invariants: an accepted `E` reply has finite speeds of at most 6 + 6 digits and re-parses from
// its own canonical text to the same values; a `D` line is always 16 bytes of the documented form,
// whatever the duties (NaN and out-of-range duties saturate).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "drivers/duty_base.hpp"
#include "fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using pfollow::fuzz::require;
  namespace d = pfollow::drivers;
  const char* line = reinterpret_cast<const char*>(data);
  d::EncoderReply e;
  if (d::parse_encoder_reply(line, size, e)) {
    require(std::isfinite(e.left_mps) && std::isfinite(e.right_mps), "Ok speeds finite");
    require(std::abs(e.left_mps) < 1e6 && std::abs(e.right_mps) < 1e6, "at most 6 integer digits");
    char text[96];
    const int n = std::snprintf(text, sizeof text, "E %.6f %.6f %u", e.left_mps, e.right_mps,
                                static_cast<unsigned>(e.stamp_ms));
    d::EncoderReply again;
    require(n > 0 && d::parse_encoder_reply(text, static_cast<std::size_t>(n), again),
            "canonical text re-parses");
    require(std::abs(again.left_mps - e.left_mps) <= 1e-6 * (1 + std::abs(e.left_mps)) &&
                std::abs(again.right_mps - e.right_mps) <= 1e-6 * (1 + std::abs(e.right_mps)) &&
                again.stamp_ms == e.stamp_ms,
            "same values");
  }
  pfollow::fuzz::FuzzInput in(data, size);
  const double left = in.real(), right = in.real();
  const auto c = d::encode_duty_command(left, right);
  require(c[0] == 'D' && c[1] == ' ' && c[8] == ' ' && c[15] == '\n', "D line layout");
  for (const int at : {2, 9}) {
    require(c[at] == '+' || c[at] == '-', "sign");
    require(c[at + 1] == '0' || c[at + 1] == '1', "one integer digit, 0 or 1");
    require(c[at + 2] == '.', "decimal point");
    for (int k = 3; k < 6; ++k) require(c[at + k] >= '0' && c[at + k] <= '9', "digits");
    const double v = std::atof(std::string(c.data() + at, 6).c_str());
    require(std::abs(v) <= 1.0, "duty within [-1, 1]");
  }
  if (std::abs(left) <= 1.0) {
    const double v = std::atof(std::string(c.data() + 2, 6).c_str());
    require(std::abs(v - left) <= 0.0005 + 1e-12, "duty rounded to 3 decimals");
  }
  return 0;
}
