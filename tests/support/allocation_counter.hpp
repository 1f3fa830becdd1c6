// Counts heap allocations made by the calling thread while a guard is alive,
// to prove that a real-time call allocates nothing. The test binaries replace
// the global operator new/delete (allocation_counter.cpp); under
// EIGEN_RUNTIME_NO_MALLOC the guard also makes Eigen assert on any malloc.
//
// Guard only the call under test and assert afterwards: Catch2's own macros
// allocate.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace gpmpc::test {

// Allocations counted on this thread since the last reset.
std::int64_t allocation_count() noexcept;
void start_counting_allocations() noexcept;
void stop_counting_allocations() noexcept;
// For c_heap_counter.cpp: one C-heap allocation on this thread.
void count_c_allocation() noexcept;

class NoAllocationGuard {
 public:
  NoAllocationGuard() noexcept {
    start_counting_allocations();
#ifdef EIGEN_RUNTIME_NO_MALLOC
    Eigen::internal::set_is_malloc_allowed(false);
#endif
  }
  ~NoAllocationGuard() { stop(); }
  NoAllocationGuard(const NoAllocationGuard&) = delete;
  NoAllocationGuard& operator=(const NoAllocationGuard&) = delete;

  // Ends counting early; returns the number of allocations seen.
  std::int64_t stop() noexcept {
    if (active_) {
#ifdef EIGEN_RUNTIME_NO_MALLOC
      Eigen::internal::set_is_malloc_allowed(true);
#endif
      stop_counting_allocations();
      active_ = false;
    }
    return allocation_count();
  }

 private:
  bool active_ = true;
};

}  // namespace gpmpc::test
