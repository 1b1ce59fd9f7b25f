// Source files held in memory, and spans into them. Line and column are
// computed only when a diagnostic is rendered.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace marie {

using FileId = std::uint32_t;
inline constexpr FileId kNoFile = 0xffffffffu;

// A half-open byte range [begin, end) in one source file.
struct Span {
  FileId file = kNoFile;
  std::uint32_t begin = 0;
  std::uint32_t end = 0;

  bool valid() const { return file != kNoFile; }
  friend bool operator==(const Span&, const Span&) = default;
};

// 1-based line and column; the column counts bytes, like clang and gcc.
struct LineColumn {
  std::uint32_t line = 1;
  std::uint32_t column = 1;
};

struct SourceFile {
  SourceFile(std::string path, std::string text) : path(std::move(path)), text(std::move(text)) {}
  // A copy makes its own line index when it needs one.
  SourceFile(const SourceFile& other) : path(other.path), text(other.text) {}
  SourceFile& operator=(const SourceFile& other) {
    path = other.path;
    text = other.text;
    lineStarts_.clear();
    indexed_.store(false, std::memory_order_relaxed);
    return *this;
  }

  std::string path;  // as the user named it, or as an import resolved it
  std::string text;

 private:
  friend class SourceManager;
  // The byte offset of each line's first byte, made when a line or column is
  // first asked for: a file that checks cleanly never needs it. Callers may
  // ask from several threads.
  mutable std::vector<std::uint32_t> lineStarts_;
  mutable std::atomic<bool> indexed_{false};
  mutable std::mutex indexing_;
};

class SourceManager {
 public:
  FileId add(std::string path, std::string text);
  const SourceFile& file(FileId id) const { return files_[id]; }
  std::size_t size() const { return files_.size(); }

  LineColumn lineColumn(FileId id, std::uint32_t offset) const;
  // The text of line `line` (1-based) without its line break.
  std::string_view lineText(FileId id, std::uint32_t line) const;
  std::string_view text(Span span) const;

 private:
  const std::vector<std::uint32_t>& lineStarts(const SourceFile& file) const;

  // A deque: adding a file moves no other, so views of a file's text (the
  // syntax trees' names) stay valid while the manager lives.
  std::deque<SourceFile> files_;
};

}  // namespace marie
