// Unit tests of the grammar and the parser: the grammar is free of left
// recursion and empty loops, every construct parses to the expected tree,
// and every syntax error has its message and its position.
#include <doctest/doctest.h>

#include <atomic>
#include <string>
#include <tao/pegtl/contrib/analyze.hpp>
#include <thread>
#include <vector>

#include "grammar/grammar.hpp"
#include "grammar/parse.hpp"

namespace {

using namespace marie;

struct Parsed {
  SourceManager sources;
  Diagnostics diags;
  ast::File file;
  FileId id = kNoFile;

  std::string_view text(Span span) const { return sources.text(span); }
  // `line:column` of diagnostic `i`.
  std::string where(std::size_t i = 0) const {
    const Diagnostic& d = diags.all().at(i);
    LineColumn at = sources.lineColumn(d.span.file, d.span.begin);
    return std::to_string(at.line) + ":" + std::to_string(at.column);
  }
  const Diagnostic& only() const {
    REQUIRE(diags.all().size() == 1);
    return diags.all().front();
  }
};

Parsed parseText(std::string text, std::string path = "test.plan") {
  Parsed p;
  p.id = p.sources.add(std::move(path), std::move(text));
  p.file = grammar::parse(p.sources, p.id, p.diags);
  return p;
}

template <typename T>
const T& declaration(const Parsed& p, std::size_t i) {
  REQUIRE(i < p.file.declarations.size());
  REQUIRE(std::holds_alternative<T>(p.file.declarations[i]));
  return std::get<T>(p.file.declarations[i]);
}

// `depth` nested `and { ... }` nodes in a mission.
std::string nestedPlan(std::size_t depth) {
  std::string text = "mission m {\n";
  for (std::size_t i = 0; i < depth; ++i) text += "and {\n";
  for (std::size_t i = 0; i < depth; ++i) text += "}\n";
  return text + "}\n";
}

}  // namespace

TEST_CASE("the grammar has no left recursion and no empty loops") {
  CHECK(tao::pegtl::analyze<grammar::file>(-1) == 0);
}

TEST_CASE("the syntax tree's records are compact") {
  // What a leaf costs in a large plan (docs/performance.md): lists, pointers
  // and spans pack without padding, spans that follow from others are not
  // kept, and what a record holds only for some kinds shares its bytes.
  CHECK(sizeof(ast::List<ast::Node>) == 12);
  CHECK(alignof(ast::List<ast::Node>) == 4);
  CHECK(sizeof(ast::Ident) == 20);
  CHECK(alignof(ast::Ident) == 4);
  CHECK(sizeof(ast::Literal) == 24);
  CHECK(sizeof(ast::Value) == 28);
  CHECK(sizeof(ast::Argument) == 48);
  CHECK(sizeof(ast::Clause) == 28);
  CHECK(sizeof(ast::Call) == 36);
  CHECK(sizeof(ast::Node) == 64);
}

TEST_CASE("a node's label is kept with the node or just before its clauses") {
  Parsed p = parseText(R"(operation op();
mission m {
  and outer { simple bare: op(); simple full: op() { initial: a; final: b; } simple op(); }
}
)");
  REQUIRE(p.diags.all().empty());
  const ast::Tree& tree = declaration<ast::Tree>(p, 1);
  REQUIRE(tree.successors.size() == 1);
  ast::Node outer = tree.successors[0];  // a copy keeps a composite's label
  REQUIRE(outer.label() != nullptr);
  CHECK(outer.label()->text() == "outer");
  CHECK(p.text(outer.label()->span) == "outer");
  CHECK(outer.label() != tree.successors[0].label());  // kept in the node, not the arena
  REQUIRE(outer.successors().size() == 3);
  const ast::Node& bare = outer.successors()[0];
  REQUIRE(bare.label() != nullptr);
  CHECK(bare.label()->text() == "bare");
  CHECK(bare.clauses.empty());
  const ast::Node& full = outer.successors()[1];
  REQUIRE(full.label() != nullptr);
  CHECK(full.label()->text() == "full");
  REQUIRE(full.clauses.size() == 2);
  CHECK(p.text(full.clauses[1].span) == "final: b;");
  // A leaf's label is in the arena just before its clauses, with or without clauses.
  CHECK(reinterpret_cast<const ast::Ident*>(full.clauses.data()) - 1 == full.label());
  CHECK(reinterpret_cast<const ast::Ident*>(bare.clauses.data()) - 1 == bare.label());
  CHECK(full.call().operation.text() == "op");
  CHECK(outer.successors()[2].label() == nullptr);
}

TEST_CASE("the parser counts the records the checker sizes its vectors to") {
  Parsed p = parseText(R"(operation op(k: int);
mission m {
  initial: a;
  and { simple op(k: 1) { initial: !a, b; turn_on: c, d, e; } simple op(k: 2); or { } }
}
macro fix {
  simple op(k: 3) { final: a; }
}
)");
  REQUIRE(p.diags.all().empty());
  CHECK(p.file.counts.nodes == 5);      // and, its three successors, the macro's leaf
  CHECK(p.file.counts.literals == 7);   // the roots' and the leaves' conditions and turn lists
  CHECK(p.file.counts.arguments == 3);  // one a call
}

