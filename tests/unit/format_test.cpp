// The formatter: the canonical layout, comments kept in every position,
// idempotence, the syntax tree preserved, world files, and every source file
// of the repository as a fixed point.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "format/format.hpp"
#include "grammar/parse.hpp"

namespace {

using namespace marie;

// The tree's names are views of the source; the dump below builds strings of them.
std::string operator+(std::string text, std::string_view more) {
  text += more;
  return text;
}
std::string operator+(const char* text, std::string_view more) {
  return std::string(text) + more;
}

// A dump of a syntax tree without its spans, to compare trees.
class Dump {
 public:
  std::string file(const ast::File& f) {
    for (const ast::Declaration& d : f.declarations)
      std::visit([this](const auto& x) { put(x); }, d);
    for (const ast::Comment& c : f.comments) {
      std::string text(c.text);
      if (!c.block) {
        while (!text.empty() &&
               (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) {
          text.pop_back();
        }
      }
      out_ += (c.block ? "block " : "line ") + text + "\n";
    }
    return out_;
  }

 private:
  void put(const ast::Value& v) {
    out_ += "value " + std::to_string(static_cast<int>(v.kind)) + " " + std::to_string(v.boolean) +
            " " + std::to_string(v.integer()) + " " + std::to_string(v.number()) + " [" + v.text() +
            "] ";
  }
  void put(const ast::Import& i) { out_ += "import " + i.path + "\n"; }
  void put(const ast::FlagBlock& b) {
    out_ += b.sensors ? "sensors" : "flags";
    for (const auto& f : b.flags) {
      out_ += " " + f.name.text() + "=" + std::to_string(f.initial) + (f.initialSpan ? "!" : "");
    }
    out_ += "\n";
  }
  void put(const ast::EnumDeclaration& e) {
    out_ += "enum " + e.name.text();
    for (const auto& v : e.values) out_ += " " + v.text();
    out_ += "\n";
  }
  void put(const ast::OperationDeclaration& o) {
    out_ += "operation " + o.name.text();
    for (const auto& p : o.parameters) {
      out_ += " " + p.name.text() + ":" + p.type.text();
      if (p.defaultValue) put(*p.defaultValue);
    }
    out_ += "\n";
  }
  void put(const ast::Clause& c) {
    out_ += "clause " + std::to_string(static_cast<int>(c.kind));
    for (const auto& l : c.condition().literals) out_ += (l.negated() ? " !" : " ") + l.flag.text();
    for (const auto& f : c.flags()) out_ += " " + f.text();
    put(c.value());
    out_ += std::to_string(c.concurrencyAny) + "\n";
  }
  void put(const ast::Node& n) {
    out_ += "node " + std::to_string(static_cast<int>(n.kind)) + " " +
            (n.label() ? n.label()->text() : "-") + " " + n.call().operation.text();
    for (const auto& a : n.call().arguments) {
      out_ += " " + a.name.text() + ":";
      put(a.value);
    }
    out_ += "{\n";
    for (const auto& c : n.clauses) put(c);
    for (const auto& s : n.successors()) put(s);
    out_ += "}\n";
  }
  void put(const ast::Tree& t) {
    out_ += std::string(t.isMission ? "mission " : "macro ") + t.name.text() + "{\n";
    for (const auto& c : t.clauses) put(c);
    for (const auto& s : t.successors) put(s);
    out_ += "}\n";
  }
  void put(const ast::SensorAssignment& a) {
    out_ += " " + a.flag.text() + "=" + std::to_string(a.value);
  }
  void put(const ast::InitRule& r) {
    out_ += "init";
    for (const auto& a : r.assignments) put(a);
    out_ += "\n";
  }
  void put(const ast::TimedRule& r) {
    out_ += std::string(r.relative ? "on " : "at ") + (r.operation ? r.operation->text() : "-");
    put(r.time);
    for (const auto& a : r.assignments) put(a);
    out_ += "\n";
  }
  void put(const ast::OperationRule& r) {
    out_ += "rule " + r.operation.text() + std::to_string(r.hasArguments);
    for (const auto& a : r.arguments) {
      out_ += " " + a.name.text() + ":";
      put(a.value);
    }
    for (const auto& choice : r.sequence) {
      out_ += " ,";
      for (const auto& o : choice.alternatives) {
        out_ += std::string(" |") + (o.ok ? "ok " : "fail ");
        if (o.after) put(*o.after);
        if (o.probability) put(*o.probability);
      }
    }
    out_ += "\n";
  }
  void put(const ast::World& w) {
    out_ += "world " + w.name.text() + "{\n";
    for (const auto& item : w.items) std::visit([this](const auto& x) { put(x); }, item);
    out_ += "}\n";
  }

  std::string out_;
};

struct Parsed {
  SourceManager sources;
  Diagnostics diags;
  ast::File file;
};

std::unique_ptr<Parsed> parseText(const std::string& text, const std::string& name) {
  auto parsed = std::make_unique<Parsed>();
  FileId id = parsed->sources.add(name, text);
  parsed->file = grammar::parse(parsed->sources, id, parsed->diags);
  return parsed;
}

// Formats `text`, and checks what must hold of every formatting: the result
// parses to the same tree and comments, and formatting it again changes nothing.
std::string formatted(const std::string& text, const std::string& name = "test.plan") {
  auto original = parseText(text, name);
  INFO(renderText(original->sources, original->diags));
  REQUIRE_FALSE(original->diags.hasErrors());
  std::string once = format::formatFile(original->file, original->sources);

  auto reparsed = parseText(once, name);
  INFO("formatted:\n" << once);
  INFO(renderText(reparsed->sources, reparsed->diags));
  REQUIRE_FALSE(reparsed->diags.hasErrors());
  CHECK(Dump().file(reparsed->file) == Dump().file(original->file));
  std::string twice = format::formatFile(reparsed->file, reparsed->sources);
  CHECK(twice == once);
  return once;
}

}  // namespace

TEST_CASE("format: the canonical layout") {
  std::string messy = R"(flags{a=true,b}   sensors { obstacle }
enum place {hall,p2}
import "nav.macro" ;
operation drive(speed:speed=0.40 m/s, target : place);
operation wait ( ) ;
mission m {final: b; simple drive(speed: 1e0 m/s, target: hall) {initial: a,!obstacle; turn_on: b;}
  or {max_retries: 2;
    simple wait();


    simple w: wait() {}
  }
      action   {concurrency:any; elementary wait() { timeout: 250 ms; } }
}
macro fix { initial: !obstacle; final: a; simple wait() { turn_on: a; } }
)";
  CHECK(formatted(messy) == R"(flags { a = true, b }
sensors { obstacle }
enum place { hall, p2 }
import "nav.macro";
operation drive(speed: speed = 0.40 m/s, target: place);
operation wait();

mission m {
  final: b;
  simple drive(speed: 1e0 m/s, target: hall) { initial: a, !obstacle; turn_on: b; }
  or {
    max_retries: 2;
    simple wait();

    simple w: wait();
  }
  action {
    concurrency: any;
    elementary wait() { timeout: 250 ms; }
  }
}

macro fix {
  initial: !obstacle;
  final: a;
  simple wait() { turn_on: a; }
}
)");
}

