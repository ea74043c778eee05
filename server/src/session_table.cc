#include "session_table.h"

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <set>
#include <tuple>

#include "egoexo/common/time.h"

namespace egoexo::server {

uint64_t SessionTable::Add() {
  std::lock_guard<std::mutex> lock(mutex_);
  const uint64_t id = next_id_++;
  records_.emplace(id, Record{});
  return id;
}

void SessionTable::Remove(uint64_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  records_.erase(id);
}

namespace {

// What makes two views one image: the render thread draws a camera once for every session that
// holds it (render_service.cc's OrbitKey and EobKey). Fields a mode ignores are left out.
using CameraKey = std::tuple<int, double, double, double, bool, double, double, double, double, int,
                             int, int, bool, bool, int, double, double, double>;

std::optional<CameraKey> RenderedCamera(const proto::View& v) {
  if (v.mode == proto::ViewMode::kOrbit) {
    const auto t = v.target_world.value_or(std::array<double, 3>{0, 0, 0});
    return CameraKey{1,
                     v.yaw_deg,
                     v.pitch_deg,
                     v.distance_m,
                     v.target_world.has_value(),
                     t[0],
                     t[1],
                     t[2],
                     v.fov_deg,
                     v.width,
                     v.height,
                     v.quality,
                     v.show_rov,
                     v.show_points,
                     0,
                     0,
                     0,
                     0};
  }
  if (v.mode == proto::ViewMode::kEob) {
    return CameraKey{2,
                     0,
                     0,
                     0,
                     false,
                     0,
                     0,
                     0,
                     0,
                     0,
                     0,
                     v.quality,
                     false,
                     false,
                     v.f.value_or(-1),
                     v.back_s.value_or(-1),
                     v.back_m.value_or(-1),
                     v.opacity};
  }
  return std::nullopt;  // ego: the camera's own frames; follow: the target's renders
}

}  // namespace

bool SessionTable::SetView(uint64_t id, const proto::View& view, uint64_t received_ns,
                           int max_role_cameras) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end()) return true;
    const std::optional<CameraKey> camera = RenderedCamera(view);
    if (max_role_cameras > 0 && camera) {
      // The role's cameras: those its other sessions hold that no session of another role does.
      std::set<CameraKey> role_cameras, others_cameras;
      for (const auto& [other_id, r] : records_) {
        if (other_id == id || !r.view) continue;
        if (const std::optional<CameraKey> other = RenderedCamera(*r.view))
          (r.role == it->second.role ? role_cameras : others_cameras).insert(*other);
      }
      for (const CameraKey& key : others_cameras) role_cameras.erase(key);
      const bool held = role_cameras.count(*camera) || others_cameras.count(*camera);
      if (!held && static_cast<int>(role_cameras.size()) >= max_role_cameras) return false;
    }
    // A change of camera (not merely a re-sent identical view) starts an interaction.
    const bool same = it->second.view && it->second.view->yaw_deg == view.yaw_deg &&
                      it->second.view->pitch_deg == view.pitch_deg &&
                      it->second.view->distance_m == view.distance_m &&
                      it->second.view->target_world == view.target_world &&
                      it->second.view->mode == view.mode && it->second.view->f == view.f;
    if (!same) it->second.view_changed_s = SteadySeconds();
    it->second.view = view;
    it->second.view_received_ns = received_ns;
    ++it->second.view_generation;
    view_changes_.fetch_add(1, std::memory_order_relaxed);
  }
  render_wake_->Notify();
  return true;
}

void SessionTable::SetRole(uint64_t id, proto::Role role) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = records_.find(id);
  if (it != records_.end()) it->second.role = role;
}

void SessionTable::SetRoleBandwidth(proto::Role role, double bytes_per_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  role_bytes_per_s_[role] = bytes_per_s;
}

std::map<proto::Role, double> SessionTable::RoleShares() const {
  std::map<proto::Role, double> shares;
  if (role_bytes_per_s_.empty()) return shares;
  std::map<proto::Role, size_t> sharing;
  for (const auto& [id, r] : records_) sharing[r.role] += r.view.has_value();
  for (const auto& [role, budget] : role_bytes_per_s_) {
    if (budget > 0) shares[role] = budget / std::max<size_t>(1, sharing[role]);
  }
  return shares;
}

