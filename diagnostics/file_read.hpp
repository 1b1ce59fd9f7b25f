// Reading a whole file that a user named (a source, a map, an IR file, a
// shard): only a regular file, and only up to a size limit, so that a FIFO
// cannot block a tool and a device such as /dev/zero cannot fill the memory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace marie {

struct FileRead {
  enum class Status : std::uint8_t { Ok, CannotOpen, Directory, NotRegular, TooLarge, ReadError };
  Status status = Status::CannotOpen;
  std::string text;         // Ok: the whole file
  std::uintmax_t size = 0;  // TooLarge: the file's size as far as it was seen
  std::string systemError;  // CannotOpen, ReadError: what the system said

  bool ok() const { return status == Status::Ok; }
  // Why the file was not read, to follow "cannot read `PATH`: ": such as
  // "it is not a regular file" or "it is larger than the limit of 64 MB".
  std::string why(std::size_t limit) const;
};

// Reads `path` whole if it is a regular file of at most `limit` bytes. It is
// opened without blocking and checked before a byte is read; a file that
// grows past the limit while it is read is TooLarge all the same.
FileRead readBoundedFile(const std::string& path, std::size_t limit);

// `limit` in words: "64 MB" for 64 << 20 bytes, "1500 bytes" when not whole MB.
std::string describeByteLimit(std::size_t limit);

}  // namespace marie
