#include "grammar/ast.hpp"

#include <algorithm>

namespace marie::ast {

namespace {
// Blocks start small, for the many small files of a program, and double up to
// a size where one more block costs nothing measurable.
constexpr std::size_t kFirstBlock = 4u << 10;
constexpr std::size_t kLargestBlock = 1u << 20;
}  // namespace

void* Arena::allocateInNewBlock(std::size_t bytes, std::size_t align) {
  std::size_t size = blocks_.empty() ? kFirstBlock : std::min(kLargestBlock, 2 * lastBlock_);
  lastBlock_ = size;
  size = std::max(size, bytes + align);
  blocks_.emplace_back(new std::byte[size]);
  next_ = blocks_.back().get();
  left_ = size;
  reserved_ += size;
  return allocate(bytes, align);
}

}  // namespace marie::ast
