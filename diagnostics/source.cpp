#include "diagnostics/source.hpp"

#include <algorithm>
#include <cstring>

namespace marie {

FileId SourceManager::add(std::string path, std::string text) {
  files_.emplace_back(std::move(path), std::move(text));
  return static_cast<FileId>(files_.size() - 1);
}

const std::vector<std::uint32_t>& SourceManager::lineStarts(const SourceFile& file) const {
  if (file.indexed_.load(std::memory_order_acquire)) return file.lineStarts_;
  std::lock_guard lock(file.indexing_);
  if (!file.indexed_.load(std::memory_order_relaxed)) {
    const char* begin = file.text.data();
    const char* end = begin + file.text.size();
    file.lineStarts_.assign(1, 0);
    for (const char* p = begin; (p = static_cast<const char*>(std::memchr(p, '\n', end - p)));) {
      ++p;
      file.lineStarts_.push_back(static_cast<std::uint32_t>(p - begin));
    }
    file.indexed_.store(true, std::memory_order_release);
  }
  return file.lineStarts_;
}

LineColumn SourceManager::lineColumn(FileId id, std::uint32_t offset) const {
  const auto& starts = lineStarts(files_[id]);
  auto after = std::upper_bound(starts.begin(), starts.end(), offset);
  auto line = static_cast<std::uint32_t>(after - starts.begin());
  return {line, offset - starts[line - 1] + 1};
}

std::string_view SourceManager::lineText(FileId id, std::uint32_t line) const {
  const auto& file = files_[id];
  const auto& starts = lineStarts(file);
  if (line == 0 || line > starts.size()) return {};
  std::uint32_t begin = starts[line - 1];
  std::uint32_t end =
      line < starts.size() ? starts[line] - 1 : static_cast<std::uint32_t>(file.text.size());
  if (end > begin && file.text[end - 1] == '\r') --end;
  return std::string_view(file.text).substr(begin, end - begin);
}

std::string_view SourceManager::text(Span span) const {
  if (!span.valid()) return {};
  return std::string_view(files_[span.file].text).substr(span.begin, span.end - span.begin);
}

}  // namespace marie
