// The scripted world (LANGUAGE.md section 7): a `.world` file that says how
// each operation ends and when sensor flags change. docs/worlds.md describes
// the format and the decisions taken where the language reference is silent.
#pragma once

#include <memory>
#include <string>

#include "ir/ir.hpp"
#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"
#include "worlds/world.hpp"

namespace marie::worlds {

// Checks `world` against `program` (the operations, parameters and sensor
// flags it names; its probabilities and times) and returns the world, or null
// when an error was reported. The world keeps no reference to `world`; it
// keeps one to `program`, which must outlive it.
std::unique_ptr<World> makeScriptedWorld(const ast::World& world, const ir::Program& program,
                                         Diagnostics& diags);

// Reads and parses the `.world` file at `path` (added to `sources`), then
// checks it as makeScriptedWorld does. Null when an error was reported.
std::unique_ptr<World> loadScriptedWorld(const std::string& path, const ir::Program& program,
                                         SourceManager& sources, Diagnostics& diags);

}  // namespace marie::worlds
