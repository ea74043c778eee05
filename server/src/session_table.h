// Sessions as the render thread sees them: each connected client's requested view and its one
// outgoing frame slot (latest wins). The network thread adds, removes and updates sessions and
// takes frames; the render thread collects due jobs and delivers frames. Any thread may call any
// method (one mutex; every operation is short).
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "egoexo/common/wake_signal.h"
#include "egoexo/pipeline/encoded_frame.h"
#include "egoexo/proto/messages.h"

namespace egoexo::server {

using pipeline::EncodedFrame;

struct OutgoingFrame {
  std::shared_ptr<const EncodedFrame> frame;
  uint32_t seq = 0;           // the view it answers
  uint64_t frame_number = 0;  // per session, from 1
  uint64_t view_received_ns = 0;
  uint64_t sent_ns = 0;  // when delivered to the network thread
};

// What a frame can show: the scene (pose, later the ground) or the newest camera frame.
struct ContentVersions {
  uint64_t scene = 0;  // the scene's drawn version (SceneState::DrawnVersion)
  uint64_t ego = 0;    // camera frame number, 0 before the first
  uint64_t eob = 0;    // the drawn version once the EOB buffer holds a frame, else 0
};

struct RenderJob {
  uint64_t session_id = 0;
  proto::View view;
  uint64_t view_received_ns = 0;
  proto::Role role = proto::Role::kObserver;  // pilots and trainers first (CollectDue's order)
  double last_delivered_s = -1e300;  // steady clock; observers longest without a frame first
  // The view keeps changing (this frame and the last one while it changed): it may be drawn
  // with fewer pixels (ResolutionBudget).
  bool interactive = false;
  uint64_t generation = 0;    // of the session's view: a later SetView replaces it
  uint64_t view_changes = 0;  // the table's SetView count when collected (Replaced's fast path)
};

// Interactive quality (as trame/ParaViewWeb do): while a client's view keeps changing, its
// frames are encoded at a lower JPEG quality; once it has been still for `still_after_s`, one
// more frame at the quality it asked for.
struct AdaptiveQuality {
  bool enabled = true;
  int interactive_quality = 50;  // JPEG quality while the view changes (capped by the client's)
  double still_after_s = 0.15;   // no view change for this long: a full-quality still
};

class SessionTable {
 public:
  explicit SessionTable(WakeSignal* render_wake, AdaptiveQuality adaptive = {})
      : render_wake_(render_wake), adaptive_(adaptive) {}

  // Network thread.
  uint64_t Add();
  void Remove(uint64_t id);
  // Sets the session's view, unless the session's role may hold at most `max_role_cameras`
  // distinct rendered cameras (0: no limit), they are all taken by its other sessions, and `view`
  // is a new one: then it returns false and the session keeps its view. A camera another session
  // already holds is free (one render serves both); ego and follow views are never counted.
  bool SetView(uint64_t id, const proto::View& view, uint64_t received_ns,
               int max_role_cameras = 0);
  void SetRole(uint64_t id, proto::Role role);
  // The frame bandwidth a role's sessions together may receive (bytes per second; 0, the
  // default: no limit), shared evenly by those that have a view: after a frame of B bytes, a
  // session's next one waits B / share seconds (issue 23: a class of 20 on one Wi-Fi link).
  void SetRoleBandwidth(proto::Role role, double bytes_per_s);
  // Whether `session` ("pilot" or a session id) names a client that could be followed now.
  bool CanFollow(uint64_t follower, const std::string& session) const;
  std::optional<OutgoingFrame> TakeFrame(uint64_t id);
  // Each session's view mode (none before its first view) and, when following, whom.
  struct ViewSummary {
    std::optional<proto::ViewMode> mode;
    std::string follows;
  };
  std::map<uint64_t, ViewSummary> Views() const;
  std::optional<proto::View> ViewOf(uint64_t id) const;  // none before its first view
  std::vector<uint64_t> SessionsWithFrames() const;
  size_t size() const;

  // Render thread. Jobs for sessions that want a new frame now: their view or what it shows
  // changed (the scene for rendered views, the camera frame for ego views), their last frame has
  // been sent, and their max_fps allows it. `next_due_s` (steady clock) receives the earliest
  // time a session held back by max_fps becomes due (or +inf).
  std::vector<RenderJob> CollectDue(const ContentVersions& versions, double now_s,
                                    double* next_due_s);
  void Deliver(uint64_t id, std::shared_ptr<const EncodedFrame> frame, uint32_t seq,
               uint64_t view_received_ns);
  // A collected job not rendered now (the observers' render budget is spent): due again at the
  // next CollectDue, as if it had never been collected.
  void Postpone(const RenderJob& job);
  // Any thread (the render's workers, between tiles): whether `job`'s view has been replaced
  // (or its session has left) since it was collected. Cheap while no view changed anywhere.
  bool Replaced(const RenderJob& job) const;

 private:
  struct Record {
    proto::Role role = proto::Role::kObserver;
    std::optional<proto::View> view;
    uint64_t view_received_ns = 0;
    double view_changed_s = -1e9;       // steady clock of the last view change
    bool rendered_interactive = false;  // the last frame was at the interactive quality
    uint64_t view_generation = 0, rendered_generation = 0;
    uint64_t rendered_content_version = 0;
    bool in_render = false;  // collected, not yet delivered
    std::optional<OutgoingFrame> pending;
    uint64_t frames = 0;
    double next_allowed_s = 0;
    double last_delivered_s = -1e300;  // steady clock of the last frame delivered
    // Before the last collection, for Postpone.
    uint64_t previous_generation = 0, previous_content_version = 0;
    bool previous_interactive = false;
    double previous_next_allowed_s = 0;
  };
  // The followed session for `session` ("pilot": the first pilot), or null. Lock held.
  const Record* FollowTarget(uint64_t follower, const std::string& session) const;
  // Each limited role's bandwidth share per session with a view (bytes/s), counted in one pass
  // over the sessions. Lock held.
  std::map<proto::Role, double> RoleShares() const;
  // Holds `r`'s next frame back until its share (`shares`, RoleShares) has paid for `bytes` sent
  // at `now_s`.
  static void PaceBandwidth(Record* r, size_t bytes, double now_s,
                            const std::map<proto::Role, double>& shares);

  mutable std::mutex mutex_;
  std::atomic<uint64_t> view_changes_{0};  // SetView calls, for Replaced's fast path
  std::map<uint64_t, Record> records_;
  uint64_t next_id_ = 1;
  std::map<proto::Role, double> role_bytes_per_s_;
  WakeSignal* render_wake_;
  AdaptiveQuality adaptive_;
};

}  // namespace egoexo::server
