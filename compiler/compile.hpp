// The compiler's entry point: a source file and its imports in, a checked IR
// out. compile.cpp lists the passes in order.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ir/ir.hpp"
#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"

namespace marie::compiler {

struct CompileOptions {
  std::vector<std::string> includeDirs;   // -I, searched after the importing file's folder
  std::string stdlibDir;                  // searched last; empty: the installed stdlib_macros
  std::vector<std::string> libraryFiles;  // --library: macros appended after the program's
  // Documents held in memory (the LSP's open files), by path; read instead of the disk.
  std::map<std::string, std::string> overlays;
};

struct Compilation {
  SourceManager sources;
  Diagnostics diagnostics;
  // Every parsed file: the root first, then imports in the order they were
  // first reached, then the library files. Index i is FileId i in `sources`
  // only for files that parsed; use File::file.
  std::vector<ast::File> files;
  std::optional<ir::Program> program;  // present when there was no error
};

// The folder of the installed standard macros (stdlib_macros), found next to
// the binary or in the source tree it was built from.
std::string defaultStdlibDir();

Compilation compileFile(const std::string& path, const CompileOptions& options = {});

}  // namespace marie::compiler
