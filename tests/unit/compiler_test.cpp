// The compiler's checks and lowering, on sources held inline and handed to
// compileFile through CompileOptions::overlays.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "compiler/check.hpp"
#include "compiler/compile.hpp"
#include "compiler/passes.hpp"
#include "ir/ir_json.hpp"

// Diagnostic lists print as `[kind line:col, ...]` when a check fails.
template <>
struct doctest::StringMaker<std::vector<std::string>> {
  static doctest::String convert(const std::vector<std::string>& items) {
    std::string out = "[";
    for (const std::string& item : items) out += (out.size() > 1 ? ", " : "") + item;
    return (out + "]").c_str();
  }
};

namespace marie::compiler {
namespace {

struct Files {
  std::map<std::string, std::string> overlays;
  CompileOptions options;
};

Compilation compileWith(const std::string& root, Files files) {
  files.options.overlays = std::move(files.overlays);
  // A stdlib folder that holds nothing, unless a test gives one.
  if (files.options.stdlibDir.empty()) files.options.stdlibDir = "no-stdlib";
  return compileFile(root, files.options);
}

Compilation compileSource(const std::string& source) {
  return compileWith("main.plan", Files{{{"main.plan", source}}, {}});
}

// Every diagnostic as `kind line:column`, in the order reported.
std::vector<std::string> found(const Compilation& c) {
  std::vector<std::string> out;
  for (const Diagnostic& d : c.diagnostics.all()) {
    std::string where = "-";
    if (d.span.valid()) {
      LineColumn at = c.sources.lineColumn(d.span.file, d.span.begin);
      where = std::to_string(at.line) + ":" + std::to_string(at.column);
    }
    out.push_back(std::string(info(d.kind).name) + " " + where);
  }
  return out;
}

using Found = std::vector<std::string>;

const Diagnostic& only(const Compilation& c) {
  REQUIRE(c.diagnostics.all().size() == 1);
  return c.diagnostics.all().front();
}

// A program that compiles cleanly, used as a base by several cases.
constexpr const char* kClean = R"(flags { path_found, at_goal }
operation plan_path();
operation drive(speed: speed = 0.4 m/s);

mission m {
  final: at_goal;
  simple plan_path() { turn_on: path_found; }
  simple drive() { initial: path_found; turn_on: at_goal; }
}
)";

TEST_CASE("a clean plan compiles to a program without diagnostics") {
  Compilation c = compileSource(kClean);
  CHECK(found(c) == Found{});
  REQUIRE(c.program);
  CHECK(c.program->mission == 0);
  CHECK(c.program->nodes.size() == 3);
}

// --- planner bounds

TEST_CASE("planner bounds are lowered, printed only where given, and read back") {
  Compilation c = compileSource(R"(flags { a, b }
operation go();
macro fix_a { final: a; simple go() { turn_on: a; } }
macro fix_b { final: b; simple go() { turn_on: b; } }
mission m {
  final: a, b;
  macros: fix_b, fix_a;
  and x { replan: off; final: a; simple go(); }
})");
  CHECK(found(c) == Found{});
  REQUIRE(c.program);
  const ir::Program& p = *c.program;
  const ir::Node& mission = p.nodes[p.mission];
  REQUIRE(mission.macroList != ir::kNone);
  CHECK(p.macroLists[mission.macroList] == std::vector<ir::MacroId>{0, 1});  // library order
  CHECK_FALSE(mission.replanOff);
  const ir::Node& x = p.nodes[mission.firstChild];
  CHECK(x.replanOff);
  CHECK(x.macroList == ir::kNone);

  std::string json = ir::writeProgramJson(p);
  CHECK(json.find(R"("replan": "off")") != std::string::npos);
  CHECK(json.find(R"("replan")") == json.rfind(R"("replan")"));  // on `x` only
  std::string error;
  std::optional<ir::Program> back = ir::readProgramJson(json, error);
  INFO(error);
  REQUIRE(back);
  CHECK(ir::writeProgramJson(*back) == json);
  CHECK(back->nodes[back->nodes[back->mission].firstChild].replanOff);

  Compilation plain = compileSource(kClean);
  REQUIRE(plain.program);
  CHECK(ir::writeProgramJson(*plain.program).find(R"("replan")") == std::string::npos);
}

TEST_CASE("planner bounds: unknown macros, places and lists that cannot achieve") {
  Compilation c = compileSource(R"(flags { a, b }
operation go();
macro fix_a { final: a; simple go() { turn_on: a; } }
macro fix_b { final: b; simple go() { turn_on: b; } }
mission m {
  final: a, b;
  macros: fix_b, fix_a;
  and x { macros: fix_a, fix_b; final: a; simple go(); }
  and y { macros: fix_b; final: a; simple go() { macros: fix_a; } }
  and z { macros: fix_aa, go; simple go(); }
})");
  CHECK(found(c) == Found{"macros_cannot_achieve 9:11", "clause_not_allowed 9:50",
                          "unknown_macro 10:19", "unknown_macro 10:27"});
  const Diagnostic& misspelt = c.diagnostics.all().at(2);
  REQUIRE(misspelt.fixes.size() == 1);
  CHECK(misspelt.fixes[0].replacement == "fix_a");
  CHECK(c.diagnostics.all().at(3).notes.size() == 1);  // `go` is an operation
}

// --- names

TEST_CASE("an undeclared flag is reported at its name with a did-you-mean fix-it") {
  Compilation c = compileSource(R"(flags { at_goal, battery_ok }
operation drive();
mission m {
  final: at_goal;
  simple drive() { initial: batery_ok; turn_on: at_goal; }
})");
  CHECK(found(c) == Found{"unused_flag 1:18", "undeclared_flag 5:29"});
  const Diagnostic& d = c.diagnostics.all().at(1);
  REQUIRE(d.fixes.size() == 1);
  CHECK(d.fixes[0].replacement == "battery_ok");
  CHECK_FALSE(c.program);
}

TEST_CASE("an undeclared operation, and a macro called as an operation") {
  Compilation c = compileSource(R"(flags { a }
operation drive();
macro get_a { final: a; simple drive() { turn_on: a; } }
mission m {
  final: a;
  simple driv();
  simple get_a();
})");
  CHECK(found(c) == Found{"undeclared_operation 6:10", "macro_called_as_operation 7:10"});
  CHECK(c.diagnostics.all()[0].fixes.at(0).replacement == "drive");
}

TEST_CASE("an unknown type and a value that is not in its enum") {
  Compilation c = compileSource(R"(flags { a }
enum place { hall, p2 }
operation go(to: place);
operation wait(for: durration);
mission m {
  simple go(to: hal) { turn_on: a; }
  simple go(to: p2);
  simple wait(for: 1 s);
})");
  CHECK(found(c) == Found{"undeclared_type 4:21", "undeclared_enum_value 6:17"});
  CHECK(c.diagnostics.all()[0].fixes.at(0).replacement == "duration");
  CHECK(c.diagnostics.all()[1].fixes.at(0).replacement == "hall");
}

TEST_CASE("a duplicate declaration points at the second with a note at the first") {
  Compilation c = compileSource(R"(flags { a }
enum a { x }
operation side();
mission m { final: a; simple side() { turn_on: a; } }
)");
  // `side` stays the built-in enum, so the call to it is not an operation.
  CHECK(found(c) == Found{"duplicate_declaration 2:6", "duplicate_declaration 3:11",
                          "undeclared_operation 4:30"});
  const Diagnostic& first = c.diagnostics.all()[0];
  REQUIRE(first.notes.size() == 1);
  CHECK(c.sources.lineColumn(first.notes[0].span.file, first.notes[0].span.begin).line == 1);
}

// --- calls and types

TEST_CASE("arguments: unknown name, missing, wrong dimension, wrong type, unknown unit") {
  Compilation c = compileSource(R"(flags { a }
operation follow_wall(side: side, distance: length, speed: speed = 0.4 m/s);
operation count(n: int, x: number, up: bool, label: string);
mission m {
  simple follow_wall(side: left, distanse: 1 m) { turn_on: a; }
  simple follow_wall(side: left, distance: 2 s);
  simple follow_wall(side: up, distance: 3 furlongs);
  simple count(n: 1.5, x: 2, up: 1, label: "ok");
  simple count(n: 1, n: 2, x: 2.5, up: true, label: x);
})");
  // Sorted by position: missing_argument (5:10) comes before unknown_argument (5:34).
  CHECK(found(c) == Found{"missing_argument 5:10", "unknown_argument 5:34", "wrong_dimension 6:44",
                          "undeclared_enum_value 7:28", "unknown_unit 7:44", "type_mismatch 8:19",
                          "type_mismatch 8:34", "duplicate_argument 9:22", "type_mismatch 9:53"});
}

// More parameters than one word of bits records as given.
TEST_CASE("a call to an operation of more than 64 parameters") {
  std::string parameters, arguments;
  for (int i = 0; i < 69; ++i) {
    parameters.append("p").append(std::to_string(i)).append(": int, ");
    arguments.append(i ? ", p" : "p").append(std::to_string(i)).append(": ");
    arguments += std::to_string(100 + i);
  }
  std::string declarations = "flags { a }\noperation wide(" + parameters + "last: int = 7);\n";

  Compilation clean = compileSource(declarations + "mission m { simple wide(" + arguments +
                                    ") { turn_on: a; } }\n");
  CHECK(found(clean).empty());
  REQUIRE(clean.program);
  REQUIRE(clean.program->calls.size() == 1);
  const std::vector<ir::Value>& values = clean.program->arguments;
  std::uint32_t first = clean.program->calls[0].firstArgument;
  REQUIRE(values.size() == first + 70);
  CHECK(values[first].integer == 100);
  CHECK(values[first + 66].integer == 166);  // past the first 64
  CHECK(values[first + 68].integer == 168);
  CHECK(values[first + 69].integer == 7);  // the default

  // p66 twice: the second is reported; every parameter not given but the
  // defaulted one is missing.
  Compilation wrong =
      compileSource(declarations + "mission m { simple wide(p66: 1, p66: 2) { turn_on: a; } }\n");
  Found reported = found(wrong);
  CHECK(std::count(reported.begin(), reported.end(), "missing_argument 3:20") == 68);
  CHECK(std::count(reported.begin(), reported.end(), "duplicate_argument 3:33") == 1);
  CHECK(reported.size() == 69);
}

TEST_CASE("a default of the wrong type is reported at the default") {
  Compilation c = compileSource(R"(flags { a }
operation drive(speed: speed = 3 m);
mission m { simple drive() { turn_on: a; } }
)");
  CHECK(found(c) == Found{"wrong_dimension 2:32"});
}

// --- structure

TEST_CASE("leaf placement: elementary only inside action, nothing else inside it") {
  Compilation c = compileSource(R"(flags { a }
operation op();
mission m {
  elementary op();
  action {
    simple op();
    and { }
    elementary op() { turn_on: a; }
  }
})");
  CHECK(found(c) == Found{"elementary_outside_action 4:3", "simple_inside_action 6:5",
                          "composite_inside_action 7:5"});
}

TEST_CASE("clauses on the wrong kind of node, and negative counts") {
  Compilation c = compileSource(R"(flags { a }
operation op();
mission m {
  max_retries: 2;
  or {
    max_retries: -1;
    concurrency: any;
    simple op() { max_replans: 1; turn_on: a; }
  }
  and { timeout: 2 s; }
})");
  CHECK(found(c) == Found{"clause_not_allowed 4:3", "negative_count 6:18", "clause_not_allowed 7:5",
                          "clause_not_allowed 8:19", "clause_not_allowed 10:9"});
}

// --- conditions

TEST_CASE("turn lists: sensor flags, a flag in both lists, a flag twice") {
  Compilation c = compileSource(R"(flags { a, b }
sensors { obstacle }
operation op();
mission m {
  final: a;
  simple op() { turn_on: a, obstacle; turn_off: b, a; }
  simple op() { turn_off: b, b; turn_on: a, b; initial: obstacle; }
})");
  CHECK(found(c) == Found{"sensor_in_turn_list 6:29", "flag_in_both_turn_lists 6:52",
                          "duplicate_flag_in_list 7:30", "flag_in_both_turn_lists 7:45"});
}

TEST_CASE("a self-contradicting condition points at the later literal, its `!` included") {
  Compilation c = compileSource(R"(flags { a, b }
operation op();
macro get_b { final: b; simple op() { initial: a, !a, a; turn_on: b; } }
mission m { final: b; simple op() { turn_on: a; } }
)");
  CHECK(found(c) == Found{"contradictory_condition 3:51"});
}

TEST_CASE("an initial against an inherited during, with a note at the during") {
  Compilation c = compileSource(R"(flags { a, b }
operation op();
mission m {
  final: b;
  simple op() { turn_on: a; }
  and {
    during: !a;
    or {
      simple op() { initial: a; turn_on: b; }
    }
  }
})");
  const Diagnostic& d = only(c);
  CHECK(found(c) == Found{"initial_contradicts_during 9:30"});
  REQUIRE(d.notes.size() == 1);
  LineColumn note = c.sources.lineColumn(d.notes[0].span.file, d.notes[0].span.begin);
  CHECK(note.line == 7);
  CHECK(note.column == 13);
}

TEST_CASE("a goal that nothing can make true is unreachable; a macro can reach it") {
  Compilation c = compileSource(R"(flags { a, b, c = true }
sensors { s }
operation op();
macro get_b { initial: s; final: b; simple op() { turn_on: b; } }
mission m {
  final: a, b, !c;
  or { simple op() { initial: b; turn_off: c; } }
})");
  CHECK(found(c) == Found{"unreachable_goal 6:10"});
}

TEST_CASE("reachability follows chains: a node waits for what another turns on") {
  Compilation c = compileSource(R"(flags { a, b, goal }
operation op();
mission m {
  final: goal;
  or {
    simple op() { initial: b; turn_on: goal; }
    simple op() { initial: a; turn_on: b; }
    simple op() { turn_on: a; }
  }
})");
  CHECK(found(c) == Found{});
}

// --- warnings

TEST_CASE("an and successor whose initial can never hold after its predecessors") {
  Compilation c = compileSource(R"(flags { a, b = true, goal }
sensors { s }
operation op();
mission m {
  final: goal;
  simple op() { turn_off: b; }
  simple op() { initial: s, !a, b; turn_on: goal; }
  simple op() { initial: a; }
})");
  CHECK(found(c) == Found{"successor_never_starts 7:33", "successor_never_starts 8:26"});
  CHECK(c.program);  // warnings only
}

TEST_CASE("the flow analysis forgets what a subtree or the planner may change") {
  Compilation c = compileSource(R"(flags { a, goal }
operation op();
macro set_a { final: goal; simple op() { turn_on: a, goal; } }
mission m {
  final: goal;
  and { final: goal; }
  simple op() { initial: a; turn_on: goal; }
})");
  CHECK(found(c) == Found{});
}

TEST_CASE("an or successor shadowed by an earlier one with a weaker initial") {
  Compilation c = compileSource(R"(flags { a, b, goal }
operation op();
mission m {
  final: goal;
  or {
    max_retries: 1;
    simple op() { initial: a; turn_on: goal; }
    simple op() { initial: a; turn_on: goal; }
    simple op() { initial: b, a; turn_on: goal; }
  }
  simple op() { turn_on: a, b; }
})");
  const Diagnostic& d = only(c);
  CHECK(found(c) == Found{"shadowed_or_successor 9:5"});
  REQUIRE(d.notes.size() == 1);
  CHECK(c.sources.lineColumn(d.notes[0].span.file, d.notes[0].span.begin).line == 7);
}

TEST_CASE("an or that may choose again runs the later successor: not shadowed") {
  Compilation c = compileSource(R"(flags { a, b, goal }
operation op();
mission m {
  final: goal;
  or {
    simple op() { initial: a; turn_on: goal; }
    simple op() { initial: b, a; turn_on: goal; }
  }
  simple op() { turn_on: a, b; }
})");
  CHECK(found(c) == Found{});
}

TEST_CASE("no warning at the place of an error, nor one that only follows from it") {
  // `at_gaol` is undeclared: the macro is not also said to achieve nothing.
  Compilation c = compileSource(R"(flags { a = true, goal }
operation op();
macro reach { initial: a; final: at_gaol; simple op() { turn_on: goal; } }
mission m { final: goal; simple op() { turn_on: goal; } }
)");
  CHECK(found(c) == Found{"undeclared_flag 3:34"});
}

TEST_CASE("a file of declarations only reports no unused flag or enum") {
  Compilation library = compileWith(
      "decls.macro", Files{{{"decls.macro", "flags { a, b }\nenum place { hall }\n"}}, {}});
  CHECK(found(library) == Found{});
  // With a macro in the file, the declarations are expected to be used.
  Compilation macros =
      compileWith("lib.macro", Files{{{"lib.macro",
                                       "flags { a, b }\noperation op();\nmacro m { final: a; "
                                       "simple op() { turn_on: a; } }\n"}},
                                     {}});
  CHECK(found(macros) == Found{"unused_flag 1:12"});
}

TEST_CASE("a number without a unit where a quantity is expected is a type error with a fix-it") {
  Compilation c = compileSource(R"(flags { goal }
operation drive(distance: length);
mission m {
  final: goal;
  simple drive(distance: 3) { timeout: 5; turn_on: goal; }
})");
  CHECK(found(c) == Found{"type_mismatch 5:26", "type_mismatch 5:40"});
  REQUIRE(c.diagnostics.all().size() == 2);
  REQUIRE(c.diagnostics.all()[0].fixes.size() == 1);
  CHECK(c.diagnostics.all()[0].fixes[0].replacement == "3 m");
  REQUIRE(c.diagnostics.all()[1].fixes.size() == 1);
  CHECK(c.diagnostics.all()[1].fixes[0].replacement == "5 s");
}

TEST_CASE("unused flags, enums and macros of the root file; a macro that achieves nothing") {
  Compilation c = compileSource(R"(flags { a, spare, lonely }
enum colour { red }
operation op();
macro helper { initial: a; final: a; simple op(); }
macro orphan { final: spare; simple op() { turn_on: spare; } }
macro silent { simple op(); }
mission m { final: a; simple op() { turn_on: a; } }
)");
  CHECK(found(c) == Found{"unused_flag 1:19", "unused_enum 2:6", "macro_achieves_nothing_new 4:7",
                          "unused_macro 5:7"});
}

TEST_CASE("a macro that achieves another macro's precondition is used") {
  Compilation c = compileSource(R"(flags { a, b }
operation op();
macro first { final: a; simple op() { turn_on: a; } }
macro second { initial: a; final: b; simple op() { turn_on: b; } }
mission m { final: b; }
)");
  CHECK(found(c) == Found{});
}

TEST_CASE("every diagnostic of one run is reported, sorted by position") {
  Compilation c = compileSource(R"(flags { a }
operation op();
mission m {
  simple op() { initial: zz; }
  elementary op();
  simple nope();
})");
  CHECK(found(c) == Found{"unused_flag 1:9", "undeclared_flag 4:26",
                          "elementary_outside_action 5:3", "undeclared_operation 6:10"});
}

// --- lowering

TEST_CASE("the IR: links, sibling names, SI values, defaults and shared conditions") {
  Compilation c = compileSource(R"(flags { a, b = true }
sensors { s }
operation drive(distance: length, speed: speed = 0.4 m/s, turn: angle = 90 deg);
operation wait(for: duration);
mission hallway {
  final: a;
  and go {
    simple drive(distance: 250 cm) { initial: b, !s; timeout: 1.5 min; }
    simple drive(distance: 3 mm) { initial: !s, b; }
    simple wait(for: 200 ms) { turn_on: a; turn_off: b; }
    or { max_retries: 2; simple drive(distance: 1 m); }
    or { simple drive(distance: 1 m); }
    action { concurrency: any; elementary d: drive(distance: 1 m); }
  }
}
macro again { final: a; simple wait(for: 1 s) { turn_on: a; } }
)");
  CHECK(found(c) == Found{});
  REQUIRE(c.program);
  const ir::Program& p = *c.program;
  REQUIRE(p.nodes.size() == 13);
  CHECK(p.flags.size() == 3);
  CHECK(p.str(p.flags[2].name) == "s");
  CHECK(p.flags[2].sensor);
  CHECK(p.flags[1].initial);

  // Preorder: the mission tree, then the macro tree.
  CHECK(p.mission == 0);
  CHECK(p.path(0) == "hallway");
  CHECK(p.path(1) == "hallway/go");
  CHECK(p.path(2) == "hallway/go/drive");
  CHECK(p.path(3) == "hallway/go/drive#2");
  CHECK(p.path(4) == "hallway/go/wait");
  CHECK(p.path(5) == "hallway/go/or");
  CHECK(p.path(6) == "hallway/go/or/drive");
  CHECK(p.path(7) == "hallway/go/or#2");
  CHECK(p.path(9) == "hallway/go/action");
  CHECK(p.path(10) == "hallway/go/action/d");
  CHECK(p.path(11) == "again");
  CHECK(p.path(12) == "again/wait");
  REQUIRE(p.macros.size() == 1);
  CHECK(p.macros[0].root == 11);
  CHECK(p.nodes[11].parent == ir::kNone);

  CHECK(p.nodes[1].parent == 0);
  CHECK(p.nodes[1].firstChild == 2);
  CHECK(p.nodes[2].nextSibling == 3);
  CHECK(p.nodes[9].nextSibling == ir::kNone);
  CHECK(p.nodes[5].maxRetries == 2);
  CHECK(p.nodes[7].maxRetries == ir::kNoRetryLimit);
  CHECK(p.nodes[5].maxReplans == ir::kDefaultMaxReplans);
  CHECK(p.nodes[9].concurrencyAny);
  CHECK(p.nodes[2].timeoutMs == 90000);
  CHECK(p.nodes[3].timeoutMs == ir::kNoTimeout);

  // The same literals in another order are one condition.
  CHECK(p.nodes[2].initial == p.nodes[3].initial);
  CHECK(p.nodes[2].initial != ir::kEmpty);
  CHECK(p.nodes[0].final == p.nodes[11].final);
  std::vector<std::uint64_t> status = p.initialStatus();  // b true
  CHECK(p.holds(p.nodes[2].initial, status.data()));
  CHECK(p.mustTrue(p.nodes[4].turns)[0] == 1);   // turn_on: a
  CHECK(p.mustFalse(p.nodes[4].turns)[0] == 2);  // turn_off: b

  // Arguments in parameter order, defaults filled in, in SI units.
  const ir::Call& first = p.calls.at(p.nodes[2].call);
  CHECK(p.str(p.operations[first.operation].name) == "drive");
  CHECK(p.arguments[first.firstArgument].number == doctest::Approx(2.5));
  CHECK(p.arguments[first.firstArgument + 1].number == doctest::Approx(0.4));
  CHECK(p.arguments[first.firstArgument + 2].number == doctest::Approx(std::numbers::pi / 2));
  CHECK(p.arguments[p.calls.at(p.nodes[3].call).firstArgument].number == doctest::Approx(0.003));
  CHECK(p.arguments[p.calls.at(p.nodes[4].call).firstArgument].number == doctest::Approx(0.2));
  CHECK(p.nodeSpans.size() == p.nodes.size());
  CHECK(c.sources.lineColumn(p.nodeSpans[2].file, p.nodeSpans[2].begin).column == 5);
}

TEST_CASE("the built-in side enum and enum arguments lower to value indexes") {
  Compilation c = compileSource(R"(flags { a }
enum place { hall, p2 }
operation go(to: place, side: side = right);
mission m { final: a; simple go(to: p2) { turn_on: a; } }
)");
  REQUIRE(c.program);
  const ir::Program& p = *c.program;
  REQUIRE(p.enums.size() == 2);
  CHECK(p.str(p.enums[0].name) == "side");
  const ir::Call& call = p.calls.at(p.nodes[1].call);
  CHECK(p.arguments[call.firstArgument].enumValue == 1);
  CHECK(p.arguments[call.firstArgument + 1].enumValue == 1);
}

// --- files and imports

TEST_CASE("imports: relative to the importer, then -I, then the stdlib folder") {
  Files files;
  files.overlays["plans/main.plan"] = R"(import "lib/nav.macro";
import "extra.macro";
import "std.macro";
mission m { final: a, b, c; }
)";
  files.overlays["plans/lib/nav.macro"] =
      "flags { a }\noperation op();\nmacro get_a { final: a; simple op() { turn_on: a; } }\n";
  files.overlays["include/extra.macro"] =
      "flags { b }\nmacro get_b { final: b; simple op() { turn_on: b; } }\n";
  files.overlays["stdlib/std.macro"] =
      "flags { c }\nmacro get_c { final: c; simple op() { turn_on: c; } }\n";
  files.options.includeDirs = {"include"};
  files.options.stdlibDir = "stdlib";
  Compilation c = compileWith("plans/main.plan", files);
  CHECK(found(c) == Found{});
  REQUIRE(c.program);
  REQUIRE(c.program->macros.size() == 3);
  CHECK(c.program->str(c.program->macros[0].name) == "get_a");
  CHECK(c.program->str(c.program->macros[2].name) == "get_c");
  CHECK(c.files.size() == 4);
}

