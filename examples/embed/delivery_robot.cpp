// A delivery robot that embeds MARIE (docs/embedding.md): the program owns
// its control loop, binds the plan's operations to C++ handlers of a small
// simulated robot, reports its sensor, and ticks the mission at 10 Hz.
//
//   delivery_robot PLAN [--trace FILE] [--realtime] [--monitor [HOST:]PORT [--monitor-paused]]
//
// PLAN is a `.plan` file (compiled here) or the IR of one that `marie compile
// --emit ir` wrote (a `.json` file, which needs no compiler on board). The
// robot drives a 4 m corridor to room 2; its route planner finds nothing the
// first time it is asked, and a person crosses the corridor from 6 s to 7.5 s.
// With --monitor, the mission is shown live in a browser (docs/monitor.md),
// whose page may pause, step and stop it; --monitor-paused waits for the
// page before the first tick.
// Exit status: 0 when the parcel was delivered, 1 when the mission failed,
// 2 for a bad command line or plan.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <marie/marie.hpp>
#include <marie/monitor.hpp>

namespace {

using marie::Millis;
using marie::OperationHandle;

constexpr Millis kTickMs = 100;             // the control loop's period
constexpr double kCorridorLengthM = 4.0;    // from the dock to room 2
constexpr Millis kPlanningTimeMs = 1000;    // what the route planner takes
constexpr Millis kHandOverTimeMs = 1000;    // the parcel changes hands
constexpr Millis kPersonArrivesMs = 6000;   // a person steps into the corridor...
constexpr Millis kPersonLeavesMs = 7500;    // ...and out of it again
constexpr Millis kMissionLimitMs = 120000;  // a mission still running then is stopped

// The robot and its corridor, advanced by the control loop.
class SimulatedRobot {
 public:
  explicit SimulatedRobot(marie::Mission& mission) : mission_(mission) {}

  // The plan's operations, as handlers of this robot.
  void bindOperations() {
    mission_.bindOperation("plan_route", {[this](const marie::OperationCall& call) {
                                            // The map server is still loading on the first request.
                                            const bool found = ++routeRequests_ > 1;
                                            startTimed(call, kPlanningTimeMs, found);
                                          },
                                          [this](OperationHandle h, Millis) { cancel(h); }});
    mission_.bindOperation("drive_route", {[this](const marie::OperationCall& call) {
                                             driving_ = call.handle;
                                             speedMps_ = call.argument("speed")->number;
                                           },
                                           [this](OperationHandle, Millis) { driving_ = 0; }});
    mission_.bindOperation("wait", {[this](const marie::OperationCall& call) {
                                      const double seconds = call.argument("time")->number;
                                      startTimed(call, static_cast<Millis>(seconds * 1000), true);
                                    },
                                    [this](OperationHandle h, Millis) { cancel(h); }});
    mission_.bindOperation("hand_over", {[this](const marie::OperationCall& call) {
                                           startTimed(call, kHandOverTimeMs, true);
                                         },
                                         [this](OperationHandle h, Millis) { cancel(h); }});
  }

  // Moves the world to mission time `now` and reports what happened.
  void step(Millis now) {
    const double dt = static_cast<double>(now - lastStepMs_) / 1000.0;
    lastStepMs_ = now;
    if (driving_ != 0) {
      positionM_ += speedMps_ * dt;
      if (positionM_ >= kCorridorLengthM) {
        positionM_ = kCorridorLengthM;
        mission_.finishOperation(driving_, true);
        driving_ = 0;
      }
    }
    const bool personAhead = now >= kPersonArrivesMs && now < kPersonLeavesMs;
    if (personAhead != personAhead_) {
      personAhead_ = personAhead;
      mission_.setSensor("person_ahead", personAhead);
    }
    for (Timed& timed : timed_) {
      if (timed.handle != 0 && timed.dueMs <= now) {
        mission_.finishOperation(timed.handle, timed.succeeds);
        timed.handle = 0;
      }
    }
  }

  double positionM() const { return positionM_; }

 private:
  struct Timed {
    OperationHandle handle;
    Millis dueMs;
    bool succeeds;
  };

  void startTimed(const marie::OperationCall& call, Millis durationMs, bool succeeds) {
    timed_.push_back({call.handle, call.now + durationMs, succeeds});
  }
  void cancel(OperationHandle handle) {
    for (Timed& timed : timed_) {
      if (timed.handle == handle) timed.handle = 0;
    }
  }

