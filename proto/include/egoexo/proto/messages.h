// JSON text messages of the WebSocket protocol (proto/README.md is the reference).
//
// Parsing never throws: every client message is validated field by field and a bad one comes
// back as an Error whose `code` the server sends to the client in an `error` message.
// Pure functions; any thread may call them.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "egoexo/common/error.h"
#include "egoexo/proto/frame_header.h"

namespace egoexo::proto {

inline constexpr size_t kMaxTextMessageBytes = 64 * 1024;  // larger messages get `too_large`

// Limits the server enforces on a view (sent to the client in `welcome.limits`).
struct ViewLimits {
  int max_width = 1920;   // pixels
  int max_height = 1080;  // pixels
  int max_fps = 60;       // frames per second per client
  // Distinct rendered cameras (orbit or trailing views that differ in what is drawn) the role's
  // sessions may hold at once; 0: no limit. A view that would exceed it gets `busy`.
  int max_cameras = 0;
  // Frame bandwidth all the role's sessions together may receive, megabits per second (10^6
  // bit/s); 0: no limit. Shared evenly by the role's sessions that have a view: a session's
  // next frame waits until its share has paid for its last one.
  double max_mbit_s = 0;
};

enum class Role { kPilot, kObserver, kTrainer };
const char* RoleName(Role role);
const char* ModeName(ViewMode mode);

struct Hello {
  Role role = Role::kObserver;
  std::string name;                  // at most 64 bytes
  std::optional<std::string> token;  // needed by pilot and trainer (issue 7)
};

// The camera a client asks for. Angles in degrees, distances in world metres, world z up.
struct View {
  uint32_t seq = 0;  // client's counter, echoed in each frame's header
  ViewMode mode = ViewMode::kOrbit;
  double yaw_deg = 180.0;   // "yaw": eye direction from the target about world z
  double pitch_deg = 20.0;  // "pitch": eye elevation above the target, [-89, 89]
  double distance_m = 3.0;  // "distance": eye to target, [0.2, 500]
  std::optional<std::array<double, 3>> target_world;  // "target"; absent: the ROV's position
  double fov_deg = 60.0;                              // "fov": vertical field of view, [10, 120]
  int width = 640, height = 480;                      // pixels, [16, limits]
  int quality = 80;                                   // JPEG quality, [1, 100]
  int max_fps = 30;          // frames per second this client wants, [1, limits]
  bool show_rov = true;      // "rov": draw the vehicle model
  bool show_points = false;  // "points": draw the sparse map points (orbit views)
  // eob: the past frame to draw the ROV into, by one of (default f = 30):
  std::optional<int> f;          // "f": buffered frames back, [0, 10000]
  std::optional<double> back_s;  // "back_s": seconds back, [0, 3600]
  std::optional<double> back_m;  // "back_m": metres travelled back, [0, 10000]
  // "auto": true: the newest buffered frame in which the whole vehicle is in view at a useful
  // size (server/src/trailing_choice.h), else f = 30.
  bool back_auto = false;
  double opacity = 1.0;                       // "opacity": of the drawn ROV, [0.1, 1]
  std::optional<std::string> follow_session;  // "session": follow mode (issue 7)
};

struct Ping {
  std::optional<double> t;  // echoed in the pong, any number (client's clock)
};

// Controls of a recorded dive (pilot and trainer only): its shared clock, and its bookmarks
// (issue 23: `bookmark` at `t`, or now, with a `label`; `unbookmark` and `jump` by `id`).
struct Playback {
  enum class Action { kPlay, kPause, kSeek, kSpeed, kBookmark, kUnbookmark, kJump };
  Action action = Action::kPlay;
  std::optional<double> t_s;         // "t": seek or bookmark time, seconds from the start, [0, 1e7]
  std::optional<double> speed;       // "speed": playback rate, [0.1, 16]
  std::optional<std::string> label;  // "label": a bookmark's, at most 64 bytes
  std::optional<int> id;             // "id": the bookmark to remove or jump to
};
const char* PlaybackActionName(Playback::Action action);

// A replay's bookmark as every client gets it ("bookmarks": [...], when they changed).
struct Bookmark {
  int id = 0;         // unique within the recording, from 1
  double t_s = 0;     // dive time, seconds from the recording's first frame
  std::string label;  // printable, at most 64 bytes
  std::string by;     // who set it: "trainer Ana"
};

// The vehicle's sensors as a pilot's page read them (Cockpit's data lake; pilot only, and only
// when the server was started with --telemetry page). At least one value; angles all or none.
struct Telemetry {
  std::optional<double> depth_m;              // [-10, 11000]
  std::optional<double> roll_deg, pitch_deg;  // ArduSub's NED/FRD attitude, [-180, 180]
  std::optional<double> yaw_deg;              // [-360, 360]
  std::optional<double> altitude_m;           // downward altimeter, [0, 1000]; null: no echo
  bool altitude_no_echo = false;              // "altitude_m": null
};

// "Bring everyone to my view" (trainer only, issue 23): the trainer's current view goes to every
// observer; with `lock`, observers may only follow the trainer until `release`.
struct PushView {
  bool lock = false;
  bool release = false;  // end a lock (no view is pushed)
};

// Recording from the page (pilot and trainer, issue 23): start a new recording of the dive, or
// stop the one being written.
struct Record {
  bool start = true;  // "action": "start" or "stop"
};

using ClientMessage = std::variant<Hello, View, Ping, Playback, Telemetry, PushView, Record>;

// Parses one text message. `limits` bounds the view's size and rate.
Expected<ClientMessage> ParseClientMessage(std::string_view text, const ViewLimits& limits);

// Server -> client messages, serialized as compact JSON.
// `takes_telemetry`: the server uses the pilot's `telemetry` messages (--telemetry page).
// `can_record`: this client may start and stop recordings (`record`: a pilot or trainer, on a
// server that records; not a replay).
std::string SerializeWelcome(uint64_t session_id, Role role, const ViewLimits& limits,
                             bool takes_telemetry = false, bool can_record = false);
std::string SerializeError(const Error& error);

// Who is connected (issue 23), for pilots and trainers: "clients": [{session, name, role, mode,
// follows}] (mode absent before a client's first view; follows only for mode "follow").
struct ClientInfo {
  uint64_t session = 0;
  std::string name;  // as its hello gave it, printable ASCII
  Role role = Role::kObserver;
  std::optional<ViewMode> mode;
  std::string follows;  // "pilot" or a session id
};
std::string SerializeClients(const std::vector<ClientInfo>& clients);

// To observers: the trainer's view ("pushed_view": {from, name, lock, view {mode, yaw, pitch,
// distance, target, fov, f | back_s | back_m | auto}}), or the end of a lock ({released: true}).
std::string SerializePushedView(uint64_t from_session, const std::string& from_name, bool lock,
                                const View& view);
std::string SerializeViewReleased(uint64_t from_session);
std::string SerializePong(std::optional<double> t, uint64_t server_time_ns);

// The part of the scene a client needs to aim its camera (issue 7 extends it).
struct SceneSummary {
  uint64_t version = 0;
  uint64_t capture_time_ns = 0;                             // wall clock, Unix ns
  std::array<double, 3> rov_position_world{};               // metres
  std::array<double, 4> rov_orientation_world{0, 0, 0, 1};  // quaternion x, y, z, w (body->world)
  double rov_heading_deg = 0;  // body x about world z, from world x to world y
  // The instruments (issue 23). Compass: clockwise from world y, 0-360 (north when
  // heading_reference is "north": the world's heading came from the compass; "map": it is the
  // first camera's). Pitch: nose up positive; roll: right side down positive (ArduSub's signs).
  double rov_compass_deg = 0;
  std::string heading_reference = "map";
  double rov_pitch_deg = 0, rov_roll_deg = 0;
  std::optional<double> depth_m;  // below the surface, from the vehicle's telemetry
  double dive_s = 0;              // since the dive started (a replay's: its dive time)
  // "alarm": {active, clearance (the altitude is below clearance_m: metres only, never in SLAM
  // units), clearance_m, camera ("ok", "blown_out", "black", "unknown")}.
  struct Alarm {
    bool clearance = false;
    double clearance_m = 0;
    std::string camera = "unknown";
    bool active() const { return clearance || camera == "blown_out" || camera == "black"; }
  };
  Alarm alarm;
  std::optional<double> altitude_m;  // camera above the ground, metres
  std::string altitude_source;       // "simulator" (truth) or "ground" (estimated)
  std::string tracking_state;        // "ground_truth", "tracking", "lost", ...
  // The monocular SLAM's own state when it runs: "slam": {state, map_id, keyframes, map_points,
  // tracked_points, track_ms}, and "map_points" at the top level for the HUD.
  struct Slam {
    std::string state;
    uint32_t map_id = 0;
    int keyframes = 0, map_points = 0, tracked_points = 0;
    double track_ms = 0;
  };
  std::optional<Slam> slam;
  // The fused ground (EgoExo++): "ground": {keyframes, tiles, triangles, memory_mb, "metrics":
  // the latest keyframe's (the paper's Eqs. 7-10; null where undefined), "summary": means over
  // the keyframes so far (its Tables 1 and 3)}. Lengths in world units (metres in the demo).
  struct GroundMetrics {
    bool success = false;
    double inlier_fraction = NAN, rmse = NAN, normal_drift_deg = NAN, altitude = NAN,
           altitude_drift = NAN;
    int candidates = 0;
    double ms = 0;
  };
  struct GroundSummary {
    double success_rate = NAN, inlier_fraction = NAN, rmse = NAN, normal_drift_deg = NAN,
           altitude_drift = NAN, median_ms = NAN;
  };
  struct Ground {
    int keyframes = 0, tiles = 0;
    uint64_t triangles = 0;
    double memory_mb = 0;
    GroundMetrics metrics;
    GroundSummary summary;
  };
  std::optional<Ground> ground;
  // A replayed recording's clock: "playback": {playing, speed, t_s, duration_s, bookmarks_version,
  // and once someone used a control, by ("trainer Ana") and action ("pause")}.
  struct Playback {
    bool playing = false;
    double speed = 1, t_s = 0, duration_s = 0;
    uint64_t bookmarks_version = 0;  // changes whenever the bookmarks do
    std::string by, action;          // who last played, paused, sought, jumped or set the speed
  };
  std::optional<Playback> playback;
  // The scene world from the vehicle's sensors (docs/TELEMETRY.md): "scale": {value (metres per
  // SLAM unit), source (none, manual, altimeter, depth, camera_height), confidence (0..1),
  // samples, fixed (the map's world no longer moves), stale (the telemetry stopped: the scale
  // holds)}, and "world_up_source": attitude, body or camera. Only for SLAM-posed scenes.
  struct Scale {
    double value = 1;
    std::string source;
    double confidence = 0;
    int samples = 0;
    bool fixed = false, stale = false;
  };
  std::optional<Scale> scale;
  std::string world_up_source;
  // The demo only: the estimate's live error against the simulator's truth, "estimate_error":
  // {position_m, heading_deg, scale_percent} (null where not yet defined).
  struct EstimateError {
    double position_m = NAN, heading_deg = NAN, scale_percent = NAN;
  };
  std::optional<EstimateError> estimate_error;
  // --record: "recording": {state ("writing" or "stopped": the disk refused a write; the server
  // retries every 5 s), frames_written, frames_lost, problem (why it stopped, while stopped)}.
  struct Recording {
    bool writing = true;
    uint64_t frames_written = 0, frames_lost = 0;
    std::string problem;
    double elapsed_s = 0;  // since it started
    std::string folder;    // its folder's name (not the server's path to it)
    std::string by;        // who started it: "pilot Bo", or "--record" for the command line
  };
  std::optional<Recording> recording;
  // Earlier SLAM maps still drawn, dimmed, in this world ("past_maps": N; absent when none).
  int past_maps = 0;
  // Per-stage rates (per second, over the last second) and counts: "stats": {name: value}.
  std::vector<std::pair<std::string, double>> stats;
  int clients = 0;
};
std::string SerializeScene(const SceneSummary& scene);
// The scene message with trajectory points [start, points.size()) appended as
// "trajectory": {"start": start, "points": [[x, y, z], ...]} (clients keep what they had).
// The scene message with the earlier SLAM maps' paths appended as "past_paths": [[[x, y, z],
// ...], ...] (sent to a client when they changed since it last got them).
std::string WithPastPaths(const std::string& scene_json,
                          const std::vector<std::vector<std::array<double, 3>>>& paths);
// The scene message with a replay's bookmarks appended as "bookmarks": [{id, t_s, label, by}]
// (sent to a client when they changed since it last got them).
std::string WithBookmarks(const std::string& scene_json, const std::vector<Bookmark>& bookmarks);
std::string WithTrajectory(const std::string& scene_json, size_t start,
                           const std::vector<std::array<double, 3>>& points);

}  // namespace egoexo::proto
