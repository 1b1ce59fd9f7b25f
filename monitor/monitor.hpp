// The live monitor (docs/monitor.md): an HTTP server on its own threads that
// serves the monitor's page and streams a run's trace events to it with
// server-sent events, batched per tick; or, for `marie monitor`, replays a
// finished run's trace. It receives the events as a trace sink on the
// thread that ticks, and never makes that thread wait on a client: each
// client has a bounded queue, and one that falls behind is dropped to a full
// snapshot of the state instead.
#pragma once

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "ir/ir.hpp"
#include "runtime/executor.hpp"
#include "runtime/observable.hpp"
#include "runtime/trace.hpp"

namespace marie::monitor {
namespace http {
class Server;
class Stream;
struct Request;
struct Response;
}  // namespace http

struct MonitorOptions {
  std::string host = "127.0.0.1";  // loopback unless asked
  int port = 0;                    // 0: a free port, which port() tells
  bool control = false;            // the page may pause, step and stop the run
  bool startPaused = false;        // hold the run before its first tick (needs control)
  std::string title;               // shown by the page: the plan's file
  // Bytes of batches waiting for one client before it is dropped to a snapshot.
  std::size_t clientQueueBytes = std::size_t{4} << 20;
  std::size_t timelineEvents = 500;  // the latest events a snapshot carries
  std::size_t pathPoints = 4000;     // the robot's path, thinned beyond this
  int maxStreams = 4;                // pages watching at once
  // A signal's stop (Ctrl-C) also ends a pause.
  const runtime::Interrupt* interrupt = nullptr;
};

// Splits `[HOST:]PORT` into options.host and options.port; false after
// putting what is wrong into `error`.
bool parseListenAddress(const std::string& text, MonitorOptions& options, std::string& error);

class Monitor : public marie::TraceSink, public runtime::TickHook {
 public:
  // `program` may be null for a replay without its plan: the page then
  // builds the tree from the events' node paths. It must outlive the monitor.
  Monitor(const ir::Program* program, MonitorOptions options);
  ~Monitor() override;
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  // Shows the world's map, the robot's path and its sonar echoes.
  void watchWorld(runtime::Observable* world);
  // What the page's `stop` does (the driver's clean stop, as for Ctrl-C).
  void onStop(std::function<void()> stop);
  // Told on the thread that ticks when the page's pause begins to hold the
  // run (true) and when the run goes on again after it (false: a resume, or
  // a step, which is held again after its tick). A pause that a stop ends is
  // not told its end: the world's halt follows.
  void onHold(std::function<void(bool held)> hold);
  // Replays a finished run: `events` are the trace's lines, as JSON objects.
  void replay(std::vector<std::string> events);

  // Binds and starts serving; false after putting why not into `error`.
  bool listen(std::string& error);
  int port() const { return port_; }
  std::string url() const;

  // The run's side, on the thread that ticks.
  void event(const marie::TraceEvent& event) override;
  // Publishes the tick's batch, then holds the run while the page has it
  // paused (until resume, a step, a stop, or close()).
  std::chrono::steady_clock::duration betweenTicks(Millis now) override;
  // Publishes what is pending without holding.
  void publish(Millis now);
  bool stopRequested() const;

  // The run is over: publishes the last batch, lets the pages read it (for
  // at most a second), stops the server and joins its threads.
  void close();

  // For the tests and the load benchmark: bytes the server holds for the
  // run's state and the clients' queues.
  std::size_t heldBytes() const;

 private:
  struct Client;
  struct NodeState {
    std::string state;
    std::string reason;
  };
  struct FlagState {
    bool value = false;
    std::string by;
    Millis t = 0;
  };

  std::string structureJson() const;
  std::string snapshotJson() const;  // with mutex_ held
  void sampleWorld(Millis now, std::string& robot, bool last);
  void publishBatch(Millis now, bool last);
  void deliver(const std::string& message);  // with mutex_ held
  // Writes a page's stream until it ends (true) or the page went away (false).
  bool serveStream(const std::shared_ptr<Client>& client, http::Stream& stream);
  http::Response answer(const http::Request& request);
  std::string control(const std::string& action);

  const ir::Program* program_;
  MonitorOptions options_;
  runtime::Observable* world_ = nullptr;
  std::function<void()> stop_;
  std::function<void(bool)> hold_;
  bool replayMode_ = false;
  std::vector<std::string> replayEvents_;

  std::unique_ptr<http::Server> server_;
  int port_ = 0;
  std::string structure_;  // made once: the tree does not change, only its state

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  // The run's state, as the page needs it to start from a snapshot.
  std::uint64_t seq_ = 0;
  Millis now_ = 0;
  std::vector<std::string> pending_;  // this tick's events
  std::vector<std::string> replans_;  // every replan event, in order: they shape the tree
  std::unordered_map<std::string, NodeState> nodes_;  // nodes that left `waiting`
  std::vector<std::string> flagNames_;
  std::unordered_map<std::string, FlagState> flags_;
  std::deque<std::string> timeline_;
  std::string mission_;  // the `mission` event once there
  std::vector<std::array<double, 3>> path_;
  std::string echoesJson_ = "[]";
  std::size_t echoesSeen_ = 0;
  std::size_t pathSeen_ = 0;
  std::chrono::steady_clock::time_point lastSample_{};
  std::chrono::steady_clock::time_point lastPublish_{};
  Millis publishedTime_ = -1;
  std::vector<std::shared_ptr<Client>> clients_;
  int streams_ = 0;
  bool paused_ = false;
  int steps_ = 0;
  bool stopRequested_ = false;
  bool closing_ = false;
};

}  // namespace marie::monitor
