// The data folder of docs/embedding.md, "Data files".
#include <marie/data.hpp>

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace marie {

namespace {

std::string findDataDirectory() {
  namespace fs = std::filesystem;
  if (const char* fromEnvironment = std::getenv("MARIE_DATA_DIR");
      fromEnvironment != nullptr && *fromEnvironment != '\0') {
    return fromEnvironment;
  }
  std::error_code error;
  const fs::path program = fs::read_symlink("/proc/self/exe", error);
  if (error) return {};
  for (const fs::path& candidate : {program.parent_path() / ".." / "share" / "marie",
                                    program.parent_path() / "share" / "marie"}) {
    if (fs::is_directory(candidate / "stdlib_macros", error)) {
      // The build tree links share/marie/* back to the sources: name the real folder.
      const fs::path real = fs::canonical(candidate / "stdlib_macros", error).parent_path();
      return (error ? candidate.lexically_normal() : real).string();
    }
  }
  return {};
}

}  // namespace

// Found once: a world made per trial asks for its map's folder every time.
std::string dataDirectory() {
  static const std::string found = findDataDirectory();
  return found;
}

}  // namespace marie
