// The daemon's rule for a sensor's messages between two ticks (SPEC 3,
// docs/TIME.md): keep up to kSensorQueue in order of receipt; when one more
// arrives, the oldest goes (the newest readings matter most) and the caller
// counts it as superseded. The daemon's LCM inputs (apps/controller/
// input_channels) and the in-process closed loop (closed_loop.cpp) both queue
// mocap frames and contact readings by it, so that both drop the same ones.
//
// A fixed ring: nothing allocates after construction; a slot is reused in
// place (a slot holding a buffer keeps its capacity).
#pragma once

#include <array>
#include <cstddef>

namespace softarm::loop {

// Mocap frames, contact readings and valve states queued per period.
constexpr std::size_t kSensorQueue = 8;

template <typename T, std::size_t N>
class DropOldestQueue {
  static_assert(N > 0, "a queue holds at least one message");

 public:
  static constexpr std::size_t kCapacity = N;

  // The slot for a newcomer, at the back, to be filled by the caller. When the
  // queue is full the oldest goes first and dropped_oldest is set (else cleared).
  T& pushSlot(bool& dropped_oldest) {
    dropped_oldest = count_ == N;
    if (dropped_oldest) {
      head_ = (head_ + 1) % N;
      --count_;
    }
    T& slot = slots_[(head_ + count_) % N];
    ++count_;
    return slot;
  }

  // The oldest, removed from the queue; nullptr when empty. The pointee stays
  // valid until the queue is full again (its slot is the last to be reused).
  T* take() {
    if (count_ == 0) return nullptr;
    T* oldest = &slots_[head_];
    head_ = (head_ + 1) % N;
    --count_;
    return oldest;
  }

  std::size_t size() const { return count_; }
  bool empty() const { return count_ == 0; }

  // Every slot, queued or not: to reserve buffers once, up front.
  std::array<T, N>& slots() { return slots_; }

 private:
  std::array<T, N> slots_{};
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace softarm::loop
