#include "egoexo/proto/scene_states.h"

namespace egoexo::proto {
namespace {

template <typename Enum, size_t N>
const char* NameIn(const std::pair<Enum, const char*> (&table)[N], Enum value, const char* none) {
  for (const auto& [e, name] : table)
    if (e == value) return name;
  return none;
}

template <typename Enum, size_t N>
std::optional<Enum> ValueIn(const std::pair<Enum, const char*> (&table)[N], std::string_view text) {
  for (const auto& [e, name] : table)
    if (text == name) return e;
  return std::nullopt;
}

}  // namespace

const char* ToString(SceneTracking state) { return NameIn(kSceneTrackingNames, state, "unknown"); }

std::optional<SceneTracking> ParseSceneTracking(std::string_view text) {
  return ValueIn(kSceneTrackingNames, text);
}

const char* ToString(AltitudeSource source) { return NameIn(kAltitudeSourceNames, source, ""); }

std::optional<AltitudeSource> ParseAltitudeSource(std::string_view text) {
  return ValueIn(kAltitudeSourceNames, text);
}

}  // namespace egoexo::proto
