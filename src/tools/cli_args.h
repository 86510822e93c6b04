// Argument parsing shared by the command-line tools (train, evaluate, rollout).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <utility>

#include "snake_rl/common/error.h"

namespace snake_rl::tools
{
/// A non-negative integer flag value; throws InvalidArgument naming the flag.
inline uint64_t parseCount(const std::string& flag, const std::string& text)
{
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
    throw InvalidArgument(flag + " expects a non-negative integer, got '" + text + "'");
  try
  {
    return std::stoull(text);
  }
  catch (const std::exception&)
  {
    throw InvalidArgument(flag + ": '" + text + "' is out of range");
  }
}

/// The tools' command lines: `--name value` options and `--name` switches, in any order, plus --help / -h.
/// Unknown arguments and a missing value throw InvalidArgument naming the argument.
class Flags
{
public:
  /// `--name value`, handed to `take(name, value)`.
  Flags& value(const std::string& name, std::function<void(const std::string&, const std::string&)> take)
  {
    values_[name] = std::move(take);
    return *this;
  }
  Flags& text(const std::string& name, std::string& out)
  {
    return value(name, [&out](const std::string&, const std::string& v) { out = v; });
  }
  /// A non-negative integer (parseCount) into `out` (uint64_t or std::optional<uint64_t>); `given` records it.
  template <typename T>
  Flags& count(const std::string& name, T& out, bool* given = nullptr)
  {
    return value(name,
                 [&out, given](const std::string& flag, const std::string& v)
                 {
                   out = parseCount(flag, v);
                   if (given != nullptr)
                     *given = true;
                 });
  }
  /// `--name` without a value sets `out`.
  Flags& on(const std::string& name, bool& out)
  {
    switches_[name] = &out;
    return *this;
  }
  /// Returns false if --help or -h was given (the caller prints its usage and exits 0).
  bool parse(int argc, char** argv) const
  {
    for (int i = 1; i < argc; ++i)
    {
      const std::string a = argv[i];
      if (a == "--help" || a == "-h")
        return false;
      if (const auto s = switches_.find(a); s != switches_.end())
        *s->second = true;
      else if (const auto v = values_.find(a); v != values_.end())
      {
        if (i + 1 >= argc)
          throw InvalidArgument(a + " needs a value");
        v->second(a, argv[++i]);
      }
      else
        throw InvalidArgument("unknown argument '" + a + "'");
    }
    return true;
  }

private:
  std::map<std::string, std::function<void(const std::string&, const std::string&)>> values_;
  std::map<std::string, bool*> switches_;
};

}  // namespace snake_rl::tools
