// The flag table: values, switches, numbers within bounds, positional words, and the messages
// for what a user got wrong.
#include "egoexo/common/flags.h"

#include <gtest/gtest.h>

#include <vector>

#include "egoexo/common/error.h"

namespace egoexo {
namespace {

// argv from words (argv[0] is the program).
struct Argv {
  explicit Argv(std::vector<std::string> w) : words(std::move(w)) {
    words.insert(words.begin(), "tool");
    for (auto& word : words) pointers.push_back(word.data());
  }
  int argc() const { return static_cast<int>(pointers.size()); }
  char** argv() { return pointers.data(); }
  std::vector<std::string> words;
  std::vector<char*> pointers;
};

std::string ErrorOf(const FlagTable& flags, std::vector<std::string> words) {
  Argv a(std::move(words));
  try {
    flags.Parse(a.argc(), a.argv());
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(FlagTable, AppliesEachKindInOrder) {
  std::string out;
  bool quiet = false, bridge = true;
  double fps = 0;
  int port = 0;
  std::vector<std::string> seen;
  FlagTable flags;
  flags.Text("--out", &out)
      .Set("--quiet", &quiet)
      .Set("--no-bridge", &bridge, false)
      .Number("--fps", &fps)
      .Int("--port", &port, 0, 65535)
      .Value("--set", [&](const std::string&, const std::string& v) { seen.push_back(v); });
  Argv a({"--out", "x.txt", "--quiet", "--fps", "12.5", "--no-bridge", "--port", "8080", "--set",
          "a=1", "--set", "b=2"});
  flags.Parse(a.argc(), a.argv());
  EXPECT_EQ(out, "x.txt");
  EXPECT_TRUE(quiet);
  EXPECT_FALSE(bridge);
  EXPECT_DOUBLE_EQ(fps, 12.5);
  EXPECT_EQ(port, 8080);
  EXPECT_EQ(seen, (std::vector<std::string>{"a=1", "b=2"}));
}

TEST(FlagTable, NamesWhatIsWrong) {
  std::string out;
  double fps = 0;
  int port = 0;
  FlagTable flags;
  flags.Text("--out", &out).Number("--fps", &fps).Int("--port", &port, 1, 100);
  EXPECT_EQ(ErrorOf(flags, {"--bogus"}), "unknown option '--bogus' (see --help)");
  EXPECT_EQ(ErrorOf(flags, {"--out"}), "--out needs a value (see --help)");
  EXPECT_EQ(ErrorOf(flags, {"--fps", "fast"}), "--fps expects a number, got 'fast'");
  EXPECT_EQ(ErrorOf(flags, {"--fps", "inf"}), "--fps expects a number, got 'inf'");
  EXPECT_EQ(ErrorOf(flags, {"--port", "101"}),
            "--port expects an integer within [1, 100], got '101'");
  EXPECT_EQ(ErrorOf(flags, {"--port", "7x"}),
            "--port expects an integer within [1, 100], got '7x'");
  EXPECT_EQ(ErrorOf(flags, {"stray"}), "unknown option 'stray' (see --help)");
}

TEST(FlagTable, PositionalWordsWhenAsked) {
  std::string out;
  FlagTable flags;
  flags.Text("--out", &out);
  Argv a({"ate", "--out", "o", "gt.txt", "est.txt"});
  std::vector<std::string> positional;
  flags.Parse(a.argc(), a.argv(), &positional);
  EXPECT_EQ(positional, (std::vector<std::string>{"ate", "gt.txt", "est.txt"}));
  EXPECT_EQ(out, "o");
}

}  // namespace
}  // namespace egoexo