TEST_CASE("format: clause order is kept as written, and empty blocks stay short") {
  CHECK(formatted("mission m { turn_on: a; final: b; initial: c; and x {} }") == R"(mission m {
  turn_on: a;
  final: b;
  initial: c;
  and x {}
}
)");
  CHECK(formatted("mission m {}") == "mission m {}\n");
  CHECK(formatted("") == "");
}

TEST_CASE("format: planner bounds") {
  CHECK(formatted("mission m {macros:a ,b,c;  and x {replan :off ; simple go() {}}}") ==
        R"(mission m {
  macros: a, b, c;
  and x {
    replan: off;
    simple go();
  }
}
)");
}

TEST_CASE("format: long lists and leaves wrap at 100 columns") {
  std::string flags =
      "flags { localized = true, path_found, at_hall, at_end, door_open, battery_ok, "
      "charger_found, lights_on }";
  REQUIRE(flags.size() > 100);
  CHECK(formatted(flags) == R"(flags {
  localized = true,
  path_found,
  at_hall,
  at_end,
  door_open,
  battery_ok,
  charger_found,
  lights_on
}
)");
  // Exactly 100 columns stays on one line.
  std::string fits = "flags { " + std::string(90, 'f') + " }";
  REQUIRE(fits.size() == 100);
  CHECK(formatted(fits) == fits + "\n");

  CHECK(formatted("mission m { simple follow_wall(side: left, distance: 3 m) { initial: localized, "
                  "path_found; during: !obstacle; turn_on: at_end; } }") ==
        R"(mission m {
  simple follow_wall(side: left, distance: 3 m) {
    initial: localized, path_found;
    during: !obstacle;
    turn_on: at_end;
  }
}
)");

  CHECK(
      formatted(
          "operation go(a_rather_long_parameter: length, another_long_parameter: speed = 0.4 m/s, "
          "side: side, turn: angle);") == R"(operation go(
  a_rather_long_parameter: length,
  another_long_parameter: speed = 0.4 m/s,
  side: side,
  turn: angle
);
)");
}

TEST_CASE("format: literals keep their spelling, strings are escaped again") {
  std::string text =
      R"(operation say(what: string = "a \"quoted\"\tword\\", n: int = -07, x: number = 2.50e3);)";
  CHECK(formatted(text) == text + "\n");
  CHECK(formatted("operation t(d: duration = 1.50   s);") ==
        "operation t(d: duration = 1.50 s);\n");
}

