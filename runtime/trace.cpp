#include "runtime/trace.hpp"

#include <cerrno>
#include <charconv>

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
    case EventKind::PlannerWait:
      return "planner_wait";
  }
  return "start";
}

namespace {

// A JSON string as nlohmann::json writes it (the trace's format is what that
// library printed before): `"` and `\` escaped, the control characters as
// \b \t \n \f \r or \u00xx, other characters as they are. A byte that is
// not part of valid UTF-8 becomes U+FFFD rather than an invalid trace.
void appendString(std::string& out, std::string_view text) {
  out += '"';
  std::size_t plain = 0;  // start of the run of bytes copied as they are
  auto copyPlain = [&](std::size_t to) { out.append(text.data() + plain, to - plain); };
  for (std::size_t i = 0; i < text.size();) {
    auto byte = static_cast<unsigned char>(text[i]);
    if (byte >= 0x20 && byte < 0x80 && byte != '"' && byte != '\\') {
      ++i;
      continue;
    }
    if (byte >= 0x80) {
      // The length of a well-formed sequence starting here, or 0.
      std::size_t length = 0;
      auto continuation = [&](std::size_t k) {
        return i + k < text.size() && (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
      };
      auto second = i + 1 < text.size() ? static_cast<unsigned char>(text[i + 1]) : 0;
      if (byte >= 0xC2 && byte <= 0xDF && continuation(1)) {
        length = 2;
      } else if (byte >= 0xE0 && byte <= 0xEF && continuation(1) && continuation(2) &&
                 !(byte == 0xE0 && second < 0xA0) && !(byte == 0xED && second > 0x9F)) {
        length = 3;
      } else if (byte >= 0xF0 && byte <= 0xF4 && continuation(1) && continuation(2) &&
                 continuation(3) && !(byte == 0xF0 && second < 0x90) &&
                 !(byte == 0xF4 && second > 0x8F)) {
        length = 4;
      }
      if (length != 0) {
        i += length;
        continue;
      }
      copyPlain(i);
      out += "\xEF\xBF\xBD";
      plain = ++i;
      continue;
    }
    copyPlain(i);
    switch (byte) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\r':
        out += "\\r";
        break;
      default: {
        constexpr char kHex[] = "0123456789abcdef";
        out += "\\u00";
        out += kHex[byte >> 4];
        out += kHex[byte & 0xF];
      }
    }
    plain = ++i;
  }
  copyPlain(text.size());
  out += '"';
}

void appendInteger(std::string& out, std::int64_t value) {
  char digits[24];
  auto [end, error] = std::to_chars(digits, digits + sizeof digits, value);
  out.append(digits, end);
}

// Milliseconds as seconds, the shortest decimal that reads back as the same
// double, as nlohmann::json prints `t / 1000.0`: 0.0, 0.1, 12.345. Exact for
// any time under 2^53 ms; beyond (never a mission's) the library prints it.
void appendSeconds(std::string& out, Millis t) {
  constexpr Millis kExact = Millis{1} << 53;
  if (t <= -kExact || t >= kExact) {
    out += nlohmann::json(static_cast<double>(t) / 1000.0).dump();
    return;
  }
  if (t < 0) {
    out += '-';
    t = -t;
  }
  appendInteger(out, t / 1000);
  out += '.';
  int fraction = static_cast<int>(t % 1000);
  if (fraction == 0) {
    out += '0';
    return;
  }
  char decimals[3] = {static_cast<char>('0' + fraction / 100),
                      static_cast<char>('0' + fraction / 10 % 10),
                      static_cast<char>('0' + fraction % 10)};
  int length = 3;
  while (decimals[length - 1] == '0') --length;
  out.append(decimals, static_cast<std::size_t>(length));
}

// `,"key":` — every key of the trace is plain ASCII.
void appendKey(std::string& out, std::string_view key) {
  out += ",\"";
  out += key;
  out += "\":";
}

void appendField(std::string& out, std::string_view key, std::string_view text) {
  appendKey(out, key);
  appendString(out, text);
}

void appendStrings(std::string& out, std::string_view key, const std::vector<std::string>& list) {
  appendKey(out, key);
  out += '[';
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (i > 0) out += ',';
    appendString(out, list[i]);
  }
  out += ']';
}

}  // namespace

