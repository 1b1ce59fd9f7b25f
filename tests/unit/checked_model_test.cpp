// The checked model between the compiler's passes (compiler/model.hpp): a
// node's literal parts, its implied links and its limits, and the model's
// size per node of a large plan.
#include <algorithm>
#include <string>
#include <vector>

#include <doctest/doctest.h>
#include <sys/mman.h>
#include <unistd.h>

#include "compiler/passes.hpp"
#include "diagnostics/huge_pages.hpp"

namespace marie::compiler {
namespace {

struct Checked {
  Compilation compilation;
  Model model;
};

// Loads and checks `source` as main.plan; the model stays valid with the compilation.
void check(const std::string& source, Checked& out) {
  CompileOptions options;
  options.overlays["main.plan"] = source;
  options.stdlibDir = "no-stdlib";
  REQUIRE(loadProgram("main.plan", options, out.compilation, out.model));
  checkProgram(out.model, out.compilation.diagnostics);
}

// A part as `!a, b`.
std::string text(const Model& model, LiteralRange range) {
  std::string out;
  for (const Literal* l = model.begin(range); l != model.end(range); ++l) {
    if (!out.empty()) out += ", ";
    out += literalText(model, *l);
  }
  return out;
}

// The node of the mission whose operation is `op`.
const CheckedNode& leaf(const Model& model, std::string_view op) {
  for (const CheckedNode& node : model.nodes) {
    if (node.ast && node.ast->call().operation.text() == op) return node;
  }
  FAIL("no leaf calls " << op);
  return model.nodes.front();
}

TEST_CASE("checked model: a node's literals by part, whatever the order of its clauses") {
  Checked c;
  check(R"(flags { a, b, c, d, e }
operation op1();
operation op2();
mission m {
  simple op1() { turn_off: c; final: b; initial: !c, e; turn_on: d; }
  simple op2() { initial: a; during: !e; turn_on: b, c; }
}
)",
        c);
  const Model& model = c.model;
  const CheckedNode& first = leaf(model, "op1");
  CHECK(text(model, model.initial(first)) == "!c, e");
  CHECK(text(model, model.during(first)) == "");
  CHECK(text(model, model.final(first)) == "b");
  CHECK(text(model, model.turnOn(first)) == "d");
  CHECK(text(model, model.turnOff(first)) == "!c");
  CHECK(text(model, model.turns(first)) == "d, !c");
  const CheckedNode& second = leaf(model, "op2");
  CHECK(text(model, model.initial(second)) == "a");
  CHECK(text(model, model.during(second)) == "!e");
  CHECK(text(model, model.final(second)) == "");
  CHECK(text(model, model.turnOn(second)) == "b, c");
  CHECK(text(model, model.turnOff(second)) == "");
  Model::NodeLiterals parts = model.literalsOf(second);
  CHECK(text(model, parts[LiteralPart::During]) == "!e");
  CHECK(text(model, parts.turns()) == "b, c");
}

TEST_CASE("checked model: a node with more literals than its byte-sized ends hold") {
  std::string wide;
  for (int i = 0; i < 300; ++i) wide += std::string(i ? ", " : "") + (i % 2 ? "a" : "!b");
  Checked c;
  check(
      "flags { a, b, c }\noperation op1();\noperation op2();\nmission m {\n"
      "  simple op1() { initial: " +
          wide + "; during: c; turn_on: c; }\n  simple op2() { initial: a; turn_off: b; }\n}\n",
      c);
  const Model& model = c.model;
  const CheckedNode& first = leaf(model, "op1");
  CHECK(model.initial(first).size() == 300);
  CHECK(text(model, model.during(first)) == "c");
  CHECK(text(model, model.turnOn(first)) == "c");
  CHECK(model.turnOff(first).empty());
  CHECK(model.wideEnds.size() == 1);
  const CheckedNode& second = leaf(model, "op2");
  CHECK(text(model, model.initial(second)) == "a");
  CHECK(text(model, model.turnOff(second)) == "!b");
}

TEST_CASE("checked model: successors, trees and limits implied or kept apart") {
  Checked c;
  check(R"(flags { a }
operation op();
mission m {
  or pick { max_retries: 3; simple op() { timeout: 2 s; } simple op(); }
  and { max_replans: 2; simple op(); }
}
macro helper { final: a; simple op() { turn_on: a; } }
)",
        c);
  const Model& model = c.model;
  REQUIRE(model.nodes.size() == 8);
  // m, pick, op, op, and, op, then the macro's root and its leaf.
  CHECK(model.firstChild(0) == 1);
  CHECK(model.firstChild(1) == 2);
  CHECK(model.firstChild(2) == ir::kNone);
  CHECK(model.nodes[2].nextSibling == 3);
  CHECK(model.nodes[3].nextSibling == ir::kNone);
  CHECK(model.nodes[1].nextSibling == 4);
  CHECK(model.firstChild(4) == 5);
  CHECK(model.firstChild(5) == ir::kNone);
  CHECK(model.firstChild(6) == 7);
  CHECK(model.treeOf(0) == 0);
  CHECK(model.treeOf(5) == 0);
  CHECK(model.treeOf(6) == 1);
  CHECK(model.treeOf(7) == 1);
  CHECK(model.limitsOf(model.nodes[1]).maxRetries == 3);
  CHECK(model.limitsOf(model.nodes[2]).timeoutMs == 2000);
  CHECK(model.limitsOf(model.nodes[3]).timeoutMs == ir::kNoTimeout);
  CHECK(model.limitsOf(model.nodes[4]).maxReplans == 2);
  CHECK(model.limitsOf(model.nodes[4]).maxRetries == ir::kNoRetryLimit);
  CHECK(model.limitsOf(model.nodes[5]).maxReplans == ir::kDefaultMaxReplans);
}