TEST_CASE("format: every comment stays where it was") {
  std::string text = R"(// Header comment.

/* Block
   header */
flags { a, b } // trailing on a declaration
// before the operation
operation op();

// before the mission
mission m { // after the brace
  final: b; /* inline block */
  // before a leaf
  simple op() { initial: a; // inside a leaf
    turn_on: b; }

  simple op(); // trailing on a leaf
  // before the closing brace
}
// at the end
)";
  CHECK(formatted(text) == R"(// Header comment.

/* Block
   header */
flags { a, b }  // trailing on a declaration
// before the operation
operation op();

// before the mission
mission m {  // after the brace
  final: b; /* inline block */
  // before a leaf
  simple op() {
    initial: a;  // inside a leaf
    turn_on: b;
  }

  simple op();  // trailing on a leaf
  // before the closing brace
}
// at the end
)");
}

TEST_CASE("format: line comments that end consecutive lines are aligned") {
  CHECK(formatted("sensors {\n  a, // one\n  longer, // two\n  c // three\n}\n"
                  "operation op(); // op\n") == R"(sensors {
  a,       // one
  longer,  // two
  c        // three
}
operation op();  // op
)");
  // A line without a comment ends the group.
  CHECK(formatted("flags { a, // one\n  bb,\n  c, // two\n  dddd // three\n}") == R"(flags {
  a,  // one
  bb,
  c,    // two
  dddd  // three
}
)");
}

TEST_CASE("format: comments inside lists and calls expand them") {
  CHECK(formatted("flags { a, // the first\n b }\n") == R"(flags {
  a,  // the first
  b
}
)");
  CHECK(formatted("mission m { simple go(/* where */ side: left); }") == R"(mission m {
  simple go( /* where */
    side: left
  );
}
)");
  CHECK(formatted("mission m { simple op() { /* nothing yet */ } }") == R"(mission m {
  simple op() { /* nothing yet */
  }
}
)");
  // A comment inside a condition breaks the line where it stood.
  CHECK(formatted("mission m { initial: a, // why\n b; }") == R"(mission m {
  initial: a,  // why
      b;
}
)");
  CHECK(formatted("mission m { final: /* goal */ b; }") ==
        "mission m {\n  final: /* goal */ b;\n}\n");
}

TEST_CASE("format: world files") {
  std::string world = R"(world bumpy {
init:obstacle=false;
plan_path->fail,ok;
drive_path -> ok after 3 s;
follow_wall -> ok after 5 s @ 0.7|fail after 2 s; // random
plan_path(target:p2)->fail;
wait() -> ok;
at 2 s: obstacle = true;
on drive_path+1.5 s: obstacle=false, door = true;
}
world second {}
)";
  CHECK(formatted(world, "test.world") == R"(world bumpy {
  init: obstacle = false;
  plan_path -> fail, ok;
  drive_path -> ok after 3 s;
  follow_wall -> ok after 5 s @ 0.7 | fail after 2 s;  // random
  plan_path(target: p2) -> fail;
  wait -> ok;
  at 2 s: obstacle = true;
  on drive_path + 1.5 s: obstacle = false, door = true;
}

world second {}
)");
}

TEST_CASE("format: a file with a syntax error is not formatted") {
  SourceManager sources;
  Diagnostics diags;
  FileId id = sources.add("broken.plan", "mission m { simple op( }\n");
  CHECK_FALSE(format::formatSource(sources, id, diags).has_value());
  REQUIRE(diags.hasErrors());
  CHECK(diags.all()[0].kind == DiagKind::syntax_error);

  Diagnostics fine;
  FileId ok = sources.add("fine.plan", "mission m {final:a;}");
  CHECK(format::formatSource(sources, ok, fine) ==
        std::optional<std::string>("mission m {\n  final: a;\n}\n"));
}

TEST_CASE("format: every source file of the repository is preserved and a fixed point") {
  namespace fs = std::filesystem;
  fs::path root = MARIE_SOURCE_DIR;
  std::vector<fs::path> folders{root / "examples", root / "stdlib_macros",
                                root / ".." / "shared" / "conformance"};
  std::size_t checked = 0;
  for (const fs::path& folder : folders) {
    bool inRepository = folder.parent_path() == root;
    // The repository's own folders are always there (shared/ may not be).
    if (inRepository) CHECK_MESSAGE(fs::is_directory(folder), folder.string());
    if (!fs::is_directory(folder)) continue;
    std::size_t checkedHere = 0;
    for (const auto& entry : fs::recursive_directory_iterator(folder)) {
      std::string extension = entry.path().extension().string();
      if (extension != ".plan" && extension != ".macro" && extension != ".world") continue;
      std::ifstream in(entry.path(), std::ios::binary);
      std::stringstream text;
      text << in.rdbuf();
      auto parsed = parseText(text.str(), entry.path().string());
      if (parsed->diags.hasErrors()) continue;  // a case of a syntax error, on purpose
      INFO(entry.path().string());
      formatted(text.str(), entry.path().string());
      ++checkedHere;
    }
    // A folder of sources in which nothing was checked means the loop tested nothing.
    CHECK_MESSAGE(checkedHere > 0, "no source file formatted in " << folder.string());
    checked += checkedHere;
  }
  MESSAGE(checked << " source files formatted");
}