TEST_CASE("a diamond re-import loads the shared file once") {
  Files files;
  files.overlays["main.plan"] =
      "import \"left.macro\";\nimport \"right.macro\";\nmission m { final: a; }\n";
  files.overlays["left.macro"] = "import \"base.macro\";\n";
  files.overlays["right.macro"] = "import \"base.macro\";\n";
  files.overlays["base.macro"] =
      "flags { a }\noperation op();\nmacro get_a { final: a; simple op() { turn_on: a; } }\n";
  Compilation c = compileWith("main.plan", files);
  CHECK(found(c) == Found{});
  CHECK(c.files.size() == 4);
}

TEST_CASE("an import cycle is reported at the import that closes it, naming the cycle") {
  Files files;
  files.overlays["a.plan"] = "import \"b.macro\";\nmission m { }\n";
  files.overlays["b.macro"] = "import \"c.macro\";\n";
  files.overlays["c.macro"] = "\nimport \"b.macro\";\n";
  Compilation c = compileWith("a.plan", files);
  const Diagnostic& d = only(c);
  CHECK(found(c) == Found{"import_cycle 2:8"});
  CHECK(d.message == "import cycle: b.macro -> c.macro -> b.macro");
}

TEST_CASE("a missing import lists the folders searched; a directory is not a file") {
  Files files;
  files.overlays["main.plan"] = "import \"nowhere.macro\";\nmission m { }\n";
  files.options.includeDirs = {"inc"};
  Compilation c = compileWith("main.plan", files);
  const Diagnostic& d = only(c);
  CHECK(found(c) == Found{"import_not_found 1:8"});
  REQUIRE(d.notes.size() == 1);
  CHECK(d.notes[0].message.find("`inc`") != std::string::npos);
  CHECK(d.notes[0].message.find("`no-stdlib`") != std::string::npos);

  Files dir;
  dir.overlays["main.plan"] =
      std::string("import \"") + MARIE_SOURCE_DIR + "/tests\";\nmission m { }\n";
  CHECK(found(compileWith("main.plan", dir)) == Found{"import_not_a_file 1:8"});
}

