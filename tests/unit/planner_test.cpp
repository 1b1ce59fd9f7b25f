// The planner strategies of docs/runtime.md ("The on-line planner") against hand-set statuses,
// and the remote planner over loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <optional>
#include <random>
#include <stdexcept>
#include <thread>

#include <doctest/doctest.h>

#include "remote/remote_planner.hpp"
#include "runtime/planner.hpp"
#include "tests/unit/runtime_support.hpp"

using namespace marie;
using runtime::Goal;
using runtime::PlanRequest;
using runtime::PlanStep;

namespace {

constexpr const char* kLibrary = R"(
  flags { have_map, path_found, at_goal, tidy }
  sensors { obstacle }
  operation op();
  macro drive_there { initial: path_found; during: !obstacle; final: at_goal; simple op() { turn_on: at_goal; } }
  macro find_path { initial: have_map; final: path_found; simple op() { turn_on: path_found; } }
  macro make_map { final: have_map; simple op() { turn_on: have_map; } }
  macro tidy_up { final: tidy; simple op() { turn_on: tidy; } }
  macro loiter { simple op(); }
  mission m { final: at_goal; }
)";

struct Fixture {
  std::shared_ptr<compiler::Compilation> compilation = testing::compileInline(kLibrary);
  const ir::Program& program = *compilation->program;
  std::vector<std::uint64_t> status = std::vector<std::uint64_t>(program.flagWords, 0);
  std::vector<std::uint64_t> none = std::vector<std::uint64_t>(program.flagWords, 0);

  ir::FlagId flag(std::string_view name) const {
    for (ir::FlagId f = 0; f < program.flags.size(); ++f)
      if (program.str(program.flags[f].name) == name) return f;
    FAIL("no flag " << name);
    return 0;
  }
  void set(std::string_view name, bool value = true) {
    ir::FlagId f = flag(name);
    if (value)
      status[f / 64] |= std::uint64_t{1} << (f % 64);
    else
      status[f / 64] &= ~(std::uint64_t{1} << (f % 64));
  }
  PlanRequest request(std::vector<Goal> goals) const {
    PlanRequest r;
    r.status = status.data();
    r.duringMustTrue = none.data();
    r.duringMustFalse = none.data();
    r.goals = std::move(goals);
    r.excluded.assign(program.macros.size(), false);
    return r;
  }
  std::string nameOf(ir::MacroId m) const {
    return std::string(program.str(program.macros[m].name));
  }
  std::string choose(const std::string& strategy, const PlanRequest& r,
                     std::uint64_t seed = 0) const {
    auto planner = runtime::makePlanner(strategy, program);
    runtime::Random random(seed);
    auto choice = planner->choose(r, random);
    if (!choice) return "nothing";
    return nameOf(choice->macro) + " " + std::string(runtime::stepName(choice->step));
  }
};

}  // namespace

TEST_CASE("the library index maps each goal literal to the macros that achieve it") {
  Fixture f;
  runtime::MacroLibrary library(f.program);
  REQUIRE(library.achievers({f.flag("at_goal"), true}).size() == 1);
  CHECK(f.nameOf(library.achievers({f.flag("at_goal"), true})[0]) == "drive_there");
  CHECK(library.achievers({f.flag("at_goal"), false}).empty());
}

TEST_CASE("marie2001 and first: goal, one step of regression, then random") {
  Fixture f;
  Goal atGoal{f.flag("at_goal"), true};
  // Nothing holds: drive_there needs path_found, find_path needs have_map:
  // one step of regression reaches find_path's goal but it is not allowed, so random.
  CHECK(f.choose("first", f.request({atGoal})) == "make_map random");
  f.set("have_map");
  CHECK(f.choose("first", f.request({atGoal})) == "find_path regression");
  f.set("path_found");
  CHECK(f.choose("first", f.request({atGoal})) == "drive_there goal");
  f.set("obstacle");  // drive_there's own during no longer holds
  CHECK(f.choose("first", f.request({atGoal})) == "tidy_up random");
}

TEST_CASE("a macro under an instance of itself takes no part in any step") {
  Fixture f;
  f.set("have_map");
  f.set("path_found");
  PlanRequest r = f.request({{f.flag("at_goal"), true}});
  runtime::MacroLibrary library(f.program);
  r.excluded[library.achievers({f.flag("at_goal"), true})[0]] = true;
  CHECK(f.choose("first", r) == "tidy_up random");
}

