// The world factory behind `--world SPEC` of `marie run` and `marie
// experiment`: the default world, a `.world` file, `exec:COMMAND`, and the
// hallway simulation.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "diagnostics/diagnostic.hpp"
#include "ir/ir.hpp"
#include "runtime/observable.hpp"
#include "worlds/exec_world.hpp"
#include "worlds/world.hpp"

namespace marie::worlds {

struct WorldOptions {
  ExecWorldOptions exec;  // for `exec:COMMAND`; its seed, trial and parameters are set from below
  // The run's seed and trial number, for the `hello` of an exec world.
  std::uint64_t seed = 0;
  std::uint64_t trial = 0;
  // `--set NAME=VALUE`: the hallway model's parameters by name, or any an
  // exec world is given in its `hello`; the other worlds take none.
  std::vector<std::pair<std::string, std::string>> parameters;
};

// The world without a `--world`: every operation succeeds at once and no
// sensor ever changes.
std::unique_ptr<World> makeDefaultWorld();

// `spec` is "" (the default world), `exec:COMMAND`, `hallway` (the default
// course), `hallway:MAP`, or the path of a `.world` file. Reports a
// diagnostic and returns null when the spec is not a known world, the world
// file has errors, the hallway map cannot be read, or a parameter is not the
// world's.
std::unique_ptr<World> makeWorld(const std::string& spec, const ir::Program& program,
                                 SourceManager& sources, Diagnostics& diags,
                                 const WorldOptions& options = {});

// The map a world spec's runs are drawn on, for pictures made after the runs
// (`marie experiment merge` has no program to make a world for): the hallway
// course; none for the other worlds, which are not made, so that no process
// starts and no world file is read. Throws WorldError when the hallway map
// cannot be read.
std::optional<runtime::MapDrawing> mapDrawing(const std::string& spec);

// Whether worlds of `spec` take parameters (`--set`): the hallway and exec worlds.
bool takesParameters(const std::string& spec);

}  // namespace marie::worlds
