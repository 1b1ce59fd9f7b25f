// The live monitor for a mission the host drives (docs/monitor.md, "In a
// robot program"): the page of `marie run --monitor`, served by the host's
// own process, showing the mission's tree, flags and events as it runs, and
// with `control`, pausing, stepping and stopping it from the page.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <marie/mission.hpp>

namespace marie {

struct MissionMonitorOptions {
  std::string address = "127.0.0.1:0";  // [HOST:]PORT; port 0: a free one
  bool control = false;                 // the page may pause, step and stop the mission
  bool startPaused = false;             // afterTick() holds the first tick (needs control)
  std::string title;                    // shown on the page
};

class MissionMonitor {
 public:
  // Attaches to `mission` before its start() and serves the page. Throws
  // std::invalid_argument for a malformed address, std::runtime_error when
  // the address cannot be listened on.
  MissionMonitor(Mission& mission, MissionMonitorOptions options = {});
  ~MissionMonitor();  // close()
  MissionMonitor(const MissionMonitor&) = delete;
  MissionMonitor& operator=(const MissionMonitor&) = delete;

  int port() const;
  std::string url() const;  // `http://127.0.0.1:PORT/`

  // Call after start() and after each Mission::tick(), on the host's loop:
  // sends what the tick did to the pages. While the page has the mission
  // paused it waits there (until resume, a step or stop) and returns how
  // long; a host that paces its ticks by the clock leaves that time out of
  // its mission time. A stop from the page stops the mission here, with
  // reason `interrupted`, as Ctrl-C stops `marie run`.
  std::chrono::steady_clock::duration afterTick();

  // Sends the end of the mission to the pages and stops serving; the
  // mission's later events go nowhere.
  void close();

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace marie
