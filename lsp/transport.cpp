// The LSP base protocol's framing.
#include "lsp/transport.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <string>

namespace marie::lsp {

namespace {

// The end of the header block in `buffer` (the index after "\r\n\r\n"), or npos.
std::size_t headerEnd(const std::string& buffer) {
  std::size_t at = buffer.find("\r\n\r\n");
  return at == std::string::npos ? at : at + 4;
}

bool equalsIgnoringCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
}

// The Content-Length of a header block, or -1 when there is none usable.
long long contentLength(std::string_view headers, std::string& error) {
  long long length = -1;
  while (!headers.empty()) {
    std::size_t eol = headers.find("\r\n");
    std::string_view line = headers.substr(0, eol);
    headers = eol == std::string_view::npos ? std::string_view{} : headers.substr(eol + 2);
    if (line.empty()) continue;
    std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      error = "a header line without `:`";
      return -1;
    }
    std::string_view name = line.substr(0, colon);
    std::string_view value = line.substr(colon + 1);
    while (!value.empty() && (value.front() == ' ' || value.front() == '\t'))
      value.remove_prefix(1);
    while (!value.empty() && (value.back() == ' ' || value.back() == '\t')) value.remove_suffix(1);
    if (!equalsIgnoringCase(name, "Content-Length")) continue;
    long long parsed = 0;
    auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), parsed);
    if (ec != std::errc{} || end != value.data() + value.size() || parsed < 0) {
      error = "a Content-Length that is not a number";
      return -1;
    }
    length = parsed;
  }
  if (length < 0 && error.empty()) error = "a header without Content-Length";
  return length;
}

}  // namespace

bool MessageReader::fill() {
  if (ended_) return false;
  char chunk[65536];
  long got = readSome_(chunk, sizeof chunk);
  if (got <= 0) {
    ended_ = true;
    return false;
  }
  buffer_.append(chunk, static_cast<std::size_t>(got));
  return true;
}

MessageReader::Status MessageReader::next(std::string& body, std::string& error) {
  error.clear();
  for (;;) {
    if (skip_ > 0) {
      std::size_t drop = std::min(skip_, buffer_.size());
      buffer_.erase(0, drop);
      skip_ -= drop;
      if (skip_ > 0 && !fill()) return Status::End;
      continue;
    }
    std::size_t end = headerEnd(buffer_);
    if (end == std::string::npos) {
      // A header block never needs this much: the stream is not LSP framing.
      if (buffer_.size() > 65536) {
        buffer_.clear();
        error = "a header block that does not end";
        return Status::BadHeader;
      }
      if (!fill()) return Status::End;
      continue;
    }
    long long length = contentLength(std::string_view(buffer_).substr(0, end), error);
    if (length < 0) {
      buffer_.erase(0, end);
      return Status::BadHeader;
    }
    if (static_cast<unsigned long long>(length) > kMaxMessageBytes) {
      buffer_.erase(0, end);
      skip_ = static_cast<std::size_t>(length);
      error = "a message of " + std::to_string(length) + " bytes, more than the limit of " +
              std::to_string(kMaxMessageBytes >> 20) + " MB; it is skipped";
      return Status::TooLarge;
    }
    while (buffer_.size() < end + static_cast<std::size_t>(length)) {
      if (!fill()) return Status::End;
    }
    body.assign(buffer_, end, static_cast<std::size_t>(length));
    buffer_.erase(0, end + static_cast<std::size_t>(length));
    return Status::Message;
  }
}

bool MessageReader::hasCompleteMessage() const {
  std::size_t end = headerEnd(buffer_);
  if (end == std::string::npos) return false;
  std::string error;
  long long length = contentLength(std::string_view(buffer_).substr(0, end), error);
  return length < 0 || buffer_.size() >= end + static_cast<std::size_t>(length);
}

std::string frameMessage(const std::string& body) {
  return "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

}  // namespace marie::lsp
