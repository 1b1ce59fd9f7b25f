// `.world` files read from disk with the real parser and compiler, and the
// world factory: which spec gives which world, and the errors for the others.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

#include "compiler/compile.hpp"
#include "tests/unit/world_fixtures.hpp"
#include "worlds/hallway/hallway_world.hpp"
#include "worlds/scripted_world.hpp"
#include "worlds/worlds.hpp"

using namespace marie;
using namespace marie::testing;

namespace {

// The plan of the example world in docs/worlds.md, "Scripted worlds".
constexpr const char* kPlan = R"(
flags { path_found }
sensors { obstacle }
enum place { hall, p2b, p2, p2br }
operation plan_path(target: place);
operation drive_path(speed: speed = 0.4 m/s);
operation follow_wall(side: side, distance: length);

mission m {
  simple plan_path(target: p2) { turn_on: path_found; }
  simple drive_path();
  simple plan_path(target: hall);
  simple follow_wall(side: left, distance: 150 cm);
}
)";

constexpr const char* kBumpy = R"(world bumpy {
  init: obstacle = false;                    // initial sensor values
  plan_path -> fail, ok;                     // 1st call fails, later calls ok
  drive_path -> ok after 3 s;
  follow_wall -> ok after 5 s @ 0.7 | fail after 2 s;
  plan_path(target: p2) -> fail;             // a match on arguments wins over the bare name
  at 2 s: obstacle = true;                   // absolute time
  on drive_path + 1 s: obstacle = true;      // relative to each start of drive_path
  on drive_path + 1.5 s: obstacle = false;
}
)";

struct Files {
  std::filesystem::path dir;
  Files() {
    char pattern[] = "/tmp/marie-world-file-XXXXXX";
    dir = ::mkdtemp(pattern);
  }
  ~Files() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  }
};

struct Compiled {
  Files files;
  compiler::Compilation compilation = compiler::compileFile(files.write("case.plan", kPlan));
  const ir::Program& program() {
    for (const Diagnostic& d : compilation.diagnostics.all()) {
      if (d.severity == Severity::Error) MESSAGE(d.message);
    }
    REQUIRE(compilation.program.has_value());
    return *compilation.program;
  }
  // The calls of the mission's leaves, in order.
  std::vector<std::uint32_t> calls() {
    std::vector<std::uint32_t> out;
    for (const ir::Node& node : program().nodes) {
      if (ir::isLeaf(node.kind)) out.push_back(node.call);
    }
    return out;
  }
};

// Where the only diagnostic points, as `line:column`.
std::string onlyAt(const SourceManager& sources, const Diagnostics& diags, DiagKind kind) {
  REQUIRE(diags.all().size() == 1);
  const Diagnostic& d = diags.all()[0];
  CHECK(d.kind == kind);
  if (!d.span.valid()) return "nowhere";
  LineColumn at = sources.lineColumn(d.span.file, d.span.begin);
  return std::to_string(at.line) + ":" + std::to_string(at.column);
}

}  // namespace

TEST_CASE("world file: the reference's example world, read from disk") {
  Compiled c;
  const ir::Program& program = c.program();
  Diagnostics diags;
  auto world = worlds::loadScriptedWorld(c.files.write("bumpy.world", kBumpy), program,
                                         c.compilation.sources, diags);
  for (const Diagnostic& d : diags.all()) MESSAGE(d.message);
  REQUIRE(world != nullptr);
  CHECK(diags.all().empty());

  auto calls = c.calls();
  REQUIRE(calls.size() == 4);
  std::uint32_t planP2 = calls[0], drive = calls[1], planHall = calls[2], follow = calls[3];
  WorldDriver run(*world, program, 1);
  auto initial = run.initial();
  REQUIRE(initial.size() == 1);
  CHECK_FALSE(initial[0].value);

  CHECK(run.runNow(planP2, 0) == false);    // the argument rule
  CHECK(run.runNow(planHall, 0) == false);  // the bare rule's first call
  CHECK(run.runNow(planHall, 0) == true);   // and its last outcome, repeated
  CHECK(run.runNow(planP2, 0) == false);

  auto driving = run.start(drive, 100);
  CHECK(run.sensors(1000).empty());
  auto obstacle = run.sensors(1100);  // 1 s after the start
  REQUIRE(obstacle.size() == 1);
  CHECK(obstacle[0].value);
  CHECK(run.sensors(1500).empty());
  auto cleared = run.sensors(1600);
  REQUIRE(cleared.size() == 1);
  CHECK_FALSE(cleared[0].value);
  auto at2 = run.sensors(2000);  // `at 2 s`
  REQUIRE(at2.size() == 1);
  CHECK(at2[0].value);
  CHECK(run.finished(3000).empty());
  auto done = run.finished(3100);
  REQUIRE(done.size() == 1);
  CHECK(done[0].handle == driving);

  runtime::Random reference(1);
  bool expectOk = runtime::drawUnit(reference) < 0.7;
  run.start(follow, 4000);
  auto followed = run.finished(expectOk ? 9000 : 6000);
  REQUIRE(followed.size() == 1);
  CHECK(followed[0].ok == expectOk);
}

