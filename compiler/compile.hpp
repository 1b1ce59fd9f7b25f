// The compiler's entry points: a source file and its imports in, a checked IR
// out; a `.world` file and a checked program in, a checked world script out.
// compile.cpp lists the passes in order.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"
#include "ir/ir.hpp"
#include "ir/world_script.hpp"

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

// A `.world` file checked against a program (docs/worlds.md).
struct WorldCompilation {
  FileId file = kNoFile;  // the world file in the SourceManager; kNoFile when it was not read
  ast::File syntax;       // as parsed; partial after a syntax error
  std::optional<ir::WorldScript> script;  // present when the world has no error
};

// Reads the `.world` file at `path` (options.overlays first) into `sources`,
// parses it, checks that it holds one `world` and nothing else, and then
// checks that world against `program`; with no program, only the syntax and
// the form. `sources` should hold the program's files too: some notes point
// at the plan's declarations. Reports into `diags` in the order found; the
// world's rules are checked only when the file parsed and holds one world.
WorldCompilation compileWorld(const std::string& path, const ir::Program* program,
                              SourceManager& sources, Diagnostics& diags,
                              const CompileOptions& options = {});

// Checks one `world` block against `program`: the operations, parameters and
// sensor flags it names, its probabilities and times. Null when an error was
// reported.
std::optional<ir::WorldScript> checkWorld(const ast::World& world, const ir::Program& program,
                                          Diagnostics& diags);

}  // namespace marie::compiler
