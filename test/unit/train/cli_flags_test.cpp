// The command-line tools' flag parser (src/tools/cli_args.h): values, switches, counts, and the errors a user
// sees for unknown flags, missing values and bad numbers.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "../../../src/tools/cli_args.h"

using snake_rl::InvalidArgument;
using snake_rl::tools::Flags;

namespace
{
// argv for `tool args...`
struct Argv
{
  explicit Argv(std::vector<std::string> args) : strings(std::move(args))
  {
    strings.insert(strings.begin(), "tool");
    for (std::string& s : strings)
      pointers.push_back(s.data());
  }
  int argc() const { return static_cast<int>(pointers.size()); }
  char** argv() { return pointers.data(); }
  std::vector<std::string> strings;
  std::vector<char*> pointers;
};

std::string errorOf(const Flags& flags, std::vector<std::string> args)
{
  Argv a(std::move(args));
  try
  {
    flags.parse(a.argc(), a.argv());
  }
  catch (const InvalidArgument& e)
  {
    return e.what();
  }
  return "<no error>";
}
}  // namespace

TEST(CliFlags, ParsesValuesSwitchesAndCountsInAnyOrder)
{
  std::string out;
  uint64_t seed = 7;
  bool seed_given = false;
  std::optional<uint64_t> steps;
  bool force = false;
  bool quiet = false;
  std::vector<std::string> sets;
  Flags flags;
  flags.text("--out", out)
      .count("--seed", seed, &seed_given)
      .count("--steps", steps)
      .on("--force", force)
      .on("--quiet", quiet)
      .value("--set", [&sets](const std::string&, const std::string& v) { sets.push_back(v); });
  Argv a({"--force", "--set", "a.b=1", "--steps", "1000", "--out", "dir with space", "--set", "c=2"});
  EXPECT_TRUE(flags.parse(a.argc(), a.argv()));
  EXPECT_EQ(out, "dir with space");
  EXPECT_EQ(seed, 7u);
  EXPECT_FALSE(seed_given);
  ASSERT_TRUE(steps.has_value());
  EXPECT_EQ(*steps, 1000u);
  EXPECT_TRUE(force);
  EXPECT_FALSE(quiet);
  EXPECT_EQ(sets, (std::vector<std::string>{"a.b=1", "c=2"}));

  Argv b({"--seed", "0"});
  EXPECT_TRUE(flags.parse(b.argc(), b.argv()));
  EXPECT_EQ(seed, 0u);
  EXPECT_TRUE(seed_given);
}

TEST(CliFlags, HelpStopsParsing)
{
  bool force = false;
  Flags flags;
  flags.on("--force", force);
  Argv a({"-h", "--force"});
  EXPECT_FALSE(flags.parse(a.argc(), a.argv()));
  EXPECT_FALSE(force);
  Argv b({"--help"});
  EXPECT_FALSE(flags.parse(b.argc(), b.argv()));
}

TEST(CliFlags, BadArgumentsNameTheFlag)
{
  std::string out;
  uint64_t n = 0;
  bool force = false;
  Flags flags;
  flags.text("--out", out).count("--steps", n).on("--force", force);
  EXPECT_EQ(errorOf(flags, {"--bogus"}), "unknown argument '--bogus'");
  EXPECT_EQ(errorOf(flags, {"--out"}), "--out needs a value");
  EXPECT_EQ(errorOf(flags, {"--steps", "-3"}), "--steps expects a non-negative integer, got '-3'");
  EXPECT_EQ(errorOf(flags, {"--steps", "99999999999999999999999"}),
            "--steps: '99999999999999999999999' is out of range");
  EXPECT_EQ(errorOf(flags, {"--force=1"}), "unknown argument '--force=1'");
  EXPECT_EQ(errorOf(flags, {"--steps", "12", "--out", "x"}), "<no error>");
  EXPECT_EQ(n, 12u);
}