TEST_CASE("the context's during must hold for a macro to be allowed") {
  Fixture f;
  f.set("have_map");
  f.set("path_found");
  PlanRequest r = f.request({{f.flag("at_goal"), true}});
  std::vector<std::uint64_t> mustTrue(f.program.flagWords, 0);
  ir::FlagId tidy = f.flag("tidy");
  mustTrue[tidy / 64] |= std::uint64_t{1} << (tidy % 64);
  r.duringMustTrue = mustTrue.data();
  CHECK(f.choose("first", r) == "nothing");
}

TEST_CASE("regress finds the start of the shortest chain to a goal") {
  Fixture f;
  Goal atGoal{f.flag("at_goal"), true};
  CHECK(f.choose("regress", f.request({atGoal})) == "make_map regression");
  f.set("have_map");
  CHECK(f.choose("regress", f.request({atGoal})) == "find_path regression");
  f.set("path_found");
  CHECK(f.choose("regress", f.request({atGoal})) == "drive_there goal");
}

TEST_CASE("regress cannot loop on cyclic preconditions") {
  auto compilation = testing::compileInline(R"(
    flags { a, b, goal }
    sensors { door }
    operation op();
    macro get_a { initial: b; final: a; simple op() { turn_on: a; } }
    macro get_b { initial: a; final: b; simple op() { turn_on: b; } }
    macro win { initial: a, door; final: goal; simple op() { turn_on: goal; } }
    mission m { final: goal; }
  )");
  REQUIRE(compilation);
  const ir::Program& program = *compilation->program;
  std::vector<std::uint64_t> status(program.flagWords, 0), none(program.flagWords, 0);
  PlanRequest r;
  r.status = status.data();
  r.duringMustTrue = none.data();
  r.duringMustFalse = none.data();
  r.goals = {{2, true}};
  r.excluded.assign(program.macros.size(), false);
  runtime::Random random(0);
  CHECK_FALSE(runtime::makePlanner("regress", program)->choose(r, random).has_value());
}

TEST_CASE("marie2001 chooses uniformly among the candidates of a step") {
  auto compilation = testing::compileInline(R"(
    flags { goal }
    operation op();
    macro one { final: goal; simple op() { turn_on: goal; } }
    macro two { final: goal; simple op() { turn_on: goal; } }
    mission m { final: goal; }
  )");
  REQUIRE(compilation);
  const ir::Program& program = *compilation->program;
  std::vector<std::uint64_t> status(program.flagWords, 0), none(program.flagWords, 0);
  PlanRequest r;
  r.status = status.data();
  r.duringMustTrue = none.data();
  r.duringMustFalse = none.data();
  r.goals = {{0, true}};
  r.excluded.assign(program.macros.size(), false);
  auto planner = runtime::makePlanner("marie2001", program);
  runtime::Random random(7);
  int counts[2] = {0, 0};
  for (int i = 0; i < 2000; ++i) ++counts[planner->choose(r, random)->macro];
  CHECK(counts[0] > 900);
  CHECK(counts[1] > 900);
}

TEST_CASE("an unknown strategy is an error naming the valid ones") {
  Fixture f;
  CHECK_THROWS_WITH_AS(runtime::makePlanner("best", f.program),
                       doctest::Contains("marie2001, first, regress, none"), std::invalid_argument);
  CHECK_THROWS_AS(runtime::makePlanner("remote:nohost", f.program), std::invalid_argument);
}

TEST_CASE("the remote planner answers over loopback and falls back when nobody answers") {
  Fixture f;
  f.set("have_map");
  PlanRequest r = f.request({{f.flag("at_goal"), true}});

  std::atomic<bool> stop{false};
  std::atomic<int> port{0};
  remote::PlannerServerOptions server;
  server.port = 0;
  server.stop = &stop;
  server.context = &port;
  server.onListening = [](int bound, void* context) {
    static_cast<std::atomic<int>*>(context)->store(bound);
  };
  auto first = runtime::makePlanner("first", f.program);
  std::thread serving([&] { remote::servePlanner(f.program, *first, server); });
  while (port.load() == 0) std::this_thread::yield();

  auto remote =
      remote::makeRemotePlanner("127.0.0.1:" + std::to_string(port.load()), f.program, 2000);
  runtime::Random random(0);
  auto choice = remote->choose(r, random);
  REQUIRE(choice);
  CHECK(f.nameOf(choice->macro) == "find_path");
  CHECK(choice->step == PlanStep::Remote);
  CHECK(choice->note.empty());
  stop = true;
  serving.join();

  auto unreachable =
      remote::makeRemotePlanner("127.0.0.1:" + std::to_string(port.load()), f.program, 200);
  auto fallback = unreachable->choose(r, random);
  REQUIRE(fallback);
  CHECK(fallback->strategy == "marie2001");
  CHECK(fallback->note.find("did not answer (cannot connect") != std::string::npos);
}

