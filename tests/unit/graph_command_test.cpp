// `marie graph` end to end: run a plan whose drive is interrupted, then draw
// the trace: the inserted macro instances, the outcome colours, SVG through
// Graphviz, and the errors for a missing `dot` and a bad trace.
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

constexpr const char* kPlan = R"(flags { path_found = true, at_goal }
sensors { obstacle }
operation drive();
operation wait();

macro drive_on {
  initial: path_found;
  during: !obstacle;
  final: at_goal;
  simple drive() { turn_on: at_goal; }
}

macro wait_clear {
  initial: obstacle;
  final: !obstacle;
  simple wait();
}

mission m {
  final: at_goal;
  simple drive() { during: !obstacle; turn_on: at_goal; }
}
)";

constexpr const char* kWorld = R"(world passer_by {
  drive -> ok after 3 s;
  wait -> ok after 1 s;
  at 1 s: obstacle = true;
  at 1.5 s: obstacle = false;
}
)";

struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("marie_graph_test_" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(dir); }
  ~Scratch() { fs::remove_all(dir); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(dir / name, std::ios::binary) << text;
    return (dir / name).string();
  }
  std::string read(const std::string& name) const {
    std::ifstream in(dir / name, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
};

// Runs a shell command line; returns its exit status.
int run(const std::string& command) {
  int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string nodeLine(const std::string& dot, const std::string& path) {
  std::size_t at = dot.find("tooltip=\"" + path + "\"");
  if (at == std::string::npos) return {};
  std::size_t begin = dot.rfind('\n', at) + 1;
  return dot.substr(begin, dot.find('\n', at) - begin);
}

}  // namespace

TEST_CASE("marie graph draws what a run did to the plan") {
  Scratch scratch;
  std::string plan = scratch.write("case.plan", kPlan);
  std::string world = scratch.write("case.world", kWorld);
  std::string marie = MARIE_BINARY;
  std::string trace = (scratch.dir / "trace.jsonl").string();
  REQUIRE(run(marie + " run " + plan + " --world " + world + " --trace " + trace +
              " --planner first -q > /dev/null 2>&1") == 0);

  std::string dotPath = (scratch.dir / "tree.dot").string();
  REQUIRE(run(marie + " graph " + plan + " --trace " + trace + " -o " + dotPath) == 0);
  std::string dot = scratch.read("tree.dot");
  // The interrupted drive, the instances that repaired it, and the success.
  CHECK(nodeLine(dot, "m/drive").find("fillcolor=lightcoral") != std::string::npos);
  CHECK(nodeLine(dot, "m/drive").find("failure: during") != std::string::npos);
  CHECK(nodeLine(dot, "m/wait_clear").find("macro instance") != std::string::npos);
  CHECK(nodeLine(dot, "m/wait_clear/wait").find("fillcolor=palegreen") != std::string::npos);
  CHECK(nodeLine(dot, "m/drive_on/drive").find("fillcolor=palegreen") != std::string::npos);
  CHECK(nodeLine(dot, "m").find("fillcolor=palegreen") != std::string::npos);
  CHECK(dot.find("label=\"mission success, 2 replans\"") != std::string::npos);
  // Both library macros are drawn as clusters of their own.
  CHECK(dot.find("label=\"macro drive_on\"") != std::string::npos);
  CHECK(dot.find("label=\"macro wait_clear\"") != std::string::npos);

  // Without -o the same DOT goes to standard output.
  std::string stdoutPath = (scratch.dir / "stdout.dot").string();
  REQUIRE(run(marie + " graph " + plan + " --trace " + trace + " > " + stdoutPath) == 0);
  CHECK(scratch.read("stdout.dot") == dot);

  if (fs::exists("/usr/bin/dot")) {
    std::string svg = (scratch.dir / "tree.svg").string();
    REQUIRE(run(marie + " graph " + plan + " --trace " + trace + " -o " + svg) == 0);
    CHECK(scratch.read("tree.svg").find("<svg") != std::string::npos);
  }
}

TEST_CASE("marie graph reports a missing Graphviz, a bad output name and a bad trace") {
  Scratch scratch;
  std::string plan = scratch.write("case.plan", kPlan);
  std::string marie = MARIE_BINARY;
  std::string err = (scratch.dir / "stderr.txt").string();

  CHECK(run("PATH=/nonexistent " + marie + " graph " + plan + " -o " +
            (scratch.dir / "x.svg").string() + " 2> " + err) == 1);
  CHECK(scratch.read("stderr.txt").find("Graphviz `dot` is not on the PATH") != std::string::npos);
  CHECK_FALSE(fs::exists(scratch.dir / "x.svg"));

  CHECK(run(marie + " graph " + plan + " -o " + (scratch.dir / "x.txt").string() + " 2> " + err) ==
        2);
  CHECK(scratch.read("stderr.txt").find("cannot tell the format") != std::string::npos);

  std::string trace =
      scratch.write("bad.jsonl", "{\"t\":0,\"event\":\"start\",\"node\":\"m\"}\n{oops\n");
  CHECK(run(marie + " graph " + plan + " --trace " + trace + " > /dev/null 2> " + err) == 1);
  CHECK(scratch.read("stderr.txt").find("bad.jsonl:2: error") != std::string::npos);
}