void JsonTraceWriter::appendJson(std::string& out, const TraceEvent& e) {
  // `t` and `event` first, which makes traces easy to read.
  out += "{\"t\":";
  appendSeconds(out, e.t);
  appendField(out, "event", eventName(e.kind));
  switch (e.kind) {
    case EventKind::Start:
    case EventKind::Success:
    case EventKind::Skip:
      appendField(out, "node", e.node);
      break;
    case EventKind::Failure:
      appendField(out, "node", e.node);
      appendField(out, "reason", e.reason);
      break;
    case EventKind::Replan:
      appendField(out, "node", e.node);
      appendStrings(out, "goals", e.goals);
      appendField(out, "macro", e.macro);
      appendField(out, "step", e.step);
      appendField(out, "strategy", e.strategy);
      if (!e.note.empty()) appendField(out, "note", e.note);
      if (e.prepared) {
        appendKey(out, "prepared");
        out += "true";
      }
      // The explanation, after the fields of before: without it a line is
      // what it was.
      if (!e.candidates.empty()) appendStrings(out, "candidates", e.candidates);
      if (e.moreCandidates > 0) {
        appendKey(out, "more");
        appendInteger(out, e.moreCandidates);
      }
      if (!e.forLiteral.empty()) appendField(out, "for", e.forLiteral);
      if (!e.from.empty()) appendField(out, "from", e.from);
      if (!e.remoteStep.empty()) appendField(out, "remote_step", e.remoteStep);
      break;
    case EventKind::PlannerWait:
      appendField(out, "node", e.node);
      appendField(out, "reason", e.reason);
      appendStrings(out, "goals", e.goals);
      if (!e.macro.empty()) appendField(out, "macro", e.macro);
      appendKey(out, "wait");
      appendSeconds(out, e.waitMs);
      break;
    case EventKind::ReplanFailed:
      appendField(out, "node", e.node);
      appendStrings(out, "goals", e.goals);
      appendField(out, "why", e.why);
      if (!e.note.empty()) appendField(out, "note", e.note);
      if (!e.budget.empty()) {
        appendField(out, "budget", e.budget);
        appendKey(out, "limit");
        appendInteger(out, e.limit);
      }
      if (!e.unachievable.empty()) appendStrings(out, "unachievable", e.unachievable);
      if (!e.blocked.empty()) {
        appendKey(out, "blocked");
        out += '[';
        for (std::size_t i = 0; i < e.blocked.size(); ++i) {
          if (i > 0) out += ',';
          out += "{\"macro\":";
          appendString(out, e.blocked[i].macro);
          appendStrings(out, "unmet", e.blocked[i].unmet);
          out += '}';
        }
        out += ']';
      }
      if (!e.excluded.empty()) appendStrings(out, "excluded", e.excluded);
      if (!e.context.empty()) appendStrings(out, "context", e.context);
      break;
    case EventKind::Flag:
      appendField(out, "flag", e.flag);
      appendKey(out, "value");
      out += e.value ? "true" : "false";
      appendField(out, "by", e.by);
      break;
    case EventKind::Mission: {
      appendField(out, "outcome", e.success ? "success" : "failure");
      appendKey(out, "flags");
      out += '{';
      for (std::size_t i = 0; i < e.flags.size(); ++i) {
        if (i > 0) out += ',';
        appendString(out, e.flags[i].first);
        out += ':';
        out += e.flags[i].second ? "true" : "false";
      }
      out += '}';
      appendKey(out, "replans");
      appendInteger(out, e.replans);
      if (!e.reason.empty()) appendField(out, "reason", e.reason);
      break;
    }
  }
  out += '}';
}

std::string JsonTraceWriter::toJson(const TraceEvent& event) {
  std::string line;
  appendJson(line, event);
  return line;
}

JsonTraceWriter::~JsonTraceWriter() {
  flush();
}

void JsonTraceWriter::event(const TraceEvent& event) {
  if (error_ != 0) return;
  appendJson(pending_, event);
  pending_ += '\n';
  // A tick with very many events is written in parts.
  constexpr std::size_t kMostHeld = std::size_t{1} << 20;
  if (pending_.size() >= kMostHeld) flush();
}

void JsonTraceWriter::flush() {
  if (error_ != 0 || pending_.empty()) return;
  errno = 0;
  bool written = std::fwrite(pending_.data(), 1, pending_.size(), out_) == pending_.size();
  written &= std::fflush(out_) == 0;
  if (!written || std::ferror(out_) != 0) error_ = errno != 0 ? errno : EIO;
  pending_.clear();
}

}  // namespace marie