TEST_CASE("spans and values the syntax tree derives rather than keeps") {
  Parsed p = parseText(R"(flags { a, b }
operation op(k: int, x: number);
mission m {
  max_replans: 4;
  simple op(k: 7, x: 2.5) {
    initial: ! /* not */ a, b;
    turn_on: a;
    timeout: 3 s;
  }
  elementary op(k: -2, x: 1);
}
)");
  REQUIRE(p.diags.all().empty());
  const auto& mission = declaration<ast::Tree>(p, 2);
  CHECK(p.text(mission.clauses[0].keyword()) == "max_replans");
  const ast::Node& leaf = mission.successors.at(0);
  CHECK(p.text(leaf.keyword()) == "simple");
  CHECK(p.text(leaf.call().span()) == "op(k: 7, x: 2.5)");
  CHECK(p.text(mission.successors.at(1).keyword()) == "elementary");

  // A literal's span starts at its `!`, whatever lies between.
  const ast::Clause& initial = leaf.clauses.at(0);
  CHECK(p.text(initial.keyword()) == "initial");
  REQUIRE(initial.condition().literals.size() == 2);
  const ast::Literal& negated = initial.condition().literals[0];
  CHECK(negated.negated());
  CHECK(p.text(negated.span()) == "! /* not */ a");
  CHECK(p.text(negated.flag.span) == "a");
  CHECK_FALSE(initial.condition().literals[1].negated());
  CHECK(p.text(initial.condition().literals[1].span()) == "b");
  CHECK(initial.flags().empty());
  CHECK(&initial.value() == &ast::kNoValue);

  // Each clause holds only what its kind has.
  const ast::Clause& turnOn = leaf.clauses.at(1);
  CHECK(p.text(turnOn.keyword()) == "turn_on");
  REQUIRE(turnOn.flags().size() == 1);
  CHECK(turnOn.flags()[0].text() == "a");
  CHECK(turnOn.condition().literals.empty());
  CHECK(&turnOn.value() == &ast::kNoValue);
  const ast::Clause& timeout = leaf.clauses.at(2);
  CHECK(p.text(timeout.keyword()) == "timeout");
  CHECK(timeout.value().number() == 3);
  CHECK(timeout.value().text() == "s");
  CHECK(p.text(timeout.value().unitSpan()) == "s");
  CHECK(timeout.flags().empty());
  CHECK(timeout.condition().literals.empty());

  // An integer reads as a number too; a number has no integer.
  const ast::Value& seven = leaf.call().arguments.at(0).value;
  CHECK(seven.kind == ast::Value::Kind::Int);
  CHECK(seven.integer() == 7);
  CHECK(seven.number() == 7.0);
  const ast::Value& real = leaf.call().arguments.at(1).value;
  CHECK(real.kind == ast::Value::Kind::Number);
  CHECK(real.number() == 2.5);
  CHECK(real.integer() == 0);
  CHECK(mission.successors.at(1).call().arguments.at(0).value.integer() == -2);
  CHECK(mission.successors.at(1).call().arguments.at(0).value.number() == -2.0);
}

TEST_CASE("reserved words") {
  // docs/reference.md section 1.
  for (const char* word :
       {"import",  "flags", "sensors", "enum",     "operation",   "mission",     "macro",
        "world",   "and",   "or",      "action",   "simple",      "elementary",  "initial",
        "during",  "final", "turn_on", "turn_off", "max_retries", "concurrency", "max_replans",
        "timeout", "true",  "false",   "init",     "at",          "on",          "after"}) {
    CAPTURE(word);
    CHECK(grammar::isReservedWord(word));
  }
  CHECK_FALSE(grammar::isReservedWord("all"));
  CHECK_FALSE(grammar::isReservedWord("ok"));
  CHECK_FALSE(grammar::isReservedWord("length"));
  CHECK_FALSE(grammar::isReservedWord("And"));
}

TEST_CASE("declarations parse to the expected tree") {
  Parsed p = parseText(R"(import "nav/navigation.macro";
flags   { localized = true, path_found, at_hall = false }
sensors { obstacle }
enum place { hall, p2b }
operation plan_path(target: place);
operation drive_path(speed: speed = 0.4 m/s, name: string = "a\"b\\c\n", n: int = -2);
operation stop();
)");
  REQUIRE(p.diags.all().empty());
  REQUIRE(p.file.declarations.size() == 7);

  const auto& import = declaration<ast::Import>(p, 0);
  CHECK(import.path == "nav/navigation.macro");
  CHECK(p.text(import.pathSpan) == "\"nav/navigation.macro\"");
  CHECK(p.text(import.keyword) == "import");
  CHECK(p.text(import.span) == "import \"nav/navigation.macro\";");

  const auto& flags = declaration<ast::FlagBlock>(p, 1);
  CHECK_FALSE(flags.sensors);
  REQUIRE(flags.flags.size() == 3);
  CHECK(flags.flags[0].name.text() == "localized");
  CHECK(flags.flags[0].initial);
  REQUIRE(flags.flags[0].initialSpan.has_value());
  CHECK(p.text(*flags.flags[0].initialSpan) == "true");
  CHECK_FALSE(flags.flags[1].initial);
  CHECK_FALSE(flags.flags[1].initialSpan.has_value());
  CHECK_FALSE(flags.flags[2].initial);
  CHECK(flags.flags[2].initialSpan.has_value());
  CHECK(p.text(flags.span) == "flags   { localized = true, path_found, at_hall = false }");

  const auto& sensors = declaration<ast::FlagBlock>(p, 2);
  CHECK(sensors.sensors);
  REQUIRE(sensors.flags.size() == 1);
  CHECK(p.text(sensors.flags[0].name.span) == "obstacle");

  const auto& place = declaration<ast::EnumDeclaration>(p, 3);
  CHECK(place.name.text() == "place");
  REQUIRE(place.values.size() == 2);
  CHECK(place.values[1].text() == "p2b");

  const auto& planPath = declaration<ast::OperationDeclaration>(p, 4);
  CHECK(planPath.name.text() == "plan_path");
  REQUIRE(planPath.parameters.size() == 1);
  CHECK(planPath.parameters[0].name.text() == "target");
  CHECK(planPath.parameters[0].type.text() == "place");
  CHECK_FALSE(planPath.parameters[0].defaultValue.has_value());

  const auto& drive = declaration<ast::OperationDeclaration>(p, 5);
  REQUIRE(drive.parameters.size() == 3);
  const ast::Value& speed = drive.parameters[0].defaultValue.value();
  CHECK(speed.kind == ast::Value::Kind::Quantity);
  CHECK(speed.number() == doctest::Approx(0.4));
  CHECK(speed.text() == "m/s");
  CHECK(p.text(speed.span) == "0.4 m/s");
  CHECK(p.text(speed.unitSpan()) == "m/s");
  const ast::Value& name = drive.parameters[1].defaultValue.value();
  CHECK(name.kind == ast::Value::Kind::String);
  CHECK(name.text() == "a\"b\\c\n");
  const ast::Value& n = drive.parameters[2].defaultValue.value();
  CHECK(n.kind == ast::Value::Kind::Int);
  CHECK(n.integer() == -2);

  const auto& stop = declaration<ast::OperationDeclaration>(p, 6);
  CHECK(stop.parameters.empty());
  CHECK(p.text(stop.span) == "operation stop();");
}

