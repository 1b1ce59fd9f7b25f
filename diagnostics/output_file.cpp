#include "diagnostics/output_file.hpp"

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>

#include <fcntl.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

namespace marie {
namespace {

// Holds back, on the calling thread, the signals that end a process from a
// terminal, a service manager or a file-size limit while a temporary file
// exists or a file is being rewritten in place: one that arrives meanwhile
// acts once the file is complete (renamed or put back) and the temporary gone.
class HoldSignals {
 public:
  HoldSignals() {
    sigset_t held;
    sigemptyset(&held);
    for (int signal : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGXFSZ}) sigaddset(&held, signal);
    pthread_sigmask(SIG_BLOCK, &held, &previous_);
  }
  ~HoldSignals() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  HoldSignals(const HoldSignals&) = delete;
  HoldSignals& operator=(const HoldSignals&) = delete;

 private:
  sigset_t previous_;
};

std::string folderOf(const std::string& path) {
  std::string folder = std::filesystem::path(path).parent_path().string();
  return folder.empty() ? "." : folder;
}

// The file a write to `path` lands in: `path` itself, or the end of its chain
// of symbolic links (which need not exist yet).
bool followLinks(const std::string& path, std::string& target, std::string& error) {
  target = path;
  for (int hop = 0; hop < 40; ++hop) {
    struct stat info {};
    if (::lstat(target.c_str(), &info) != 0 || !S_ISLNK(info.st_mode)) return true;
    std::string link(static_cast<std::size_t>(info.st_size > 0 ? info.st_size : 4096) + 1, '\0');
    ssize_t length = ::readlink(target.c_str(), link.data(), link.size());
    if (length < 0) {
      error = std::strerror(errno);
      return false;
    }
    link.resize(static_cast<std::size_t>(length));
    target = link.starts_with('/') ? link : folderOf(target) + "/" + link;
  }
  error = std::strerror(ELOOP);
  return false;
}

bool writeAll(int fd, std::string_view text, off_t offset, bool positioned) {
  std::size_t written = 0;
  while (written < text.size()) {
    ssize_t n = positioned ? ::pwrite(fd, text.data() + written, text.size() - written,
                                      offset + static_cast<off_t>(written))
                           : ::write(fd, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      return false;
    }
    written += static_cast<std::size_t>(n);
  }
  return true;
}

// A file that exists: may the user write it, and is it meant to be written?
bool mayOverwrite(const std::string& target, const struct stat& info, std::string& error) {
  if (S_ISDIR(info.st_mode)) {
    error = "it is a directory";
    return false;
  }
  if (::access(target.c_str(), W_OK) != 0) {
    error = std::strerror(errno);
    return false;
  }
  // access() says yes to root for any file: a file nobody may write is
  // read-only on purpose and stays as it is.
  if ((info.st_mode & (S_IWUSR | S_IWGRP | S_IWOTH)) == 0) {
    error = "it is read-only";
    return false;
  }
  return true;
}

bool readAll(int fd, std::string& text) {
  char buffer[65536];
  for (;;) {
    ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return false;
    if (n == 0) return true;
    text.append(buffer, static_cast<std::size_t>(n));
  }
}

// Rewrites `target` through its own inode, which keeps its hard links and
// owner. A regular file gets its old text back when the new one cannot be
// written whole; a device or a pipe is just written.
bool writeInPlace(const std::string& target, std::string_view text, bool regular,
                  std::string& error) {
  // Only a regular file has an old text to protect; a pipe may block until
  // its reader comes, and a signal must still end the wait.
  std::optional<HoldSignals> hold;
  if (regular) hold.emplace();
  int fd = ::open(target.c_str(), regular ? O_RDWR | O_CLOEXEC : O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    error = std::strerror(errno);
    return false;
  }
  bool ok = true;
  if (!regular) {
    ok = writeAll(fd, text, 0, false);
    if (!ok) error = std::strerror(errno);
  } else {
    std::string original;
    if (!readAll(fd, original)) {
      error = std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (!writeAll(fd, text, 0, true) || ::ftruncate(fd, static_cast<off_t>(text.size())) != 0) {
      ok = false;
      error = std::strerror(errno);
      // The old text fitted before, so it fits again.
      writeAll(fd, original, 0, true);
      if (::ftruncate(fd, static_cast<off_t>(original.size())) != 0) {
        error += " (and the old text could not be put back whole)";
      }
    }
  }
  if (::close(fd) != 0 && ok) {
    ok = false;
    error = std::strerror(errno);
  }
  return ok;
}

// Opens a new, unused name next to `target`: `.NAME.PID-N.tmp`, created with
// the umask's mode, as the file itself would be.
int openTemporary(const std::string& target, std::string& temporary) {
  std::filesystem::path path(target);
  std::string stem = folderOf(target) + "/." + path.filename().string() + "." +
                     std::to_string(static_cast<long>(::getpid())) + "-";
  for (unsigned attempt = 0;; ++attempt) {
    temporary = stem + std::to_string(attempt) + ".tmp";
    int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0 || errno != EEXIST || attempt == 1000) return fd;
  }
}

}  // namespace