namespace {

// A server planner that always names one macro, or fails: stands for a
// server whose answers the client must not take on trust.
class FixedPlanner : public runtime::Planner {
 public:
  FixedPlanner(std::optional<ir::MacroId> macro) : macro_(macro) {}
  std::string name() const override { return "fixed"; }
  std::optional<runtime::PlanChoice> choose(const PlanRequest&, runtime::Random&) override {
    if (!macro_) throw std::runtime_error("out of \x1b[31mideas\xff");
    return runtime::PlanChoice{*macro_, PlanStep::Goal, {}, {}, {}};
  }

 private:
  std::optional<ir::MacroId> macro_;
};

// `servePlanner` on a free loopback port, on a thread, for the life of the object.
struct Serving {
  Serving(const ir::Program& program, runtime::Planner& planner) {
    options.port = 0;
    options.stop = &stop;
    options.context = &port;
    options.onListening = [](int bound, void* context) {
      static_cast<std::atomic<int>*>(context)->store(bound);
    };
    thread = std::thread(
        [&program, &planner, this] { remote::servePlanner(program, planner, options); });
    while (port.load() == 0) std::this_thread::yield();
  }
  ~Serving() {
    stop = true;
    thread.join();
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(port.load()); }

  std::atomic<bool> stop{false};
  std::atomic<int> port{0};
  remote::PlannerServerOptions options;
  std::thread thread;
};

ir::MacroId macroNamed(const Fixture& f, std::string_view name) {
  for (ir::MacroId m = 0; m < f.program.macros.size(); ++m)
    if (f.nameOf(m) == name) return m;
  FAIL("no macro " << name);
  return 0;
}

}  // namespace