TEST_CASE("values of every kind") {
  Parsed p = parseText(R"(mission m {
  simple op(a: true, b: false, c: 42, d: 0.4, e: 1e3, f: -2, g: -1.5e-2, h: "x\ty",
            i: 3 m, j: 90 deg, k: 250ms, l: 2 min, m: hall, n: 3 furlong);
})");
  REQUIRE(p.diags.all().empty());
  const auto& args = declaration<ast::Tree>(p, 0).successors.at(0).call().arguments;
  REQUIRE(args.size() == 14);
  using K = ast::Value::Kind;
  CHECK(args[0].value.kind == K::Bool);
  CHECK(args[0].value.boolean);
  CHECK(args[1].value.kind == K::Bool);
  CHECK_FALSE(args[1].value.boolean);
  CHECK(args[2].value.kind == K::Int);
  CHECK(args[2].value.integer() == 42);
  CHECK(args[3].value.kind == K::Number);
  CHECK(args[3].value.number() == doctest::Approx(0.4));
  CHECK(args[4].value.kind == K::Number);
  CHECK(args[4].value.number() == doctest::Approx(1000));
  CHECK(args[5].value.kind == K::Int);
  CHECK(args[5].value.integer() == -2);
  CHECK(args[6].value.kind == K::Number);
  CHECK(args[6].value.number() == doctest::Approx(-0.015));
  CHECK(args[7].value.kind == K::String);
  CHECK(args[7].value.text() == "x\ty");
  CHECK(args[8].value.kind == K::Quantity);
  CHECK(args[8].value.number() == doctest::Approx(3));
  CHECK(args[8].value.text() == "m");
  CHECK(args[9].value.text() == "deg");
  CHECK(args[10].value.text() == "ms");
  CHECK(args[10].value.number() == doctest::Approx(250));
  CHECK(p.text(args[10].value.span) == "250ms");
  CHECK(args[11].value.text() == "min");
  CHECK(args[12].value.kind == K::Name);
  CHECK(args[12].value.text() == "hall");
  // Units are stored as written; the compiler reports an unknown one.
  CHECK(args[13].value.kind == K::Quantity);
  CHECK(args[13].value.text() == "furlong");
  CHECK(p.text(args[0].name.span) == "a");
  CHECK(p.text(args[7].value.span) == "\"x\\ty\"");
}

TEST_CASE("nodes, labels and clauses parse to the expected tree") {
  Parsed p = parseText(R"(mission hallway {
  max_replans: 2;
  final: at_end, !lost;
  or go {
    max_retries: 3;
    during: !obstacle;
    simple plan: plan_path(target: p2) { initial: localized; turn_on: path_found, planned; }
    simple drive_path();
  }
  action {
    concurrency: any;
    turn_off: path_found;
    elementary follow_wall(side: left, distance: 3 m) { timeout: 5 s; }
    elementary watch();
  }
  and { }
}
macro find_path {
  initial: localized;
  final: path_found;
  simple plan_path(target: hall) { turn_on: path_found; }
}
)");
  REQUIRE(p.diags.all().empty());
  REQUIRE(p.file.declarations.size() == 2);

  const auto& mission = declaration<ast::Tree>(p, 0);
  CHECK(mission.isMission);
  CHECK(mission.name.text() == "hallway");
  REQUIRE(mission.clauses.size() == 2);
  CHECK(mission.clauses[0].kind == ast::ClauseKind::MaxReplans);
  CHECK(mission.clauses[0].value().integer() == 2);
  const ast::Clause& final = mission.clauses[1];
  CHECK(final.kind == ast::ClauseKind::Final);
  CHECK(p.text(final.keyword()) == "final");
  CHECK(p.text(final.span) == "final: at_end, !lost;");
  CHECK(p.text(final.condition().span()) == "at_end, !lost");
  REQUIRE(final.condition().literals.size() == 2);
  CHECK_FALSE(final.condition().literals[0].negated());
  CHECK(final.condition().literals[1].negated());
  CHECK(final.condition().literals[1].flag.text() == "lost");
  CHECK(p.text(final.condition().literals[1].span()) == "!lost");
  CHECK(p.text(final.condition().literals[1].flag.span) == "lost");

  REQUIRE(mission.successors.size() == 3);
  const ast::Node& go = mission.successors[0];
  CHECK(go.kind == ast::NodeKind::Or);
  REQUIRE(go.label() != nullptr);
  CHECK(go.label()->text() == "go");
  CHECK(p.text(go.keyword()) == "or");
  REQUIRE(go.clauses.size() == 2);
  CHECK(go.clauses[0].kind == ast::ClauseKind::MaxRetries);
  CHECK(go.clauses[0].value().integer() == 3);
  CHECK(go.clauses[1].kind == ast::ClauseKind::During);
  REQUIRE(go.successors().size() == 2);

  const ast::Node& plan = go.successors()[0];
  CHECK(plan.kind == ast::NodeKind::Simple);
  REQUIRE(plan.label() != nullptr);
  CHECK(plan.label()->text() == "plan");
  CHECK(plan.hasBody);
  CHECK(plan.call().operation.text() == "plan_path");
  CHECK(p.text(plan.call().span()) == "plan_path(target: p2)");
  REQUIRE(plan.call().arguments.size() == 1);
  CHECK(plan.call().arguments[0].name.text() == "target");
  CHECK(plan.call().arguments[0].value.text() == "p2");
  REQUIRE(plan.clauses.size() == 2);
  CHECK(plan.clauses[1].kind == ast::ClauseKind::TurnOn);
  REQUIRE(plan.clauses[1].flags().size() == 2);
  CHECK(plan.clauses[1].flags()[1].text() == "planned");
  CHECK(p.text(plan.span) ==
        "simple plan: plan_path(target: p2) { initial: localized; turn_on: path_found, planned; }");

  const ast::Node& drive = go.successors()[1];
  CHECK(drive.label() == nullptr);
  CHECK_FALSE(drive.hasBody);
  CHECK(p.text(drive.span) == "simple drive_path();");

  const ast::Node& action = mission.successors[1];
  CHECK(action.kind == ast::NodeKind::Action);
  CHECK(action.label() == nullptr);
  REQUIRE(action.clauses.size() == 2);
  CHECK(action.clauses[0].kind == ast::ClauseKind::Concurrency);
  CHECK(action.clauses[0].concurrencyAny);
  CHECK(p.text(action.clauses[0].valueSpan()) == "any");
  CHECK(action.clauses[1].kind == ast::ClauseKind::TurnOff);
  REQUIRE(action.successors().size() == 2);
  const ast::Node& wall = action.successors()[0];
  CHECK(wall.kind == ast::NodeKind::Elementary);
  REQUIRE(wall.clauses.size() == 1);
  CHECK(wall.clauses[0].kind == ast::ClauseKind::Timeout);
  CHECK(wall.clauses[0].value().kind == ast::Value::Kind::Quantity);
  CHECK(wall.clauses[0].value().text() == "s");

  const ast::Node& empty = mission.successors[2];
  CHECK(empty.kind == ast::NodeKind::And);
  CHECK(empty.clauses.empty());
  CHECK(empty.successors().empty());

  const auto& macro = declaration<ast::Tree>(p, 1);
  CHECK_FALSE(macro.isMission);
  CHECK(macro.name.text() == "find_path");
  CHECK(macro.clauses.size() == 2);
  CHECK(macro.successors.size() == 1);
}

