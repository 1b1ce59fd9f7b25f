// Runtime benchmarks: executor overhead per node, the cost of a tick with many
// running leaves, the planner's choice in large libraries, and the trace.
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "compiler/compile.hpp"
#include "runtime/executor.hpp"
#include "runtime/planner.hpp"
#include "runtime/trace.hpp"

using namespace marie;

namespace {

std::unique_ptr<compiler::Compilation> compileText(const std::string& text) {
  compiler::CompileOptions options;
  options.overlays["/bench/generated.plan"] = text;
  auto compilation = std::make_unique<compiler::Compilation>(
      compiler::compileFile("/bench/generated.plan", options));
  if (!compilation->program) {
    std::fputs(renderText(compilation->sources, compilation->diagnostics).c_str(), stderr);
    std::abort();
  }
  return compilation;
}

// Every operation finishes within the tick it started in; `toggle` (if set)
// flips one sensor at every tick; with `never` no operation finishes.
class BenchWorld : public runtime::World {
 public:
  explicit BenchWorld(bool never = false, ir::FlagId toggle = ir::kNone)
      : never_(never), toggle_(toggle) {}
  void bind(const ir::Program&, runtime::Random&) override {}
  void initialSensors(std::vector<runtime::SensorChange>&) override {}
  void advance(marie::Millis now) override {
    if (toggle_ != ir::kNone && now > 0) pending_.push_back({toggle_, (now / 100) % 2 == 1, now});
  }
  // Every operation succeeds at once (or, `never`, runs on): said from start()
  // while no sensor change waits, as any world may.
  runtime::StartOutcome start(const runtime::OperationStart& start) override {
    if (never_) return runtime::StartOutcome::Running;
    if (pending_.empty()) return runtime::StartOutcome::Succeeded;
    return reportLater(start.handle);
  }
  void abort(runtime::OperationHandle, marie::Millis) override {}
  void sensorChanges(marie::Millis, std::vector<runtime::SensorChange>& out) override {
    out.insert(out.end(), pending_.begin(), pending_.end());
    pending_.clear();
  }
  void finished(marie::Millis, std::vector<runtime::FinishedOperation>& out) override {
    out.insert(out.end(), done_.begin(), done_.end());
    done_.clear();
  }
  void halt() override {}

 private:
  // Out of line, so that the common answer saves no registers.
  [[gnu::noinline]] runtime::StartOutcome reportLater(runtime::OperationHandle handle) {
    done_.push_back({handle, true});
    return runtime::StartOutcome::Running;
  }

