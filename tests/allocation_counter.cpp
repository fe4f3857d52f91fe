#include "allocation_counter.hpp"

#include <cerrno>
#include <cstdlib>

// Counted where every heap allocation ends up, the C allocator: operator new calls malloc, and
// Eigen allocates its dynamic matrices with malloc directly, so a counter of operator new alone
// would miss a temporary matrix in the step.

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
void countOne() {
  if (retarget::test::countingAllocations()) ++retarget::test::allocationCount();
}
}  // namespace

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RETARGET_TEST_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define RETARGET_TEST_ASAN 1
#endif

#ifdef RETARGET_TEST_ASAN
// AddressSanitizer owns malloc: its allocator calls a hook on every allocation.
#include <sanitizer/allocator_interface.h>
namespace {
void onMalloc(const volatile void*, std::size_t) {
  countOne();
}
void onFree(const volatile void*) {}
[[maybe_unused]] const int hooksInstalled =
    __sanitizer_install_malloc_and_free_hooks(onMalloc, onFree);
}  // namespace
#else
// glibc: the executable's malloc family takes precedence over the C library's for every
// library in the process; each counts, then calls glibc's own.
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) {
  countOne();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  countOne();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  countOne();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  countOne();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  countOne();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  countOne();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}
#endif