TEST_CASE("concurrency all") {
  Parsed p = parseText("mission m { action { concurrency: all; elementary a(); } }");
  REQUIRE(p.diags.all().empty());
  const ast::Clause& c = declaration<ast::Tree>(p, 0).successors.at(0).clauses.at(0);
  CHECK_FALSE(c.concurrencyAny);
  CHECK(p.text(c.valueSpan()) == "all");
}

TEST_CASE("a world file parses to the expected tree") {
  Parsed p = parseText(R"(world bumpy {
  init: obstacle = false, door = true;
  plan_path -> fail, ok;
  drive_path -> ok after 3 s;
  follow_wall -> ok after 5 s @ 0.7 | fail after 2 s;
  plan_path(target: p2) -> fail;
  stop() -> ok;
  at 2 s: obstacle = true;
  on drive_path + 1.5 s: obstacle = false, door = false;
}
)",
                       "test.world");
  REQUIRE(p.diags.all().empty());
  const auto& world = declaration<ast::World>(p, 0);
  CHECK(world.name.text() == "bumpy");
  REQUIRE(world.items.size() == 8);

  const auto& init = std::get<ast::InitRule>(world.items[0]);
  REQUIRE(init.assignments.size() == 2);
  CHECK(init.assignments[0].flag.text() == "obstacle");
  CHECK_FALSE(init.assignments[0].value);
  CHECK(init.assignments[1].value);
  CHECK(p.text(init.assignments[1].valueSpan) == "true");
  CHECK(p.text(init.span) == "init: obstacle = false, door = true;");

  const auto& planPath = std::get<ast::OperationRule>(world.items[1]);
  CHECK(planPath.operation.text() == "plan_path");
  CHECK_FALSE(planPath.hasArguments);
  REQUIRE(planPath.sequence.size() == 2);
  CHECK_FALSE(planPath.sequence[0].alternatives.at(0).ok);
  CHECK(planPath.sequence[1].alternatives.at(0).ok);

  const auto& drive = std::get<ast::OperationRule>(world.items[2]);
  const ast::Outcome& after = drive.sequence.at(0).alternatives.at(0);
  REQUIRE(after.after.has_value());
  CHECK(after.after->number() == doctest::Approx(3));
  CHECK(after.after->text() == "s");
  CHECK_FALSE(after.probability.has_value());

  const auto& wall = std::get<ast::OperationRule>(world.items[3]);
  REQUIRE(wall.sequence.size() == 1);
  const ast::OutcomeChoice& choice = wall.sequence[0];
  REQUIRE(choice.alternatives.size() == 2);
  REQUIRE(choice.alternatives[0].probability.has_value());
  CHECK(choice.alternatives[0].probability->number() == doctest::Approx(0.7));
  CHECK(p.text(choice.alternatives[0].span) == "ok after 5 s @ 0.7");
  CHECK_FALSE(choice.alternatives[1].ok);
  CHECK(p.text(choice.span) == "ok after 5 s @ 0.7 | fail after 2 s");

  const auto& matched = std::get<ast::OperationRule>(world.items[4]);
  CHECK(matched.hasArguments);
  REQUIRE(matched.arguments.size() == 1);
  CHECK(matched.arguments[0].value.text() == "p2");

  const auto& stop = std::get<ast::OperationRule>(world.items[5]);
  CHECK_FALSE(stop.hasArguments);

  const auto& at = std::get<ast::TimedRule>(world.items[6]);
  CHECK_FALSE(at.relative);
  CHECK_FALSE(at.operation.has_value());
  CHECK(at.time.number() == doctest::Approx(2));
  REQUIRE(at.assignments.size() == 1);
  CHECK(at.assignments[0].value);

  const auto& on = std::get<ast::TimedRule>(world.items[7]);
  CHECK(on.relative);
  REQUIRE(on.operation.has_value());
  CHECK(on.operation->text() == "drive_path");
  CHECK(on.time.number() == doctest::Approx(1.5));
  CHECK(on.assignments.size() == 2);
  CHECK(p.text(on.span) == "on drive_path + 1.5 s: obstacle = false, door = false;");
}

TEST_CASE("comments are kept in source order, and ignored between tokens") {
  Parsed p = parseText("// head\nflags /* inline */ { a, // after a\n b }\n/* tail\n*/");
  REQUIRE(p.diags.all().empty());
  REQUIRE(p.file.comments.size() == 4);
  CHECK_FALSE(p.file.comments[0].block);
  CHECK(p.file.comments[0].text == "// head");
  CHECK(p.file.comments[1].block);
  CHECK(p.file.comments[1].text == "/* inline */");
  CHECK(p.text(p.file.comments[1].span) == "/* inline */");
  CHECK(p.file.comments[2].text == "// after a");
  CHECK(p.file.comments[3].text == "/* tail\n*/");
  CHECK(declaration<ast::FlagBlock>(p, 0).flags.size() == 2);
}

