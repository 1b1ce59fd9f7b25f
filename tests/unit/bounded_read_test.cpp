// Files read whole are regular files under a limit: a FIFO, a device or a
// file too large is refused before it is read (docs/worlds.md,
// docs/reference.md section 1), by the shared reader and by each tool's
// entry point that uses it.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <sys/stat.h>
#include <unistd.h>
#include <marie/program.hpp>

#include "compiler/compile.hpp"
#include "diagnostics/file_read.hpp"
#include "worlds/hallway/map.hpp"
#include "worlds/world.hpp"

namespace marie {
namespace {

namespace fs = std::filesystem;

// A fresh folder under the system's temporary folder, removed at the end.
class TempFolder {
 public:
  TempFolder() {
    std::string pattern = (fs::temp_directory_path() / "marie-bounded-XXXXXX").string();
    REQUIRE(::mkdtemp(pattern.data()) != nullptr);
    path_ = pattern;
  }
  ~TempFolder() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

std::string makeFifo(const TempFolder& folder, const std::string& name) {
  std::string path = (folder / name).string();
  REQUIRE(::mkfifo(path.c_str(), 0600) == 0);
  return path;
}

// A file of `size` bytes that takes no disk: the size check must not read it.
std::string makeSparse(const TempFolder& folder, const std::string& name, std::uintmax_t size) {
  std::string path = (folder / name).string();
  { std::ofstream create(path); }
  fs::resize_file(path, size);
  return path;
}

TEST_CASE("bounded read: a regular file within the limit is read whole") {
  TempFolder folder;
  std::string path = (folder / "small.txt").string();
  std::ofstream(path, std::ios::binary) << std::string(1000, 'x');
  FileRead exact = readBoundedFile(path, 1000);
  CHECK(exact.ok());
  CHECK(exact.text == std::string(1000, 'x'));
  FileRead over = readBoundedFile(path, 999);
  CHECK(over.status == FileRead::Status::TooLarge);
  CHECK(over.size == 1000);
  CHECK(over.why(999) == "it is larger than the limit of 999 bytes");
}

TEST_CASE("bounded read: a file of many blocks is held once, not in a doubled buffer") {
  TempFolder folder;
  std::string path = (folder / "large.txt").string();
  const std::size_t size = 3 * 1024 * 1024 + 17;
  std::ofstream(path, std::ios::binary) << std::string(size, 'x');
  FileRead read = readBoundedFile(path, 8 * 1024 * 1024);
  REQUIRE(read.ok());
  CHECK(read.text.size() == size);
  // The last read, which finds the end, needs room of one block at most.
  CHECK(read.text.capacity() <= size + 64 * 1024);
}

TEST_CASE("bounded read: a FIFO, a device and a directory are refused without reading") {
  TempFolder folder;
  // Without O_NONBLOCK, opening a FIFO that nobody writes to would block here.
  FileRead fifo = readBoundedFile(makeFifo(folder, "map.fifo"), 1 << 20);
  CHECK(fifo.status == FileRead::Status::NotRegular);
  CHECK(fifo.why(1 << 20) == "it is not a regular file");
  CHECK(readBoundedFile("/dev/zero", 1 << 20).status == FileRead::Status::NotRegular);
  CHECK(readBoundedFile("/dev/null", 1 << 20).status == FileRead::Status::NotRegular);
  FileRead directory = readBoundedFile((folder / ".").string(), 1 << 20);
  CHECK(directory.status == FileRead::Status::Directory);
  FileRead missing = readBoundedFile((folder / "missing").string(), 1 << 20);
  CHECK(missing.status == FileRead::Status::CannotOpen);
  CHECK(missing.why(1 << 20) == "No such file or directory");
}

TEST_CASE("bounded read: a file over the limit is refused from its size") {
  TempFolder folder;
  std::string big = makeSparse(folder, "big.map", (std::uintmax_t{64} << 20) + 1);
  FileRead read = readBoundedFile(big, std::size_t{64} << 20);
  CHECK(read.status == FileRead::Status::TooLarge);
  CHECK(read.text.empty());
  CHECK(read.why(std::size_t{64} << 20) == "it is larger than the limit of 64 MB");
  CHECK(describeByteLimit(std::size_t{32} << 20) == "32 MB");
}

TEST_CASE("bounded read: the hallway map names the file and the limit") {
  TempFolder folder;
  CHECK_THROWS_WITH_AS(worlds::hallway::loadMap(makeFifo(folder, "course.fifo")),
                       doctest::Contains("is not a regular file"), runtime::WorldError);
  CHECK_THROWS_WITH_AS(worlds::hallway::loadMap("/dev/zero"),
                       "the hallway map `/dev/zero` is not a regular file", runtime::WorldError);
  std::string big = makeSparse(folder, "big.map", worlds::hallway::kMaxMapBytes + 1);
  CHECK_THROWS_WITH_AS(worlds::hallway::loadMap(big),
                       ("the hallway map `" + big + "` is larger than the limit of 64 MB").c_str(),
                       runtime::WorldError);
}

TEST_CASE("bounded read: a .world FIFO and an IR FIFO are errors, not a hang") {
  TempFolder folder;
  SourceManager sources;
  Diagnostics diags;
  compiler::WorldCompilation world =
      compiler::compileWorld(makeFifo(folder, "w.world"), nullptr, sources, diags);
  CHECK_FALSE(world.script.has_value());
  REQUIRE(diags.all().size() == 1);
  CHECK(diags.all()[0].kind == DiagKind::cannot_read_file);
  CHECK(renderText(sources, diags).find("it is not a regular file") != std::string::npos);

  std::string ir = makeFifo(folder, "plan.json");
  CHECK(loadProgramIr(ir).error == "cannot read `" + ir + "`: it is not a regular file");
}

}  // namespace
}  // namespace marie
