// The `exec:` world against tests/worlds/protocol_world.py: a normal session
// of the protocol, and every way a world process can break it (a crash, a
// hang, a malformed or unknown line), each a WorldError naming the line, with
// the process stopped and reaped.
#include <doctest/doctest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "tests/unit/world_fixtures.hpp"
#include "worlds/exec_world.hpp"

using namespace marie;
using namespace marie::testing;

namespace {

struct ExecPlan {
  ProgramBuilder b;
  ir::FlagId obstacle = b.flag("obstacle", true);
  ir::FlagId atGoal = b.flag("at_goal", false);
  ir::EnumId place = b.enumeration("place", {"hall", "p2"});
  ir::OperationId wait = b.operation("wait", {});
  ir::OperationId drive = b.operation(
      "drive", {{"speed", typeOf(ir::TypeKind::Speed), real(ir::TypeKind::Speed, 0.4)}});
  ir::OperationId planPath =
      b.operation("plan_path", {{"target", typeOf(ir::TypeKind::Enum, place), {}}});
  std::uint32_t waitCall = b.call(wait, {});
  std::uint32_t driveCall = b.call(drive, {});
  std::uint32_t planHall = b.call(planPath, {{"target", enumValue(0)}});
  std::uint32_t planP2 = b.call(planPath, {{"target", enumValue(1)}});
  const ir::Program& program() const { return b.program; }
};

// A scratch folder for the world's pid and log files.
struct Scratch {
  std::filesystem::path dir;
  Scratch() {
    char pattern[] = "/tmp/marie-exec-world-XXXXXX";
    dir = ::mkdtemp(pattern);
  }
  ~Scratch() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
  std::string path(const char* name) const { return (dir / name).string(); }
};

std::string worldCommand(const std::string& mode, const Scratch& scratch) {
  return fmt::format("python3 {}/tests/worlds/protocol_world.py {} {} {}", MARIE_SOURCE_DIR, mode,
                     scratch.path("pid"), scratch.path("log"));
}

// Children of this process, zombies included, from /proc.
std::vector<pid_t> children() {
  std::vector<pid_t> out;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    std::ifstream stat(entry.path() / "stat");
    std::string text;
    if (!std::getline(stat, text)) continue;
    std::size_t close = text.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(text.substr(close + 2));
    char state = 0;
    pid_t parent = 0;
    rest >> state >> parent;
    if (parent == ::getpid()) out.push_back(std::stoi(entry.path().filename().string()));
  }
  return out;
}

// Whether `pid` still runs (a zombie someone else must reap does not count).
bool running(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text;
  if (!std::getline(stat, text)) return false;
  std::size_t close = text.rfind(')');
  return close != std::string::npos && close + 2 < text.size() && text[close + 2] != 'Z';
}