void SessionTable::PaceBandwidth(Record* r, size_t bytes, double now_s,
                                 const std::map<proto::Role, double>& shares) {
  const auto share = shares.find(r->role);
  if (share == shares.end()) return;
  r->next_allowed_s = std::max(r->next_allowed_s, now_s + bytes / share->second);
}

const SessionTable::Record* SessionTable::FollowTarget(uint64_t follower,
                                                       const std::string& session) const {
  const Record* target = nullptr;
  if (session == "pilot") {
    for (const auto& [id, r] : records_) {
      if (r.role == proto::Role::kPilot && id != follower) {
        target = &r;
        break;
      }
    }
  } else {
    char* end = nullptr;
    const unsigned long long id = std::strtoull(session.c_str(), &end, 10);
    auto it = records_.find(id);
    if (!session.empty() && *end == '\0' && id != follower && it != records_.end()) {
      target = &it->second;
    }
  }
  // Following a follower would chain (or loop): follow what it shows instead, one level only.
  if (target && target->view && target->view->mode == proto::ViewMode::kFollow) return nullptr;
  return target;
}

bool SessionTable::CanFollow(uint64_t follower, const std::string& session) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return FollowTarget(follower, session) != nullptr;
}

std::map<uint64_t, SessionTable::ViewSummary> SessionTable::Views() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<uint64_t, ViewSummary> out;
  for (const auto& [id, r] : records_) {
    ViewSummary& v = out[id];
    if (!r.view) continue;
    v.mode = r.view->mode;
    if (r.view->mode == proto::ViewMode::kFollow)
      v.follows = r.view->follow_session.value_or("pilot");
  }
  return out;
}

std::optional<proto::View> SessionTable::ViewOf(uint64_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = records_.find(id);
  return it == records_.end() ? std::nullopt : it->second.view;
}

std::optional<OutgoingFrame> SessionTable::TakeFrame(uint64_t id) {
  std::optional<OutgoingFrame> out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end() || !it->second.pending) return std::nullopt;
    out = std::move(it->second.pending);
    it->second.pending.reset();
  }
  render_wake_->Notify();  // the slot is free: this session may be due again
  return out;
}

std::vector<uint64_t> SessionTable::SessionsWithFrames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<uint64_t> ids;
  for (const auto& [id, r] : records_) {
    if (r.pending) ids.push_back(id);
  }
  return ids;
}

size_t SessionTable::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return records_.size();
}

