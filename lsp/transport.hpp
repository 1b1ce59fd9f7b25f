// JSON-RPC over a byte stream, framed as the LSP base protocol says:
// `Content-Length: N\r\n` (other headers allowed), a blank line, N bytes.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace marie::lsp {

// Messages larger than this are refused and their bytes skipped in chunks,
// never held whole, so that a bogus length cannot make the server allocate
// without bound (docs/lsp.md, "Limits"). It is half the largest source.
inline constexpr std::size_t kMaxMessageBytes = std::size_t{16} << 20;

// Reads framed messages from a source of bytes.
class MessageReader {
 public:
  // `readSome` fills up to `size` bytes and returns how many it read; 0 is the
  // end of the stream, a negative value an error (taken as the end).
  using ReadSome = std::function<long(char* buffer, std::size_t size)>;
  explicit MessageReader(ReadSome readSome) : readSome_(std::move(readSome)) {}

  enum class Status { Message, BadHeader, TooLarge, End };
  // The next message's body. BadHeader: a header block without a usable
  // Content-Length; TooLarge: a Content-Length over kMaxMessageBytes, whose
  // body is skipped as it arrives. `error` says why, and reading can go on.
  Status next(std::string& body, std::string& error);

  // Whether a complete message is already buffered (no read would be needed).
  bool hasCompleteMessage() const;

 private:
  bool fill();  // reads more bytes; false at the end of the stream

  ReadSome readSome_;
  std::string buffer_;
  std::size_t skip_ = 0;  // body bytes of a refused message still to discard
  bool ended_ = false;
};

// `body` with its Content-Length header.
std::string frameMessage(const std::string& body);

}  // namespace marie::lsp
