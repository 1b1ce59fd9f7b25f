// The world factory behind `--world SPEC` of `marie run` and `marie
// experiment`: the default world, a `.world` file, `exec:COMMAND`, and the
// hallway simulation.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "diagnostics/diagnostic.hpp"
#include "ir/ir.hpp"
#include "runtime/observable.hpp"
#include "worlds/exec_world.hpp"
#include "worlds/world.hpp"

namespace marie::worlds {

struct WorldOptions {
  ExecWorldOptions exec;  // for `exec:COMMAND`
};

// The world without a `--world`: every operation succeeds at once and no
// sensor ever changes.
std::unique_ptr<World> makeDefaultWorld();

// `spec` is "" (the default world), `exec:COMMAND`, `hallway` (the default
// course), `hallway:MAP`, or the path of a `.world` file. Reports a
// diagnostic and returns null when the spec is not a known world, the world
// file has errors, or the hallway map cannot be read.
std::unique_ptr<World> makeWorld(const std::string& spec, const ir::Program& program,
                                 SourceManager& sources, Diagnostics& diags,
                                 const WorldOptions& options = {});

// The map a world spec's runs are drawn on, for pictures made after the runs
// (`marie experiment merge` has no program to make a world for): the hallway
// course; none for the other worlds, which are not made, so that no process
// starts and no world file is read. Throws WorldError when the hallway map
// cannot be read.
std::optional<runtime::MapDrawing> mapDrawing(const std::string& spec);

}  // namespace marie::worlds
