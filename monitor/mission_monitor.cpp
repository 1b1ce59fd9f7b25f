// marie::MissionMonitor (include/marie/monitor.hpp) over the monitor layer.
#include <marie/monitor.hpp>

#include <stdexcept>

#include "monitor/monitor.hpp"

namespace marie {

struct MissionMonitor::State {
  Mission* mission = nullptr;
  std::shared_ptr<monitor::Monitor> server;
  bool stopped = false;
};

MissionMonitor::MissionMonitor(Mission& mission, MissionMonitorOptions options)
    : state_(std::make_shared<State>()) {
  if (mission.started()) {
    throw std::logic_error("a monitor is attached to a mission before its start()");
  }
  monitor::MonitorOptions o;
  std::string error;
  if (!monitor::parseListenAddress(options.address, o, error)) {
    throw std::invalid_argument("monitor address: " + error);
  }
  o.control = options.control;
  o.startPaused = options.startPaused;
  o.title = options.title.empty() ? std::string(mission.program().missionName()) : options.title;
  // The program's IR is shared and immutable: it outlives the mission's use of it.
  state_->mission = &mission;
  state_->server = std::make_shared<monitor::Monitor>(&mission.program().ir(), o);
  if (!state_->server->listen(error)) throw std::runtime_error(error);
  // The callback shares the server, so that a mission that outlives this
  // monitor sends its events to a closed server rather than a dead one.
  std::shared_ptr<monitor::Monitor> server = state_->server;
  mission.onTrace([server](const TraceEvent& event) { server->event(event); });
}

MissionMonitor::~MissionMonitor() {
  close();
}

int MissionMonitor::port() const {
  return state_->server->port();
}

std::string MissionMonitor::url() const {
  return state_->server->url();
}

std::chrono::steady_clock::duration MissionMonitor::afterTick() {
  Mission& mission = *state_->mission;
  auto held = state_->server->betweenTicks(mission.missionTime());
  if (state_->server->stopRequested() && !state_->stopped) {
    state_->stopped = true;
    if (mission.running()) mission.stop("interrupted");
    state_->server->publish(mission.missionTime());
  }
  return held;
}

void MissionMonitor::close() {
  if (state_ && state_->server) state_->server->close();
}

}  // namespace marie
