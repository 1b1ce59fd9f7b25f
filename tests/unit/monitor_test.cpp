// The live monitor's server (docs/monitor.md) without a browser: its
// address parsing, its answers, its control of a run, and the bound on what
// it holds for a client that never reads.
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <doctest/doctest.h>

#include "loopback.hpp"
#include "monitor/monitor.hpp"
#include "runtime_support.hpp"

namespace marie::monitor {
namespace {

constexpr const char* kPlan = R"(
flags { route_planned }
operation plan_route();
macro again {
  final: route_planned;
  simple plan_route() { turn_on: route_planned; }
}
mission deliver {
  final: route_planned;
  simple plan_route() { turn_on: route_planned; }
}
)";

// One request, the whole answer (the server closes: `Connection: close`).
std::string request(int port, const std::string& method, const std::string& path) {
  int fd = testing::connectToLoopback(port);
  REQUIRE(fd >= 0);
  std::string text = method + " " + path +
                     " HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nConnection: close\r\n\r\n";
  REQUIRE(::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()));
  std::string answer;
  char buffer[4096];
  ssize_t n;
  while ((n = ::read(fd, buffer, sizeof buffer)) > 0) answer.append(buffer, static_cast<size_t>(n));
  ::close(fd);
  return answer;
}

TraceEvent event(EventKind kind, Millis t, std::string node, std::string reason = "") {
  TraceEvent e;
  e.kind = kind;
  e.t = t;
  e.node = std::move(node);
  e.reason = std::move(reason);
  return e;
}

}  // namespace

TEST_CASE("monitor: --monitor [HOST:]PORT") {
  MonitorOptions o;
  std::string error;
  CHECK(parseListenAddress("8080", o, error));
  CHECK(o.host == "127.0.0.1");
  CHECK(o.port == 8080);
  CHECK(parseListenAddress("0.0.0.0:0", o, error));
  CHECK(o.host == "0.0.0.0");
  CHECK(o.port == 0);
  CHECK(parseListenAddress("[::1]:9000", o, error));
  CHECK(o.host == "::1");
  for (const char* bad : {"", "x", "70000", ":80", "-1", "+80", "80x", "host:"}) {
    CAPTURE(bad);
    CHECK_FALSE(parseListenAddress(bad, o, error));
  }
  CHECK(error.find("found") != std::string::npos);
}

TEST_CASE("monitor: the structure, the state and refusals") {
  auto compiled = testing::compileInline(kPlan);
  REQUIRE(compiled);
  Monitor monitor(&*compiled->program, MonitorOptions{});
  std::string error;
  REQUIRE(monitor.listen(error));
  monitor.event(event(EventKind::Start, 0, "deliver"));
  monitor.event(event(EventKind::Failure, 100, "deliver/plan_route", "operation"));
  TraceEvent replan = event(EventKind::Replan, 100, "deliver");
  replan.macro = "again";
  replan.step = "regression";
  replan.goals = {"route_planned"};
  monitor.event(replan);
  TraceEvent flag;
  flag.kind = EventKind::Flag;
  flag.t = 200;
  flag.flag = "route_planned";
  flag.value = true;
  flag.by = "deliver/again/plan_route";
  monitor.event(flag);
  monitor.publish(200);

  std::string structure = request(monitor.port(), "GET", "/api/structure");
  CHECK(structure.find("200 OK") != std::string::npos);
  CHECK(structure.find(R"(["deliver","plan_route")") == std::string::npos);  // rows, not paths
  CHECK(structure.find(R"("again":[[-1,"again","and")") != std::string::npos);
  CHECK(structure.find(R"([0,"plan_route","simple","","","","route_planned",""])") !=
        std::string::npos);

  std::string state = request(monitor.port(), "GET", "/api/state");
  CHECK(state.find(R"("deliver/plan_route":["failed","operation"])") != std::string::npos);
  CHECK(state.find(R"(["route_planned",true,"deliver/again/plan_route",200])") !=
        std::string::npos);
  CHECK(state.find(R"("step":"regression")") != std::string::npos);

  CHECK(request(monitor.port(), "GET", "/").find("monitor.js") != std::string::npos);
  CHECK(request(monitor.port(), "GET", "/nothing").find("404") != std::string::npos);
  CHECK(request(monitor.port(), "POST", "/api/control?do=stop").find("403") != std::string::npos);
  CHECK(request(monitor.port(), "GET", "/api/replay").find("404") != std::string::npos);
  monitor.close();
}

