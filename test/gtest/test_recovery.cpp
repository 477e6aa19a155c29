// Recovery: amcl's random-particle rule with the changes recovery.h gives reasons for.
#include <gtest/gtest.h>

#include "canopy_mcl/recovery.h"

using canopy_mcl::LocalizerParams;
using canopy_mcl::Recovery;

TEST(Recovery, WaitsForTheFilterToSettle) {
  Recovery r{LocalizerParams{}};
  r.observe(0.5);  // during the global search: ignored
  EXPECT_EQ(r.slow(), 0.0);
  r.startIfSettled(5.0);  // spread 5 m > recovery_start_std 1 m
  EXPECT_FALSE(r.started());
  r.startIfSettled(0.5);
  EXPECT_TRUE(r.started());
  r.observe(0.5);
  EXPECT_DOUBLE_EQ(r.slow(), 0.5);  // the first fit starts both averages
  EXPECT_DOUBLE_EQ(r.fast(), 0.5);
  r.reset();
  EXPECT_FALSE(r.started());
  EXPECT_EQ(r.slow(), 0.0);
}

TEST(Recovery, DrawsRandomParticlesOnlyAfterAClearDrop) {
  Recovery r{LocalizerParams{}};
  r.startIfSettled(0.0);
  r.observe(1.0);
  EXPECT_EQ(r.randomShare(), 0.0);
  // a place that fits a little worse (fast average 10 % below the slow): not a lost robot
  for (int i = 0; i < 100; ++i) r.observe(0.9);
  EXPECT_EQ(r.randomShare(), 0.0);
  // kidnapped: the fit collapses; the share grows as the fast average falls below 0.8 x slow
  double before = 0;
  for (int i = 0; i < 30; ++i) {
    r.observe(0.05);
    EXPECT_GE(r.randomShare(), before);
    before = r.randomShare();
  }
  EXPECT_GT(before, 0.5);
  // and it keeps drawing (no reset after an injection, unlike amcl)
  r.observe(0.05);
  EXPECT_GT(r.randomShare(), 0.5);
}

TEST(Recovery, ZeroSlowRateDisablesIt) {
  LocalizerParams p;
  p.recovery_alpha_slow = 0;
  Recovery r{p};
  r.startIfSettled(0.0);
  r.observe(1.0);
  for (int i = 0; i < 50; ++i) r.observe(0.01);
  EXPECT_EQ(r.randomShare(), 0.0);
}