TEST_CASE("what each kind of file may hold") {
  Files files;
  files.overlays["main.plan"] = "import \"lib.macro\";\nflags { a }\n";
  files.overlays["lib.macro"] = "mission inner { }\n";
  CHECK(found(compileWith("main.plan", files)) ==
        Found{"mission_missing 1:1", "mission_in_import 1:1"});

  Files twice;
  twice.overlays["main.plan"] = "mission a { }\nmission b { }\n";
  CHECK(found(compileWith("main.plan", twice)) == Found{"mission_twice 2:1"});

  Files library;
  library.overlays["lib.macro"] = "mission a { }\nworld w { }\n";
  CHECK(found(compileWith("lib.macro", library)) ==
        Found{"mission_in_library 1:1", "world_misplaced 2:1"});
}

TEST_CASE("--library files come after the program's own macros") {
  Files files;
  files.overlays["main.plan"] =
      "flags { a }\noperation op();\nmacro own { final: a; simple op() { turn_on: a; } }\n"
      "mission m { final: a; }\n";
  files.overlays["extra.macro"] = "macro more { final: a; simple op() { turn_on: a; } }\n";
  files.options.libraryFiles = {"extra.macro"};
  Compilation c = compileWith("main.plan", files);
  CHECK(found(c) == Found{});
  REQUIRE(c.program);
  REQUIRE(c.program->macros.size() == 2);
  CHECK(c.program->str(c.program->macros[1].name) == "more");
}