bool writeWholeFile(const std::string& path, std::string_view text, std::string& error) {
  std::string target;
  if (!followLinks(path, target, error)) return false;
  struct stat info {};
  std::optional<struct stat> old;
  if (::stat(target.c_str(), &info) == 0) {
    old = info;
  } else if (errno != ENOENT) {
    error = std::strerror(errno);
    return false;
  }
  if (old) {
    if (!mayOverwrite(target, *old, error)) return false;
    if (!S_ISREG(old->st_mode)) return writeInPlace(target, text, false, error);
    if (old->st_nlink > 1) return writeInPlace(target, text, true, error);
  }

  HoldSignals hold;
  std::string temporary;
  int fd = openTemporary(target, temporary);
  // A file the user may write in a folder they may not: its own inode it is.
  if (fd < 0 && errno == EACCES && old) return writeInPlace(target, text, true, error);
  if (fd < 0) {
    error = std::strerror(errno);
    return false;
  }
  auto fail = [&](int number) {
    error = std::strerror(number);
    ::close(fd);
    ::unlink(temporary.c_str());
    return false;
  };
  if (old) {
    // The owner first: changing it clears the set-user-ID and set-group-ID
    // bits. (A folder's set-group-ID bit may have given the temporary its group.)
    struct stat made {};
    if (::fstat(fd, &made) != 0) return fail(errno);
    if ((old->st_uid != made.st_uid || old->st_gid != made.st_gid) &&
        ::fchown(fd, old->st_uid, old->st_gid) != 0) {
      // Only the file's own inode keeps an owner we may not give away.
      ::close(fd);
      ::unlink(temporary.c_str());
      return writeInPlace(target, text, true, error);
    }
    if (::fchmod(fd, old->st_mode & 07777) != 0) return fail(errno);
  }
  if (!writeAll(fd, text, 0, false)) return fail(errno);
  if (::close(fd) != 0) {
    error = std::strerror(errno);
    ::unlink(temporary.c_str());
    return false;
  }
  if (::rename(temporary.c_str(), target.c_str()) != 0) {
    error = std::strerror(errno);
    ::unlink(temporary.c_str());
    return false;
  }
  return true;
}

bool canWriteFile(const std::string& path, std::string& error) {
  std::string target;
  if (!followLinks(path, target, error)) return false;
  struct stat info {};
  if (::stat(target.c_str(), &info) == 0) return mayOverwrite(target, info, error);
  if (errno != ENOENT) {
    error = std::strerror(errno);
    return false;
  }
  std::string folder = folderOf(target);
  if (::access(folder.c_str(), W_OK | X_OK) != 0) {
    error = std::strerror(errno);
    return false;
  }
  return true;
}

bool flushStandardOutput(std::string& error) {
  // A write that failed before this call left its errno: nothing between it
  // and here is likely to have changed it.
  int earlier = errno;
  bool failedEarlier = std::cout.fail() || std::ferror(stdout) != 0;
  errno = 0;
  std::cout.flush();
  bool failed = failedEarlier || std::cout.fail();
  if (std::fflush(stdout) != 0 || std::ferror(stdout) != 0) failed = true;
  if (!failed) return true;
  int number = errno != 0 ? errno : failedEarlier ? earlier : 0;
  error = number != 0 ? std::strerror(number) : "a write error";
  return false;
}

}  // namespace marie
