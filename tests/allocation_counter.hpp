#pragma once
// Counts heap allocations on this thread while an AllocationCounter is alive: every call of the
// C allocator (malloc and its family, which operator new and Eigen both use), counted by
// allocation_counter.cpp (one per test binary).

#include <cstddef>

namespace retarget::test {

std::size_t& allocationCount();
bool& countingAllocations();

class AllocationCounter {
 public:
  AllocationCounter() : start_(allocationCount()) { countingAllocations() = true; }
  ~AllocationCounter() { countingAllocations() = false; }
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  std::size_t count() const { return allocationCount() - start_; }

 private:
  std::size_t start_;
};

}  // namespace retarget::test