TEST_CASE("a file that cannot be read is an error without a location") {
  Compilation c = compileWith("missing.plan", Files{});
  CHECK(found(c) == Found{"cannot_read_file -"});
}

TEST_CASE("a file longer than a read block is read whole") {
  // 200,000 bytes of comments, then an error on the last line: the position
  // shows that every byte before it was read.
  std::string text;
  while (text.size() < 200000) text += "// a comment line to make the file long\n";
  const std::size_t lines = std::count(text.begin(), text.end(), '\n');
  text += "mission m { final: undeclared; }\n";
  const std::string path =
      (std::filesystem::temp_directory_path() / "marie_long_file.plan").string();
  {
    std::ofstream out(path, std::ios::binary);
    out << text;
  }
  Compilation c = compileWith(path, Files{});
  std::filesystem::remove(path);
  CHECK(found(c) == Found{"undeclared_flag " + std::to_string(lines + 1) + ":20"});
}

TEST_CASE("checkFile reports what compileFile reports, and builds no program") {
  const std::string source =
      "flags { a, b, unused }\n"
      "operation go(d: length = 2 m);\n"
      "mission m {\n"
      "  final: b;\n"
      "  simple go() { turn_on: a; }\n"
      "  simple go(d: 5 m) { initial: !a; turn_on: b; }\n"
      "}\n";
  Files files{{{"main.plan", source}}, {}};
  files.options.stdlibDir = "no-stdlib";
  files.options.overlays = files.overlays;
  Compilation compiled = compileFile("main.plan", files.options);
  Compilation checked = checkFile("main.plan", files.options);
  CHECK(found(checked) == found(compiled));
  CHECK(found(checked) == Found{"unused_flag 1:15", "successor_never_starts 6:32"});
  CHECK(compiled.program.has_value());
  CHECK_FALSE(checked.program.has_value());
}

