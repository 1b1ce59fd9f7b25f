// Compiler throughput on generated plans of 1,000 to 100,000 nodes: parsing
// alone, parsing and every check, and the whole compilation to IR, with the
// IR's size per node as a counter.
#include <map>
#include <string>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "compiler/compile.hpp"
#include "compiler/passes.hpp"
#include "grammar/parse.hpp"

namespace {

constexpr int kFlags = 64;

// One group of ten nodes: an `and` with an `or` of two leaves, an `action`
// of two elementary leaves and an inner `and` of two leaves, with conditions,
// turn lists, defaults and quantities as real plans have them.
void appendGroup(std::string& out, int i) {
  int a = i % kFlags, b = (i * 7 + 3) % kFlags, c = (i * 13 + 5) % kFlags;
  if (b == a) b = (b + 1) % kFlags;
  if (c == a || c == b) c = (std::max(a, b) + 1) % kFlags;
  if (c == a || c == b) c = (c + 1) % kFlags;
  fmt::format_to(
      std::back_inserter(out),
      "    and g{0} {{\n"
      "      during: !s0;\n"
      "      or {{\n"
      "        max_retries: 2;\n"
      "        simple plan_path(target: p2) {{ initial: f{1}; turn_on: f{2}; timeout: 2 s; }}\n"
      "        simple drive(distance: 3 m) {{ initial: f{2}, !f{3}; during: !s1; turn_off: f{3}; "
      "}}\n"
      "      }}\n"
      "      action {{\n"
      "        concurrency: any;\n"
      "        elementary sense(side: left);\n"
      "        elementary sense(side: right, range: 150 cm);\n"
      "      }}\n"
      "      and {{\n"
      "        simple beep(times: 3) {{ turn_on: f{1}; }}\n"
      "        simple drive(distance: 50 cm, speed: 1 m/s);\n"
      "      }}\n"
      "    }}\n",
      i, a, b, c);
}

// A plan of about `nodes` nodes: sections of ten groups under the mission.
std::string generatePlan(int nodes) {
  std::string out = "flags { goal";
  for (int f = 0; f < kFlags; ++f) fmt::format_to(std::back_inserter(out), ", f{}", f);
  out +=
      " }\n"
      "sensors { s0, s1 }\n"
      "enum place { hall, p2b, p2, p2br }\n"
      "operation plan_path(target: place);\n"
      "operation drive(distance: length, speed: speed = 0.4 m/s);\n"
      "operation sense(side: side, range: length = 2 m);\n"
      "operation beep(times: int = 1);\n"
      "\n"
      "mission bench {\n"
      "  final: goal;\n";
  int groups = std::max(1, (nodes - 2) / 101 * 10 + ((nodes - 2) % 101) / 10);
  for (int g = 0; g < groups; ++g) {
    if (g % 10 == 0) fmt::format_to(std::back_inserter(out), "  and section{} {{\n", g / 10);
    appendGroup(out, g);
    if (g % 10 == 9 || g == groups - 1) out += "  }\n";
  }
  out += "  simple beep() { turn_on: goal; }\n}\n";
  return out;
}

const std::string& plan(int nodes) {
  static std::map<int, std::string> plans;
  auto [it, inserted] = plans.try_emplace(nodes);
  if (inserted) it->second = generatePlan(nodes);
  return it->second;
}

marie::compiler::CompileOptions overlay(int nodes) {
  marie::compiler::CompileOptions options;
  options.overlays["bench.plan"] = plan(nodes);
  return options;
}

// The nodes of a tree: the mission or macro and every node under it.
std::size_t countNodes(const marie::ast::List<marie::ast::Node>& nodes) {
  std::size_t count = nodes.size();
  for (const marie::ast::Node& node : nodes) count += countNodes(node.successors());
  return count;
}

void BM_Parse(benchmark::State& state) {
  const std::string& source = plan(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    marie::SourceManager sources;
    marie::Diagnostics diags;
    marie::FileId id = sources.add("bench.plan", source);
    marie::ast::File file = marie::grammar::parse(sources, id, diags);
    benchmark::DoNotOptimize(file);
    if (diags.hasErrors()) state.SkipWithError("the generated plan does not parse");
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * source.size()));
  // The syntax tree's memory, from one more parse outside the timing: the
  // arena's blocks over the nodes of the plan.
  marie::SourceManager sources;
  marie::Diagnostics diags;
  marie::ast::File file = marie::grammar::parse(sources, sources.add("bench.plan", source), diags);
  double nodes = 0;
  for (const marie::ast::Declaration& declaration : file.declarations)
    if (const auto* tree = std::get_if<marie::ast::Tree>(&declaration))
      nodes += static_cast<double>(1 + countNodes(tree->successors));
  state.counters["arena_bytes_per_node"] =
      nodes > 0 ? static_cast<double>(file.arena.reserved()) / nodes : 0;
}

// Parsing and every check, without lowering.
void BM_ParseAndCheck(benchmark::State& state) {
  using namespace marie::compiler;
  CompileOptions options = overlay(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    Compilation compilation;
    Model model;
    marie::Diagnostics& diags = compilation.diagnostics;
    if (loadProgram("bench.plan", options, compilation, model)) checkProgram(model, diags);
    if (!diags.all().empty()) state.SkipWithError("the generated plan has diagnostics");
    benchmark::DoNotOptimize(model.nodes.data());
  }
}

void BM_CompileToIr(benchmark::State& state) {
  using namespace marie::compiler;
  CompileOptions options = overlay(static_cast<int>(state.range(0)));
  double bytesPerNode = 0, nodes = 0;
  for (auto _ : state) {
    Compilation compilation = compileFile("bench.plan", options);
    if (!compilation.program || !compilation.diagnostics.all().empty()) {
      state.SkipWithError("the generated plan does not compile cleanly");
      break;
    }
    nodes = static_cast<double>(compilation.program->nodes.size());
    bytesPerNode = static_cast<double>(compilation.program->memoryBytes()) / nodes;
  }
  state.counters["nodes"] = nodes;
  state.counters["ir_bytes_per_node"] = bytesPerNode;
}

// Lowering alone: the checked model of the plan, made once, lowered to IR
// (and the IR freed) in each iteration; the share of CompileToIr that is not
// ParseAndCheck.
void BM_Lower(benchmark::State& state) {
  using namespace marie::compiler;
  CompileOptions options = overlay(static_cast<int>(state.range(0)));
  Compilation compilation;
  Model model;
  if (loadProgram("bench.plan", options, compilation, model))
    checkProgram(model, compilation.diagnostics);
  if (model.nodes.empty() || !compilation.diagnostics.all().empty()) {
    state.SkipWithError("the generated plan has diagnostics");
    return;
  }
  for (auto _ : state) {
    marie::ir::Program program = lowerProgram(model);
    benchmark::DoNotOptimize(program.nodes.data());
  }
  state.counters["ns_per_node"] =
      benchmark::Counter(static_cast<double>(state.iterations() * model.nodes.size()) * 1e-9,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_Parse)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ParseAndCheck)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CompileToIr)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Lower)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace
