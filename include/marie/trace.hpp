// Trace events as data (docs/runtime.md, "The trace"), and the sinks that
// receive them: the JSON-lines writer, collectors, a fan-out. A sink is called
// on the thread that ticks the mission.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace marie {

// Mission time in milliseconds since the mission started.
using Millis = std::int64_t;

enum class EventKind : std::uint8_t {
  Start,
  Success,
  Skip,
  Failure,
  Replan,
  ReplanFailed,
  Flag,
  Mission,
  PlannerWait
};

// A replan event lists at most this many candidates (a random step may draw
// from the whole library).
inline constexpr std::size_t kMostCandidatesListed = 16;

// The event's name in the JSON-lines trace (`replan_failed`).
std::string_view eventName(EventKind kind);

// An achiever that could not be inserted, and the literals of its initial
// and during that did not hold (a replan_failed event's `blocked`).
struct BlockedMacroText {
  std::string macro;
  std::vector<std::string> unmet;
};

struct TraceEvent {
  EventKind kind = EventKind::Start;
  Millis t = 0;
  std::string node;    // Start, Success, Skip, Failure, Replan, ReplanFailed, PlannerWait
  std::string reason;  // Failure; Mission when cut short (`interrupted`, `max_time`);
                       // PlannerWait: request, prepared, stale
  std::vector<std::string> goals;  // Replan, ReplanFailed, PlannerWait: `flag` or `!flag`
  std::string macro;               // Replan; PlannerWait `stale`: the answer no longer allowed
  std::string step;                // Replan: goal, regression, random, remote
  std::string strategy;            // Replan
  std::string note;      // Replan, ReplanFailed: what a remote planner did, when it failed
  std::string why;       // ReplanFailed: no_macro, budget
  std::string flag;      // Flag
  bool value = false;    // Flag
  std::string by;        // Flag: a node path, or `world`
  bool success = false;  // Mission
  std::vector<std::pair<std::string, bool>> flags;  // Mission: every flag's final value
  int replans = 0;                                  // Mission
  int depth = 0;                                    // tree depth of `node` (for the live view)
  Millis waitMs = 0;      // PlannerWait: how long until the answer arrives
  bool prepared = false;  // Replan: a choice prepared ahead (+predict) was used
  // Replan, when the planner explains its choice (docs/runtime.md, "The
  // trace"): the macros it chose among, in library order, at most
  // kMostCandidatesListed of them, and how many more there were; the goal or
  // precondition literal the chosen macro is for; for a regression step, the
  // macro whose precondition that is; for a remote choice, the server's step.
  std::vector<std::string> candidates;
  int moreCandidates = 0;
  std::string forLiteral;
  std::string from;
  std::string remoteStep;
  // ReplanFailed, no_macro: goals no macro achieves, the achievers closest to
  // usable with what blocked them, the achievers excluded as an ancestor's
  // instance, the literals of the node's during that do not hold.
  std::vector<std::string> unachievable;
  std::vector<BlockedMacroText> blocked;
  std::vector<std::string> excluded;
  std::vector<std::string> context;
  // ReplanFailed, budget: `node` (the node's max_replans) or `mission`
  // (--max-replans), and its limit.
  std::string budget;
  int limit = 0;
};

class TraceSink {
 public:
  virtual ~TraceSink() = default;
  virtual void event(const TraceEvent& event) = 0;
  // The end of a tick (and of the mission, and the moment before a world
  // error goes up): a sink that buffers writes out what it holds.
  virtual void flush() {}
};

// One JSON object per line. Lines are buffered within a tick and written out
// at every flush(), so that the file is complete up to the last tick even when
// the run is interrupted (and at most 1 MiB is held in between). A line that
// cannot be written (a full disk, a closed pipe) is remembered and nothing
// more is written: the host asks failed() after each tick, or at the end, and
// stops.
class JsonTraceWriter : public TraceSink {
 public:
  explicit JsonTraceWriter(std::FILE* out) : out_(out) {}
  ~JsonTraceWriter() override;
  JsonTraceWriter(const JsonTraceWriter&) = delete;
  JsonTraceWriter& operator=(const JsonTraceWriter&) = delete;

  void event(const TraceEvent& event) override;
  void flush() override;
  // The event as one JSON object, without the line break.
  static std::string toJson(const TraceEvent& event);
  // The same, appended to `out`.
  static void appendJson(std::string& out, const TraceEvent& event);

  // Whether a write failed; error() is its errno value (EIO when the stream
  // did not say).
  bool failed() const { return error_ != 0; }
  int error() const { return error_; }

 private:
  std::FILE* out_;
  std::string pending_;  // lines not yet written
  int error_ = 0;
};

// Keeps every event in memory.
class TraceCollector : public TraceSink {
 public:
  void event(const TraceEvent& event) override { events.push_back(event); }
  std::vector<TraceEvent> events;
};

// Sends each event to several sinks, in the order they were added.
class TraceFanout : public TraceSink {
 public:
  void add(TraceSink* sink) { sinks_.push_back(sink); }
  void event(const TraceEvent& event) override {
    for (TraceSink* sink : sinks_) sink->event(event);
  }
  void flush() override {
    for (TraceSink* sink : sinks_) sink->flush();
  }
  bool empty() const { return sinks_.empty(); }

 private:
  std::vector<TraceSink*> sinks_;
};

}  // namespace marie
