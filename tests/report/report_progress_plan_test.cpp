// The progress bar's remaining time for a planned report
// (planned_remaining_s), against values worked out by hand from its rule:
// the running sweep's rest is the larger of its mean time per unit times its
// units left and its share (scaled) less its time so far; later sweeps add
// their shares, scaled by the finished sweeps' time against their shares,
// or in the first sweep by the time it is heading to take.
#include <gtest/gtest.h>

#include "lfsim/report/report.h"

namespace lfsim::report {
namespace {

const std::vector<std::pair<std::string, double>> kPlan{{"a", 10}, {"b", 30}, {"c", 60}};

TEST(ProgressPlan, FirstSweepScalesTheLaterOnesByItsOwnProjection) {
  // 1 of 2 units in 5 s: 5 s left by the mean, heading to 10 s for a share
  // of 10 (rate 1): max(5, 10 - 5) + (30 + 60) x 1.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 0, 5, 1, 2, 0, 0), 95);
  // Twice as slow (1 of 2 units in 10 s): rate 2, max(10, 20 - 10) + 90 x 2.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 0, 10, 1, 2, 0, 0), 190);
}

TEST(ProgressPlan, LaterSweepsUseTheFinishedOnesRate) {
  // a took 20 s for its 10 (rate 2). In b, 1 of 4 units in 10 s: the mean
  // says 30 s left, the share 30 x 2 - 10 = 50 s; c adds 60 x 2.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 1, 10, 1, 4, 20, 10), 50 + 120);
  // Cheap units first (1 of 4 in 1 s): the share, not the mean, holds.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 1, 1, 1, 4, 20, 10), 59 + 120);
  // Dear units (1 of 4 in 40 s): the mean, 120 s, beats the share's 20 s.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 1, 40, 1, 4, 20, 10), 120 + 120);
  // The last sweep's last unit done: nothing left.
  EXPECT_DOUBLE_EQ(planned_remaining_s(kPlan, 2, 100, 3, 3, 80, 40), 0);
}

}  // namespace
}  // namespace lfsim::report
