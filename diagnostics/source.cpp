#include "diagnostics/source.hpp"

#include <algorithm>
#include <cstring>

namespace marie {

FileId SourceManager::add(std::string path, std::string text) {
  SourceFile file{std::move(path), std::move(text), {0}};
  const char* begin = file.text.data();
  const char* end = begin + file.text.size();
  for (const char* p = begin; (p = static_cast<const char*>(std::memchr(p, '\n', end - p)));) {
    ++p;
    file.lineStarts.push_back(static_cast<std::uint32_t>(p - begin));
  }
  files_.push_back(std::move(file));
  return static_cast<FileId>(files_.size() - 1);
}

LineColumn SourceManager::lineColumn(FileId id, std::uint32_t offset) const {
  const auto& starts = files_[id].lineStarts;
  auto after = std::upper_bound(starts.begin(), starts.end(), offset);
  auto line = static_cast<std::uint32_t>(after - starts.begin());
  return {line, offset - starts[line - 1] + 1};
}

std::string_view SourceManager::lineText(FileId id, std::uint32_t line) const {
  const auto& file = files_[id];
  if (line == 0 || line > file.lineStarts.size()) return {};
  std::uint32_t begin = file.lineStarts[line - 1];
  std::uint32_t end = line < file.lineStarts.size() ? file.lineStarts[line] - 1
                                                    : static_cast<std::uint32_t>(file.text.size());
  if (end > begin && file.text[end - 1] == '\r') --end;
  return std::string_view(file.text).substr(begin, end - begin);
}

std::string_view SourceManager::text(Span span) const {
  if (!span.valid()) return {};
  return std::string_view(files_[span.file].text).substr(span.begin, span.end - span.begin);
}

}  // namespace marie