TEST_CASE("interning after lowering finds the names the program already holds") {
  Compilation c = compileSource(
      "flags { ready }\noperation go();\nmission m { simple go() { turn_on: ready; } }\n");
  REQUIRE(c.program);
  ir::Program& program = *c.program;
  const std::size_t strings = program.strings.size();
  CHECK(program.intern("ready") == program.flags[0].name);
  CHECK(program.intern("go") == program.operations[0].name);
  CHECK(program.strings.size() == strings);
  ir::StringId added = program.intern("a new name");
  CHECK(added == strings);
  CHECK(program.intern("a new name") == added);
}

TEST_CASE("adding a condition after lowering finds the conditions the program already holds") {
  Compilation c = compileSource(
      "flags { ready, clear }\noperation go();\n"
      "mission m { simple go() { initial: ready, !clear; turn_on: clear; } }\n");
  REQUIRE(c.program);
  ir::Program& program = *c.program;
  const ir::Node& leaf = program.nodes[1];
  const std::uint32_t conditions = program.conditionCount();
  CHECK(program.addCondition(std::vector<ir::FlagId>{0}, std::vector<ir::FlagId>{1}) ==
        leaf.initial);
  CHECK(program.addCondition(std::vector<ir::FlagId>{1}, std::vector<ir::FlagId>{}) == leaf.turns);
  CHECK(program.addCondition(std::vector<ir::FlagId>{}, std::vector<ir::FlagId>{}) == ir::kEmpty);
  CHECK(program.conditionCount() == conditions);
  ir::CondId added = program.addCondition(std::vector<ir::FlagId>{}, std::vector<ir::FlagId>{0});
  CHECK(added == conditions);
  CHECK(program.addCondition(std::vector<ir::FlagId>{}, std::vector<ir::FlagId>{0}) == added);
}

