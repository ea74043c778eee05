#include "replay_dive.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "egoexo/common/files.h"
#include "egoexo/common/time.h"
#include "mcap_recording.h"

namespace egoexo::server {

namespace {

// A folder recording, or an MCAP file (mcap_recording.h).
Recording ReadAnyRecording(const std::string& path, const SourceOptions& common) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec))
    return ReadMcapRecording(path, common.mount.T_body_cam());
  return ReadRecording(path);
}

}  // namespace

ReplayDive::ReplayDive(const std::string& dir, const SourceOptions& common,
                       Snapshot<SceneState>* scene, WakeSignal* wake)
    : recording_(ReadAnyRecording(dir, common)),
      common_(common),
      scene_(scene),
      wake_(wake),
      duration_s_(recording_.frames.back().t_s - recording_.frames.front().t_s),
      bookmarks_(recording_.bookmarks_path, duration_s_) {
  bookmarks_shown_ =
      std::make_shared<PlaybackStatus::Bookmarks>(PlaybackStatus::Bookmarks{1, bookmarks_.list()});
  // The path as the live source made it (PathMoved), restarted with each SLAM map.
  for (size_t i = 0; i < recording_.frames.size(); ++i) {
    const RecordedFrame& f = recording_.frames[i];
    if (!f.pose_valid) continue;
    const Eigen::Vector3d p = f.T_world_body.translation();
    const bool new_map = !path_.empty() && recording_.frames[path_.back().first].map_id != f.map_id;
    if (path_.empty() || new_map || PathMoved(path_.back().second, p)) {
      path_.push_back({i, {p.x(), p.y(), p.z()}});
    }
  }
  for (const std::string& note : recording_.notes)
    std::fprintf(stderr, "egoexo-server: %s\n", note.c_str());
  if (recording_.truncated_lines > 0) {
    std::fprintf(stderr,
                 "egoexo-server: %s ends in an incomplete line (a recording cut off): replaying "
                 "its %zu complete frames\n",
                 dir.c_str(), recording_.frames.size());
  }
}

ReplayDive::~ReplayDive() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ReplayDive::Start() {
  thread_ = std::thread([this] { Loop(); });
}

std::string ReplayDive::Describe() const {
  char text[256];
  std::snprintf(text, sizeof(text), "recording %s (%zu frames, %.1f s, %zu ground tiles; from %s)",
                recording_.dir.c_str(), recording_.frames.size(), duration_s_,
                recording_.ground ? recording_.ground->tiles.size() : size_t{0},
                recording_.source.c_str());
  return text;
}

void ReplayDive::BookmarksChanged() {
  bookmarks_shown_ = std::make_shared<PlaybackStatus::Bookmarks>(
      PlaybackStatus::Bookmarks{bookmarks_shown_->version + 1, bookmarks_.list()});
}

std::optional<Error> ReplayDive::Control(const proto::Playback& request, const std::string& by) {
  std::lock_guard<std::mutex> lock(mutex_);
  using Action = proto::Playback::Action;
  if (request.action == Action::kBookmark || request.action == Action::kUnbookmark) {
    if (request.action == Action::kBookmark) {
      const Expected<int> id = bookmarks_.Add(request.t_s.value_or(t_s_), *request.label, by);
      if (!id.ok()) return id.error();
    } else if (!bookmarks_.Remove(*request.id)) {
      return Error{"not_found", "no bookmark " + std::to_string(*request.id)};
    }
    BookmarksChanged();
    // Kept for this run either way; the class is told when the file could not keep it.
    if (const auto problem = bookmarks_.Save())
      return Error{"not_saved", "the bookmarks are kept until the server stops, but " + *problem};
    return std::nullopt;
  }
  if (request.action == Action::kJump) {
    const std::optional<Bookmark> mark = bookmarks_.Find(*request.id);
    if (!mark) return Error{"not_found", "no bookmark " + std::to_string(*request.id)};
    t_s_ = mark->t_s;
    seeked_ = true;
    by_ = by;
    action_ = "jump";
    return std::nullopt;
  }
  switch (request.action) {
    case proto::Playback::Action::kPlay:
      if (t_s_ >= duration_s_) t_s_ = 0;  // play at the end starts again
      playing_ = true;
      break;
    case proto::Playback::Action::kPause:
      playing_ = false;
      break;
    case proto::Playback::Action::kSeek:
      if (!request.t_s || *request.t_s > duration_s_ + 1e-9) {
        char text[160];
        std::snprintf(text, sizeof(text), "seek to %.3f s: the recording lasts %.3f s",
                      request.t_s.value_or(-1), duration_s_);
        return Error{"bad_field", text};
      }
      t_s_ = *request.t_s;
      seeked_ = true;
      break;
    case proto::Playback::Action::kSpeed:
      if (request.speed) speed_ = *request.speed;
      break;
    default:
      break;
  }
  by_ = by;
  action_ = proto::PlaybackActionName(request.action);
  return std::nullopt;
}