TEST_CASE("the server answers a malformed request with an error in its own words") {
  Fixture f;
  auto first = runtime::makePlanner("first", f.program);
  runtime::Random random(0);
  auto answer = [&](const std::string& line) {
    return remote::answerRequest(f.program, *first, random, line);
  };
  CHECK(
      answer(R"({"version":1,"status":["have_map"],"goals":["path_found"]})") ==
      R"({"candidates":["find_path"],"for":"path_found","macro":"find_path","step":"goal","version":1})");
  for (const auto& [line, expected] : std::vector<std::pair<std::string, std::string>>{
           {"{\"version\":1,\"status\":[\"\xff\"],\"goals\":[]}", "not valid UTF-8"},
           {"{\"version\":1", "is not JSON (at byte"},
           {R"({"version":2,"status":[],"goals":[]})", "protocol version `2`"},
           {R"({"status":[],"goals":[]})", "has no `version`"},
           {R"([1,2])", "must be a JSON object"},
           {R"({"version":1,"status":{},"goals":[]})", "`status` must be"},
           {R"({"version":1,"status":["!have_map"],"goals":[]})", "is not a flag name"},
           {R"({"version":1,"status":[],"goals":["nowhere"]})", "unknown flag `nowhere`"},
           {std::string(100, '[') + std::string(100, ']'), "nests deeper"},
       }) {
    CAPTURE(line);
    std::string reply = answer(line);
    CHECK(reply.find("\"error\":") != std::string::npos);
    CHECK(reply.find(expected) != std::string::npos);
    CHECK(reply.find("json.exception") == std::string::npos);
  }
  FixedPlanner failing(std::nullopt);
  CHECK(remote::answerRequest(f.program, failing, random,
                              R"({"version":1,"status":[],"goals":["at_goal"]})") ==
        R"({"error":"the planner `fixed` failed: out of \\x1B[31mideas\\xFF","version":1})");
}

TEST_CASE("text from outside is escaped") {
  CHECK(remote::escapeText("plain é") == "plain é");
  CHECK(remote::escapeText("a\x1b[2Jb\n\\") == "a\\x1B[2Jb\\x0A\\");
  CHECK(remote::escapeText("\xff\xc3(\xe2\x80\xae") == "\\xFF\\xC3(\\u{202E}");
  CHECK(remote::escapeText("\xed\xa0\x80") == "\\xED\\xA0\\x80");  // a surrogate
  CHECK(remote::escapeText(std::string(500, 'x'), 10) == std::string(10, 'x') + "...");
  CHECK(remote::validUtf8("ok é"));
  CHECK_FALSE(remote::validUtf8("\xc0\xaf"));  // overlong
}

TEST_CASE("remote:HOST:PORT takes ports from 1 to 65535 only") {
  Fixture f;
  for (const char* address : {"127.0.0.1:99999", "127.0.0.1:0", "127.0.0.1:http",
                              "127.0.0.1:", "127.0.0.1:-5", ":7411", "::1:7411"}) {
    CAPTURE(address);
    CHECK_THROWS_AS(remote::makeRemotePlanner(address, f.program), std::invalid_argument);
  }
  CHECK_THROWS_WITH(remote::makeRemotePlanner("127.0.0.1:65536", f.program),
                    doctest::Contains("from 1 to 65535"));
  CHECK(remote::makeRemotePlanner("localhost:65535", f.program)->name() ==
        "remote:localhost:65535");
  CHECK(remote::makeRemotePlanner("[::1]:1", f.program)->name() == "remote:[::1]:1");
}

TEST_CASE("the remote planner checks the server's choice as a local one and says what was wrong") {
  Fixture f;
  f.set("have_map");
  runtime::Random random(0);
  struct Case {
    const char* serverChooses;
    const char* note;
  };
  for (const Case& c : {
           Case{"drive_there", "named `drive_there`, whose initial `path_found` does not hold"},
           Case{"make_map", "named `make_map`, whose final already holds"},
       }) {
    CAPTURE(c.serverChooses);
    FixedPlanner fixed(macroNamed(f, c.serverChooses));
    Serving serving(f.program, fixed);
    auto remote = remote::makeRemotePlanner(serving.address(), f.program, 2000);
    auto choice = remote->choose(f.request({{f.flag("at_goal"), true}}), random);
    REQUIRE(choice);
    CHECK(choice->strategy == "marie2001");
    CHECK(choice->note ==
          "remote:" + serving.address() + " " + c.note + "; chose locally with marie2001");
  }
  // The no-recursion rule: a macro with an instance among the node's ancestors.
  FixedPlanner fixed(macroNamed(f, "find_path"));
  Serving serving(f.program, fixed);
  auto remote = remote::makeRemotePlanner(serving.address(), f.program, 2000);
  PlanRequest excluded = f.request({{f.flag("path_found"), true}});
  excluded.excluded[macroNamed(f, "find_path")] = true;
  auto choice = remote->choose(excluded, random);
  CHECK(
      (!choice || choice->note.find("named `find_path`, which is excluded") != std::string::npos));
  // An allowed choice is taken as the server's.
  choice = remote->choose(f.request({{f.flag("path_found"), true}}), random);
  REQUIRE(choice);
  CHECK(choice->step == PlanStep::Remote);
  CHECK(choice->note.empty());
}

TEST_CASE("the remote planner keeps the text of a server's error, escaped") {
  Fixture f;
  FixedPlanner failing(std::nullopt);
  Serving serving(f.program, failing);
  auto remote = remote::makeRemotePlanner(serving.address(), f.program, 2000);
  runtime::Random random(0);
  auto choice = remote->choose(f.request({{f.flag("tidy"), true}}), random);
  REQUIRE(choice);
  CHECK(f.nameOf(choice->macro) == "tidy_up");
  CHECK(choice->note == "remote:" + serving.address() +
                            " answered with an error: the planner `fixed` failed: out of "
                            "\\x1B[31mideas\\xFF; chose locally with marie2001");
}

TEST_CASE("the server answers one client while another holds its connection idle") {
  Fixture f;
  f.set("have_map");
  auto first = runtime::makePlanner("first", f.program);
  Serving serving(f.program, *first);
  int idle = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(serving.port.load()));
  ::inet_pton(AF_INET, "127.0.0.1", &address.sin_addr);
  REQUIRE(::connect(idle, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // accepted before the client asks
  auto remote = remote::makeRemotePlanner(serving.address(), f.program, 2000);
  runtime::Random random(0);
  auto choice = remote->choose(f.request({{f.flag("at_goal"), true}}), random);
  REQUIRE(choice);
  CHECK(choice->step == PlanStep::Remote);
  CHECK(choice->note.empty());
  ::close(idle);
}

namespace {

// The paper's algorithm written plainly from the program's conditions, each
// check made afresh: the reference for the planner's index and bitsets.
struct ReferencePlanner {
  const ir::Program& program;

  bool holds(ir::CondId c, const PlanRequest& r) const { return program.holds(c, r.status); }
  const ir::Node& root(ir::MacroId m) const { return program.nodes[program.macros[m].root]; }
  bool contextHolds(const PlanRequest& r) const {
    for (std::uint32_t w = 0; w < program.flagWords; ++w) {
      if ((r.status[w] & r.duringMustTrue[w]) != r.duringMustTrue[w] ||
          (r.status[w] & r.duringMustFalse[w]) != 0)
        return false;
    }
    return true;
  }
  bool allowed(ir::MacroId m, const PlanRequest& r) const {
    return holds(root(m).initial, r) && holds(root(m).during, r) && contextHolds(r);
  }
  bool usable(ir::MacroId m, const PlanRequest& r) const {
    bool achieved = !program.empty(root(m).final) && holds(root(m).final, r);
    return !r.excluded[m] && !achieved && allowed(m, r);
  }
  bool achieves(ir::MacroId m, const std::vector<Goal>& goals) const {
    bool any = false;
    program.forEachLiteral(root(m).final, [&](ir::FlagId flag, bool value) {
      for (const Goal& g : goals) any |= g.flag == flag && g.value == value;
    });
    return any;
  }
  std::vector<Goal> unmet(ir::MacroId m, const PlanRequest& r) const {
    std::vector<Goal> out;
    for (ir::CondId c : {root(m).initial, root(m).during}) {
      program.forEachLiteral(c, [&](ir::FlagId flag, bool value) {
        bool now = ((r.status[flag / 64] >> (flag % 64)) & 1u) != 0;
        Goal g{flag, value};
        if (now != value && std::find(out.begin(), out.end(), g) == out.end()) out.push_back(g);
      });
    }
    return out;
  }
  std::optional<runtime::PlanChoice> choose(const PlanRequest& r, runtime::Random& random,
                                            bool randomChoice) const {
    auto pick = [&](const std::vector<ir::MacroId>& c, PlanStep step) {
      std::size_t i = randomChoice ? runtime::drawIndex(random, c.size()) : 0;
      runtime::PlanChoice choice{c[i], step, {}, {}, {}};
      choice.explanation.candidates = c;
      return choice;
    };
    const auto macros = static_cast<ir::MacroId>(program.macros.size());
    std::vector<ir::MacroId> candidates;
    for (ir::MacroId m = 0; m < macros; ++m)
      if (achieves(m, r.goals) && usable(m, r)) candidates.push_back(m);
    if (!candidates.empty()) return pick(candidates, PlanStep::Goal);
    std::vector<Goal> goals;
    for (ir::MacroId m = 0; m < macros; ++m) {
      if (!achieves(m, r.goals) || r.excluded[m] || allowed(m, r)) continue;
      for (const Goal& g : unmet(m, r))
        if (std::find(goals.begin(), goals.end(), g) == goals.end()) goals.push_back(g);
    }
    for (ir::MacroId m = 0; m < macros; ++m)
      if (achieves(m, goals) && usable(m, r)) candidates.push_back(m);
    if (!candidates.empty()) return pick(candidates, PlanStep::Regression);
    for (ir::MacroId m = 0; m < macros; ++m)
      if (usable(m, r)) candidates.push_back(m);
    if (!candidates.empty()) return pick(candidates, PlanStep::Random);
    return std::nullopt;
  }
};

// 70 flags (two words), 300 macros with random preconditions and finals.
std::string randomLibrary(std::mt19937& random) {
  std::string text = "flags {";
  for (int f = 0; f < 70; ++f) text += (f ? ", f" : " f") + std::to_string(f);
  text += " }\noperation op();\n";
  for (int f = 0; f < 70; ++f)
    text += "macro set" + std::to_string(f) + " { final: f" + std::to_string(f) +
            "; simple op() { turn_on: f" + std::to_string(f) + "; } }\n";
  auto literal = [&](int f) {
    return std::string(random() % 2 ? "!" : "") + "f" + std::to_string(f);
  };
  for (int m = 0; m < 230; ++m) {
    int a = static_cast<int>(random() % 70), b = (a + 1 + static_cast<int>(random() % 69)) % 70;
    int goal = static_cast<int>(random() % 70);
    std::string clauses = "initial: " + literal(a) + "; ";
    if (m % 3 == 0) clauses += "during: " + literal(b) + "; ";
    if (m % 7 != 0) clauses += "final: f" + std::to_string(goal) + "; ";
    text += "macro m" + std::to_string(m) + " { " + clauses + "simple op() { turn_on: f" +
            std::to_string(goal) + "; } }\n";
  }
  text += "mission m { final: f0; }\n";
  return text;
}

}  // namespace

TEST_CASE("planner: one planner over a run of statuses chooses as the plain algorithm does") {
  std::mt19937 random(11);
  auto compilation = testing::compileInline(randomLibrary(random));
  REQUIRE(compilation);
  const ir::Program& program = *compilation->program;
  ReferencePlanner reference{program};
  for (const char* strategy : {"marie2001", "first"}) {
    auto planner = runtime::makePlanner(strategy, program);
    std::vector<std::uint64_t> status(program.flagWords, 0), none(program.flagWords, 0);
    std::vector<std::uint64_t> context(program.flagWords, 0);
    for (int step = 0; step < 3000; ++step) {
      // Mostly a few flags change between choices, sometimes many.
      int changes = step % 50 == 0 ? 40 : static_cast<int>(random() % 4);
      for (int c = 0; c < changes; ++c) {
        auto f = random() % 70;
        status[f / 64] ^= std::uint64_t{1} << (f % 64);
      }
      PlanRequest r;
      r.status = status.data();
      context.assign(program.flagWords, 0);
      if (step % 13 == 0) context[0] = std::uint64_t{1} << (random() % 64);
      r.duringMustTrue = context.data();
      r.duringMustFalse = none.data();
      for (int g = 0; g < 1 + step % 3; ++g) {
        auto f = static_cast<ir::FlagId>(random() % 70);
        r.goals.push_back({f, random() % 4 != 0});
      }
      r.excluded.assign(program.macros.size(), false);
      for (int e = 0; e < step % 5; ++e) r.excluded[random() % program.macros.size()] = true;
      runtime::Random ours(step), theirs(step);
      auto got = planner->choose(r, ours);
      auto want = reference.choose(r, theirs, std::string(strategy) == "marie2001");
      INFO(strategy << ", step " << step);
      REQUIRE(got.has_value() == want.has_value());
      if (got) {
        CHECK(got->macro == want->macro);
        CHECK(got->step == want->step);
        CHECK(got->explanation.candidates == want->explanation.candidates);
      }
    }
  }
}

TEST_CASE("planner: regress kept over a run of statuses chooses as a fresh one does") {
  std::mt19937 random(5);
  auto compilation = testing::compileInline(randomLibrary(random));
  REQUIRE(compilation);
  const ir::Program& program = *compilation->program;
  auto kept = runtime::makePlanner("regress", program);
  std::vector<std::uint64_t> status(program.flagWords, 0), none(program.flagWords, 0);
  for (int step = 0; step < 1500; ++step) {
    for (int c = 0; c < static_cast<int>(random() % 5); ++c) {
      auto f = random() % 70;
      status[f / 64] ^= std::uint64_t{1} << (f % 64);
    }
    PlanRequest r;
    r.status = status.data();
    r.duringMustTrue = none.data();
    r.duringMustFalse = none.data();
    r.goals.push_back({static_cast<ir::FlagId>(random() % 70), true});
    r.excluded.assign(program.macros.size(), false);
    runtime::Random ours(step), theirs(step);
    auto got = kept->choose(r, ours);
    auto want = runtime::makePlanner("regress", program)->choose(r, theirs);
    INFO("step " << step);
    REQUIRE(got.has_value() == want.has_value());
    if (got) {
      CHECK(got->macro == want->macro);
      CHECK(got->step == want->step);
    }
  }
}
