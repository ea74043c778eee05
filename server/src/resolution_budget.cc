#include "resolution_budget.h"

#include <algorithm>
#include <cmath>

#include "egoexo/common/error.h"

namespace egoexo::server {

void ResolutionBudgetOptions::Check() const {
  if (!(fixed_scale > 0 && fixed_scale <= 1))
    throw InputError("--interactive-scale must be auto, off or a scale within (0, 1]");
  if (!(min_scale > 0 && min_scale <= 1 && low_load < high_load && step > 0 && step < 1 &&
        window_s > 0 && interval_s >= 0))
    throw InputError("the dynamic resolution's options are inconsistent");
}

void ResolutionBudget::AddWork(double now_s, double busy_s) {
  work_.emplace_back(now_s, std::max(0.0, busy_s));
}

void ResolutionBudget::Update(double now_s) {
  while (!work_.empty() && work_.front().first < now_s - options_.window_s) work_.pop_front();
  double busy = 0;
  for (const auto& [end_s, busy_s] : work_) busy += busy_s;
  load_ = busy / options_.window_s;
  if (options_.mode != ResolutionBudgetOptions::Mode::kAuto) return;
  if (now_s - last_step_s_ < options_.interval_s) return;
  const double floor = options_.min_scale;
  if (load_ > options_.high_load) {
    // Observers give way first, then the pilot and trainer.
    if (observer_scale_ > floor)
      observer_scale_ = std::max(floor, observer_scale_ * options_.step);
    else
      priority_scale_ = std::max(floor, priority_scale_ * options_.step);
    last_step_s_ = now_s;
  } else if (load_ < options_.low_load) {
    if (priority_scale_ < 1)
      priority_scale_ = std::min(1.0, priority_scale_ / options_.step);
    else
      observer_scale_ = std::min(1.0, observer_scale_ / options_.step);
    last_step_s_ = now_s;
  }
}

double ResolutionBudget::scale(bool observer) const {
  switch (options_.mode) {
    case ResolutionBudgetOptions::Mode::kOff:
      return 1;
    case ResolutionBudgetOptions::Mode::kFixed:
      return options_.fixed_scale;
    case ResolutionBudgetOptions::Mode::kAuto:
      break;
  }
  return observer ? observer_scale_ : priority_scale_;
}

}  // namespace egoexo::server
