// The live view of `marie run`: the plan tree as it runs, indented, with
// times, outcomes and the planner's choices; coloured on a terminal only.
#pragma once

#include <cstdio>
#include <string>

#include "runtime/trace.hpp"

namespace marie::driver {

// Like the trace writer, it stops writing after a failed write and says so
// through failed(), for the run to end (docs/runtime.md, "Outputs").
class LiveView : public marie::TraceSink {
 public:
  // With `explain`, each replan and replan_failed line is followed by the
  // planner's reason (`marie run --explain`).
  LiveView(std::FILE* out, bool colour, bool explain = false)
      : out_(out), colour_(colour), explain_(explain) {}
  void event(const marie::TraceEvent& event) override;

  // One line saying why the planner chose what a replan event shows, or
  // what a replan_failed event found missing.
  static std::string reason(const marie::TraceEvent& event);

  // Whether a write failed; error() is its errno value.
  bool failed() const { return error_ != 0; }
  int error() const { return error_; }

 private:
  std::FILE* out_;
  bool colour_;
  bool explain_;
  int error_ = 0;
};

}  // namespace marie::driver
