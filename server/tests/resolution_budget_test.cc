#include "resolution_budget.h"

#include <gtest/gtest.h>

#include "egoexo/common/error.h"

namespace egoexo::server {
namespace {

// `share` of each 10 ms busy, from `from_s` for `seconds`, updating as the render thread does.
void Load(ResolutionBudget* b, double from_s, double seconds, double share) {
  for (double t = from_s; t < from_s + seconds; t += 0.01) {
    b->AddWork(t, 0.01 * share);
    b->Update(t);
  }
}

TEST(ResolutionBudget, UnderLoadObserversGiveWayFirstThenThePilotAndBothComeBack) {
  ResolutionBudget b;
  Load(&b, 0, 1, 0.3);  // light: full resolution
  EXPECT_EQ(b.scale(true), 1);
  EXPECT_EQ(b.scale(false), 1);
  EXPECT_NEAR(b.load(), 0.3, 0.05);
  Load(&b, 1, 0.7, 1.0);  // saturated for a while: observers step down, the pilot not yet
  EXPECT_LT(b.scale(true), 1);
  EXPECT_EQ(b.scale(false), 1);
  Load(&b, 1.7, 3, 1.0);  // still saturated: observers at the floor, then the pilot too
  EXPECT_EQ(b.scale(true), 0.5);
  EXPECT_LT(b.scale(false), 1);
  EXPECT_GE(b.scale(false), 0.5);
  Load(&b, 4.7, 3, 0.2);  // light again: the pilot back first, then observers
  EXPECT_EQ(b.scale(false), 1);
  EXPECT_EQ(b.scale(true), 1);
}

TEST(ResolutionBudget, FixedAndOffIgnoreTheLoadAndBadOptionsAreRefused) {
  ResolutionBudgetOptions fixed;
  fixed.mode = ResolutionBudgetOptions::Mode::kFixed;
  fixed.fixed_scale = 0.5;
  ResolutionBudget f(fixed);
  Load(&f, 0, 1, 0.1);
  EXPECT_EQ(f.scale(false), 0.5);
  ResolutionBudgetOptions off;
  off.mode = ResolutionBudgetOptions::Mode::kOff;
  ResolutionBudget o(off);
  Load(&o, 0, 2, 1.0);
  EXPECT_EQ(o.scale(true), 1);
  ResolutionBudgetOptions bad;
  bad.fixed_scale = 0;
  EXPECT_THROW(bad.Check(), InputError);
  EXPECT_NO_THROW(ResolutionBudgetOptions{}.Check());
}

}  // namespace
}  // namespace egoexo::server