size_t ReplayDive::MapStart(size_t index) const {
  const uint32_t map = recording_.frames[index].map_id;
  while (index > 0 && recording_.frames[index - 1].map_id == map) --index;
  return index;
}

size_t ReplayDive::FrameAt(double dive_time_s) const {
  const double t = recording_.frames.front().t_s + dive_time_s + 1e-9;
  const auto it = std::upper_bound(recording_.frames.begin(), recording_.frames.end(), t,
                                   [](double v, const RecordedFrame& f) { return v < f.t_s; });
  return it == recording_.frames.begin() ? 0
                                         : static_cast<size_t>(it - recording_.frames.begin() - 1);
}

std::shared_ptr<const CameraFrame> ReplayDive::LoadFrame(size_t index) const {
  const RecordedFrame& r = recording_.frames[index];
  // Checked when the recording was read (ReadRecording), but read at most kMaxRecordedFrameBytes
  // here: a file replaced since (by a link to /dev/zero, say) must not exhaust the replay thread.
  std::vector<uint8_t> jpeg;
  if (recording_.mcap) {
    Expected<std::string> bytes = McapFrameJpeg(recording_, r);
    if (bytes.ok()) {
      jpeg.assign(bytes->begin(), bytes->end());
    } else if (!mcap_failed_) {  // said once: the file changed under the replay
      mcap_failed_ = true;
      std::fprintf(stderr, "egoexo-server: %s\n", bytes.error().message.c_str());
    }
  } else {
    const Expected<std::string> bytes =
        ReadSmallFile(std::filesystem::path(recording_.dir) / r.file, kMaxRecordedFrameBytes);
    if (bytes.ok()) jpeg.assign(bytes->begin(), bytes->end());
  }
  pipeline::CameraFrameInfo info;
  info.number = r.number;
  info.t_s = r.t_s;
  info.pose_valid = r.pose_valid;
  info.T_world_cam = r.T_world_cam;
  info.quality = common_.camera_quality;
  return pipeline::CameraFrameFromJpeg(std::move(jpeg), recording_.camera.K.width,
                                       recording_.camera.K.height, info);
}

ReplayDive::Clock ReplayDive::Advance(double dt_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  Clock c;
  c.seeked = seeked_;
  seeked_ = false;
  if (playing_) t_s_ = std::min(duration_s_, t_s_ + dt_s * speed_);
  if (t_s_ >= duration_s_) playing_ = false;  // the end: paused there
  c.playing = playing_;
  c.speed = speed_;
  c.t_s = t_s_;
  c.by = by_;
  c.action = action_;
  c.bookmarks = bookmarks_shown_;
  return c;
}

void ReplayDive::ShowFrame(size_t index, bool seeked, Shown* shown) const {
  // The buffer, within the current SLAM map (another map is another world frame): frame by
  // frame when playing on (several per tick at high speed), rebuilt after a seek or a long
  // jump (so that a seek lands on the same buffer whatever was shown before).
  const size_t map_start = MapStart(index);
  const size_t window = 4 * common_.buffer.capacity;
  size_t from = index > window ? index - window : 0;
  if (!seeked && shown->index != SIZE_MAX && index > shown->index &&
      index - shown->index <= window && shown->index >= map_start) {
    from = shown->index + 1;  // playing on: admit what came since
  } else {
    shown->history.reset();
  }
  from = std::max(from, map_start);
  for (size_t i = from; i < index; ++i) {
    if (recording_.frames[i].pose_valid)
      shown->history = FrameHistory::Admit(shown->history, LoadFrame(i), common_.buffer);
  }
  shown->camera = LoadFrame(index);
  shown->history = FrameHistory::Admit(shown->history, shown->camera, common_.buffer);
  // The path points of this map up to this frame: [first, last) of path_ (by frame index).
  const auto by_frame = [](const auto& entry, size_t i) { return entry.first < i; };
  const auto first = std::lower_bound(path_.begin(), path_.end(), map_start, by_frame);
  const auto last = std::lower_bound(path_.begin(), path_.end(), index + 1, by_frame);
  const std::pair<size_t, size_t> span(first - path_.begin(),
                                       std::max(first, last) - path_.begin());
  if (!shown->trajectory || span != shown->trajectory_span) {  // most frames add no point
    // Another map or a seek back: the clients get the path whole again.
    if (span.first != shown->trajectory_span.first || span.second < shown->trajectory_span.second)
      ++shown->trajectory_epoch;
    auto points = std::make_shared<std::vector<std::array<double, 3>>>();
    for (auto it = first; it < last; ++it) points->push_back(it->second);
    shown->trajectory = std::move(points);
    shown->trajectory_span = span;
  }
  shown->index = index;
}

