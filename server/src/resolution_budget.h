// Dynamic resolution (issue 24: 4 distinct 1280x720 orbit views got 10.5 fps each on this
// machine): when the render thread cannot keep up, views that are moving are rendered with fewer
// pixels before any client's rate falls, as games' dynamic resolution does. A still view gets
// its full-resolution frame anyway (the session table's still frame, 0.15 s after the last
// change). Observers give way first; the pilot's and trainer's views only once observers are at
// the floor. The load is the render thread's busy share of the wall clock.
//
// Threading: the render thread only.
#pragma once

#include <deque>
#include <utility>

namespace egoexo::server {

struct ResolutionBudgetOptions {
  // auto (the default): the scale follows the load; a fixed scale in (0, 1] for moving views
  // (--interactive-scale F); off: every frame at full resolution.
  enum class Mode { kAuto, kFixed, kOff } mode = Mode::kAuto;
  double fixed_scale = 1;   // kFixed: each side's scale of moving views
  double min_scale = 0.5;   // the floor of each side's scale (a quarter of the pixels)
  double high_load = 0.85;  // busy share above which the scale steps down
  double low_load = 0.55;   // and below which it steps back up
  double step = 0.85;       // factor per step (each side)
  double window_s = 0.5;    // the load is measured over this much wall time
  double interval_s = 0.1;  // at most one step per interval
  void Check() const;       // throws InputError
};

class ResolutionBudget {
 public:
  explicit ResolutionBudget(ResolutionBudgetOptions options = {}) : options_(options) {}

  // `busy_s` of render work that ended at `now_s` (steady clock).
  void AddWork(double now_s, double busy_s);
  // Steps the scales after the load at `now_s` (at most once per interval).
  void Update(double now_s);
  // Each side's scale for a moving view of an observer, or of a pilot or trainer: (0, 1].
  double scale(bool observer) const;
  double load() const { return load_; }  // the busy share at the last Update

 private:
  ResolutionBudgetOptions options_;
  std::deque<std::pair<double, double>> work_;  // (end time, busy seconds), within the window
  double load_ = 0;
  double observer_scale_ = 1, priority_scale_ = 1;
  double last_step_s_ = -1e9;
};

}  // namespace egoexo::server
