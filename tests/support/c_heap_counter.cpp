// Counts the C heap too (malloc and friends, which C libraries such as LCM
// and GLib call), for the tests that prove a whole cycle through such a
// library allocates nothing. Linked only into those test programs: it
// interposes the C allocation functions, forwarding to glibc's own, and
// adds each call made while counting to allocation_counter's count.
// AddressSanitizer replaces these functions itself, so under it only
// operator new is counted (the sanitizer job still checks memory errors).
#include "support/allocation_counter.hpp"

#include <cerrno>
#include <cstddef>

#include "support/sanitizers.hpp"

#if !GPMPC_TEST_UNDER_ASAN

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);

void* malloc(std::size_t size) {
  gpmpc::test::count_c_allocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  gpmpc::test::count_c_allocation();
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  gpmpc::test::count_c_allocation();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  gpmpc::test::count_c_allocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  gpmpc::test::count_c_allocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  gpmpc::test::count_c_allocation();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}

#endif