bool ReplayDive::ShowGround(double t_s, Shown* shown) const {
  // The ground as it had grown by this frame (each tile from its first appearance on).
  // (ground_by_time is sorted by appearance time.)
  const size_t tiles =
      std::upper_bound(recording_.ground_by_time.begin(), recording_.ground_by_time.end(),
                       t_s + 1e-9, [](double t, const auto& tile) { return t < tile.first; }) -
      recording_.ground_by_time.begin();
  // And its metrics as they were then: the latest keyframe's, and the means so far.
  const auto& metrics = recording_.ground_metrics;
  const size_t keyframes =
      std::upper_bound(metrics.begin(), metrics.end(), t_s + 1e-9,
                       [](double t, const ground::FrameMetrics& m) { return t < m.t_s; }) -
      metrics.begin();
  if (shown->ground && tiles == shown->ground_tiles && keyframes == shown->ground_keyframes)
    return false;
  auto g = std::make_shared<ground::GroundSnapshot>();
  g->version = ++shown->ground_version;
  for (size_t i = 0; i < tiles; ++i) {
    g->tiles[static_cast<int64_t>(i)] = recording_.ground_by_time[i].second;
    g->triangles += recording_.ground_by_time[i].second.mesh->num_triangles();
  }
  if (keyframes > 0) {
    g->last = metrics[keyframes - 1];
    g->summary = ground::Summarize({metrics.begin(), metrics.begin() + keyframes});
  }
  shown->ground = std::move(g);
  shown->ground_tiles = tiles;
  shown->ground_keyframes = keyframes;
  return true;
}

void ReplayDive::Loop() {
  using SteadyClock = std::chrono::steady_clock;
  const auto period = std::chrono::duration<double>(1.0 / 30.0);
  uint64_t version = 0;
  uint64_t drawn_version = 0;  // the version at which the drawn content last changed
  bool shown_playing = false;
  Shown shown;
  auto last = SteadyClock::now();
  while (!stop_) {
    std::this_thread::sleep_until(last + std::chrono::duration_cast<SteadyClock::duration>(period));
    const auto now = SteadyClock::now();
    const Clock clock = Advance(std::chrono::duration<double>(now - last).count());
    last = now;
    const size_t index = FrameAt(clock.t_s);
    // Pausing redraws too: the render service then draws the path up to this very frame.
    bool redraw = index != shown.index || clock.seeked || clock.playing != shown_playing;
    shown_playing = clock.playing;
    if (redraw) ShowFrame(index, clock.seeked, &shown);
    const RecordedFrame& f = recording_.frames[index];
    if (ShowGround(f.t_s, &shown)) redraw = true;
    auto state = std::make_shared<SceneState>();
    state->version = ++version;
    state->capture_time_ns = WallClockNs();
    state->dive_time_s = clock.t_s;
    state->T_world_body = f.T_world_body;
    state->camera = shown.camera;
    state->history = shown.history;
    state->trajectory = shown.trajectory;
    state->trajectory_epoch = shown.trajectory_epoch;
    state->tracking_state = f.tracking_state;
    state->altitude_m = f.altitude_m;
    state->altitude_source = f.altitude_source;
    // Paused on a frame, nothing is drawn differently: the views are not rendered again.
    if (redraw) drawn_version = version;
    state->drawn_version = drawn_version;
    state->ground = shown.ground;
    state->playback = PlaybackStatus{clock.playing, clock.speed,  clock.t_s,      duration_s_,
                                     clock.by,      clock.action, clock.bookmarks};
    scene_->Publish(std::move(state));
    wake_->Notify();
  }
}

}  // namespace egoexo::server
