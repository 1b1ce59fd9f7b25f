// The compiler as a library call: a plan from a file or a string in, a
// checked program and its diagnostics out (docs/embedding.md, "Compiling").
// Every static check of `marie check` runs; a program is made only when
// there is no error.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <marie/program.hpp>

namespace marie {

// One diagnostic with its place resolved: what `marie check` prints as
// `file:line:col: error: message [code]`.
struct DiagnosticMessage {
  enum class Level : std::uint8_t { Error, Warning, Note };
  Level level = Level::Error;
  std::string code;          // `E0101`; empty for a note
  std::string message;       // lowercase, no final period
  std::string file;          // as the compiler named it; empty when it has no place
  std::uint32_t line = 0;    // 1-based; 0 when it has no place
  std::uint32_t column = 0;  // 1-based, in bytes
  std::vector<DiagnosticMessage> notes;
};

struct CompileOptions {
  std::vector<std::string> includeDirs;   // searched after the importing file's folder
  std::string stdlibDir;                  // searched last; empty: dataDirectory()'s stdlib_macros
  std::vector<std::string> libraryFiles;  // macro files appended to the program's library
};

struct CompileResult {
  std::optional<Program> program;  // present when there was no error
  std::vector<DiagnosticMessage> diagnostics;
  std::size_t errors = 0;
  std::size_t warnings = 0;
  // Every diagnostic rendered as `marie check` prints it, source lines and
  // carets included (no colour).
  std::string text;

  bool ok() const { return program.has_value(); }
};

// Compiles the plan or macro file at `path` with its imports.
CompileResult compileFile(const std::string& path, const CompileOptions& options = {});

// Compiles `source` as if it were the file `name` (imports are found
// relative to name's folder). Thread-safe: compilations share nothing.
CompileResult compileSource(std::string_view source, const std::string& name = "plan.plan",
                            const CompileOptions& options = {});

}  // namespace marie
