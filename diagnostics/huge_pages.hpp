// Large buffers in huge pages: a buffer of megabytes (the source text of a
// large plan, the checker's node and literal vectors) costs one page fault per
// 2 MB instead of one per 4 KB, where the system gives huge pages on request
// (docs/performance.md, "Page faults and the line index").
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include <sys/mman.h>
#include <unistd.h>

namespace marie {

inline constexpr std::size_t kHugePageBytes = std::size_t{2} << 20;

// Asks for huge pages for the whole 2 MB pages inside [data, data + bytes).
// Only advice: where huge pages are off, nothing changes.
inline void adviseHugePages(void* data, std::size_t bytes) {
  auto first = reinterpret_cast<std::uintptr_t>(data);
  std::uintptr_t begin = (first + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
  std::uintptr_t end = (first + bytes) & ~(kHugePageBytes - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
}

// Memory for `bytes`, aligned on 2 MB and advised as huge pages. A last
// piece of less than 1 MB stays in small pages, so that no more than 1 MB is
// resident that is not used. From malloc, which maps a block this large on
// its own and, as for any other block, sets its thresholds from it when it is
// freed: a program that makes such buffers again and again gets them from
// the heap it kept, already resident.
inline std::size_t largeBufferLength(std::size_t bytes) {
  std::size_t whole = bytes & ~(kHugePageBytes - 1);
  std::size_t rest = bytes - whole;
  return rest >= kHugePageBytes / 2 ? whole + kHugePageBytes : bytes;
}

inline void* allocateLargeBuffer(std::size_t bytes) {
  std::size_t length = largeBufferLength(bytes);
  void* data = nullptr;
  if (posix_memalign(&data, kHugePageBytes, length) != 0) throw std::bad_alloc();
  adviseHugePages(data, length);
  return data;
}

inline void freeLargeBuffer(void* data) {
  std::free(data);
}

// Gives back to the system the whole pages of a large buffer of `bytes`
// (allocateLargeBuffer) past its first `used` bytes. A buffer made for more
// than it came to hold keeps resident only what it holds, also where that
// ends inside a huge page, which its first touch made resident whole.
inline void releaseUnusedPages(void* data, std::size_t used, std::size_t bytes) {
  if (bytes < kHugePageBytes || used >= bytes) return;  // not a large buffer, or full
  static const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  auto first = reinterpret_cast<std::uintptr_t>(data);
  std::uintptr_t begin = (first + used + page - 1) & ~(page - 1);
  std::uintptr_t end = (first + bytes) & ~(page - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_DONTNEED);
}

// A vector's allocator that puts arrays of 2 MB or more in huge pages
// (allocateLargeBuffer).
template <typename T>
struct LargeBufferAllocator {
  using value_type = T;

  LargeBufferAllocator() = default;
  template <typename U>
  LargeBufferAllocator(const LargeBufferAllocator<U>&) {}

  T* allocate(std::size_t n) {
    if (n * sizeof(T) >= kHugePageBytes) return static_cast<T*>(allocateLargeBuffer(n * sizeof(T)));
    return std::allocator<T>().allocate(n);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) >= kHugePageBytes)
      freeLargeBuffer(p);
    else
      std::allocator<T>().deallocate(p, n);
  }
  template <typename U>
  bool operator==(const LargeBufferAllocator<U>&) const {
    return true;
  }
};

// A vector whose large arrays are in huge pages.
template <typename T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

// releaseUnusedPages for the buffer of a vector past its size: its capacity
// and the rest of the huge page its allocator rounded that up to
// (largeBufferLength). What it gives back is zero when touched again.
template <typename T>
void releaseUnusedCapacity(LargeVector<T>& vector) {
  std::size_t bytes = vector.capacity() * sizeof(T);
  if (bytes < kHugePageBytes) return;  // not a large buffer
  releaseUnusedPages(vector.data(), vector.size() * sizeof(T), largeBufferLength(bytes));
}

}  // namespace marie
