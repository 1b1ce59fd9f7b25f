// The world factory, and the default world it gives when no world is named.
#include "worlds/worlds.hpp"

#include <filesystem>

#include <fmt/format.h>
#include <string_view>

#include "worlds/hallway/hallway_world.hpp"
#include "worlds/scripted_world.hpp"

namespace marie::worlds {
namespace {

constexpr std::string_view kExecPrefix = "exec:";
constexpr std::string_view kHallway = "hallway";
constexpr std::string_view kValidForms =
    "a world is a `.world` file, `hallway` or `hallway:MAP` (the simulation of the paper's "
    "experiment, on its default course or on a map file), or `exec:COMMAND` (an external "
    "process speaking the world protocol)";

// Every operation succeeds as it starts, and the world has nothing else to
// report: it says so from start().
class DefaultWorld final : public World {
 public:
  void bind(const ir::Program&, Random&) override {}
  void initialSensors(std::vector<SensorChange>&) override {}
  void advance(Millis) override {}
  StartOutcome start(const OperationStart&) override { return StartOutcome::Succeeded; }
  void abort(OperationHandle, Millis) override {}
  void sensorChanges(Millis, std::vector<SensorChange>&) override {}
  void finished(Millis, std::vector<FinishedOperation>&) override {}
  void halt() override {}
};

// The map file of a hallway spec (empty: the default course), or none when
// `spec` is not one.
std::optional<std::string> hallwayMap(const std::string& spec) {
  if (spec == kHallway) return std::string();
  if (spec.starts_with(std::string(kHallway) + ":")) return spec.substr(kHallway.size() + 1);
  return std::nullopt;
}

bool isWorldFile(const std::string& spec) {
  std::error_code error;
  return spec.ends_with(".world") || std::filesystem::is_regular_file(spec, error);
}

}  // namespace

std::unique_ptr<World> makeDefaultWorld() {
  return std::make_unique<DefaultWorld>();
}

std::unique_ptr<World> makeWorld(const std::string& spec, const ir::Program& program,
                                 SourceManager& sources, Diagnostics& diags,
                                 const WorldOptions& options) {
  if (spec.empty() && options.parameters.empty()) return makeDefaultWorld();
  if (spec.starts_with(kExecPrefix)) {
    std::string command = spec.substr(kExecPrefix.size());
    if (command.find_first_not_of(" \t") == std::string::npos) {
      diags.world_exec_without_command(Span{});
      return nullptr;
    }
    ExecWorldOptions exec = options.exec;
    exec.seed = options.seed;
    exec.trial = options.trial;
    exec.parameters = options.parameters;
    return makeExecWorld(command, program, exec);
  }
  if (std::optional<std::string> map = hallwayMap(spec)) {
    try {
      return makeHallwayWorld(*map, options.parameters);  // an empty map: the default course
    } catch (const WorldError& error) {
      diags.world_setup_failed(Span{}, kHallway, error.what());
      return nullptr;
    }
  }
  if (!options.parameters.empty() && (spec.empty() || isWorldFile(spec))) {
    diags.world_setup_failed(Span{}, spec.empty() ? "default" : spec,
                             fmt::format("it takes no parameters (`--set {}=...`); only the "
                                         "hallway and exec worlds do",
                                         options.parameters.front().first));
    return nullptr;
  }
  if (isWorldFile(spec)) return loadScriptedWorld(spec, program, sources, diags);
  diags.unknown_world(Span{}, spec, kValidForms);
  return nullptr;
}

std::optional<runtime::MapDrawing> mapDrawing(const std::string& spec) {
  std::optional<std::string> map = hallwayMap(spec);
  if (!map) return std::nullopt;
  std::unique_ptr<World> world = makeHallwayWorld(*map);
  return world->observable()->map();
}

bool takesParameters(const std::string& spec) {
  return spec.starts_with(kExecPrefix) || hallwayMap(spec).has_value();
}

}  // namespace marie::worlds
