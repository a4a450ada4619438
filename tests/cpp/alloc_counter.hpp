// Heap-allocation counting for the real-time tests ("no allocation in the tick
// after construction").
//
// alloc_counter.cpp replaces the global operator new/delete (every C++17 form)
// and, with glibc, also interposes the C malloc family, because Eigen's dynamic
// matrices allocate through std::malloc rather than operator new: a counter on
// operator new alone would miss exactly the temporaries these tests look for.
// Counts are per thread, so a scope measures only the code it runs.
//
//   softarm::testing::AllocationCounter counter;
//   estimator.ingest(frame);
//   EXPECT_EQ(counter.allocations(), 0u);
#pragma once

#include <cstdint>

namespace softarm::testing {

struct AllocationStats {
  uint64_t allocations = 0;    // operator new (any form), malloc, calloc, realloc, aligned
  uint64_t deallocations = 0;  // operator delete (any form) and free of a non-null pointer
  uint64_t bytes = 0;          // bytes requested by the allocations
};

// Totals of the calling thread since it started.
AllocationStats threadAllocationStats();

// What the calling thread allocated since this object was constructed.
class AllocationCounter {
 public:
  AllocationCounter() : start_(threadAllocationStats()) {}
  uint64_t allocations() const { return threadAllocationStats().allocations - start_.allocations; }
  uint64_t deallocations() const {
    return threadAllocationStats().deallocations - start_.deallocations;
  }
  uint64_t bytes() const { return threadAllocationStats().bytes - start_.bytes; }

 private:
  AllocationStats start_;
};

}  // namespace softarm::testing