  bool never_;
  ir::FlagId toggle_;
  std::vector<runtime::FinishedOperation> done_;
  std::vector<runtime::SensorChange> pending_;
};

// A mission of `nodes` nodes: and/or groups of leaves with conditions and turn lists.
std::string treeProgram(int nodes) {
  std::string text = "flags { a, b, c, d }\nsensors { s }\noperation op(x: length);\nmission m {\n";
  int made = 1;
  int group = 0;
  while (made < nodes) {
    int leaves = std::min(9, nodes - made - 1);
    if (leaves <= 0) {
      text += "  simple op(x: 1 m);\n";
      ++made;
      continue;
    }
    text += group % 3 == 2 ? "  or {\n" : "  and {\n";
    ++made;
    for (int i = 0; i < leaves; ++i, ++made) {
      text +=
          fmt::format("    simple op(x: {} m) {{ during: !s; turn_on: {}; }}\n", i, "abcd"[i % 4]);
    }
    text += "  }\n";
    ++group;
  }
  text += "}\n";
  return text;
}

void BM_ExecutorPerNode(benchmark::State& state) {
  auto compilation = compileText(treeProgram(static_cast<int>(state.range(0))));
  const ir::Program& program = *compilation->program;
  auto planner = runtime::makePlanner("none", program);
  runtime::RunOptions options;
  for (auto _ : state) {
    BenchWorld world;
    runtime::RunResult result = runtime::runMission(program, world, *planner, options, nullptr);
    benchmark::DoNotOptimize(result.success);
  }
  // Seconds per node started and finished (printed with an SI prefix: 20n is 20 ns).
  state.counters["per_node"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * static_cast<double>(program.nodes.size()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ExecutorPerNode)->Arg(1000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// 1,000 leaves running at once (an action of elementary leaves whose
// operations never finish) and one sensor change per tick: the cost of a tick.
void BM_TickWithRunningLeaves(benchmark::State& state) {
  std::string text =
      "flags { done }\nsensors { door, alarm }\noperation op();\nmission m {\n  action all_of_them "
      "{\n";
  for (int i = 0; i < 1000; ++i) text += "    elementary op() { during: !alarm; }\n";
  text += "  }\n}\n";
  auto compilation = compileText(text);
  const ir::Program& program = *compilation->program;
  auto planner = runtime::makePlanner("none", program);
  const int ticks = static_cast<int>(state.range(0));
  runtime::RunOptions options;
  options.maxTimeMs = ticks * 100;
  for (auto _ : state) {
    BenchWorld world(true, 0);  // toggles `door`, which no during mentions
    runtime::RunResult result = runtime::runMission(program, world, *planner, options, nullptr);
    benchmark::DoNotOptimize(result.endTimeMs);
  }
  state.SetItemsProcessed(state.iterations() * ticks);
}
// The difference between the two sizes is the cost of the ticks alone.
BENCHMARK(BM_TickWithRunningLeaves)->Arg(1)->Arg(10001)->Unit(benchmark::kMicrosecond);

std::string libraryProgram(int macros) {
  std::mt19937 random(1);
  std::string text = "flags {";
  for (int f = 0; f < 256; ++f) text += fmt::format("{} f{}", f ? "," : "", f);
  text += " }\noperation op();\n";
  // The checker wants every goal reachable: one unconditional macro per flag.
  for (int f = 0; f < 256; ++f)
    text += fmt::format("macro set{0} {{ final: f{0}; simple op() {{ turn_on: f{0}; }} }}\n", f);
  for (int m = 256; m < macros; ++m) {
    int a = random() % 256, b = (a + 1 + random() % 255) % 256, goal = random() % 256;
    text += fmt::format(
        "macro m{} {{ initial: {}f{}, {}f{}; final: f{}; simple op() {{ turn_on: f{}; }} }}\n", m,
        random() % 2 ? "!" : "", a, random() % 2 ? "!" : "", b, goal, goal);
  }
  text += "mission m { final: f0; }\n";
  return text;
}

void BM_PlannerChoice(benchmark::State& state) {
  auto compilation = compileText(libraryProgram(static_cast<int>(state.range(0))));
  const ir::Program& program = *compilation->program;
  auto planner = runtime::makePlanner("marie2001", program);
  std::vector<std::uint64_t> status(program.flagWords, 0x5555555555555555ull),
      none(program.flagWords, 0);
  runtime::PlanRequest request;
  request.status = status.data();
  request.duringMustTrue = none.data();
  request.duringMustFalse = none.data();
  request.goals = {{7, true}, {100, true}};
  request.excluded.assign(program.macros.size(), false);
  runtime::Random random(0);
  for (auto _ : state) {
    auto choice = planner->choose(request, random);
    benchmark::DoNotOptimize(choice);
  }
}
BENCHMARK(BM_PlannerChoice)->Arg(100)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

void BM_TraceEvent(benchmark::State& state) {
  std::FILE* sink = std::fopen("/dev/null", "w");
  marie::TraceEvent event;
  event.kind = marie::EventKind::Failure;
  event.t = 12300;
  event.node = "hallway/go/drive_on#2/drive_path";
  event.reason = "during";
  {
    // Gone before the file closes: it writes what it holds when destroyed.
    marie::JsonTraceWriter writer(sink);
    for (auto _ : state) writer.event(event);
  }
  std::fclose(sink);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TraceEvent);

}  // namespace
