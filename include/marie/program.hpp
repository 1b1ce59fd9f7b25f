// A checked program: a mission and its macro library, ready to run
// (docs/embedding.md). Made by the compiler (marie/compiler.hpp) or read
// from the IR that `marie compile --emit ir` writes, which needs no parser.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace marie {

namespace ir {
struct Program;  // the flat IR the runtime executes (internal)
}

using FlagIndex = std::uint32_t;
using OperationIndex = std::uint32_t;

// An immutable, shared program. Copies are cheap and share the IR; a
// Program may be used by any number of threads and missions at once.
class Program {
 public:
  // The mission's name; empty for a macro library (which cannot be run).
  std::string_view missionName() const;
  bool hasMission() const;

  // Flags in declaration order, with the flags of imported files.
  std::size_t flagCount() const;
  std::string_view flagName(FlagIndex flag) const;
  bool isSensor(FlagIndex flag) const;
  bool initialValue(FlagIndex flag) const;
  std::optional<FlagIndex> findFlag(std::string_view name) const;

  // Elementary operations, the ones a host binds to handlers.
  std::size_t operationCount() const;
  std::string_view operationName(OperationIndex operation) const;
  std::optional<OperationIndex> findOperation(std::string_view name) const;

  // The macros the on-line planner may insert, in library order.
  std::size_t macroCount() const;
  std::string_view macroName(std::size_t macro) const;

  // Tree nodes, the mission's and the macros'.
  std::size_t nodeCount() const;

  // The IR as `marie compile --emit ir` prints it.
  std::string irJson() const;

  // The IR itself, for the layers of the library.
  const ir::Program& ir() const { return *program_; }
  explicit Program(std::shared_ptr<const ir::Program> program);

 private:
  std::shared_ptr<const ir::Program> program_;
};

// A program read from IR JSON, or why it could not be.
struct ProgramLoad {
  std::optional<Program> program;
  std::string error;  // empty when `program` is set
};

// Reads the IR that `marie compile --emit ir` wrote. Every reference in it
// is checked, so a damaged or hand-edited file is an error, not a crash.
ProgramLoad readProgramIr(std::string_view json);
// The same, from a file; an unreadable file is an error naming it, and so
// is one that is not a regular file or is larger than 256 MB.
ProgramLoad loadProgramIr(const std::string& path);

}  // namespace marie
