// The language server's re-check after a one-character edit: a document of
// 1,000 to 10,000 nodes (the tree of benchmarks/check_process.py) is edited
// in one digit and checked again, as the server does on every keystroke:
// the document compiled from its overlay, indexed, and its diagnostics built.
#include <map>
#include <string>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "lsp/analysis.hpp"
#include "lsp/features.hpp"

namespace {

// Composites of up to ten successors, `and`/`or` alternating by depth,
// leaves alternating two operations with an `initial` and a `turn_on`.
void emit(std::string& out, int budget, int depth, int indent, int& count) {
  int kids = std::min(10, budget);
  if (kids == 0) return;
  int base = (budget - kids) / kids, extra = (budget - kids) % kids;
  for (int i = 0; i < kids; ++i) {
    int sub = base + (i < extra ? 1 : 0);
    std::string pad(2 * indent, ' ');
    int k = count++;
    if (sub == 0) {
      fmt::format_to(std::back_inserter(out),
                     "{}simple {}(k: {}) {{ initial: !a{}; turn_on: b{}; }}\n", pad,
                     k % 2 ? "act" : "probe", k, k % 32, k % 32);
    } else {
      fmt::format_to(std::back_inserter(out), "{}{} n{} {{\n", pad, depth % 2 ? "or" : "and", k);
      emit(out, sub, depth + 1, indent + 1, count);
      out += pad + "}\n";
    }
  }
}

std::string generateTree(int nodes) {
  std::string out = "flags { ";
  for (int i = 0; i < 32; ++i) fmt::format_to(std::back_inserter(out), "a{}, ", i);
  for (int i = 0; i < 32; ++i)
    fmt::format_to(std::back_inserter(out), "b{}{}", i, i < 31 ? ", " : "");
  out += " }\noperation act(k: int);\noperation probe(k: int);\n\nmission big {\n";
  int count = 1;
  emit(out, nodes - 1, 1, 1, count);
  out += "}\n";
  return out;
}

void BM_RecheckAfterEdit(benchmark::State& state) {
  std::string text = generateTree(static_cast<int>(state.range(0)));
  // The digit edited: the last argument of the file, `k: N`, typed over.
  std::size_t digit = text.rfind("(k: ") + 4;
  const std::string path = "/bench/tree.plan";
  marie::lsp::AnalysisOptions options;
  std::size_t diagnostics = 0;
  char typed = '0';
  for (auto _ : state) {
    text[digit] = typed;
    typed = typed == '9' ? '0' : static_cast<char>(typed + 1);
    options.overlays[path] = text;
    marie::lsp::Analysis analysis("file://" + path, path, options);
    nlohmann::json published = marie::lsp::publishDiagnostics(analysis, 1);
    diagnostics = published["diagnostics"].size();
    benchmark::DoNotOptimize(published);
  }
  if (diagnostics != 0) state.SkipWithError("the generated document has diagnostics");
  state.counters["bytes"] = static_cast<double>(text.size());
}

BENCHMARK(BM_RecheckAfterEdit)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace
