#include "session_table.h"

#include <limits>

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

void SessionTable::SetView(uint64_t id, const proto::View& view, uint64_t received_ns) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end()) return;
    it->second.view = view;
    it->second.view_received_ns = received_ns;
    ++it->second.view_generation;
  }
  render_wake_->Notify();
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
    const uint64_t content = r.view->mode == proto::ViewMode::kEgo ? versions.ego : versions.scene;
    if (content == 0) continue;  // nothing to show yet (no camera frame)
    const bool changed =
        r.view_generation != r.rendered_generation || r.rendered_content_version != content;
    if (!changed) continue;
    if (now_s < r.next_allowed_s) {
      *next_due_s = std::min(*next_due_s, r.next_allowed_s);
      continue;
    }
    r.rendered_generation = r.view_generation;
    r.rendered_content_version = content;
    r.in_render = true;
    // Pace from the later of the due time and now, so that a late frame does not cause a burst.
    r.next_allowed_s =
        std::max(r.next_allowed_s + 1.0 / r.view->max_fps, now_s + 0.5 / r.view->max_fps);
    jobs.push_back({id, *r.view, r.view_received_ns});
  }
  return jobs;
}

void SessionTable::Deliver(uint64_t id, std::shared_ptr<const EncodedFrame> frame, uint32_t seq,
                           uint64_t view_received_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = records_.find(id);
  if (it == records_.end()) return;  // the client left while we rendered
  Record& r = it->second;
  r.in_render = false;
  OutgoingFrame out;
  out.frame = std::move(frame);
  out.seq = seq;
  out.frame_number = ++r.frames;
  out.view_received_ns = view_received_ns;
  out.sent_ns = WallClockNs();
  r.pending = std::move(out);
}

}  // namespace egoexo::server
