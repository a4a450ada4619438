// softarm-plant's bus publishing off the lockstep's critical path (sim with
// --sim-link-fd). With the link the controller gets its messages over the
// socket pair; the bus (the recorder's log, lcm-spy) still gets every message,
// in order, but each lcm_publish costs ~12 µs on a 2-core VM (the kernel's
// multicast loopback) and a tick has ~3 of them: done by the loop's thread
// they were the longest stretch of the tick (the controller had answered
// before they were out). This thread publishes them instead, while the plant
// integrates the next period.
//
// The loop hands over one batch per tick (post); the thread publishes batches
// in order. drain() waits until all are out (the run's end, before the last
// acks are awaited). A batch queue longer than kMaxQueued makes post() wait
// (without a recorder nothing else bounds how far the bus may lag). A failed
// publish is kept and thrown by the next post() or drain() in the loop's
// thread. Batches are recycled: no allocation once the buffers have grown.
#pragma once

#include <lcm/lcm-cpp.hpp>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace softarm::plant_app {

class BusPublisher {
 public:
  struct Message {
    const std::string* channel = nullptr;  // outlives the publisher
    std::vector<uint8_t> bytes;
  };
  struct Batch {
    std::vector<Message> messages;  // slots [0, count) in use; the rest keep their buffers
    size_t count = 0;
    Message& next() {
      if (count == messages.size()) messages.emplace_back();
      return messages[count++];
    }
  };

  static constexpr size_t kMaxQueued = 256;  // batches (ticks) the bus may lag

  explicit BusPublisher(lcm::LCM& lcm);
  ~BusPublisher();  // publishes what is queued, then stops
  BusPublisher(const BusPublisher&) = delete;
  BusPublisher& operator=(const BusPublisher&) = delete;

  // Queues `batch` (taken: it comes back empty, with recycled buffers) and
  // wakes the thread. Throws std::runtime_error if a publish has failed.
  void post(Batch& batch);
  // Waits until everything posted is published; throws as post().
  void drain();

 private:
  void run();
  void throwIfFailed();  // with mutex_ held

  lcm::LCM& lcm_;
  std::mutex mutex_;
  std::condition_variable work_, done_;
  std::deque<Batch> queue_;
  std::vector<Batch> free_;
  bool busy_ = false, stop_ = false;
  std::string error_;
  std::thread thread_;
};

}  // namespace softarm::plant_app