TEST_CASE("an empty file and a file of comments have no declarations") {
  CHECK(parseText("").file.declarations.empty());
  CHECK(parseText("").diags.all().empty());
  Parsed p = parseText("  // nothing\n");
  CHECK(p.diags.all().empty());
  CHECK(p.file.declarations.empty());
}

TEST_CASE("a byte-order mark is skipped and offsets stay those of the file") {
  Parsed p = parseText(
      "\xEF\xBB\xBF"
      "flags { a }");
  REQUIRE(p.diags.all().empty());
  CHECK(declaration<ast::FlagBlock>(p, 0).keyword.begin == 3);
}

TEST_CASE("syntax errors say what was expected, just after the last token") {
  struct Case {
    const char* source;
    const char* message;
    const char* where;
  };
  const Case cases[] = {
      {"operation op()\nmission m {}", "expected `;` after the operation declaration", "1:15"},
      {"mission m {\n  initial:\n}", "expected a condition after `initial:`", "2:11"},
      {"mission m {\n  simple op()\n}", "expected `{` or `;` after the call", "2:14"},
      {"mission m { simple op(a: 1 }", "expected `)` to close the argument list", "1:27"},
      {"mission m { simple op(a: 1, ) }", "expected an argument after `,`", "1:28"},
      {"mission m { simple op(a 1) }", "expected `:` after the argument's name", "1:24"},
      {"mission m { simple op(a: ) }", "expected a value after `:`", "1:25"},
      {"mission m { simple op; }", "expected `(` after the operation's name", "1:22"},
      {"mission m { simple ; }", "expected an operation call after `simple`", "1:19"},
      {"mission m { final: a }", "expected `;` after the `final` clause", "1:21"},
      {"mission m { final a; }", "expected `:` after `final`", "1:18"},
      {"mission m { final: a, ; }", "expected a flag after `,`", "1:22"},
      {"mission m { final: !; }", "expected a flag after `!`", "1:21"},
      {"mission m { turn_on: ; }", "expected a list of flags after `turn_on:`", "1:21"},
      {"mission m { or { max_retries: x; } }", "expected an integer after `max_retries:`", "1:30"},
      {"mission m { or { max_retries: 2.5; } }", "expected an integer after `max_retries:`",
       "1:30"},
      {"mission m { action { concurrency: some; } }",
       "expected `all` or `any` after `concurrency:`", "1:34"},
      {"mission m { simple a() { timeout: soon; } }",
       "expected a duration such as `5 s` after `timeout:`", "1:34"},
      {"mission m { and go }", "expected `{` after `go`", "1:19"},
      {"mission m { and { simple a(); b } }", "expected a clause, a node or `}`", "1:30"},
      {"mission m { simple a() { simple b(); } }", "expected a clause or `}` in the leaf's body",
       "1:25"},
      {"mission m {", "expected a clause, a node or `}`", "1:12"},
      {"mission {", "expected a name after `mission`", "1:8"},
      {"macro m ;", "expected `{` after the macro's name", "1:8"},
      {"import nav.macro;", "expected a file name in double quotes after `import`", "1:7"},
      {"import \"nav.macro\"\nflags { a }", "expected `;` after the import", "1:19"},
      {"flags a, b", "expected `{` after `flags`", "1:6"},
      {"sensors [ a ]", "expected `{` after `sensors`", "1:8"},
      {"flags { a b }", "expected `,` or `}` in the flag list", "1:10"},
      {"flags { 3 }", "expected a flag name or `}` after `{`", "1:8"},
      {"flags { a, }", "expected a flag name after `,`", "1:11"},
      {"flags { a = yes }", "expected `true` or `false` after `=`", "1:12"},
      {"enum { a }", "expected the enum's name after `enum`", "1:5"},
      {"enum e ( a )", "expected `{` after the enum's name", "1:7"},
      {"enum e { a b }", "expected `,` or `}` in the enum's values", "1:11"},
      {"operation op", "expected `(` after the operation's name", "1:13"},
      {"operation op(a);", "expected `:` after the parameter's name", "1:15"},
      {"operation op(a: );", "expected a type after `:`", "1:16"},
      {"operation op(a: int = );", "expected a default value after `=`", "1:22"},
      {"operation op(a: int b: int);", "expected `,` or `)` in the parameter list", "1:20"},
      {"mission m {}\n}",
       "expected a declaration: `import`, `flags`, `sensors`, `enum`, "
       "`operation`, `mission`, `macro` or `world`",
       "1:13"},
      {"world w {\n  drive -> ok\n}", "expected `;` after the world rule", "2:14"},
      {"world w { drive ok; }", "expected `->` after the operation", "1:16"},
      {"world w { drive -> ; }", "expected an outcome (`ok` or `fail`) after `->`", "1:19"},
      {"world w { drive -> ok | ; }", "expected an outcome (`ok` or `fail`) after `|`", "1:24"},
      {"world w { drive -> ok, ; }", "expected an outcome (`ok` or `fail`) after `,`", "1:23"},
      {"world w { drive -> ok after; }", "expected a duration such as `3 s` after `after`", "1:28"},
      {"world w { drive -> ok @ ; }", "expected a probability such as `0.7` after `@`", "1:24"},
      {"world w { init obstacle = true; }", "expected `:` after `init`", "1:15"},
      {"world w { init: obstacle; }", "expected `=` after the sensor's name", "1:25"},
      {"world w { init: obstacle = 1; }", "expected `true` or `false` after `=`", "1:27"},
      {"world w { init: ; }", "expected a sensor assignment such as `obstacle = true` after `:`",
       "1:16"},
      {"world w { at 2 s obstacle = true; }", "expected `:` after the time", "1:17"},
      {"world w { at soon: obstacle = true; }", "expected a time such as `2 s` after `at`", "1:13"},
      {"world w { on drive 1 s: obstacle = true; }", "expected `+` after the operation's name",
       "1:19"},
      {"world w { on drive + : a = true; }", "expected a duration such as `1 s` after `+`", "1:21"},
      {"world w { 42 }",
       "expected a world rule (`init:`, `at`, `on` or `OPERATION -> OUTCOMES;`) or `}`", "1:10"},
      {"world { }", "expected the world's name after `world`", "1:6"},
      {"mission m { simple a(); } garbage",
       "expected a declaration: `import`, `flags`, "
       "`sensors`, `enum`, `operation`, `mission`, "
       "`macro` or `world`",
       "1:26"},
      {"mission m { simple a() // the call\n   // more\n}", "expected `{` or `;` after the call",
       "1:23"},
      {"mission m { simple a() /* a\nb */ }", "expected `{` or `;` after the call", "1:23"},
      {"mission m { simple op(s: \"a\\q\") ; }",
       "unknown escape `\\q` in a string: use `\\\"`, `\\\\`, `\\n` or `\\t`", "1:28"},
  };
  for (const Case& c : cases) {
    std::string source = c.source;
    CAPTURE(source);
    Parsed p = parseText(c.source);
    const Diagnostic& d = p.only();
    CHECK(d.kind == DiagKind::syntax_error);
    CHECK(d.message == c.message);
    CHECK(p.where() == c.where);
  }
}

