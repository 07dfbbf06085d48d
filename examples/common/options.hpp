/// @file
/// The command line of the example binaries, declared once per binary: commands, options (with or
/// without a value, --name VALUE or --name=VALUE), which commands each option applies to, a help
/// text per command, and a YAML configuration file (--config FILE, read with cv::FileStorage) whose
/// keys are the option names (--grid-step -> grid_step); the command line wins over the file.
/// Errors name the option and say why; the binaries exit 2 on them.
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace pfollow::examples::cli {

/// One option. `commands` lists the commands it applies to (empty: all).
struct OptionSpec {
  std::string name;        ///< without the dashes: "out" for --out
  std::string value_name;  ///< empty: a flag without a value
  std::string help;
  std::vector<std::string> commands{};
};

/// One command (the first positional argument). `args` names its further positional arguments.
struct CommandSpec {
  std::string name;
  std::string args;  ///< e.g. "NAME" (shown in the help), empty for none
  std::string help;
  std::vector<std::string> arg_values{};  ///< allowed values of the one argument (empty: none)
};

/// What the command line (and the configuration file) said.
struct Parsed {
  std::string command;
  std::vector<std::string> args;              ///< positional arguments after the command
  std::map<std::string, std::string> values;  ///< option name -> value ("" for a flag)
  bool help = false;

  [[nodiscard]] bool has(const std::string& name) const { return values.count(name) != 0; }
  [[nodiscard]] std::string get(const std::string& name, const std::string& fallback = {}) const {
    const auto it = values.find(name);
    return it == values.end() ? fallback : it->second;
  }
};

/// Typed values with the reason when a value is bad ("--seed: not a non-negative integer: x").
class Values {
 public:
  explicit Values(const Parsed& p) : p_(p) {}
  [[nodiscard]] const std::string& error() const { return error_; }
  [[nodiscard]] bool ok() const { return error_.empty(); }

  /// The integer value of --name in [lo, hi], or `fallback` when not given.
  long long integer(const std::string& name, long long lo, long long hi, long long fallback,
                    const char* what) {
    if (!p_.has(name)) return fallback;
    const std::string v = p_.get(name);
    char* end = nullptr;
    errno = 0;
    const long long n = std::strtoll(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno != 0 || n < lo || n > hi) fail(name, what, v);
    return n;
  }
  /// The number of --name in [lo, hi] (finite), or `fallback` when not given.
  double number(const std::string& name, double lo, double hi, double fallback, const char* what) {
    if (!p_.has(name)) return fallback;
    const std::string v = p_.get(name);
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(x) || x < lo || x > hi)
      fail(name, what, v);
    return x;
  }
  /// One of `allowed`, or `fallback` when not given.
  std::string choice(const std::string& name, const std::vector<std::string>& allowed,
                     const std::string& fallback) {
    if (!p_.has(name)) return fallback;
    const std::string v = p_.get(name);
    if (std::find(allowed.begin(), allowed.end(), v) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(name, ("must be one of " + list).c_str(), v);
    }
    return v;
  }
  /// A non-empty text, or `fallback` when not given.
  std::string text(const std::string& name, const std::string& fallback) {
    if (!p_.has(name)) return fallback;
    const std::string v = p_.get(name);
    if (v.empty()) fail(name, "must not be empty", v);
    return v;
  }
  /// DEV@T of --name (a device of `devices` failing at T >= 0 s): false when not given; on a bad
  /// value the error names the devices.
  bool device_at(const std::string& name, const std::vector<std::string>& devices,
                 std::string& device, double& t_s) {
    if (!p_.has(name)) return false;
    const std::string s = p_.get(name);
    const auto at = s.find('@');
    char* end = nullptr;
    device = s.substr(0, at);
    t_s = at == std::string::npos ? -1 : std::strtod(s.c_str() + at + 1, &end);
    if (at == std::string::npos || *end != '\0' || !(t_s >= 0) ||
        std::find(devices.begin(), devices.end(), device) == devices.end()) {
      std::string list;
      for (const auto& d : devices) list += (list.empty() ? "" : ", ") + d + "@T";
      fail(name, ("expected " + list + " with T >= 0 s").c_str(), s);
      return false;
    }
    return true;
  }
  /// Records an error of the caller's own check.
  void fail(const std::string& name, const char* what, const std::string& value) {
    if (error_.empty()) error_ = "--" + name + ": " + what + ": " + value;
  }

 private:
  const Parsed& p_;
  std::string error_;
};

