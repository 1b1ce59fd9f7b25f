// libFuzzer target: arbitrary bytes through the IR reader (docs/embedding.md,
// "Plans compiled elsewhere"). A program it accepts must print back to IR
// that reads again into the same text, and must run under the executor
// without breaking: the reader's checks are what the executor relies on.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "ir/ir_json.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "worlds/worlds.hpp"

namespace {

// A finding: libFuzzer reports the input that broke an invariant.
void require(bool holds) {
  if (!holds) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace marie;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::string error;
  std::optional<ir::Program> program = ir::readProgramJson(text, error);
  if (!program) {
    require(!error.empty());
    return 0;
  }
  const std::string written = ir::writeProgramJson(*program);
  std::string again;
  std::optional<ir::Program> reread = ir::readProgramJson(written, again);
  require(reread.has_value() && ir::writeProgramJson(*reread) == written);

  if (program->mission != ir::kNone) {
    std::unique_ptr<runtime::World> world = worlds::makeDefaultWorld();
    std::unique_ptr<runtime::Planner> planner = runtime::makePlanner("marie2001", *program);
    runtime::RunOptions options;
    options.maxTimeMs = 2000;  // 20 ticks: enough to reach every rule, bounded per input
    options.maxReplans = 20;
    runtime::runMission(*program, *world, *planner, options, nullptr);
  }
  return 0;
}