TEST_CASE("monitor: pause holds the run between ticks, step lets one tick through, stop asks") {
  auto compiled = testing::compileInline(kPlan);
  REQUIRE(compiled);
  MonitorOptions o;
  o.control = true;
  o.startPaused = true;
  Monitor monitor(&*compiled->program, o);
  std::atomic<int> stops{0};
  monitor.onStop([&] { ++stops; });
  std::string error;
  REQUIRE(monitor.listen(error));

  std::atomic<int> ticks{0};
  auto run = std::async(std::launch::async, [&] {
    while (!monitor.stopRequested()) {
      monitor.betweenTicks(ticks * 100);
      ++ticks;
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  CHECK(ticks == 0);  // paused before the first tick
  CHECK(request(monitor.port(), "POST", "/api/control?do=step").find("200 OK") !=
        std::string::npos);
  for (int i = 0; i < 100 && ticks < 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  CHECK(ticks == 1);  // one tick, then paused again
  CHECK(request(monitor.port(), "POST", "/api/control?do=jump").find("400") != std::string::npos);
  CHECK(request(monitor.port(), "POST", "/api/control?do=stop").find("200 OK") !=
        std::string::npos);
  REQUIRE(run.wait_for(std::chrono::seconds(10)) == std::future_status::ready);
  CHECK(stops == 1);
  monitor.close();
}

TEST_CASE("monitor: the hold is told when a pause begins and when the run goes on") {
  auto compiled = testing::compileInline(kPlan);
  REQUIRE(compiled);
  MonitorOptions o;
  o.control = true;
  o.startPaused = true;
  Monitor monitor(&*compiled->program, o);
  std::string error;
  REQUIRE(monitor.listen(error));
  std::mutex heldMutex;
  std::vector<std::pair<bool, int>> held;  // (held, ticks so far)
  std::atomic<int> ticks{0};
  monitor.onHold([&](bool paused) {
    std::lock_guard lock(heldMutex);
    held.emplace_back(paused, ticks.load());
  });
  auto told = [&](std::size_t count) {
    for (int i = 0; i < 500; ++i) {
      {
        std::lock_guard lock(heldMutex);
        if (held.size() >= count) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  };
  auto post = [&](const char* action) {
    return request(monitor.port(), "POST", std::string("/api/control?do=") + action)
               .find("200 OK") != std::string::npos;
  };
  auto run = std::async(std::launch::async, [&] {
    while (!monitor.stopRequested()) {
      monitor.betweenTicks(ticks * 100);
      ++ticks;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  CHECK(told(1));  // held before the first tick
  CHECK(post("step"));
  CHECK(told(3));  // goes on for one tick, then held again
  CHECK(post("resume"));
  CHECK(told(4));
  CHECK(post("pause"));
  CHECK(told(5));
  CHECK(post("stop"));
  REQUIRE(run.wait_for(std::chrono::seconds(10)) == std::future_status::ready);
  monitor.close();
  std::lock_guard lock(heldMutex);
  REQUIRE(held.size() == 5);  // a stop ends the pause without telling the hold
  CHECK(held[0] == std::pair{true, 0});
  CHECK(held[1] == std::pair{false, 0});
  CHECK(held[2] == std::pair{true, 1});
  CHECK(held[3] == std::pair{false, 1});
  CHECK(held[4].first);
  CHECK(held[4].second >= 1);
}

TEST_CASE("monitor: a client that never reads costs a bounded amount and never holds the run") {
  auto compiled = testing::compileInline(kPlan);
  REQUIRE(compiled);
  MonitorOptions o;
  o.clientQueueBytes = 64 * 1024;
  o.timelineEvents = 100;
  Monitor monitor(&*compiled->program, o);
  std::string error;
  REQUIRE(monitor.listen(error));
  int stalled = testing::connectToLoopback(monitor.port());
  REQUIRE(stalled >= 0);
  int small = 1024;
  ::setsockopt(stalled, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  std::string text = "GET /api/events HTTP/1.1\r\nHost: x\r\n\r\n";
  REQUIRE(::write(stalled, text.data(), text.size()) == static_cast<ssize_t>(text.size()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  auto began = std::chrono::steady_clock::now();
  std::string reason(200, 'r');
  std::size_t most = 0;
  for (int tick = 0; tick < 5000; ++tick) {
    for (int i = 0; i < 10; ++i) {
      monitor.event(event(EventKind::Failure, tick, "deliver/plan_route", reason));
    }
    monitor.publish(tick);
    most = std::max(most, monitor.heldBytes());
  }
  // 5000 ticks of ~3 KB each went by: the client's queue was cut to a snapshot.
  CHECK(most < 64 * 1024 + 100 * 400 + 4096);
  CHECK(std::chrono::steady_clock::now() - began < std::chrono::seconds(30));
  monitor.close();
  ::close(stalled);
}

}  // namespace marie::monitor
