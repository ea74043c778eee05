#include "egoexo/proto/scene_states.h"

namespace egoexo::proto {

const char* ToString(SceneTracking state) {
  switch (state) {
    case SceneTracking::kGroundTruth:
      return "ground_truth";
    case SceneTracking::kInitializing:
      return "initializing";
    case SceneTracking::kTracking:
      return "tracking";
    case SceneTracking::kLost:
      return "lost";
    case SceneTracking::kRelocalized:
      return "relocalized";
    case SceneTracking::kExternal:
      return "external";
    case SceneTracking::kNoPose:
      return "no_pose";
    case SceneTracking::kNoSignal:
      return "no_signal";
    case SceneTracking::kEnded:
      return "ended";
    case SceneTracking::kInputError:
      return "input_error";
  }
  return "unknown";
}

std::optional<SceneTracking> ParseSceneTracking(std::string_view text) {
  for (SceneTracking s : kAllSceneTracking)
    if (text == ToString(s)) return s;
  return std::nullopt;
}

const char* ToString(AltitudeSource source) {
  switch (source) {
    case AltitudeSource::kUnknown:
      return "";
    case AltitudeSource::kGround:
      return "ground";
    case AltitudeSource::kSimulator:
      return "simulator";
  }
  return "";
}

std::optional<AltitudeSource> ParseAltitudeSource(std::string_view text) {
  for (AltitudeSource s : kAllAltitudeSources)
    if (text == ToString(s)) return s;
  return std::nullopt;
}

}  // namespace egoexo::proto
