// Text as the language server sees it: LSP positions (0-based line, UTF-16
// code units) against byte offsets, edits of open documents, and file URIs.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace marie::lsp {

struct Position {
  std::uint32_t line = 0;
  std::uint32_t character = 0;  // UTF-16 code units from the line's start
  friend bool operator==(const Position&, const Position&) = default;
};

struct Range {
  Position start;
  Position end;
  friend bool operator==(const Range&, const Range&) = default;
};

// Line starts of one text, for converting between byte offsets and positions.
// Lines end at "\n", "\r\n" or a lone "\r", as the protocol says.
class LineIndex {
 public:
  explicit LineIndex(std::string_view text);

  // The position of byte `offset` (clamped to the text). An offset inside a
  // multi-byte character maps to that character's start.
  Position position(std::uint32_t offset) const;
  // The byte offset of `position`; a line past the end gives the text's end, a
  // character past the line's end gives the line's end (before its break).
  std::uint32_t offset(Position position) const;
  Range range(std::uint32_t begin, std::uint32_t end) const {
    return {position(begin), position(end)};
  }
  std::uint32_t lineCount() const { return static_cast<std::uint32_t>(starts_.size()); }

 private:
  std::uint32_t lineEnd(std::uint32_t line) const;  // before the line break

  std::string_view text_;
  std::vector<std::uint32_t> starts_;
};

// Bytes of one UTF-8 sequence starting with `lead` (1 for a stray byte), and
// the UTF-16 units it takes.
std::uint32_t utf8Length(unsigned char lead);
std::uint32_t utf16Units(std::uint32_t utf8Bytes);

// Replaces `range` of `text` by `replacement` (an incremental didChange).
void applyEdit(std::string& text, const Range& range, std::string_view replacement);

// `file:///a%20b/c.plan` <-> `/a b/c.plan`. Other schemes have no path.
std::optional<std::string> uriToPath(std::string_view uri);
std::string pathToUri(std::string_view path);

}  // namespace marie::lsp