  marie::Mission& mission_;
  std::vector<Timed> timed_;
  int routeRequests_ = 0;
  OperationHandle driving_ = 0;
  double speedMps_ = 0;
  double positionM_ = 0;
  bool personAhead_ = false;
  Millis lastStepMs_ = 0;
};

// One line per step of the tree and per repair, as the mission runs.
void printEvent(const marie::TraceEvent& event) {
  const double t = static_cast<double>(event.t) / 1000.0;
  switch (event.kind) {
    case marie::EventKind::Failure:
      std::printf("%6.1f s  %s failed (%s)\n", t, event.node.c_str(), event.reason.c_str());
      break;
    case marie::EventKind::Replan:
      std::printf("%6.1f s  planner inserts %s under %s (%s step)\n", t, event.macro.c_str(),
                  event.node.c_str(), event.step.c_str());
      break;
    case marie::EventKind::Success:
      std::printf("%6.1f s  %s succeeded\n", t, event.node.c_str());
      break;
    default:
      break;
  }
}

std::optional<marie::Program> loadPlan(const std::string& path) {
  const bool isIr = path.size() > 5 && path.compare(path.size() - 5, 5, ".json") == 0;
  if (isIr) {
    marie::ProgramLoad load = marie::loadProgramIr(path);
    if (!load.program) std::cerr << "delivery_robot: " << load.error << "\n";
    return load.program;
  }
  marie::CompileResult compiled = marie::compileFile(path);
  std::cerr << compiled.text;
  return compiled.program;
}

}  // namespace

int main(int argc, char** argv) {
  std::string planPath, tracePath, monitorAddress;
  bool realtime = false;
  bool monitorPaused = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--trace") == 0 && i + 1 < argc) {
      tracePath = argv[++i];
    } else if (std::strcmp(argv[i], "--monitor") == 0 && i + 1 < argc) {
      monitorAddress = argv[++i];
    } else if (std::strcmp(argv[i], "--monitor-paused") == 0) {
      monitorPaused = true;
    } else if (std::strcmp(argv[i], "--realtime") == 0) {
      realtime = true;
    } else if (planPath.empty() && argv[i][0] != '-') {
      planPath = argv[i];
    } else {
      planPath.clear();
      break;
    }
  }
  if (planPath.empty()) {
    std::cerr << "usage: delivery_robot PLAN [--trace FILE] [--realtime] "
                 "[--monitor [HOST:]PORT [--monitor-paused]]\n";
    return 2;
  }
  std::optional<marie::Program> program = loadPlan(planPath);
  if (!program) return 2;

  marie::Mission mission(*program);
  SimulatedRobot robot(mission);
  robot.bindOperations();
  mission.onTrace(printEvent);
  std::FILE* traceFile = nullptr;
  std::optional<marie::JsonTraceWriter> traceWriter;
  if (!tracePath.empty()) {
    traceFile = std::fopen(tracePath.c_str(), "w");
    if (traceFile == nullptr) {
      std::cerr << "delivery_robot: cannot write `" << tracePath << "`\n";
      return 2;
    }
    traceWriter.emplace(traceFile);
    mission.addTraceSink(*traceWriter);
  }
  std::optional<marie::MissionMonitor> monitor;
  if (!monitorAddress.empty()) {
    try {
      monitor.emplace(
          mission, marie::MissionMonitorOptions{
                       .address = monitorAddress, .control = true, .startPaused = monitorPaused});
    } catch (const std::exception& e) {
      std::cerr << "delivery_robot: --monitor: " << e.what() << "\n";
      return 2;
    }
    std::cerr << "delivery_robot: monitor at " << monitor->url() << "\n";
  }

  // The loop is the robot's: simulated time in steps of the period, or the
  // steady clock paced to the period with --realtime.
  using Clock = std::chrono::steady_clock;
  Clock::time_point begin = Clock::now();
  auto hostNow = [&](Millis simulated) {
    if (!realtime) return simulated;
    return static_cast<Millis>(
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - begin).count());
  };
  mission.start(hostNow(0));
  // The time the page held the mission paused is left out of its clock.
  if (monitor) begin += monitor->afterTick();
  for (Millis next = kTickMs; mission.running(); next += kTickMs) {
    if (realtime) std::this_thread::sleep_until(begin + std::chrono::milliseconds(next));
    const Millis now = hostNow(next);
    if (now >= kMissionLimitMs) {
      mission.stop("max_time");
      break;
    }
    robot.step(now);
    mission.tick(now);
    if (monitor) begin += monitor->afterTick();
  }
  if (monitor) monitor->close();
  if (traceFile != nullptr) std::fclose(traceFile);

  const marie::MissionOutcome& outcome = *mission.outcome();
  std::printf("mission %s %s after %.1f s, %d repairs, robot at %.1f m\n",
              std::string(program->missionName()).c_str(), outcome.success ? "succeeded" : "failed",
              static_cast<double>(outcome.endTime) / 1000, outcome.replans, robot.positionM());
  return outcome.success ? 0 : 1;
}