/// The parser of one binary.
class OptionParser {
 public:
  OptionParser(std::string program, std::string summary, std::vector<CommandSpec> commands,
               std::vector<OptionSpec> options, std::string default_command = {})
      : program_(std::move(program)),
        summary_(std::move(summary)),
        commands_(std::move(commands)),
        options_(std::move(options)),
        default_command_(std::move(default_command)) {
    options_.push_back({"config", "FILE",
                        "read options from a YAML file (keys: option names, "
                        "'-' as '_'); the command line wins"});
    options_.push_back({"help", "", "this text (after a command: that command's)"});
  }

  /// Parses argv (and --config). On error returns nullopt and sets `error`.
  [[nodiscard]] std::optional<Parsed> parse(int argc, char** argv, std::string& error) const {
    Parsed p;
    std::vector<std::string> positional;
    std::map<std::string, std::string> given;
    for (int i = 1; i < argc; ++i) {
      std::string a = argv[i];
      if (a == "-h" || a == "--help") {
        p.help = true;
        continue;
      }
      if (a.rfind("--", 0) != 0 || a == "--") {
        positional.push_back(a);
        continue;
      }
      std::string name = a.substr(2), value;
      bool inline_value = false;
      if (const auto eq = name.find('='); eq != std::string::npos) {
        value = name.substr(eq + 1);
        name = name.substr(0, eq);
        inline_value = true;
      }
      const OptionSpec* spec = find(name);
      if (spec == nullptr) return fail(error, "unknown option --" + name);
      if (spec->value_name.empty()) {
        if (inline_value) return fail(error, "--" + name + " takes no value");
      } else if (!inline_value) {
        if (i + 1 >= argc)
          return fail(error, "--" + name + " needs a value (" + spec->value_name + ")");
        const std::string next = argv[i + 1];
        if (next.rfind("--", 0) == 0 || next == "-h")
          return fail(error,
                      "--" + name + " needs a value (" + spec->value_name + "), got " + next);
        value = next;
        ++i;
      }
      given[name] = value;
    }
    if (!positional.empty() && find_command(positional[0]) != nullptr) {
      p.command = positional[0];
      positional.erase(positional.begin());
    } else if (!positional.empty() && !commands_.empty()) {
      if (default_command_.empty() || p.help)
        return fail(error, "unknown command '" + positional[0] + "' (" + command_list() + ")");
    }
    if (p.help) {  // without a command: the whole binary's help
      p.values = given;
      return p;
    }
    if (p.command.empty()) p.command = default_command_;
    if (p.command.empty() && !commands_.empty())
      return fail(error, "missing command (" + command_list() + ")");
    std::set<std::string> from_file;
    if (given.count("config")) {
      if (!read_config(given["config"], given, from_file, error)) return std::nullopt;
    }
    if (const CommandSpec* c = find_command(p.command)) {
      if (!c->arg_values.empty()) {
        if (positional.empty())
          return fail(error, c->name + ": missing " + c->args + " (" + join(c->arg_values) + ")");
        if (std::find(c->arg_values.begin(), c->arg_values.end(), positional[0]) ==
            c->arg_values.end())
          return fail(error, c->name + ": unknown " + c->args + " '" + positional[0] + "' (" +
                                 join(c->arg_values) + ")");
        p.args.push_back(positional[0]);
        positional.erase(positional.begin());
      }
    }
    if (!positional.empty()) return fail(error, "unexpected argument '" + positional[0] + "'");
    for (auto it = given.begin(); it != given.end();) {
      const OptionSpec* spec = find(it->first);
      const bool applies = spec->commands.empty() || p.command.empty() ||
                           std::find(spec->commands.begin(), spec->commands.end(), p.command) !=
                               spec->commands.end();
      if (applies) {
        ++it;
      } else if (from_file.count(it->first)) {  // a shared file: keys of other commands are fine
        it = given.erase(it);
      } else {
        return fail(error, "--" + it->first + " does not apply to '" + p.command + "' (only to " +
                               join(spec->commands) + ")");
      }
    }
    p.values = std::move(given);
    return p;
  }

