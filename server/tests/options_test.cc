#include "options.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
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
  const ServerOptions c =
      Parse({"--observer-size", "640x360", "--observer-fps", "10", "--observer-mbit-s", "8.5"});
  EXPECT_EQ(c.network.observer_limits.max_width, 640);
  EXPECT_EQ(c.network.observer_limits.max_height, 360);
  EXPECT_EQ(c.network.observer_limits.max_fps, 10);
  EXPECT_EQ(c.network.observer_limits.max_mbit_s, 8.5);
  EXPECT_EQ(Parse({}).network.observer_limits.max_mbit_s, 24);  // the documented default
}

TEST(ServerOptions, BadInputNamesTheProblem) {
  EXPECT_NE(ErrorOf({"--frobnicate"}).find("unknown option '--frobnicate'"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port", "99999"}).find("--port"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port", "80a"}).find("'80a'"), std::string::npos);
  EXPECT_NE(ErrorOf({"--port"}).find("needs a value"), std::string::npos);
  EXPECT_NE(ErrorOf({"--bind", "example.org"}).find("not an IPv4 address"), std::string::npos);
  EXPECT_NE(ErrorOf({"--web-root", "/no/such/dir"}).find("/no/such/dir"), std::string::npos);
  for (const char* size : {"1280", "1280x", "8x8", "4000x720", "1280x720x3", "axb"})
    EXPECT_NE(ErrorOf({"--observer-size", size}).find("WIDTHxHEIGHT"), std::string::npos) << size;
  EXPECT_NE(ErrorOf({"--observer-mbit-s", "-1"}).find("megabits"), std::string::npos);
  EXPECT_NE(ErrorOf({"--observer-fps", "0"}).find("--observer-fps"), std::string::npos);
}

}  // namespace
}  // namespace egoexo::server

namespace egoexo::server {
namespace {

std::string WriteTemp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(ConfigFile, SetsTheVehicleAndBufferAndFlagsOverrideIt) {
  const std::string model = WriteTemp("egoexo_model.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const std::string config = WriteTemp("egoexo_config.json", R"({
    // comments are allowed
    "rov": {"model": "egoexo_model.obj", "scale": 0.5, "rotate_deg": [90, 0, 0],
            "camera_position_m": [0.2, 0, 0.05], "camera_tilt_down_deg": 10},
    "buffer": {"frames": 200},
    "ground": {"every_s": 0.25, "plane.inlier_threshold_u": 0.05, "fusion.tile_cells": 16}
  })");
  const ServerOptions o = Parse({"--config", config, "--rov-scale", "2"});
  EXPECT_EQ(o.rov_model, model);            // relative to the config file
  EXPECT_DOUBLE_EQ(o.rov_file.scale, 2.0);  // the flag wins
  EXPECT_DOUBLE_EQ(o.rov_file.rotate_deg.x(), 90.0);
  EXPECT_DOUBLE_EQ(o.source.mount.tilt_down_deg, 10.0);
  EXPECT_DOUBLE_EQ(o.source.mount.position_body_m.z(), 0.05);
  EXPECT_EQ(o.source.buffer.capacity, 200u);
  EXPECT_DOUBLE_EQ(o.demo_options.ground_every_s, 0.25);
  EXPECT_DOUBLE_EQ(o.source.ground_options.plane.inlier_threshold_u, 0.05);
  EXPECT_EQ(o.source.ground_options.fusion.tile_cells, 16);
}

TEST(ConfigFile, UnknownKeysAndBadValuesAreReported) {
  const std::string typo = WriteTemp("egoexo_typo.json", R"({"rov": {"scael": 2}})");
  EXPECT_NE(ErrorOf({"--config", typo}).find("unknown key 'rov.scael'"), std::string::npos);
  const std::string bad = WriteTemp("egoexo_bad.json", R"({"buffer": {"frames": -3}})");
  EXPECT_NE(ErrorOf({"--config", bad}).find("buffer.frames"), std::string::npos);
  const std::string ground = WriteTemp("egoexo_ground.json", R"({"ground": {"plane.tau": 0.1}})");
  EXPECT_NE(ErrorOf({"--config", ground}).find("unknown ground option 'plane.tau'"),
            std::string::npos);
  const std::string range = WriteTemp("egoexo_range.json", R"({"ground": {"fusion.cell_u": -1}})");
  EXPECT_NE(ErrorOf({"--config", range}).find("fusion.cell_u must be > 0"), std::string::npos);
  const std::string broken = WriteTemp("egoexo_broken.json", "{");
  EXPECT_NE(ErrorOf({"--config", broken}).find("not valid JSON"), std::string::npos);
  EXPECT_NE(ErrorOf({"--config", "/no/such.json"}).find("does not exist"), std::string::npos);
  // A folder or a device: a message, not an uncaught std::ios_base::failure (issue 22).
  EXPECT_NE(ErrorOf({"--config", "/tmp"}).find("'/tmp' is not a file"), std::string::npos);
  EXPECT_NE(ErrorOf({"--config", "/dev/zero"}).find("is not a file"), std::string::npos);
  EXPECT_NE(ErrorOf({"--rov-model", "/no/such.glb"}).find("does not exist"), std::string::npos);
}

}  // namespace
}  // namespace egoexo::server
