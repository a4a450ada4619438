// The newest state transitions of a state machine, in a ring buffer sized at
// construction: recording never allocates (the control tick records), and every
// transition since construction is counted. Shared by the ContactStateMachine
// and the Controller.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace softarm {

template <class Entry>
class TransitionLog {
 public:
  // capacity >= 1 (the owners validate it).
  explicit TransitionLog(size_t capacity) : slots_(capacity) {}

  void record(const Entry& entry) {
    slots_[count_ % slots_.size()] = entry;
    ++count_;
  }

  size_t count() const { return count_; }  // every transition recorded
  size_t kept() const { return count_ < slots_.size() ? count_ : slots_.size(); }
  // at(0) is the oldest kept, at(kept() - 1) the newest; std::out_of_range past it.
  const Entry& at(size_t i_from_oldest_kept) const {
    const size_t n = kept();
    if (i_from_oldest_kept >= n) {
      throw std::out_of_range("transition index " + std::to_string(i_from_oldest_kept) +
                              " >= kept " + std::to_string(n));
    }
    return slots_[(count_ - n + i_from_oldest_kept) % slots_.size()];
  }

 private:
  std::vector<Entry> slots_;
  size_t count_ = 0;
};

}  // namespace softarm