TEST_CASE("a syntax error is a zero-width span at the end of the previous token") {
  Parsed p = parseText("operation op()\n\n   mission m {}");
  const Diagnostic& d = p.only();
  CHECK(d.span.begin == 14);
  CHECK(d.span.end == 14);
}

TEST_CASE("a missing `;` is offered as a fix-it where it belongs") {
  for (const char* source : {"operation op()\nmission m {}", "import \"a.macro\"\nflags { a }",
                             "mission m { final: a }", "mission m { simple op() }"}) {
    CAPTURE(source);
    Parsed p = parseText(source);
    const Diagnostic& d = p.only();
    REQUIRE(d.fixes.size() == 1);
    CHECK(d.fixes[0].replacement == ";");
    CHECK(d.fixes[0].span == d.span);
    CHECK(d.fixes[0].message == "insert `;`");
  }
}

TEST_CASE("a misspelt outcome after `->` is pointed at with the closest outcome") {
  Parsed p = parseText("world w { grasp -> fial; }", "test.world");
  const Diagnostic& d = p.only();
  CHECK(p.text(d.span) == "fial");
  REQUIRE(d.fixes.size() == 1);
  CHECK(d.fixes[0].replacement == "fail");
  CHECK(d.fixes[0].message == "did you mean `fail`?");
  Parsed far = parseText("world w { grasp -> done; }", "test.world");
  CHECK(far.text(far.only().span) == "done");
  CHECK(far.only().fixes.empty());
}

TEST_CASE("a timeout without a unit parses, for the checker to offer the unit") {
  Parsed p = parseText("mission m { simple a() { timeout: 5; } }");
  CHECK(p.diags.all().empty());
}

TEST_CASE("after a syntax error the parser goes on: every declaration that parsed is kept") {
  Parsed p = parseText("flags { a }\noperation op();\nmission m { simple op() }");
  CHECK(p.diags.errorCount() == 1);
  CHECK(p.file.syntaxErrors == 1);
  CHECK(p.file.complete);
  REQUIRE(p.file.declarations.size() == 3);
  CHECK(std::holds_alternative<ast::FlagBlock>(p.file.declarations[0]));
  CHECK(std::holds_alternative<ast::OperationDeclaration>(p.file.declarations[1]));
  // The leaf without its `;` is kept: the error is at its end.
  CHECK(declaration<ast::Tree>(p, 2).successors.size() == 1);
}

TEST_CASE("every syntax error at once, each at its place, and the rest of the tree kept") {
  Parsed p = parseText(
      "flags { a, b }\n"
      "operation op(n: int;\n"                                                  // 2:20 `)` missing
      "macro x { final a; simple op(n: 1); }\n"                                 // 3:16 `:` missing
      "macro y { simple op(n: 1) simple op(n: 2); }\n"                          // 4:26 `;` missing
      "mission m { and first second { } simple op(n: 3) { turn_on: a; } }\n");  // 5:22
  REQUIRE(p.diags.all().size() == 4);
  CHECK(p.where(0) == "2:20");
  CHECK(p.where(1) == "3:16");
  CHECK(p.where(2) == "4:26");
  CHECK(p.where(3) == "5:22");
  CHECK(p.diags.all()[2].fixes.size() == 1);  // insert `;`
  REQUIRE(p.file.declarations.size() == 5);
  // The operation keeps the parameter before the error, so calls to it check.
  CHECK(declaration<ast::OperationDeclaration>(p, 1).parameters.size() == 1);
  // A bad clause is left out, its node stays.
  CHECK(declaration<ast::Tree>(p, 2).clauses.empty());
  CHECK(declaration<ast::Tree>(p, 2).successors.size() == 1);
  // The parse goes on at the keyword of the next node.
  CHECK(declaration<ast::Tree>(p, 3).successors.size() == 2);
  // A node whose header is wrong is skipped with its body; the next one parses.
  const ast::Tree& m = declaration<ast::Tree>(p, 4);
  REQUIRE(m.successors.size() == 1);
  CHECK(m.successors[0].clauses.size() == 1);
}

TEST_CASE("an unclosed `{` is reported where the block had to end, with a note at the brace") {
  Parsed p = parseText("macro x {\n  and {\n    simple a();\n\nmission m { simple b(); }\n");
  const Diagnostic& d = p.only();
  CHECK(d.message == "expected a clause, a node or `}`");
  CHECK(p.where() == "3:16");
  REQUIRE(d.notes.size() == 1);
  CHECK(p.text(d.notes[0].span) == "{");
  CHECK(p.sources.lineColumn(p.id, d.notes[0].span.begin).line == 2);
  // Both blocks close; the mission after them parses.
  REQUIRE(p.file.declarations.size() == 2);
  CHECK(declaration<ast::Tree>(p, 0).successors.size() == 1);
  CHECK(declaration<ast::Tree>(p, 1).isMission);

  Parsed flags = parseText("flags { a, b\nmission m { }");
  CHECK(flags.only().message == "expected `,` or `}` in the flag list");
  REQUIRE(flags.only().notes.size() == 1);
  CHECK(declaration<ast::FlagBlock>(flags, 0).flags.size() == 2);
}

