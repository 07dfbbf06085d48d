// Tests for examples/common/options.hpp, the binaries' command line: --name VALUE and --name=VALUE,
// flags, commands and their arguments, options that do not apply, values that look like options,
// typed values with their reasons, and the YAML file under the command line.
#include <catch2/catch.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "common/options.hpp"

namespace {
namespace cli = pfollow::examples::cli;

const cli::OptionParser& parser() {
  static const cli::OptionParser p(
      "prog", "A test program.",
      {{"run", "", "Runs."}, {"scenario", "NAME", "A scenario.", {"a", "b"}}},
      {{"out", "DIR", "output"}, {"seed", "N", "seed"}, {"fast", "", "a flag", {"run"}}}, "run");
  return p;
}

std::optional<cli::Parsed> parse(std::vector<std::string> args, std::string& error) {
  args.insert(args.begin(), "prog");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return parser().parse(static_cast<int>(argv.size()), argv.data(), error);
}
}  // namespace

TEST_CASE("options: values, flags, commands and their errors", "[options]") {
  std::string e;
  auto p = parse({"--seed=5", "--out", "x", "--fast"}, e);
  REQUIRE(p);
  CHECK(p->command == "run");  // the default command
  CHECK(p->get("seed") == "5");
  CHECK(p->get("out") == "x");
  CHECK(p->has("fast"));
  p = parse({"scenario", "b", "--seed", "3"}, e);
  REQUIRE(p);
  CHECK(p->command == "scenario");
  CHECK(p->args == std::vector<std::string>{"b"});
  CHECK_FALSE(parse({"--bogus"}, e));
  CHECK(e == "unknown option --bogus");
  CHECK_FALSE(parse({"--out", "--help"}, e));
  CHECK(e == "--out needs a value (DIR), got --help");
  CHECK_FALSE(parse({"--out"}, e));
  CHECK(e == "--out needs a value (DIR)");
  CHECK_FALSE(parse({"--fast=1"}, e));
  CHECK(e == "--fast takes no value");
  CHECK_FALSE(parse({"scenario", "a", "--fast"}, e));
  CHECK(e == "--fast does not apply to 'scenario' (only to run)");
  CHECK_FALSE(parse({"scenario", "c"}, e));
  CHECK(e == "scenario: unknown NAME 'c' (a or b)");
  CHECK_FALSE(parse({"scenario"}, e));
  CHECK(e == "scenario: missing NAME (a or b)");
  CHECK_FALSE(parse({"run", "extra"}, e));
  CHECK(e == "unexpected argument 'extra'");
  p = parse({"scenario", "--help"}, e);
  REQUIRE(p);
  CHECK(p->help);
  CHECK(parser().help("scenario").find("usage: prog scenario NAME") != std::string::npos);
  CHECK(parser().help("scenario").find("--fast") == std::string::npos);  // not its option
}

TEST_CASE("options: typed values say why", "[options]") {
  std::string e;
  auto p = parse({"--seed", "x", "--out", "o"}, e);
  REQUIRE(p);
  cli::Values v(*p);
  CHECK(v.integer("seed", 0, 10, 1, "not an integer in [0, 10]") == 0);
  CHECK(v.error() == "--seed: not an integer in [0, 10]: x");
  cli::Values w(*p);
  CHECK(w.text("out", "d") == "o");
  CHECK(w.number("missing", 0, 1, 0.5, "") == 0.5);
  std::string dev;
  double t = 0;
  auto q = parse({"--out=a@2.5"}, e);
  REQUIRE(q);
  cli::Values d(*q);
  CHECK(d.device_at("out", {"a", "b"}, dev, t));
  CHECK(dev == "a");
  CHECK(t == 2.5);
  CHECK_FALSE(d.device_at("out", {"b"}, dev, t));
  CHECK(d.error() == "--out: expected b@T with T >= 0 s: a@2.5");
}

TEST_CASE("options: the YAML file, under the command line", "[options]") {
  const std::string path = "pfollow_test_options.yaml";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    REQUIRE(f);
    std::fputs("%YAML:1.0\nseed: 7\nout: \"from_file\"\nfast: true\n", f);
    std::fclose(f);
  }
  std::string e;
  auto p = parse({"--config", path, "--out", "cli"}, e);
  REQUIRE(p);
  CHECK(p->get("seed") == "7");
  CHECK(p->get("out") == "cli");
  CHECK(p->has("fast"));
  p = parse({"scenario", "a", "--config", path}, e);  // fast does not apply: ignored from a file
  REQUIRE(p);
  CHECK_FALSE(p->has("fast"));
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("%YAML:1.0\nbogus: 1\n", f);
    std::fclose(f);
  }
  CHECK_FALSE(parse({"--config", path}, e));
  CHECK(e == "--config " + path + ": unknown key 'bogus'");
  std::remove(path.c_str());
  CHECK_FALSE(parse({"--config", "/nonexistent/x.yaml"}, e));
  CHECK(e == "--config /nonexistent/x.yaml: cannot open the file");
}
