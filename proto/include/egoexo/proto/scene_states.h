// The scene message's named states: `tracking_state` (how the pose the views are drawn from was
// obtained) and `altitude_source`, as enums with one string table each. The strings are the
// scene schema's `enum`s (proto/schema/scene.schema.json); a test holds the two equal.
//
// Threading: pure functions.
#pragma once

#include <optional>
#include <string_view>
#include <utility>

namespace egoexo::proto {

enum class SceneTracking {
  kGroundTruth,   // "ground_truth": the simulator's true pose (the demo)
  kInitializing,  // "initializing": our SLAM has no map yet
  kTracking,      // "tracking"
  kLost,          // "lost": the last good pose is held
  kRelocalized,   // "relocalized": found again in its map
  kExternal,      // "external": an external SLAM's pose (--poses)
  kNoPose,        // "no_pose": the external trajectory has none at this time
  kNoSignal,      // "no_signal": a live stream sent nothing for a second
  kEnded,         // "ended": the end of a file input
  kInputError,    // "input_error": the input was stopped (e.g. a calibration for another camera)
};
// The one string table: every state and its name on the wire.
inline constexpr std::pair<SceneTracking, const char*> kSceneTrackingNames[] = {
    {SceneTracking::kGroundTruth, "ground_truth"},
    {SceneTracking::kInitializing, "initializing"},
    {SceneTracking::kTracking, "tracking"},
    {SceneTracking::kLost, "lost"},
    {SceneTracking::kRelocalized, "relocalized"},
    {SceneTracking::kExternal, "external"},
    {SceneTracking::kNoPose, "no_pose"},
    {SceneTracking::kNoSignal, "no_signal"},
    {SceneTracking::kEnded, "ended"},
    {SceneTracking::kInputError, "input_error"}};
const char* ToString(SceneTracking state);
std::optional<SceneTracking> ParseSceneTracking(std::string_view text);

enum class AltitudeSource {
  kUnknown,    // no altitude (not sent)
  kGround,     // "ground": above the latest fused ground plane (estimated)
  kSimulator,  // "simulator": the simulator's truth
};
// The names of the known sources (kUnknown is not sent, and has none).
inline constexpr std::pair<AltitudeSource, const char*> kAltitudeSourceNames[] = {
    {AltitudeSource::kGround, "ground"}, {AltitudeSource::kSimulator, "simulator"}};
const char* ToString(AltitudeSource source);  // "" for kUnknown
std::optional<AltitudeSource> ParseAltitudeSource(std::string_view text);

}  // namespace egoexo::proto
