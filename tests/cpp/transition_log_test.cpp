// TransitionLog: the newest entries in order, every one counted, no allocation
// when recording (the control tick records).
#include <gtest/gtest.h>

#include <stdexcept>

#include "alloc_counter.hpp"
#include "softarm/transition_log.hpp"

namespace {

TEST(TransitionLog, KeepsTheNewestInOrder) {
  softarm::TransitionLog<int> log(3);
  EXPECT_EQ(log.count(), 0u);
  EXPECT_EQ(log.kept(), 0u);
  EXPECT_THROW(log.at(0), std::out_of_range);
  log.record(1);
  log.record(2);
  EXPECT_EQ(log.kept(), 2u);
  EXPECT_EQ(log.at(0), 1);
  EXPECT_EQ(log.at(1), 2);
  softarm::testing::AllocationCounter counter;
  for (int v = 3; v <= 7; ++v) log.record(v);
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_EQ(log.count(), 7u);
  ASSERT_EQ(log.kept(), 3u);
  EXPECT_EQ(log.at(0), 5);
  EXPECT_EQ(log.at(1), 6);
  EXPECT_EQ(log.at(2), 7);
  EXPECT_THROW(log.at(3), std::out_of_range);
}

}  // namespace