// The world process (the python interpreter, whether or not the shell exec'd
// it) has stopped, and this process has no child left, not even a zombie.
void checkStopped(const Scratch& scratch) {
  std::ifstream pidFile(scratch.path("pid"));
  pid_t pid = 0;
  pidFile >> pid;
  REQUIRE(pid > 0);
  for (int i = 0; i < 200 && running(pid); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CHECK_FALSE(running(pid));
  CHECK(children().empty());
}

std::vector<nlohmann::json> loggedLines(const Scratch& scratch) {
  std::vector<nlohmann::json> out;
  std::ifstream log(scratch.path("log"));
  for (std::string line; std::getline(log, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

// Runs `body` and returns the message of the WorldError it throws.
template <typename Body>
std::string worldError(Body&& body) {
  try {
    body();
  } catch (const runtime::WorldError& error) {
    return error.what();
  }
  FAIL("no WorldError was thrown");
  return {};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("exec world: a session of the protocol") {
  ExecPlan plan;
  Scratch scratch;
  auto world = worlds::makeExecWorld(worldCommand("normal", scratch), plan.program());
  runtime::OperationHandle aborted = 0;
  {
    WorldDriver run(*world, plan.program());
    auto initial = run.initial();
    REQUIRE(initial.size() == 1);
    CHECK(initial[0].flag == plan.obstacle);
    CHECK_FALSE(initial[0].value);

    run.advance(0);
    CHECK(run.sensors(0).empty());
    CHECK(run.finished(0).empty());
    CHECK(run.runNow(plan.waitCall, 0) == true);  // finishes within its tick
    auto drive = run.start(plan.driveCall, 0);
    for (marie::Millis t = 100; t < 1000; t += 100) {
      run.advance(t);
      auto sensors = run.sensors(t);
      if (t == 500) {
        REQUIRE(sensors.size() == 1);
        CHECK(sensors[0].flag == plan.obstacle);
        CHECK(sensors[0].value);
        CHECK(sensors[0].at == 500);
      } else {
        CHECK(sensors.empty());
      }
      CHECK(run.finished(t).empty());
    }
    run.advance(1000);
    auto done = run.finished(1000);
    REQUIRE(done.size() == 1);
    CHECK(done[0].handle == drive);
    CHECK(done[0].ok);

    CHECK(run.runNow(plan.planP2, 1000) == true);
    CHECK(run.runNow(plan.planHall, 1000) == false);

    aborted = run.start(plan.driveCall, 1000);
    run.advance(1100);
    run.abort(aborted, 1100);
    for (marie::Millis t = 1200; t <= 2500; t += 100) {
      run.advance(t);
      CHECK(run.finished(t).empty());
    }
    world->halt();
  }
  checkStopped(scratch);

  auto lines = loggedLines(scratch);
  REQUIRE(lines.size() >= 4);
  const auto& hello = lines.front();
  CHECK(hello["type"] == "hello");
  CHECK(hello["version"] == worlds::kWorldProtocolVersion);
  CHECK(hello["sensors"] == nlohmann::json::parse(R"([{"name":"obstacle","initial":false}])"));
  CHECK(hello["operations"][1] == nlohmann::json::parse(
                                      R"({"name":"drive","parameters":[{"name":"speed",
                                          "type":"speed","default":0.4}]})"));
  CHECK(hello["operations"][2]["parameters"][0]["values"] ==
        nlohmann::json::parse(R"(["hall","p2"])"));
  CHECK(lines[1] == nlohmann::json::parse(R"({"type":"tick","t":0.0,"ms":0})"));
  CHECK(lines[2] == nlohmann::json::parse(
                        R"({"type":"start","id":1,"operation":"wait","args":{},"t":0.0,"ms":0})"));
  bool sawTarget = false, sawAbort = false;
  for (const auto& line : lines) {
    if (line["type"] == "start" && line["operation"] == "plan_path" &&
        line["args"]["target"] == "p2") {
      sawTarget = true;
    }
    if (line["type"] == "abort" && line["id"] == aborted && line["ms"] == 1100) sawAbort = true;
  }
  CHECK(sawTarget);
  CHECK(sawAbort);
  CHECK(lines.back() == nlohmann::json::parse(R"({"type":"halt"})"));
}

TEST_CASE("exec world: a world that breaks the protocol is a WorldError naming the line") {
  ExecPlan plan;
  struct Case {
    std::string mode;
    std::vector<std::string> parts;  // what the message must say
  };
  std::vector<Case> cases = {
      {"crash", {"exited with status 3", "answer to `tick`", "line 5: {\"type\": \"done\"}"}},
      {"malformed", {"line 4 of its output is not valid JSON: {this is not json"}},
      {"unknown",
       {"line 4 of its output has the unknown message type `teleport`",
        "{\"type\": \"teleport\", \"to\": \"p2\"}"}},
      {"badflag", {"line 6 of its output sets `no_such_sensor`", "not declare as a sensor flag"}},
      {"badid", {"line 6 of its output finishes operation 4242, which is not running"}},
      {"version", {"line 1 of its output speaks protocol version 99"}},
  };
  for (const Case& c : cases) {
    CAPTURE(c.mode);
    Scratch scratch;
    worlds::ExecWorldOptions options;
    options.exitGraceMs = 200;
    auto world = worlds::makeExecWorld(worldCommand(c.mode, scratch), plan.program(), options);
    std::string message = worldError([&] {
      WorldDriver run(*world, plan.program());
      run.start(plan.waitCall, 0);
      run.advance(100);
    });
    CAPTURE(message);
    CHECK(contains(message, worldCommand(c.mode, scratch)));
    for (const std::string& part : c.parts) CHECK(contains(message, part));
    checkStopped(scratch);
    // The world stays failed: it does not hang or crash on later calls either.
    CHECK(worldError([&] { world->advance(200); }) == message);
    world->halt();
  }
}

TEST_CASE("exec world: a world that hangs, or never ends its answer, is stopped in time") {
  ExecPlan plan;
  for (const char* mode : {"hang", "flood"}) {
    CAPTURE(mode);
    Scratch scratch;
    worlds::ExecWorldOptions options;
    options.answerTimeoutMs = 300;  // python's start, on a loaded machine, has startTimeoutMs
    options.exitGraceMs = 100;
    auto world = worlds::makeExecWorld(worldCommand(mode, scratch), plan.program(), options);
    std::string message;
    auto took = std::chrono::steady_clock::duration{};
    {
      WorldDriver run(*world, plan.program());
      auto began = std::chrono::steady_clock::now();
      message = worldError([&] { run.advance(100); });
      took = std::chrono::steady_clock::now() - began;
    }
    CAPTURE(message);
    // A flood is cut by the timeout or, on a fast machine, by the bound on
    // an answer's events first ("an answer has a bound on its events").
    CHECK(
        (contains(message, "did not answer `tick` within 0.3 s at t = 0.1 s") ||
         (std::string(mode) == "flood" &&
          contains(message, "wrote more than 10000 events in its answer to `tick` at t = 0.1 s"))));
    CHECK(
        contains(message, std::string(mode) == "hang"
                              ? "line 3: {\"type\": \"done\"}"
                              : "{\"type\": \"sensor\", \"flag\": \"obstacle\", \"value\": true}"));
    CHECK(took < std::chrono::seconds(3));
    checkStopped(scratch);
  }
}

TEST_CASE("exec world: a command that cannot run, or exits at once, is a WorldError") {
  ExecPlan plan;
  for (const char* command : {"no_such_world_command_here 2>/dev/null", "true", "exit 5"}) {
    CAPTURE(command);
    // Repeated, since whether the world has gone before or after `hello` is sent is a race.
    for (int attempt = 0; attempt < 5; ++attempt) {
      auto world = worlds::makeExecWorld(command, plan.program());
      std::string message = worldError([&] { WorldDriver run(*world, plan.program()); });
      CAPTURE(message);
      CHECK(contains(message, "(it wrote no output)"));
    }
  }
  CHECK(children().empty());
}

TEST_CASE("exec world: each bind starts the process anew") {
  ExecPlan plan;
  Scratch scratch;
  auto world = worlds::makeExecWorld(worldCommand("normal", scratch), plan.program());
  for (int runNumber = 0; runNumber < 2; ++runNumber) {
    WorldDriver run(*world, plan.program());
    auto drive = run.start(plan.driveCall, 0);
    run.advance(1000);
    CHECK(run.sensors(1000).size() == 1);  // the world's own clock started over too
    auto done = run.finished(1000);
    REQUIRE(done.size() == 1);
    CHECK(done[0].handle == drive);
  }
  world.reset();  // destroying the world stops its process
  checkStopped(scratch);
}

TEST_CASE("exec world: a stop request cuts a silent world's answer short") {
  ExecPlan plan;
  Scratch scratch;
  runtime::Interrupt interrupt;
  worlds::ExecWorldOptions options;
  options.exitGraceMs = 100;
  options.interrupt = &interrupt;
  std::vector<std::string> warnings;
  options.warn = [&](const std::string& warning) { warnings.push_back(warning); };
  auto world = worlds::makeExecWorld(worldCommand("hang", scratch), plan.program(), options);
  {
    WorldDriver run(*world, plan.program());
    std::thread signal([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      interrupt.request(SIGTERM);
    });
    auto began = std::chrono::steady_clock::now();
    run.advance(100);  // the world sleeps instead of answering; the 10 s timeout is not reached
    auto took = std::chrono::steady_clock::now() - began;
    signal.join();
    CHECK(took < std::chrono::seconds(5));
    // The rest of the run sends nothing: the world is in the middle of an answer.
    run.start(plan.waitCall, 100);
    run.advance(200);
    CHECK(run.finished(200).empty());
    world->halt();
  }
  checkStopped(scratch);
  auto lines = loggedLines(scratch);
  REQUIRE(!lines.empty());
  CHECK(lines.back() == nlohmann::json::parse(R"({"type":"tick","t":0.1,"ms":100})"));
  // Still asleep in its answer, it never read the `halt`: SIGTERM ended it.
  REQUIRE(warnings.size() == 1);
  CHECK(contains(warnings[0], "did not exit within 0.1 s of `halt`; sending it SIGTERM"));
}

TEST_CASE("exec world: an answer has a bound on its events") {
  ExecPlan plan;
  Scratch scratch;
  worlds::ExecWorldOptions options;
  options.maxAnswerEvents = 50;
  options.exitGraceMs = 100;
  auto world = worlds::makeExecWorld(worldCommand("flood", scratch), plan.program(), options);
  std::string message = worldError([&] {
    WorldDriver run(*world, plan.program());
    run.advance(100);
  });
  CAPTURE(message);
  CHECK(contains(message, "wrote more than 50 events in its answer to `tick` at t = 0.1 s"));
  checkStopped(scratch);
}

TEST_CASE("exec world: pause and resume go only to a world that announced them") {
  ExecPlan plan;
  for (const char* mode : {"pausable", "normal"}) {
    CAPTURE(mode);
    const bool announced = std::string(mode) == "pausable";
    Scratch scratch;
    auto world = worlds::makeExecWorld(worldCommand(mode, scratch), plan.program());
    {
      WorldDriver run(*world, plan.program());
      run.advance(0);
      auto drive = run.start(plan.driveCall, 0);
      run.advance(100);
      world->pause(true);
      world->pause(false);
      run.advance(200);
      world->pause(true);
      world->pause(false);
      for (marie::Millis t = 300; t <= 1000; t += 100) run.advance(t);
      auto done = run.finished(1000);
      REQUIRE(done.size() == 1);  // the exchange stays in step after a pause
      CHECK(done[0].handle == drive);
      world->halt();
    }
    checkStopped(scratch);
    std::vector<nlohmann::json> pauses;
    for (const auto& line : loggedLines(scratch)) {
      if (line["type"] == "pause" || line["type"] == "resume") pauses.push_back(line);
    }
    if (announced) {
      REQUIRE(pauses.size() == 4);
      CHECK(pauses[0] == nlohmann::json::parse(R"({"type":"pause","t":0.1,"ms":100})"));
      CHECK(pauses[1] == nlohmann::json::parse(R"({"type":"resume","t":0.1,"ms":100})"));
      CHECK(pauses[2] == nlohmann::json::parse(R"({"type":"pause","t":0.2,"ms":200})"));
      CHECK(pauses[3] == nlohmann::json::parse(R"({"type":"resume","t":0.2,"ms":200})"));
    } else {
      CHECK(pauses.empty());  // a world that did not announce them is sent neither
    }
  }
}

TEST_CASE("exec world: a world that fails its answer to `pause` is a WorldError") {
  ExecPlan plan;
  for (const char* mode : {"pauseerror", "pausehang"}) {
    CAPTURE(mode);
    const bool hangs = std::string(mode) == "pausehang";
    Scratch scratch;
    worlds::ExecWorldOptions options;
    options.answerTimeoutMs = 300;
    options.exitGraceMs = 100;
    auto world = worlds::makeExecWorld(worldCommand(mode, scratch), plan.program(), options);
    std::string message;
    {
      WorldDriver run(*world, plan.program());
      run.advance(100);
      message = worldError([&] { world->pause(true); });
    }
    CAPTURE(message);
    CHECK(contains(message, worldCommand(mode, scratch)));
    CHECK(contains(message, hangs ? "did not answer `pause` within 0.3 s at t = 0.1 s"
                                  : "line 5 of its output reports an error: the motors do not "
                                    "answer"));
    checkStopped(scratch);
    CHECK(worldError([&] { world->pause(false); }) == message);
    world->halt();
  }
}

TEST_CASE("exec world: the lines of an answer, parsed on their own") {
  std::string problem;
  auto parse = [&](std::string_view line) {
    problem.clear();
    return worlds::parseWorldLine(line, problem);
  };
  CHECK(parse("")->kind == worlds::WorldLine::Kind::Blank);
  CHECK(parse(" \t\r")->kind == worlds::WorldLine::Kind::Blank);
  CHECK(parse(R"({"type":"done"})"
              "\r")
            ->kind == worlds::WorldLine::Kind::Done);
  auto hello = parse(R"({"type":"hello","version":1,"name":"w"})");
  REQUIRE(hello);
  CHECK(hello->version == 1);
  CHECK_FALSE(hello->pauses);
  CHECK(parse(R"({"type":"hello","version":1,"requests":["pause","later"]})")->pauses);
  CHECK_FALSE(parse(R"({"type":"hello","version":1,"requests":[]})")->pauses);
  auto sensor = parse(R"({"type":"sensor","flag":"obstacle","value":true})");
  REQUIRE(sensor);
  CHECK(sensor->flag == "obstacle");
  CHECK(sensor->value);
  auto finished = parse(R"({"type":"finished","id":7,"ok":false})");
  REQUIRE(finished);
  CHECK(finished->id == 7);
  CHECK_FALSE(finished->value);
  CHECK(parse(R"({"type":"error"})")->message == "(no message)");
  CHECK(parse(R"({"type":"teleport"})")->type == "teleport");
  CHECK(parse(R"({"type":"hello","version":18446744073709551615})")->version == INT64_MAX);

  const std::pair<const char*, const char*> bad[] = {
      {"{not json", "is not valid JSON"},
      {"\"\xff\"", "is not valid JSON"},
      {"[1]", "is not a JSON object with a string `type`"},
      {R"({"type":3})", "is not a JSON object with a string `type`"},
      {R"({"type":"hello","version":1.5})", "is a `hello` without an integer `version`"},
      {R"({"type":"hello","version":1,"requests":"pause"})",
       "is a `hello` whose `requests` is not an array of strings"},
      {R"({"type":"hello","version":1,"requests":[true]})",
       "is a `hello` whose `requests` is not an array of strings"},
      {R"({"type":"sensor","flag":"a","value":1})", "without a string `flag` and a boolean"},
      {R"({"type":"finished","id":-1,"ok":true})", "without an integer `id` and a boolean"},
  };
  for (const auto& [line, expected] : bad) {
    CAPTURE(line);
    CHECK_FALSE(parse(line));
    CHECK(contains(problem, expected));
  }
}

TEST_CASE("exec world: text from a world is escaped for the terminal") {
  CHECK(worlds::escapeWorldText("plain\ttext\n") == "plain\ttext\n");
  CHECK(worlds::escapeWorldText("\x1b[31mred\r\x7f") == "\\x1b[31mred\\x0d\\x7f");
  CHECK(worlds::escapeWorldText("csi \xc2\x9b"
                                "2J, caf\xc3\xa9") == "csi \\xc2\\x9b2J, caf\xc3\xa9");
  CHECK(worlds::signalName(SIGSEGV) == "SIGSEGV");
  CHECK(worlds::signalName(SIGKILL) == "SIGKILL");
}
