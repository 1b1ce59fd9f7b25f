// The live view of `marie run`: the plan tree as it runs, indented, with
// times, outcomes and the planner's choices; coloured on a terminal only.
#pragma once

#include <cstdio>

#include "runtime/trace.hpp"

namespace marie::driver {

// Like the trace writer, it stops writing after a failed write and says so
// through failed(), for the run to end (docs/runtime.md, "Outputs").
class LiveView : public marie::TraceSink {
 public:
  LiveView(std::FILE* out, bool colour) : out_(out), colour_(colour) {}
  void event(const marie::TraceEvent& event) override;

  // Whether a write failed; error() is its errno value.
  bool failed() const { return error_ != 0; }
  int error() const { return error_; }

 private:
  std::FILE* out_;
  bool colour_;
  int error_ = 0;
};

}  // namespace marie::driver
