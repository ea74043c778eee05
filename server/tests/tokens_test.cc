#include "tokens.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace egoexo::server {
namespace {

namespace fs = std::filesystem;

fs::path Scratch(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("egoexo_tokens_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove_all(p);
  return p;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Tokens, RandomTokensAre32HexDigitsAndDiffer) {
  const std::string a = RandomToken(), b = RandomToken();
  EXPECT_EQ(a.size(), 32u);
  EXPECT_EQ(a.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_NE(a, b);
}

TEST(Tokens, AFileIsParsedAndEveryProblemNamed) {
  const auto ok = ParseTokenFile(
      R"({"pilot": "pilot-token-1234567", "trainer": "trainer-token-12345"})", "t.json");
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(ok->pilot, "pilot-token-1234567");
  EXPECT_EQ(ok->trainer, "trainer-token-12345");
  EXPECT_TRUE(ok->observer.empty());
  const std::pair<const char*, const char*> bad[] = {
      {"[1, 2]", "not a JSON object"},
      {"{\"pilot\": ", "not a JSON object"},
      {R"({"pilot": "pilot-token-1234567"})", "no 'trainer' token"},
      {R"({"pilot": "short", "trainer": "trainer-token-12345"})", "pilot token is 5 characters"},
      {R"({"pilot": 12, "trainer": "trainer-token-12345"})", "'pilot' is not a string"},
      {R"({"pilot": "pilot token with space", "trainer": "trainer-token-12345"})", "a space"},
      {R"({"pilot": "pilot-token-1234567", "trainer": "trainer-token-12345", "admin": "x"})",
       "unknown key 'admin'"},
  };
  for (const auto& [text, message] : bad) {
    const auto r = ParseTokenFile(text, "t.json");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.error().message.find(message), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("t.json"), std::string::npos) << r.error().message;
  }
}

TEST(Tokens, AMissingFileIsCreatedPrivateAndTheSameTokensComeBackNextStart) {
  unsetenv("EGOEXO_PILOT_TOKEN");
  unsetenv("EGOEXO_TRAINER_TOKEN");
  unsetenv("EGOEXO_OBSERVER_TOKEN");
  const fs::path file = Scratch("tokens.json");
  const RoleTokens first = ChooseTokens(file.string());
  EXPECT_TRUE(first.file_created);
  EXPECT_EQ(first.pilot.size(), 32u);
  struct stat st {};
  ASSERT_EQ(stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600);                    // the owner's only
  const RoleTokens again = ChooseTokens(file.string());  // a restart
  EXPECT_FALSE(again.file_created);
  EXPECT_EQ(again.pilot, first.pilot);
  EXPECT_EQ(again.trainer, first.trainer);
  EXPECT_NE(Read(file).find(first.pilot), std::string::npos);
}

TEST(Tokens, BadFilesAndTwoSourcesAreStartUpErrors) {
  unsetenv("EGOEXO_PILOT_TOKEN");
  const fs::path file = Scratch("bad.json");
  std::ofstream(file) << R"({"pilot": "short"})";
  try {
    ChooseTokens(file.string());
    ADD_FAILURE() << "a short token was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("5 characters"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ChooseTokens(Scratch("folder").parent_path().string()), InputError);
  const fs::path good = Scratch("good.json");
  ChooseTokens(good.string());
  setenv("EGOEXO_PILOT_TOKEN", "an-environment-token", 1);
  try {
    ChooseTokens(good.string());
    ADD_FAILURE() << "--tokens and the environment were both taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("both set"), std::string::npos) << e.what();
  }
  // Without --tokens the environment's token is used, a short one refused.
  EXPECT_EQ(ChooseTokens("").pilot, "an-environment-token");
  EXPECT_EQ(ChooseTokens("").pilot_from, "environment");
  setenv("EGOEXO_PILOT_TOKEN", "short", 1);
  EXPECT_THROW(ChooseTokens(""), InputError);
  unsetenv("EGOEXO_PILOT_TOKEN");
  EXPECT_EQ(ChooseTokens("").pilot_from, "generated");
}

}  // namespace
}  // namespace egoexo::server
