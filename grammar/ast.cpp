#include "grammar/ast.hpp"

#include <algorithm>
#include <new>

#include <sys/mman.h>

namespace marie::ast {

namespace {
// Blocks start small, for the many small files of a program, and double up to
// a size where one more block costs nothing measurable.
constexpr std::size_t kFirstBlock = 4u << 10;
constexpr std::size_t kLargestBlock = 8u << 20;

// From this size on, a block is mapped on its own, aligned to a huge page and
// marked for huge pages: the tree of a large file then costs one page fault
// per 2 MB instead of one per 4 KB, and those faults were a quarter of the
// time of checking it.
constexpr std::size_t kHugePage = 2u << 20;

std::byte* mapHugeBlock(std::size_t size) {
  std::size_t length = size + kHugePage;
  void* mapped = mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (mapped == MAP_FAILED) throw std::bad_alloc();
  auto first = reinterpret_cast<std::uintptr_t>(mapped);
  std::uintptr_t aligned = (first + kHugePage - 1) & ~(kHugePage - 1);
  std::uintptr_t used = aligned + size, end = first + length;
  if (aligned > first) munmap(mapped, aligned - first);
  if (end > used) munmap(reinterpret_cast<void*>(used), end - used);
  // Only advice: where huge pages are off, the block works as any other.
  madvise(reinterpret_cast<void*>(aligned), size, MADV_HUGEPAGE);
  return reinterpret_cast<std::byte*>(aligned);
}
}  // namespace

Arena::Block::Block(std::size_t size)
    : data_(size >= kHugePage ? mapHugeBlock(size) : new std::byte[size]), size_(size) {}

Arena::Block::~Block() {
  if (data_ == nullptr) return;
  if (size_ >= kHugePage)
    munmap(data_, size_);
  else
    delete[] data_;
}

void* Arena::allocateInNewBlock(std::size_t bytes, std::size_t align) {
  std::size_t size = blocks_.empty() ? kFirstBlock : std::min(kLargestBlock, 2 * lastBlock_);
  lastBlock_ = size;
  size = std::max(size, bytes + align);
  if (size >= kHugePage) size = (size + kHugePage - 1) & ~(kHugePage - 1);
  blocks_.emplace_back(size);
  next_ = blocks_.back().data();
  left_ = size;
  reserved_ += size;
  return allocate(bytes, align);
}

}  // namespace marie::ast