TEST_CASE("checked model: under 90 bytes per node for a large plan") {
  // The shape of benchmarks/check_process.py's tree: composites of ten
  // successors, leaves with an argument, an `initial` and a `turn_on`.
  std::string source =
      "flags { a0, a1, a2, a3, b0, b1, b2, b3 }\noperation act(k: int);\nmission m {\n";
  for (int group = 0; group < 200; ++group) {
    source += "  and {\n";
    for (int i = 0; i < 10; ++i) {
      std::string n = std::to_string(i % 4);
      source += "    simple act(k: " + std::to_string(i) + ") { initial: !a" + n + "; turn_on: b" +
                n + "; }\n";
    }
    source += "  }\n";
  }
  source += "}\n";
  Checked c;
  check(source, c);
  const Model& model = c.model;
  REQUIRE(model.nodes.size() == 2201);
  // Resolution sizes the vectors to what the parser counted: no room past
  // what they hold (the plan has no defaults to add arguments).
  CHECK(model.nodes.capacity() == model.nodes.size());
  CHECK(model.literals.capacity() == model.literals.size());
  CHECK(model.arguments.capacity() == model.arguments.size());
  std::size_t bytes = model.nodes.capacity() * sizeof(model.nodes[0]) +
                      model.literals.capacity() * sizeof(model.literals[0]) +
                      model.arguments.capacity() * sizeof(model.arguments[0]);
  CHECK(bytes / model.nodes.size() <= 90);
}

// Whether each page of [data, data + bytes) is resident.
std::vector<bool> residentPages(const void* data, std::size_t bytes) {
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::vector<unsigned char> status((bytes + page - 1) / page);
  REQUIRE(mincore(const_cast<void*>(data), bytes, status.data()) == 0);
  std::vector<bool> out;
  for (unsigned char s : status) out.push_back((s & 1) != 0);
  return out;
}

TEST_CASE("large buffers: a syntax tree's arena gives back its last block past what it holds") {
  // One list of one and a half huge pages takes a block of two, in huge pages.
  ast::Arena arena;
  std::vector<std::uint64_t> items(3 * kHugePageBytes / 2 / sizeof(std::uint64_t), 7);
  ast::List<std::uint64_t> list = arena.copy(items);
  REQUIRE(reinterpret_cast<std::uintptr_t>(list.data()) % kHugePageBytes == 0);
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::size_t firstFree = items.size() * sizeof(std::uint64_t) / page;
  // Where the system gave no huge page, nothing past the list was made resident.
  std::vector<bool> before = residentPages(list.data(), 2 * kHugePageBytes);
  if (std::find(before.begin() + firstFree, before.end(), true) == before.end()) {
    MESSAGE("no huge page for the arena's block here: nothing to give back");
    return;
  }
  arena.releaseUnusedTail();
  std::vector<bool> resident = residentPages(list.data(), 2 * kHugePageBytes);
  for (std::size_t p = 0; p < resident.size(); ++p) {
    INFO("page ", p);
    CHECK(resident[p] == (p < firstFree));
  }
  CHECK(list[list.size() - 1] == 7);
}

TEST_CASE("large buffers: the capacity past a vector's size is given back to the system") {
  // Four huge pages' worth of room, all of it touched, then a size of one
  // and a half: the pages past it are given back, those before it stay.
  constexpr std::size_t kRoom = 4 * kHugePageBytes / sizeof(std::uint64_t);
  LargeVector<std::uint64_t> vector;
  vector.reserve(kRoom);
  vector.resize(kRoom, 7);
  vector.resize(kRoom * 3 / 8);
  releaseUnusedCapacity(vector);
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::vector<bool> resident = residentPages(vector.data(), kRoom * sizeof(std::uint64_t));
  std::size_t firstFree = (vector.size() * sizeof(std::uint64_t) + page - 1) / page;
  for (std::size_t p = 0; p < resident.size(); ++p) {
    INFO("page ", p);
    CHECK(resident[p] == (p < firstFree));
  }
  // What it holds is unchanged.
  CHECK(vector.front() == 7);
  CHECK(vector.back() == 7);
}

TEST_CASE(
    "large buffers: the rest of the huge page a vector's capacity was rounded up to is given "
    "back") {
  // A capacity of one and a half huge pages is allocated as two, in huge
  // pages: filling it makes the second resident whole, beyond the capacity.
  constexpr std::size_t kCapacity = 3 * kHugePageBytes / 2 / sizeof(std::uint64_t);
  LargeVector<std::uint64_t> vector;
  vector.reserve(kCapacity);
  vector.resize(kCapacity, 7);
  REQUIRE(vector.capacity() == kCapacity);
  releaseUnusedCapacity(vector);
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  std::vector<bool> resident = residentPages(vector.data(), 2 * kHugePageBytes);
  std::size_t firstFree = kCapacity * sizeof(std::uint64_t) / page;
  for (std::size_t p = 0; p < resident.size(); ++p) {
    INFO("page ", p);
    CHECK(resident[p] == (p < firstFree));
  }
  CHECK(vector.back() == 7);
}

}  // namespace
}  // namespace marie::compiler