TEST_CASE("the parser stops after too many syntax errors, with a note") {
  std::string text = "mission m {\n";
  for (int i = 0; i < 80; ++i) text += "  final a;\n";
  Parsed p = parseText(text + "}\n");
  REQUIRE(p.diags.errorCount() == grammar::kMaxSyntaxErrors);
  CHECK_FALSE(p.file.complete);
  const Diagnostic& last = p.diags.all().back();
  REQUIRE(last.notes.size() == 1);
  CHECK(last.notes[0].message.find("too many syntax errors") == 0);
  CHECK(p.diags.all().front().notes.empty());
}

TEST_CASE("a reserved word where a name belongs") {
  struct Case {
    const char* source;
    const char* word;
    const char* where;
  };
  const Case cases[] = {
      {"flags { and }", "and", "1:9"},
      {"flags { a, final }", "final", "1:12"},
      {"mission world { }", "world", "1:9"},
      {"operation at();", "at", "1:11"},
      {"enum e { on, off }", "on", "1:10"},
      {"mission m { simple final: op(); }", "final", "1:20"},
      {"mission m { and mission { } }", "mission", "1:17"},
      {"mission m { simple op(after: 3 s); }", "after", "1:23"},
      {"mission m { initial: init; }", "init", "1:22"},
      {"world w { init: true = false; }", "true", "1:17"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.source);
    Parsed p = parseText(c.source);
    const Diagnostic& d = p.only();
    CHECK(d.kind == DiagKind::reserved_word);
    CHECK(d.message == std::string("`").append(c.word).append(
                           "` is a reserved word and cannot be used as a name"));
    CHECK(p.where() == c.where);
    CHECK(p.text(d.span) == c.word);
  }
}

TEST_CASE("contextual words are names") {
  Parsed p = parseText(
      "flags { all, any, ok, fail, bool }\nenum length { m, s }\noperation int(string: length);");
  CHECK(p.diags.all().empty());
  CHECK(declaration<ast::FlagBlock>(p, 0).flags.size() == 5);
}

TEST_CASE("unterminated comments and strings") {
  Parsed comment = parseText("flags { a }\n/* never\nclosed");
  CHECK(comment.only().kind == DiagKind::unterminated_comment);
  CHECK(comment.where() == "2:1");
  CHECK(comment.text(comment.only().span) == "/*");

  Parsed string = parseText("import \"nav.macro;\nflags { a }");
  CHECK(string.only().kind == DiagKind::unterminated_string);
  CHECK(string.where() == "1:8");

  // The file ends in the string: the mission left open is not a second error.
  Parsed atEnd = parseText("mission m { simple op(a: \"abc");
  CHECK(atEnd.only().kind == DiagKind::unterminated_string);
  CHECK(atEnd.where() == "1:26");
  Parsed cut = parseText("mission m {\n  simple op() { turn_on: a");
  CHECK(cut.only().message == "expected `;` after the `turn_on` clause");

  // A comment to the end of the file hides the `}` it may hold: no second error.
  CHECK(parseText("mission m { /* never").only().kind == DiagKind::unterminated_comment);

  Parsed escapeAtEnd = parseText("import \"abc\\\n\";");
  CHECK(escapeAtEnd.only().kind == DiagKind::unterminated_string);
}

TEST_CASE("an integer out of range is reported and parsing goes on") {
  Parsed p = parseText("mission m { max_replans: 99999999999999999999; final: a; }");
  const Diagnostic& d = p.only();
  CHECK(d.kind == DiagKind::integer_out_of_range);
  CHECK(p.text(d.span) == "99999999999999999999");
  // The clause is left out rather than checked with a count the file does not say.
  const auto& tree = declaration<ast::Tree>(p, 0);
  REQUIRE(tree.clauses.size() == 1);
  CHECK(tree.clauses[0].kind == ast::ClauseKind::Final);
}

TEST_CASE("clause order and duplicate clauses") {
  Parsed p = parseText(R"(mission m {
  final: a;
  simple op();
  initial: b;
  final: c;
})");
  REQUIRE(p.diags.all().size() == 3);
  const Diagnostic& after = p.diags.all()[0];
  CHECK(after.kind == DiagKind::clause_after_successor);
  CHECK(after.message ==
        "`initial` clause after a successor: clauses come before the successors of a node");
  CHECK(p.where(0) == "4:3");
  CHECK(p.diags.all()[1].kind == DiagKind::clause_after_successor);
  const Diagnostic& twice = p.diags.all()[2];
  CHECK(twice.kind == DiagKind::duplicate_clause);
  CHECK(p.where(2) == "5:3");
  CHECK(p.text(twice.span) == "final");
  REQUIRE(twice.notes.size() == 1);
  CHECK(p.sources.lineColumn(twice.notes[0].span.file, twice.notes[0].span.begin).line == 2);
  // The tree is complete: the first `final` stands, the late `initial` is kept.
  const auto& tree = declaration<ast::Tree>(p, 0);
  REQUIRE(tree.clauses.size() == 2);
  CHECK(tree.clauses[0].condition().literals.at(0).flag.text() == "a");
  CHECK(tree.clauses[1].kind == ast::ClauseKind::Initial);

  Parsed leaf = parseText("mission m { simple op() { timeout: 1 s; timeout: 2 s; } }");
  CHECK(leaf.only().kind == DiagKind::duplicate_clause);
  CHECK(leaf.where() == "1:41");
}