std::vector<RenderJob> SessionTable::CollectDue(const ContentVersions& versions, double now_s,
                                                double* next_due_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<RenderJob> jobs;
  *next_due_s = std::numeric_limits<double>::infinity();
  for (auto& [id, r] : records_) {
    if (!r.view || r.pending || r.in_render) continue;
    // Followers are never rendered for: they get their target's frames as they are delivered.
    if (r.view->mode == proto::ViewMode::kFollow) continue;
    proto::View view = *r.view;
    const uint64_t generation = r.view_generation;
    // Rendered views only: the camera's own JPEGs are sent as they are.
    const bool adapts = adaptive_.enabled && view.mode != proto::ViewMode::kEgo;
    const bool interactive = adapts && now_s - r.view_changed_s < adaptive_.still_after_s;
    if (interactive) {
      view.quality = std::min(view.quality, adaptive_.interactive_quality);
      *next_due_s = std::min(*next_due_s, r.view_changed_s + adaptive_.still_after_s);
    }
    const uint64_t content = view.mode == proto::ViewMode::kEgo   ? versions.ego
                             : view.mode == proto::ViewMode::kEob ? versions.eob
                                                                  : versions.scene;
    if (content == 0) continue;  // nothing to show yet (no camera frame, an empty buffer)
    const bool still_due = r.rendered_interactive && !interactive;  // the full-quality still
    const bool changed =
        generation != r.rendered_generation || r.rendered_content_version != content || still_due;
    if (!changed) continue;
    if (now_s < r.next_allowed_s) {
      *next_due_s = std::min(*next_due_s, r.next_allowed_s);
      continue;
    }
    // Dynamic resolution only while the view keeps moving (the previous frame was interactive
    // too): a single change gets its frame at full resolution.
    const bool moving = interactive && r.rendered_interactive;
    r.previous_generation = r.rendered_generation;
    r.previous_interactive = r.rendered_interactive;
    r.previous_content_version = r.rendered_content_version;
    r.previous_next_allowed_s = r.next_allowed_s;
    r.rendered_generation = generation;
    r.rendered_interactive = interactive;
    r.rendered_content_version = content;
    r.in_render = true;
    // Pace from the later of the due time and now, so that a late frame does not cause a burst.
    r.next_allowed_s = std::max(r.next_allowed_s + 1.0 / view.max_fps, now_s + 0.5 / view.max_fps);
    jobs.push_back({id, view, r.view_received_ns, r.role, r.last_delivered_s, moving, generation,
                    view_changes_.load(std::memory_order_relaxed)});
  }
  // Pilots and trainers first: in a batch, their frames do not wait behind observers'. Then
  // observers, the one longest without a frame first: when their render budget runs out, the
  // ones postponed are those served most recently (round robin, not the same ones every time).
  std::stable_sort(jobs.begin(), jobs.end(), [](const RenderJob& a, const RenderJob& b) {
    const bool a_first = a.role != proto::Role::kObserver,
               b_first = b.role != proto::Role::kObserver;
    if (a_first != b_first) return a_first;
    return !a_first && a.last_delivered_s < b.last_delivered_s;
  });
  return jobs;
}

bool SessionTable::Replaced(const RenderJob& job) const {
  if (view_changes_.load(std::memory_order_relaxed) == job.view_changes) return false;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = records_.find(job.session_id);
  return it == records_.end() || it->second.view_generation != job.generation;
}

void SessionTable::Postpone(const RenderJob& job) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = records_.find(job.session_id);
  if (it == records_.end() || !it->second.in_render) return;
  Record& r = it->second;
  r.in_render = false;
  r.rendered_generation = r.previous_generation;
  r.rendered_interactive = r.previous_interactive;
  r.rendered_content_version = r.previous_content_version;
  r.next_allowed_s = r.previous_next_allowed_s;
}

void SessionTable::Deliver(uint64_t id, std::shared_ptr<const EncodedFrame> frame, uint32_t seq,
                           uint64_t view_received_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = records_.find(id);
  if (it == records_.end()) return;  // the client left while we rendered
  Record& r = it->second;
  r.in_render = false;
  const uint64_t now_ns = WallClockNs();
  const double now_s = SteadySeconds();
  r.last_delivered_s = now_s;
  const std::map<proto::Role, double> shares = RoleShares();  // once, not per follower
  const size_t bytes = proto::kFrameHeaderBytes + frame->jpeg.size();
  // The same bytes for every follower of this session: followers cost only bandwidth.
  for (auto& [fid, f] : records_) {
    if (fid == id || !f.view || f.view->mode != proto::ViewMode::kFollow) continue;
    if (FollowTarget(fid, f.view->follow_session.value_or("pilot")) != &r) continue;
    if (now_s < f.next_allowed_s) continue;  // the follower's own max_fps
    // Half a period: the target is paced already, so this only thins a faster target's frames
    // for a slower follower, without dropping every other frame to the target's jitter.
    f.next_allowed_s = now_s + 0.5 / f.view->max_fps;
    PaceBandwidth(&f, bytes, now_s, shares);
    OutgoingFrame copy;
    copy.frame = frame;
    copy.seq = f.view->seq;
    copy.frame_number = ++f.frames;
    copy.view_received_ns = f.view_received_ns;
    copy.sent_ns = now_ns;
    f.pending = std::move(copy);  // latest wins
  }
  PaceBandwidth(&r, bytes, now_s, shares);
  OutgoingFrame out;
  out.frame = std::move(frame);
  out.seq = seq;
  out.frame_number = ++r.frames;
  out.view_received_ns = view_received_ns;
  out.sent_ns = now_ns;
  r.pending = std::move(out);
}

}  // namespace egoexo::server
