// libFuzzer target: arbitrary bytes as the output lines of an `exec:` world
// (docs/world-protocol.md), through the parser of one line and the escaping
// of a world's text for the terminal. The parser never throws, says what is
// wrong with each line it refuses, and the escaped text carries no control
// character but newline and tab.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "worlds/exec_world.hpp"

namespace {

// A finding: libFuzzer reports the input that broke an invariant.
void require(bool holds) {
  if (!holds) __builtin_trap();
}

void checkLine(std::string_view line) {
  using marie::worlds::WorldLine;
  std::string problem;
  std::optional<WorldLine> parsed = marie::worlds::parseWorldLine(line, problem);
  if (!parsed) {
    require(!problem.empty());
    return;
  }
  require(problem.empty());
  switch (parsed->kind) {
    case WorldLine::Kind::Blank:
      require(line.find_first_not_of(" \t\r") == std::string_view::npos);
      break;
    case WorldLine::Kind::Unknown:
      require(parsed->type != "hello" && parsed->type != "done" && parsed->type != "sensor" &&
              parsed->type != "finished" && parsed->type != "error");
      break;
    default:
      require(!parsed->type.empty());
      break;
  }
}

void checkEscaped(std::string_view text) {
  const std::string escaped = marie::worlds::escapeWorldText(text);
  for (std::size_t i = 0; i < escaped.size(); ++i) {
    auto byte = static_cast<unsigned char>(escaped[i]);
    require(byte >= 0x20 || byte == '\n' || byte == '\t');
    require(byte != 0x7F);
    if (byte == 0xC2 && i + 1 < escaped.size()) {
      auto next = static_cast<unsigned char>(escaped[i + 1]);
      require(next < 0x80 || next > 0x9F);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::size_t begin = 0;
  while (begin <= text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    checkLine(text.substr(begin, end - begin));
    begin = end + 1;
  }
  checkEscaped(text);
  return 0;
}