TEST_CASE("nesting deeper than the limit is a clean error") {
  // The mission is level 1, so kMaxNesting - 1 nested nodes fit.
  Parsed fits = parseText(nestedPlan(grammar::kMaxNesting - 1));
  CHECK(fits.diags.all().empty());

  Parsed deep = parseText(nestedPlan(grammar::kMaxNesting));
  const Diagnostic& d = deep.only();
  CHECK(d.kind == DiagKind::nesting_too_deep);
  CHECK(d.message == "nesting is deeper than the limit of 200 levels");
  CHECK(deep.where() == std::to_string(grammar::kMaxNesting + 1) + ":1");
  CHECK(deep.text(d.span) == "and");

  Parsed veryDeep = parseText(nestedPlan(10000));
  CHECK(veryDeep.only().kind == DiagKind::nesting_too_deep);
}

TEST_CASE("text that is not UTF-8, NUL bytes and oversized files") {
  Parsed bad = parseText("flags { a }\n// caf\xC3\xA9 \xFF\n");
  CHECK(bad.only().kind == DiagKind::invalid_utf8);
  CHECK(bad.only().message ==
        "the file is not valid UTF-8: byte 0xff cannot start or continue a character here");
  CHECK(bad.where() == "2:10");

  // A character cut short by the end of the file: the span stays inside the file.
  Parsed truncated = parseText("// \xE2\x82");
  CHECK(truncated.only().kind == DiagKind::invalid_utf8);
  CHECK(truncated.where() == "1:4");
  CHECK(truncated.only().span.end <= 5);
  Parsed cutAtEnd = parseText("1\xC3");  // found by the fuzzer
  CHECK(cutAtEnd.only().kind == DiagKind::invalid_utf8);
  CHECK(cutAtEnd.text(cutAtEnd.only().span) == "\xC3");

  Parsed badContinuation = parseText("// \xE2\x28\xA1");
  CHECK(badContinuation.where() == "1:5");

  Parsed overlong = parseText("// \xC0\xAF");
  CHECK(overlong.only().kind == DiagKind::invalid_utf8);
  CHECK(overlong.where() == "1:4");

  Parsed surrogate = parseText("// \xED\xA0\x80");
  CHECK(surrogate.only().kind == DiagKind::invalid_utf8);
  CHECK(surrogate.where() == "1:5");

  Parsed good = parseText("// caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\xA4\x96\nflags { a }");
  CHECK(good.diags.all().empty());

  Parsed nul = parseText(std::string("flags { a }\nflags { b", 21) + std::string(1, '\0') + " }");
  CHECK(nul.only().kind == DiagKind::nul_byte);
  CHECK(nul.where() == "2:10");

  Parsed large = parseText(std::string(grammar::kMaxSourceBytes + 1, ' '));
  CHECK(large.only().kind == DiagKind::file_too_large);
}

TEST_CASE("the syntax tree's arena keeps small and huge blocks apart and intact") {
  marie::ast::Arena arena;
  std::vector<std::uint64_t> small(100);
  for (std::size_t i = 0; i < small.size(); ++i) small[i] = i * 3;
  // Larger than a huge page: a block mapped on its own.
  std::vector<std::uint64_t> large((5u << 20) / sizeof(std::uint64_t));
  for (std::size_t i = 0; i < large.size(); ++i) large[i] = i ^ 0x5a5a;
  std::vector<marie::ast::List<std::uint64_t>> smallCopies;
  for (int round = 0; round < 50; ++round) smallCopies.push_back(arena.copy(small));
  marie::ast::List<std::uint64_t> largeCopy = arena.copy(large);
  marie::ast::List<std::uint64_t> afterLarge = arena.copy(small);
  CHECK(reinterpret_cast<std::uintptr_t>(largeCopy.data()) % alignof(std::uint64_t) == 0);
  CHECK(std::equal(large.begin(), large.end(), largeCopy.begin(), largeCopy.end()));
  for (const auto& copy : smallCopies)
    CHECK(std::equal(small.begin(), small.end(), copy.begin(), copy.end()));
  CHECK(std::equal(small.begin(), small.end(), afterLarge.begin(), afterLarge.end()));
  CHECK(arena.reserved() >= large.size() * sizeof(std::uint64_t));
  // Moved, the arena's blocks go with it and are freed once.
  marie::ast::Arena moved = std::move(arena);
  CHECK(largeCopy[12345] == (12345u ^ 0x5a5a));
}

TEST_CASE("lines and columns, the line index made on first use, from several threads at once") {
  marie::SourceManager sources;
  std::string text;
  for (int line = 1; line <= 2000; ++line) text += "line " + std::to_string(line) + "\r\n";
  text += "last, without a line break";
  marie::FileId id = sources.add("lines.plan", text);
  marie::FileId empty = sources.add("empty.plan", "");
  std::vector<std::thread> askers;
  std::atomic<int> wrong{0};
  for (int t = 0; t < 4; ++t) {
    askers.emplace_back([&, t] {
      for (std::uint32_t line = 1 + t; line <= 2000; line += 97) {
        std::uint32_t offset =
            static_cast<std::uint32_t>(text.find("line " + std::to_string(line) + "\r"));
        marie::LineColumn at = sources.lineColumn(id, offset + 2);
        if (at.line != line || at.column != 3) ++wrong;
        if (sources.lineText(id, line) != "line " + std::to_string(line)) ++wrong;
      }
    });
  }
  for (std::thread& asker : askers) asker.join();
  CHECK(wrong == 0);
  CHECK(sources.lineText(id, 2001) == "last, without a line break");
  CHECK(sources.lineText(id, 2002).empty());
  CHECK(sources.lineColumn(id, static_cast<std::uint32_t>(text.size())).line == 2001);
  CHECK(sources.lineColumn(empty, 0).line == 1);
  CHECK(sources.lineText(empty, 1).empty());
}

TEST_CASE("a copy of the sources finds the same lines") {
  marie::SourceManager sources;
  marie::FileId id = sources.add("a.plan", "one\ntwo\nthree");
  CHECK(sources.lineColumn(id, 5).line == 2);  // the original's index is made
  marie::SourceManager copy = sources;
  CHECK(copy.lineText(id, 3) == "three");
  CHECK(copy.lineColumn(id, 9).column == 2);
  copy = marie::SourceManager{};
  copy = sources;
  CHECK(copy.lineText(id, 1) == "one");
}
