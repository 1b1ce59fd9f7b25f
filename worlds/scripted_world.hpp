// The scripted world (docs/worlds.md): plays a `.world` file that the
// compiler checked against the program (compiler::compileWorld), saying how
// each operation ends and when sensor flags change.
#pragma once

#include <memory>
#include <string>

#include "diagnostics/diagnostic.hpp"
#include "ir/ir.hpp"
#include "ir/world_script.hpp"
#include "worlds/world.hpp"

namespace marie::ast {
struct World;  // a parsed `world` block; only passed on to the compiler here
}

namespace marie::worlds {

// The world that plays `script`, which compiler::checkWorld made against
// `program`. The world keeps a reference to `program` (until bind() gives it
// the program of a run), which must outlive it.
std::unique_ptr<World> makeScriptedWorld(ir::WorldScript script, const ir::Program& program);

// Checks `world` against `program` with compiler::checkWorld and plays it;
// null when an error was reported. The world keeps no reference to `world`.
std::unique_ptr<World> makeScriptedWorld(const ast::World& world, const ir::Program& program,
                                         Diagnostics& diags);

// Reads and checks the `.world` file at `path` (added to `sources`) with
// compiler::compileWorld and plays it; null when an error was reported.
std::unique_ptr<World> loadScriptedWorld(const std::string& path, const ir::Program& program,
                                         SourceManager& sources, Diagnostics& diags);

}  // namespace marie::worlds
