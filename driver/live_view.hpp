// The live view of `marie run`: the plan tree as it runs, indented, with
// times, outcomes and the planner's choices; coloured on a terminal only.
#pragma once

#include <cstdio>

#include "runtime/trace.hpp"

namespace marie::driver {

class LiveView : public marie::TraceSink {
 public:
  LiveView(std::FILE* out, bool colour) : out_(out), colour_(colour) {}
  void event(const marie::TraceEvent& event) override;

 private:
  std::FILE* out_;
  bool colour_;
};

}  // namespace marie::driver
