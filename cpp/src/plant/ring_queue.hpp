// FIFO of samples waiting for their publish time. Storage is reused: in steady
// state (the consumer drains every period) nothing allocates; it grows, by
// doubling, only when the consumer falls behind its initial capacity.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace softarm::plant {

template <class T>
class RingQueue {
 public:
  explicit RingQueue(size_t capacity, const T& prototype = T())
      : slots_(capacity < 2 ? 2 : capacity, prototype) {}

  bool empty() const { return size_ == 0; }
  size_t size() const { return size_; }
  const T& front() const { return slots_[head_]; }

  // The slot to fill next; commit with push().
  T& back() {
    if (size_ == slots_.size()) grow();
    return slots_[(head_ + size_) % slots_.size()];
  }
  void push() { ++size_; }
  void pop() {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }

 private:
  void grow() {
    std::vector<T> bigger(2 * slots_.size(), slots_[head_]);
    for (size_t i = 0; i < size_; ++i) bigger[i] = std::move(slots_[(head_ + i) % slots_.size()]);
    slots_ = std::move(bigger);
    head_ = 0;
  }

  std::vector<T> slots_;
  size_t head_ = 0, size_ = 0;
};

}  // namespace softarm::plant
