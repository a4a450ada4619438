// The sensor queue's rule (cpp/src/loop/drop_oldest_queue.hpp), against a
// plain reference: a std::deque that keeps the newest N in order of receipt.
// Driven by a seeded random sequence of pushes and takes, so that the ring
// wraps at every phase; plus the pointer a take returns staying valid until
// the queue is full again, and nothing allocating once a slot's buffer is
// reserved.
#include <gtest/gtest.h>

#include <deque>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "loop/drop_oldest_queue.hpp"

namespace {

using softarm::loop::DropOldestQueue;

TEST(DropOldestQueue, KeepsTheNewestInOrderAndReportsEachDrop) {
  constexpr std::size_t kN = 5;
  DropOldestQueue<int, kN> queue;
  std::deque<int> reference;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> action(0, 9);
  int next = 0, drops = 0, reference_drops = 0;
  for (int step = 0; step < 20000; ++step) {
    if (action(rng) < 6) {  // pushes outnumber takes: the queue fills and drops
      bool dropped = true;
      queue.pushSlot(dropped) = next;
      if (reference.size() == kN) {
        reference.pop_front();
        ++reference_drops;
      }
      reference.push_back(next++);
      drops += dropped ? 1 : 0;
      ASSERT_EQ(drops, reference_drops) << "step " << step;
    } else {
      const int* taken = queue.take();
      if (reference.empty()) {
        ASSERT_EQ(taken, nullptr) << "step " << step;
      } else {
        ASSERT_NE(taken, nullptr) << "step " << step;
        ASSERT_EQ(*taken, reference.front()) << "step " << step;
        reference.pop_front();
      }
    }
    ASSERT_EQ(queue.size(), reference.size());
    ASSERT_EQ(queue.empty(), reference.empty());
  }
  EXPECT_GT(drops, 100);  // the sequence did exercise the drop
}

TEST(DropOldestQueue, ATakenSlotSurvivesUntilTheQueueIsFullAgain) {
  DropOldestQueue<int, 3> queue;
  bool dropped = false;
  queue.pushSlot(dropped) = 1;
  queue.pushSlot(dropped) = 2;
  const int* one = queue.take();
  ASSERT_NE(one, nullptr);
  queue.pushSlot(dropped) = 3;  // size 2: the taken slot is still free
  EXPECT_EQ(*one, 1);
  EXPECT_FALSE(dropped);
  queue.pushSlot(dropped) = 4;  // full again: that slot held the newcomer
  EXPECT_EQ(*one, 4);
  EXPECT_FALSE(dropped);
  queue.pushSlot(dropped) = 5;
  EXPECT_TRUE(dropped);
  EXPECT_EQ(*queue.take(), 3);
}

TEST(DropOldestQueue, ReservedBuffersAreReusedWithoutAllocating) {
  DropOldestQueue<std::vector<unsigned char>, 4> queue;
  for (auto& slot : queue.slots()) slot.reserve(64);
  const std::vector<unsigned char> message(48, 0xab);
  bool dropped = false;
  softarm::testing::AllocationCounter counter;
  for (int i = 0; i < 100; ++i) {
    queue.pushSlot(dropped).assign(message.begin(), message.end());
    if (i % 3 == 0) queue.take();
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_TRUE(dropped);
  EXPECT_EQ(*queue.take(), message);
}

}  // namespace
