#include "runtime/trace.hpp"

#include <cerrno>

#include <nlohmann/json.hpp>

namespace marie {

std::string_view eventName(EventKind kind) {
  switch (kind) {
    case EventKind::Start:
      return "start";
    case EventKind::Success:
      return "success";
    case EventKind::Skip:
      return "skip";
    case EventKind::Failure:
      return "failure";
    case EventKind::Replan:
      return "replan";
    case EventKind::ReplanFailed:
      return "replan_failed";
    case EventKind::Flag:
      return "flag";
    case EventKind::Mission:
      return "mission";
  }
  return "start";
}

std::string JsonTraceWriter::toJson(const TraceEvent& e) {
  // ordered_json keeps `t` and `event` first, which makes traces easy to read.
  nlohmann::ordered_json j;
  j["t"] = static_cast<double>(e.t) / 1000.0;
  j["event"] = eventName(e.kind);
  switch (e.kind) {
    case EventKind::Start:
    case EventKind::Success:
    case EventKind::Skip:
      j["node"] = e.node;
      break;
    case EventKind::Failure:
      j["node"] = e.node;
      j["reason"] = e.reason;
      break;
    case EventKind::Replan:
      j["node"] = e.node;
      j["goals"] = e.goals;
      j["macro"] = e.macro;
      j["step"] = e.step;
      j["strategy"] = e.strategy;
      if (!e.note.empty()) j["note"] = e.note;
      break;
    case EventKind::ReplanFailed:
      j["node"] = e.node;
      j["goals"] = e.goals;
      j["why"] = e.why;
      if (!e.note.empty()) j["note"] = e.note;
      break;
    case EventKind::Flag:
      j["flag"] = e.flag;
      j["value"] = e.value;
      j["by"] = e.by;
      break;
    case EventKind::Mission: {
      j["outcome"] = e.success ? "success" : "failure";
      nlohmann::ordered_json flags = nlohmann::ordered_json::object();
      for (const auto& [name, value] : e.flags) flags[name] = value;
      j["flags"] = std::move(flags);
      j["replans"] = e.replans;
      if (!e.reason.empty()) j["reason"] = e.reason;
      break;
    }
  }
  return j.dump();
}

void JsonTraceWriter::event(const TraceEvent& event) {
  if (error_ != 0) return;
  std::string line = toJson(event);
  line += '\n';
  errno = 0;
  bool written = std::fwrite(line.data(), 1, line.size(), out_) == line.size();
  written &= std::fflush(out_) == 0;
  if (!written || std::ferror(out_) != 0) error_ = errno != 0 ? errno : EIO;
}

}  // namespace marie
