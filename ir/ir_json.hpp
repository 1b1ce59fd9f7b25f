// The IR as JSON (docs/embedding.md, "Plans compiled elsewhere"): what
// `marie compile --emit ir` writes, and the reader that turns it back into a
// program, so that a robot can run a plan checked on another machine without
// the parser on board.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "ir/ir.hpp"

namespace marie::ir {

// The program as stable, readable JSON (two-space indented, no final line break).
std::string writeProgramJson(const Program& program);

// Reads what writeProgramJson wrote. Every reference (flag names, node ids,
// operations, parameters) is checked, so that a program read here holds the
// invariants the executor relies on; on the first problem returns nothing
// and says what and where in `error`. Spans are empty: there is no source.
std::optional<Program> readProgramJson(std::string_view text, std::string& error);

}  // namespace marie::ir
