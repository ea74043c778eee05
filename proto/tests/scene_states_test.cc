// The scene's state names: one string table in C++, the same list as the schema's enum.
#include "egoexo/proto/scene_states.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace egoexo::proto {
namespace {

nlohmann::json SceneSchemaProperty(const std::string& name) {
  const char* source = std::getenv("EGOEXO_SOURCE_DIR");
  std::ifstream in(std::filesystem::path(source ? source : ".") / "proto" / "schema" /
                   "scene.schema.json");
  EXPECT_TRUE(in) << "scene.schema.json not found (EGOEXO_SOURCE_DIR)";
  return nlohmann::json::parse(in)["properties"][name];
}

template <typename Enum, size_t N>
void ExpectSameAsSchema(const std::pair<Enum, const char*> (&table)[N],
                        const std::string& property) {
  const nlohmann::json schema = SceneSchemaProperty(property);
  ASSERT_TRUE(schema.contains("enum")) << property << " has no enum in the schema";
  std::set<std::string> in_schema(schema["enum"].begin(), schema["enum"].end());
  std::set<std::string> in_code;
  for (const auto& [e, name] : table) in_code.insert(ToString(e));
  EXPECT_EQ(in_code, in_schema) << property;
}

TEST(SceneStates, TheStringTablesAreTheSchemasEnums) {
  ExpectSameAsSchema(kSceneTrackingNames, "tracking_state");
  ExpectSameAsSchema(kAltitudeSourceNames, "altitude_source");
}

TEST(SceneStates, NamesRoundTripAndUnknownNamesAreRefused) {
  for (const auto& [s, name] : kSceneTrackingNames) EXPECT_EQ(ParseSceneTracking(ToString(s)), s);
  for (const auto& [s, name] : kAltitudeSourceNames) EXPECT_EQ(ParseAltitudeSource(ToString(s)), s);
  EXPECT_FALSE(ParseSceneTracking("Tracking"));
  EXPECT_FALSE(ParseSceneTracking(""));
  EXPECT_FALSE(ParseAltitudeSource("sonar"));
  EXPECT_STREQ(ToString(AltitudeSource::kUnknown), "");
}

}  // namespace
}  // namespace egoexo::proto
