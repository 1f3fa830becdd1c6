// Writes every page of working memory once, at set-up, so that the control
// step never takes a page fault on it.
//
// Zeroing does not do this. GCC fuses an allocation and the setZero() that
// follows it into calloc, and glibc's calloc hands large blocks back as
// fresh mmap()ed pages, known to be zero, without writing them: the pages
// are mapped when the solver first writes them, on the first control step.
// The same holds for the fixed-capacity Eigen vectors inside a large
// object, which nothing initialises. On the 2-core VM this cost the first
// solve of the WAM's QP 214 minor faults and 3.2 ms (qp/README.md).
#pragma once

#include <cstddef>

#include <Eigen/Core>

namespace gpmpc::core {

inline constexpr std::size_t kPageBytes = 4096;

// Reads and writes back one byte per page of [data, data + bytes): volatile,
// so that the compiler keeps the stores although they change nothing.
inline void prefault(void* data, std::size_t bytes) noexcept {
  if (data == nullptr || bytes == 0) return;
  auto* p = static_cast<volatile unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; i += kPageBytes) p[i] = p[i];
  p[bytes - 1] = p[bytes - 1];
}

template <typename Derived>
void prefault(Eigen::PlainObjectBase<Derived>& m) noexcept {
  prefault(m.data(), static_cast<std::size_t>(m.size()) * sizeof(typename Derived::Scalar));
}

}  // namespace gpmpc::core
