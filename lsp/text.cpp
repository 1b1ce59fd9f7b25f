// LSP positions against byte offsets, document edits and file URIs.
#include "lsp/text.hpp"

#include <algorithm>
#include <cstring>

namespace marie::lsp {

LineIndex::LineIndex(std::string_view text) : text_(text) {
  starts_.push_back(0);
  // Breaks are found with memchr, many bytes a step; the next `\r` (alone,
  // or before a `\n`) is looked up again only once it is passed.
  const char* data = text.data();
  const std::size_t size = text.size();
  auto next = [&](char c, std::size_t from) {
    const void* at = from < size ? std::memchr(data + from, c, size - from) : nullptr;
    return at ? static_cast<std::size_t>(static_cast<const char*>(at) - data) : size;
  };
  std::size_t lf = next('\n', 0), cr = next('\r', 0);
  for (;;) {
    std::size_t i = std::min(lf, cr);
    if (i >= size) break;
    if (i == cr && i + 1 < size && data[i + 1] == '\n') ++i;
    starts_.push_back(static_cast<std::uint32_t>(i + 1));
    if (lf <= i) lf = next('\n', i + 1);
    if (cr <= i) cr = next('\r', i + 1);
  }
}

std::uint32_t utf8Length(unsigned char lead) {
  if (lead < 0x80) return 1;
  if ((lead & 0xe0) == 0xc0) return 2;
  if ((lead & 0xf0) == 0xe0) return 3;
  if ((lead & 0xf8) == 0xf0) return 4;
  return 1;  // a continuation or invalid byte stands for itself
}

std::uint32_t utf16Units(std::uint32_t utf8Bytes) {
  return utf8Bytes == 4 ? 2 : 1;
}

std::uint32_t LineIndex::lineEnd(std::uint32_t line) const {
  std::uint32_t end =
      line + 1 < starts_.size() ? starts_[line + 1] : static_cast<std::uint32_t>(text_.size());
  while (end > starts_[line] && (text_[end - 1] == '\n' || text_[end - 1] == '\r')) --end;
  return end;
}

Position LineIndex::position(std::uint32_t offset) const {
  offset = std::min<std::uint32_t>(offset, static_cast<std::uint32_t>(text_.size()));
  auto after = std::upper_bound(starts_.begin(), starts_.end(), offset);
  std::uint32_t line = static_cast<std::uint32_t>(after - starts_.begin()) - 1;
  std::uint32_t end = std::min(offset, lineEnd(line));
  std::uint32_t units = 0;
  for (std::uint32_t i = starts_[line]; i < end;) {
    std::uint32_t bytes = utf8Length(static_cast<unsigned char>(text_[i]));
    if (i + bytes > end) break;  // `offset` is inside this character
    units += utf16Units(bytes);
    i += bytes;
  }
  return {line, units};
}

std::uint32_t LineIndex::offset(Position position) const {
  if (position.line >= starts_.size()) return static_cast<std::uint32_t>(text_.size());
  std::uint32_t i = starts_[position.line];
  std::uint32_t end = lineEnd(position.line);
  std::uint32_t units = 0;
  while (i < end && units < position.character) {
    std::uint32_t bytes = std::min(utf8Length(static_cast<unsigned char>(text_[i])), end - i);
    // A position between the two halves of a surrogate pair means the character.
    units += utf16Units(bytes);
    i += bytes;
  }
  return i;
}

void applyEdit(std::string& text, const Range& range, std::string_view replacement) {
  LineIndex index(text);
  std::uint32_t begin = index.offset(range.start);
  std::uint32_t end = std::max(begin, index.offset(range.end));
  text.replace(begin, end - begin, replacement);
}

namespace {

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::optional<std::string> uriToPath(std::string_view uri) {
  constexpr std::string_view scheme = "file://";
  if (uri.substr(0, scheme.size()) != scheme) return std::nullopt;
  std::string_view rest = uri.substr(scheme.size());
  // `file://host/path`: only the local host (empty or `localhost`) is ours.
  std::size_t slash = rest.find('/');
  if (slash == std::string_view::npos) return std::nullopt;
  std::string_view host = rest.substr(0, slash);
  if (!host.empty() && host != "localhost") return std::nullopt;
  rest = rest.substr(slash);
  std::string path;
  for (std::size_t i = 0; i < rest.size(); ++i) {
    if (rest[i] == '%' && i + 2 < rest.size() && hexValue(rest[i + 1]) >= 0 &&
        hexValue(rest[i + 2]) >= 0) {
      path += static_cast<char>(hexValue(rest[i + 1]) * 16 + hexValue(rest[i + 2]));
      i += 2;
    } else if (rest[i] == '?' || rest[i] == '#') {
      break;
    } else {
      path += rest[i];
    }
  }
  return path;
}

std::string pathToUri(std::string_view path) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string uri = "file://";
  for (unsigned char c : path) {
    bool plain = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                 c == '/' || c == '-' || c == '_' || c == '.' || c == '~';
    if (plain) {
      uri += static_cast<char>(c);
    } else {
      uri += '%';
      uri += kHex[c >> 4];
      uri += kHex[c & 15];
    }
  }
  return uri;
}

}  // namespace marie::lsp
