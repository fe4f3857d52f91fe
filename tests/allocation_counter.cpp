#include "allocation_counter.hpp"

#include <cstdlib>
#include <new>

namespace retarget::test {
std::size_t& allocationCount() {
  static thread_local std::size_t count = 0;
  return count;
}
bool& countingAllocations() {
  static thread_local bool on = false;
  return on;
}
}  // namespace retarget::test

namespace {
void* allocate(std::size_t size) {
  if (retarget::test::countingAllocations()) ++retarget::test::allocationCount();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) {
  return allocate(size);
}
void* operator new[](std::size_t size) {
  return allocate(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
