#include "egoexo/proto/messages.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

namespace egoexo::proto {
namespace {

const ViewLimits kLimits;

Error ErrorOf(const std::string& text) {
  const auto r = ParseClientMessage(text, kLimits);
  EXPECT_FALSE(r.ok()) << text;
  return r.ok() ? Error{} : r.error();
}

TEST(Messages, ParsesHello) {
  const auto r = ParseClientMessage(R"({"type":"hello","role":"pilot","name":"ana"})", kLimits);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& hello = std::get<Hello>(r.value());
  EXPECT_EQ(hello.role, Role::kPilot);
  EXPECT_EQ(hello.name, "ana");
}

TEST(Messages, ParsesOrbitViewWithDefaults) {
  const auto r = ParseClientMessage(
      R"({"type":"view","seq":7,"mode":"orbit","yaw":45.5,"pitch":-10,"distance":4,
          "target":[1,2,-3],"fov":50,"width":320,"height":240,"quality":70})",
      kLimits);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& v = std::get<View>(r.value());
  EXPECT_EQ(v.seq, 7u);
  EXPECT_EQ(v.mode, ViewMode::kOrbit);
  EXPECT_DOUBLE_EQ(v.yaw_deg, 45.5);
  EXPECT_DOUBLE_EQ(v.pitch_deg, -10);
  ASSERT_TRUE(v.target_world.has_value());
  EXPECT_DOUBLE_EQ((*v.target_world)[2], -3);
  EXPECT_EQ(v.width, 320);
  EXPECT_EQ(v.max_fps, 30);  // default
}

TEST(Messages, RejectsMalformedInputWithCodes) {
  EXPECT_EQ(ErrorOf("{not json").code, "bad_json");
  EXPECT_EQ(ErrorOf("[1,2]").code, "bad_json");
  EXPECT_EQ(ErrorOf(R"({"no":"type"})").code, "bad_type");
  EXPECT_EQ(ErrorOf(R"({"type":"launch_torpedo"})").code, "bad_type");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","width":100000})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","width":"640"})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","width":640.5})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","quality":0})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","seq":-1})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","target":[1,2]})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"sideways"})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view"})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"orbit","pich":3})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"hello","role":"admiral"})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"hello","name":")" + std::string(65, 'x') + "\"}").code,
            "bad_field");
}

TEST(Messages, RejectsOversizedAndDeeplyNestedMessages) {
  EXPECT_EQ(ErrorOf(std::string(kMaxTextMessageBytes + 1, ' ')).code, "too_large");
  EXPECT_EQ(ErrorOf(std::string(20000, '[') + std::string(20000, ']')).code, "bad_json");
}

TEST(Messages, ErrorsSerializeEvenWithInvalidUtf8) {
  const std::string text = SerializeError(Error{"bad_type", "unknown type '\xff\xfe'"});
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["type"], "error");
  EXPECT_EQ(j["code"], "bad_type");
}

TEST(Messages, WelcomeCarriesSessionAndLimits) {
  const auto j = nlohmann::json::parse(SerializeWelcome(12, Role::kObserver, kLimits));
  EXPECT_EQ(j["type"], "welcome");
  EXPECT_EQ(j["session"], "12");
  EXPECT_EQ(j["limits"]["max_width"], kLimits.max_width);
}

}  // namespace
}  // namespace egoexo::proto

namespace egoexo::proto {
namespace {
TEST(Messages, ParsesEobReferenceChoices) {
  const auto r =
      ParseClientMessage(R"({"type":"view","mode":"eob","back_s":2.5,"opacity":0.6})", kLimits);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& v = std::get<View>(r.value());
  EXPECT_EQ(v.mode, ViewMode::kEob);
  EXPECT_DOUBLE_EQ(*v.back_s, 2.5);
  EXPECT_FALSE(v.f.has_value());
  EXPECT_DOUBLE_EQ(v.opacity, 0.6);
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"eob","f":3,"back_m":1})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"eob","f":-1})").code, "bad_field");
  EXPECT_EQ(ErrorOf(R"({"type":"view","mode":"eob","opacity":0})").code, "bad_field");
}
}  // namespace
}  // namespace egoexo::proto

namespace egoexo::proto {
namespace {
// The example messages in proto/examples (shared with the JavaScript test against the JSON
// Schemas): every valid client message parses, every invalid one fails with the code its file
// name gives (NAME.CODE.json).
std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::filesystem::path Examples() {
  const char* source = std::getenv("EGOEXO_SOURCE_DIR");
  return std::filesystem::path(source ? source : ".") / "proto" / "examples";
}

TEST(Messages, ValidExamplesParse) {
  int parsed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(Examples() / "valid")) {
    const std::string text = ReadAll(entry.path());
    const auto type = nlohmann::json::parse(text)["type"].get<std::string>();
    if (type != "hello" && type != "view" && type != "ping" && type != "playback" &&
        type != "telemetry" && type != "push_view" && type != "record")
      continue;
    const auto r = ParseClientMessage(text, kLimits);
    EXPECT_TRUE(r.ok()) << entry.path() << ": " << (r.ok() ? "" : r.error().message);
    ++parsed;
  }
  EXPECT_GE(parsed, 8);
}

TEST(Messages, InvalidExamplesFailWithTheirCode) {
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(Examples() / "invalid")) {
    const std::string stem = entry.path().stem().string();  // NAME.CODE
    const std::string code = stem.substr(stem.rfind('.') + 1);
    const auto r = ParseClientMessage(ReadAll(entry.path()), kLimits);
    ASSERT_FALSE(r.ok()) << entry.path();
    EXPECT_EQ(r.error().code, code) << entry.path() << ": " << r.error().message;
    ++checked;
  }
  EXPECT_GE(checked, 8);
}
TEST(Messages, TelemetryValuesAndRanges) {
  const auto r = ParseClientMessage(
      R"({"type":"telemetry","depth_m":4.5,"roll_deg":1,"pitch_deg":-2,"yaw_deg":350,"altitude_m":null})",
      kLimits);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& t = std::get<Telemetry>(r.value());
  EXPECT_DOUBLE_EQ(*t.depth_m, 4.5);
  EXPECT_DOUBLE_EQ(*t.yaw_deg, 350);
  EXPECT_FALSE(t.altitude_m);
  EXPECT_TRUE(t.altitude_no_echo);
  for (const char* bad : {R"({"type":"telemetry"})", R"({"type":"telemetry","depth_m":1e9})",
                          R"({"type":"telemetry","altitude_m":-1})",
                          R"({"type":"telemetry","roll_deg":1,"pitch_deg":2})"}) {
    const auto e = ParseClientMessage(bad, kLimits);
    ASSERT_FALSE(e.ok()) << bad;
    EXPECT_EQ(e.error().code, "bad_field") << bad;
  }
}

}  // namespace
}  // namespace egoexo::proto