TEST_CASE("world file: errors point into the world file") {
  Compiled c;
  const ir::Program& program = c.program();
  struct Case {
    const char* text;
    DiagKind kind;
    const char* at;
  };
  const Case cases[] = {
      {"world w {\n  plan_paht -> ok;\n}\n", DiagKind::world_unknown_operation, "2:3"},
      {"world w {\n  at 1 s: path_found = true;\n}\n", DiagKind::world_sets_plan_flag, "2:11"},
      {"world w {\n  on drive_path + 1 s: obstacel = true;\n}\n", DiagKind::world_unknown_sensor,
       "2:24"},
      {"world w {\n  drive_path -> ok @ 1.5 | fail;\n}\n", DiagKind::probability_out_of_range,
       "2:22"},
      {"world w {\n  plan_path(target: p3) -> ok;\n}\n", DiagKind::undeclared_enum_value, "2:21"},
      {"world w {\n  init: obstacle = true;\n  init: obstacle = false;\n}\n",
       DiagKind::world_duplicate_init, "3:9"},
      {"world w {\n  drive_path -> ok after 3 m;\n}\n", DiagKind::wrong_dimension, "2:26"},
      {"flags { x }\nworld w {\n}\n", DiagKind::world_file_content, "1:1"},
      {"world w {\n}\nworld v {\n}\n", DiagKind::world_file_content, "3:1"},
  };
  for (const Case& item : cases) {
    CAPTURE(item.text);
    Diagnostics diags;
    auto world = worlds::loadScriptedWorld(c.files.write("bad.world", item.text), program,
                                           c.compilation.sources, diags);
    CHECK(world == nullptr);
    CHECK(onlyAt(c.compilation.sources, diags, item.kind) == item.at);
  }
}

TEST_CASE("world file: a file that cannot be read or does not parse") {
  Compiled c;
  const ir::Program& program = c.program();
  Diagnostics diags;
  CHECK(worlds::loadScriptedWorld((c.files.dir / "missing.world").string(), program,
                                  c.compilation.sources, diags) == nullptr);
  CHECK(onlyAt(c.compilation.sources, diags, DiagKind::cannot_read_file) == "nowhere");

  diags.clear();
  CHECK(
      worlds::loadScriptedWorld(c.files.write("broken.world", "world w {\n  drive_path -> ;\n}\n"),
                                program, c.compilation.sources, diags) == nullptr);
  CHECK(diags.hasErrors());
}

TEST_CASE("world factory: each form of --world") {
  Compiled c;
  const ir::Program& program = c.program();
  SourceManager& sources = c.compilation.sources;

  SUBCASE("no world: every operation succeeds at once") {
    Diagnostics diags;
    auto world = worlds::makeWorld("", program, sources, diags);
    REQUIRE(world != nullptr);
    CHECK(diags.all().empty());
    WorldDriver run(*world, program);
    CHECK(run.initial().empty());
    for (std::uint32_t call : c.calls()) CHECK(run.runNow(call, 0) == true);
    auto aborted = run.start(c.calls()[0], 100);
    run.abort(aborted, 100);
    CHECK(run.finished(100).empty());
    CHECK(run.sensors(10000).empty());
  }
  SUBCASE("a .world file") {
    Diagnostics diags;
    auto world = worlds::makeWorld(c.files.write("bumpy.world", kBumpy), program, sources, diags);
    REQUIRE(world != nullptr);
    WorldDriver run(*world, program);
    CHECK(run.runNow(c.calls()[0], 0) == false);
  }
  SUBCASE("a .world file with errors") {
    Diagnostics diags;
    auto world = worlds::makeWorld(c.files.write("bad.world", "world w { nothing -> ok; }"),
                                   program, sources, diags);
    CHECK(world == nullptr);
    CHECK(onlyAt(sources, diags, DiagKind::world_unknown_operation) == "1:11");
  }
  SUBCASE("a missing .world file") {
    Diagnostics diags;
    CHECK(worlds::makeWorld("no/such.world", program, sources, diags) == nullptr);
    CHECK(onlyAt(sources, diags, DiagKind::cannot_read_file) == "nowhere");
  }
  SUBCASE("exec:COMMAND, and exec: without a command") {
    Diagnostics diags;
    CHECK(worlds::makeWorld("exec:python3 robot.py", program, sources, diags) != nullptr);
    CHECK(diags.all().empty());
    CHECK(worlds::makeWorld("exec:  ", program, sources, diags) == nullptr);
    CHECK(onlyAt(sources, diags, DiagKind::world_exec_without_command) == "nowhere");
  }
  SUBCASE("an unknown world lists the valid forms") {
    Diagnostics diags;
    CHECK(worlds::makeWorld("bumpy", program, sources, diags) == nullptr);
    CHECK(onlyAt(sources, diags, DiagKind::unknown_world) == "nowhere");
    const std::string& message = diags.all()[0].message;
    CHECK(message.find("`bumpy`") != std::string::npos);
    CHECK(message.find("`.world` file") != std::string::npos);
    CHECK(message.find("`exec:COMMAND`") != std::string::npos);
    CHECK(message.find("`hallway:MAP`") != std::string::npos);
  }
  SUBCASE("hallway, on the default course or a map file") {
    Diagnostics diags;
    auto world = worlds::makeWorld("hallway", program, sources, diags);
    CHECK(dynamic_cast<worlds::hallway::HallwayWorld*>(world.get()) != nullptr);
    auto onMap =
        worlds::makeWorld("hallway:" + worlds::hallway::defaultMapPath(), program, sources, diags);
    CHECK(dynamic_cast<worlds::hallway::HallwayWorld*>(onMap.get()) != nullptr);
    CHECK(diags.all().empty());
    CHECK(worlds::makeWorld("hallway:" + (c.files.dir / "none.map").string(), program, sources,
                            diags) == nullptr);
    CHECK(onlyAt(sources, diags, DiagKind::world_setup_failed) == "nowhere");
    CHECK(diags.all()[0].message.find("none.map") != std::string::npos);
  }
}