  /// The help text: the whole binary's, or one command's (its options only).
  [[nodiscard]] std::string help(const std::string& command = {}) const {
    std::string out;
    const CommandSpec* c = command.empty() ? nullptr : find_command(command);
    if (c != nullptr) {
      out += "usage: " + program_ + " " + c->name + (c->args.empty() ? "" : " " + c->args) +
             " [options]\n" + c->help + "\n";
      if (!c->arg_values.empty()) out += c->args + ": " + join(c->arg_values) + "\n";
    } else {
      out += "usage: " + program_ + (commands_.empty() ? "" : " <command>") + " [options]\n" +
             summary_ + "\n";
      if (!commands_.empty()) {
        out += "\ncommands:\n";
        for (const auto& k : commands_)
          out += line(k.name + (k.args.empty() ? "" : " " + k.args), first_line(k.help));
        out += "  (" + program_ + " <command> --help: that command's options)\n";
      }
    }
    out += "\noptions:\n";
    for (const auto& o : options_) {
      if (c != nullptr && !o.commands.empty() &&
          std::find(o.commands.begin(), o.commands.end(), c->name) == o.commands.end())
        continue;
      out += line("--" + o.name + (o.value_name.empty() ? "" : " " + o.value_name), o.help);
    }
    out +=
        "exit codes: 0 ok, 1 run failed, 2 bad option or file, 3 device failure (base stopped), "
        "130 interrupted (Ctrl-C or SIGTERM, base stopped)\n";
    return out;
  }

  [[nodiscard]] const std::string& program() const { return program_; }

 private:
  static std::optional<Parsed> fail(std::string& error, std::string msg) {
    error = std::move(msg);
    return std::nullopt;
  }
  [[nodiscard]] const OptionSpec* find(const std::string& name) const {
    for (const auto& o : options_)
      if (o.name == name) return &o;
    return nullptr;
  }
  [[nodiscard]] const CommandSpec* find_command(const std::string& name) const {
    for (const auto& c : commands_)
      if (c.name == name) return &c;
    return nullptr;
  }
  [[nodiscard]] std::string command_list() const {
    std::vector<std::string> names;
    for (const auto& c : commands_) names.push_back(c.name);
    return join(names);
  }
  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i)
      s += (i == 0 ? "" : (i + 1 == v.size() ? " or " : ", ")) + v[i];
    return s;
  }
  static std::string first_line(const std::string& s) { return s.substr(0, s.find('\n')); }
  static std::string line(const std::string& left, const std::string& right) {
    std::string l = "  " + left;
    if (l.size() < 26)
      l.resize(26, ' ');
    else
      l += "\n" + std::string(26, ' ');
    std::string r = right;
    for (std::size_t p = 0; (p = r.find('\n', p)) != std::string::npos; p += 27)
      r.insert(p + 1, 26, ' ');
    return l + r + "\n";
  }

  /// Reads FILE's keys into `given` (command-line values already there win).
  bool read_config(const std::string& path, std::map<std::string, std::string>& given,
                   std::set<std::string>& from_file, std::string& error) const {
    if (std::FILE* f = std::fopen(path.c_str(), "r")) {  // (OpenCV would log its own complaint)
      std::fclose(f);
    } else {
      error = "--config " + path + ": cannot open the file";
      return false;
    }
    cv::FileStorage fs;
    try {
      if (!fs.open(path, cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML)) {
        error = "--config " + path + ": cannot open the file";
        return false;
      }
    } catch (const cv::Exception& e) {
      error =
          "--config " + path + ": malformed YAML (" + std::string(e.what()).substr(0, 160) + ")";
      return false;
    }
    const cv::FileNode root = fs.root();
    for (auto it = root.begin(); it != root.end(); ++it) {
      const cv::FileNode n = *it;
      std::string key = n.name(), name = key;
      std::replace(name.begin(), name.end(), '_', '-');
      const OptionSpec* spec = find(name);
      if (spec == nullptr || name == "config" || name == "help") {
        error = "--config " + path + ": unknown key '" + key + "'";
        return false;
      }
      std::string value;
      if (n.isString()) {
        value = static_cast<std::string>(n);
      } else if (n.isInt()) {
        value = std::to_string(static_cast<int>(n));
      } else if (n.isReal()) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(n));
        value = buf;
      } else {
        error = "--config " + path + ": key '" + key + "' must be a number or a text";
        return false;
      }
      if (spec->value_name.empty()) {  // a flag: true / false, 1 / 0
        if (value == "true" || value == "1")
          value.clear();
        else if (value == "false" || value == "0")
          continue;
        else {
          error =
              "--config " + path + ": key '" + key + "' is a flag (true or false), got " + value;
          return false;
        }
      }
      if (given.emplace(name, value).second) from_file.insert(name);  // the command line wins
    }
    given.erase("config");
    return true;
  }

  std::string program_, summary_;
  std::vector<CommandSpec> commands_;
  std::vector<OptionSpec> options_;
  std::string default_command_;
};

}  // namespace pfollow::examples::cli
