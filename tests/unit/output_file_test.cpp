// Files written whole (diagnostics/output_file.hpp): the new text or the old,
// never half; links, hard links and modes kept; read-only files refused; a
// trace writer that says when it could not write.
#include <doctest/doctest.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "diagnostics/output_file.hpp"
#include "runtime/trace.hpp"

namespace {

namespace fs = std::filesystem;

struct Folder {
  Folder() {
    std::string pattern = (fs::temp_directory_path() / "marie-output-XXXXXX").string();
    path = ::mkdtemp(pattern.data());
  }
  ~Folder() {
    std::error_code ignored;
    fs::permissions(path, fs::perms::owner_all, fs::perm_options::add, ignored);
    fs::remove_all(path, ignored);
  }
  std::string operator/(const std::string& name) const { return (fs::path(path) / name).string(); }
  // Names in the folder that look like our temporaries.
  int temporaries() const {
    int n = 0;
    for (const auto& entry : fs::directory_iterator(path))
      n += entry.path().filename().string().ends_with(".tmp") ? 1 : 0;
    return n;
  }
  fs::path path;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void put(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

}  // namespace

TEST_CASE("writeWholeFile: a new file, an old one replaced, no temporary left") {
  Folder folder;
  std::string error;
  std::string path = folder / "a.txt";
  REQUIRE(marie::writeWholeFile(path, "one\n", error));
  CHECK(slurp(path) == "one\n");
  REQUIRE(marie::writeWholeFile(path, "two\n", error));
  CHECK(slurp(path) == "two\n");
  CHECK(folder.temporaries() == 0);
  CHECK_FALSE(marie::writeWholeFile(folder / "missing/a.txt", "x", error));
  CHECK(error == "No such file or directory");
  CHECK_FALSE(marie::writeWholeFile(folder.path.string(), "x", error));
  CHECK(error == "it is a directory");
}

TEST_CASE("writeWholeFile: through a symbolic link, keeping hard links and the mode") {
  Folder folder;
  std::string error;
  put(folder / "target.txt", "old\n");
  fs::create_symlink("target.txt", folder / "link.txt");
  REQUIRE(marie::writeWholeFile(folder / "link.txt", "new\n", error));
  CHECK(fs::is_symlink(folder / "link.txt"));
  CHECK(slurp(folder / "target.txt") == "new\n");

  put(folder / "first.txt", "old\n");
  fs::create_hard_link(folder / "first.txt", folder / "second.txt");
  REQUIRE(marie::writeWholeFile(folder / "first.txt", "shared\n", error));
  CHECK(slurp(folder / "second.txt") == "shared\n");
  CHECK(fs::hard_link_count(folder / "first.txt") == 2);

  put(folder / "private.txt", "old\n");
  ::chmod((folder / "private.txt").c_str(), 0640);
  REQUIRE(marie::writeWholeFile(folder / "private.txt", "new\n", error));
  struct stat info {};
  REQUIRE(::stat((folder / "private.txt").c_str(), &info) == 0);
  CHECK((info.st_mode & 07777) == 0640);
}

TEST_CASE("writeWholeFile: a read-only file is refused untouched") {
  Folder folder;
  std::string error;
  std::string path = folder / "read_only.txt";
  put(path, "old\n");
  ::chmod(path.c_str(), 0444);
  CHECK_FALSE(marie::canWriteFile(path, error));
  CHECK_FALSE(marie::writeWholeFile(path, "new\n", error));
  CHECK(slurp(path) == "old\n");
  CHECK(folder.temporaries() == 0);
}

TEST_CASE("writeWholeFile: a write that fails midway leaves the old file and no temporary") {
  Folder folder;
  std::string path = folder / "big.txt";
  put(path, "old\n");
  put(folder / "linked.txt", "old\n");
  fs::create_hard_link(folder / "linked.txt", folder / "other.txt");
  // A file-size limit makes write() fail with EFBIG once SIGXFSZ is ignored.
  struct rlimit saved {};
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &saved) == 0);
  auto previous = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit small = saved;
  small.rlim_cur = 1000;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  std::string error, linkedError;
  bool written = marie::writeWholeFile(path, std::string(5000, 'x'), error);
  bool linkedWritten =
      marie::writeWholeFile(folder / "linked.txt", std::string(5000, 'x'), linkedError);
  ::setrlimit(RLIMIT_FSIZE, &saved);
  std::signal(SIGXFSZ, previous);
  CHECK_FALSE(written);
  CHECK(error == "File too large");
  CHECK(slurp(path) == "old\n");
  // Rewritten in place, and put back.
  CHECK_FALSE(linkedWritten);
  CHECK(slurp(folder / "other.txt") == "old\n");
  CHECK(folder.temporaries() == 0);
}

TEST_CASE("JsonTraceWriter: a failed write is remembered, and nothing more is written") {
  std::FILE* full = std::fopen("/dev/full", "w");
  REQUIRE(full != nullptr);
  marie::JsonTraceWriter writer(full);
  marie::TraceEvent event;
  event.node = "m";
  CHECK_FALSE(writer.failed());
  writer.event(event);
  writer.flush();  // the end of the tick, when the lines are written
  CHECK(writer.failed());
  CHECK(writer.error() == ENOSPC);
  writer.event(event);
  writer.flush();
  CHECK(writer.error() == ENOSPC);
  std::fclose(full);
}
