#include "grammar/ast.hpp"

#include <algorithm>
#include <new>

#include "diagnostics/huge_pages.hpp"

namespace marie::ast {

namespace {
// Blocks start small, for the many small files of a program, and double up to
// a size where one more block costs nothing measurable.
constexpr std::size_t kFirstBlock = 4u << 10;
constexpr std::size_t kLargestBlock = 8u << 20;

}  // namespace

// From this size on, a block is aligned to a huge page and advised as huge
// pages (diagnostics/huge_pages.hpp): the tree of a large file then costs one
// page fault per 2 MB instead of one per 4 KB, and those faults were a
// quarter of the time of checking it.
Arena::Block::Block(std::size_t size)
    : data_(size >= kHugePageBytes ? static_cast<std::byte*>(allocateLargeBuffer(size))
                                   : new std::byte[size]),
      size_(size) {}

Arena::Block::~Block() {
  if (data_ == nullptr) return;
  if (size_ >= kHugePageBytes)
    freeLargeBuffer(data_);
  else
    delete[] data_;
}

void* Arena::allocateInNewBlock(std::size_t bytes, std::size_t align) {
  std::size_t size = blocks_.empty() ? kFirstBlock : std::min(kLargestBlock, 2 * lastBlock_);
  lastBlock_ = size;
  size = std::max(size, bytes + align);
  if (size >= kHugePageBytes) size = (size + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
  blocks_.emplace_back(size);
  next_ = blocks_.back().data();
  left_ = size;
  reserved_ += size;
  return allocate(bytes, align);
}

void Arena::releaseUnusedTail() {
  if (blocks_.empty() || blocks_.back().size() < kHugePageBytes) return;
  const Block& last = blocks_.back();
  releaseUnusedPages(last.data(), static_cast<std::size_t>(next_ - last.data()), last.size());
}

}  // namespace marie::ast
