#include "options.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "egoexo/common/error.h"

namespace egoexo::server {
namespace {

ServerOptions Parse(std::vector<std::string> args) {
  args.insert(args.begin(), "egoexo-server");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  return ParseCommandLine(static_cast<int>(argv.size()), argv.data());
}

std::string ErrorOf(std::vector<std::string> args) {
  try {
    Parse(std::move(args));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ServerOptions, DefaultsAreTheDemoOnLoopback8080) {
  const ServerOptions o = Parse({});
  EXPECT_TRUE(o.demo);
  EXPECT_EQ(o.network.bind_address, "127.0.0.1");
  EXPECT_EQ(o.network.port, 8080);
}

TEST(ServerOptions, ParsesFlags) {
  const ServerOptions o =
      Parse({"--demo", "--port", "0", "--bind", "0.0.0.0", "--render-threads", "2"});
  EXPECT_EQ(o.network.port, 0);
  EXPECT_EQ(o.network.bind_address, "0.0.0.0");
  EXPECT_EQ(o.renderer.num_threads, 2);
}

TEST(ServerOptions, BadInputNamesTheProblem) {
  EXPECT_NE(ErrorOf({"--frobnicate"}).find("unknown option '--frobnicate'"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port", "99999"}).find("--port"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port", "80a"}).find("'80a'"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port"}).find("needs a value"), std::string::npos);
  EXPECT_NE(ErrorOf({"--bind", "example.org"}).find("not an IPv4 address"), std::string::npos);
  EXPECT_NE(ErrorOf({"--web-root", "/no/such/dir"}).find("/no/such/dir"), std::string::npos);
}

}  // namespace
}  // namespace egoexo::server
