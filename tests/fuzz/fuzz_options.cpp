// Fuzz target: the example binaries' option scanner (examples/common/options.hpp). The input is
// split at NUL bytes into argv. Invariants: parse() never throws except std::bad_alloc; a failure
// has a message; a success knows only declared options, a declared command, and the typed
// accessors either accept a value in range or explain the refusal. --config is dropped (it names
// a file to read).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/options.hpp"
#include "fuzz/fuzz_input.hpp"

namespace cli = pfollow::examples::cli;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using pfollow::fuzz::require;
  static const cli::OptionParser parser(
      "fuzzed", "a parser with the shapes the binaries use",
      {{"follow", "", "follow"}, {"scenario", "NAME", "a scenario", {"table1", "follow"}}},
      {{"seed", "N", "a seed"},
       {"speed", "X", "a number", {"follow"}},
       {"out", "DIR", "a folder"},
       {"quiet", "", "a flag"},
       {"fail", "DEV@T", "a fault"}},
      "follow");
  std::vector<std::string> args{"fuzzed"};
  std::string cur;
  for (std::size_t i = 0; i < size && args.size() < 64; ++i) {
    if (data[i] == 0) {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(static_cast<char>(data[i]));
    }
  }
  if (!cur.empty()) args.push_back(cur);
  std::vector<char*> argv;
  for (auto& a : args)
    if (a.find("config") == std::string::npos) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::string error;
  const auto p = parser.parse(static_cast<int>(argv.size() - 1), argv.data(), error);
  if (!p) {
    require(!error.empty(), "a failure has a message");
    return 0;
  }
  require(p->help || p->command == "follow" || p->command == "scenario", "a declared command");
  for (const auto& [name, value] : p->values)
    require(name == "seed" || name == "speed" || name == "out" || name == "quiet" ||
                name == "fail" || name == "help",
            "only declared options");
  if (p->help) (void)parser.help();
  cli::Values v(*p);
  const long long seed = v.integer("seed", 0, 1000000, 1, "must be an integer in [0, 1e6]");
  const double speed = v.number("speed", -2, 2, 0.5, "must be in [-2, 2]");
  std::string dev;
  double t_s = 0;
  const bool fault = v.device_at("fail", {"left-ptu", "base"}, dev, t_s);
  if (v.ok()) {
    require(seed >= 0 && seed <= 1000000, "seed in range");
    require(std::isfinite(speed) && speed >= -2 && speed <= 2, "speed in range");
    if (fault)
      require((dev == "left-ptu" || dev == "base") && t_s >= 0 && std::isfinite(t_s),
              "a known device at T >= 0");
  } else {
    require(!v.error().empty(), "a refusal has a message");
  }
  return 0;
}