// A mission of `leaves` leaves, in `and` nodes of ten.
std::string largePlan(int leaves, const char* goal) {
  std::string out =
      "flags { a, b, goal, c = true }\noperation op(times: int = 1);\nmission m {\n  final: ";
  out += goal;
  out += ";\n";
  for (int i = 0; i < leaves; ++i) {
    if (i % 10 == 0) out += "  and {\n";
    out += "    simple op(times: " + std::to_string(i) + ") { turn_on: " + (i % 2 ? "a" : "b") +
           "; }\n";
    if (i % 10 == 9) out += "  }\n";
  }
  return out + "  simple op() { initial: c; turn_on: goal; }\n}\n";
}

// `large.plan`, a plan large enough that the lowering runs beside the later
// checks (compiler/compile.cpp), with `goal` as its mission's goal.
CompileOptions largeProgram(const char* goal) {
  CompileOptions options;
  options.stdlibDir = "no-stdlib";
  options.overlays["large.plan"] = largePlan(6000, goal);
  return options;
}

TEST_CASE("a large program lowered beside the later checks is the program lowered after them") {
  CompileOptions options = largeProgram("goal");
  Compilation concurrent = compileFile("large.plan", options);
  REQUIRE(concurrent.program);
  CHECK(found(concurrent) == Found{});
  CHECK(concurrent.program->nodes.size() > 6000);
  // The same passes one after the other, as for a small program.
  Compilation sequential;
  Model model;
  REQUIRE(loadProgram("large.plan", options, sequential, model));
  checkProgram(model, sequential.diagnostics);
  CHECK(ir::writeProgramJson(*concurrent.program) == ir::writeProgramJson(lowerProgram(model)));
}

TEST_CASE("a large program with an error from the checks after resolution has no program") {
  // Nothing turns `c` off: the goal is unreachable (a check that runs while the
  // program is lowered).
  Compilation c = compileFile("large.plan", largeProgram("!c"));
  CHECK_FALSE(c.program);
  CHECK(found(c) == Found{"unreachable_goal 4:10"});
}

}  // namespace
}  // namespace marie::compiler
