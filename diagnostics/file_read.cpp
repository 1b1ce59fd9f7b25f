#include "diagnostics/file_read.hpp"
#include "diagnostics/huge_pages.hpp"
#include "diagnostics/unique_fd.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace marie {

std::string describeByteLimit(std::size_t limit) {
  constexpr std::size_t kMB = std::size_t{1} << 20;
  if (limit >= kMB && limit % kMB == 0) return std::to_string(limit / kMB) + " MB";
  return std::to_string(limit) + " bytes";
}

std::string FileRead::why(std::size_t limit) const {
  switch (status) {
    case Status::Ok:
      return "";
    case Status::CannotOpen:
      return systemError;
    case Status::Directory:
      return "it is a directory";
    case Status::NotRegular:
      return "it is not a regular file";
    case Status::TooLarge:
      return "it is larger than the limit of " + describeByteLimit(limit);
    case Status::ReadError:
      return "a read error: " + systemError;
  }
  return "";
}

FileRead readBoundedFile(const std::string& path, std::size_t limit) {
  FileRead result;
  // O_NONBLOCK: opening a FIFO that no one writes to returns at once instead
  // of waiting for a writer; fstat then refuses it.
  UniqueFd fd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY));
  if (fd.fd() < 0) {
    result.status = errno == EISDIR ? FileRead::Status::Directory : FileRead::Status::CannotOpen;
    result.systemError = std::strerror(errno);
    return result;
  }
  struct stat info {};
  if (::fstat(fd.fd(), &info) != 0) {
    result.systemError = std::strerror(errno);
    return result;
  }
  if (S_ISDIR(info.st_mode)) {
    result.status = FileRead::Status::Directory;
    return result;
  }
  if (!S_ISREG(info.st_mode)) {
    result.status = FileRead::Status::NotRegular;
    return result;
  }
  if (static_cast<std::uintmax_t>(info.st_size) > limit) {
    result.status = FileRead::Status::TooLarge;
    result.size = static_cast<std::uintmax_t>(info.st_size);
    return result;
  }
  // Up to one byte past the limit, so that a file that grew is seen as such
  // without reading all of it.
  constexpr std::size_t kBlock = 64 * 1024;
  std::string text;
  // Room for the last read too, which finds the end: without it the string
  // would double its capacity for those few bytes.
  text.reserve(static_cast<std::size_t>(info.st_size) + kBlock);
  // A large file's text is read once and kept: one page fault per 2 MB.
  adviseHugePages(text.data(), text.capacity());
  for (;;) {
    std::size_t had = text.size();
    std::size_t want = std::min(kBlock, limit + 1 - had);
    text.resize(had + want);
    ssize_t got = ::read(fd.fd(), text.data() + had, want);
    if (got < 0 && errno == EINTR) {
      text.resize(had);
      continue;
    }
    if (got < 0) {
      result.status = FileRead::Status::ReadError;
      result.systemError = std::strerror(errno);
      return result;
    }
    text.resize(had + static_cast<std::size_t>(got));
    if (got == 0) break;
    if (text.size() > limit) {
      result.status = FileRead::Status::TooLarge;
      result.size = text.size();
      return result;
    }
  }
  result.status = FileRead::Status::Ok;
  result.text = std::move(text);
  return result;
}

}  // namespace marie
