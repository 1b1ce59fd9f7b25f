#include "driver/live_view.hpp"

#include <cerrno>
#include <string>

#include <fmt/format.h>

namespace marie::driver {
namespace {

std::string_view lastName(const std::string& path) {
  auto slash = path.rfind('/');
  return slash == std::string::npos ? std::string_view(path)
                                    : std::string_view(path).substr(slash + 1);
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// `a, b, c`, at most five names, then how many more.
std::string someNames(const std::vector<std::string>& names, int more) {
  constexpr std::size_t kShown = 5;
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < kShown; ++i)
    out += (out.empty() ? "" : ", ") + names[i];
  auto hidden = static_cast<int>(names.size() > kShown ? names.size() - kShown : 0) + more;
  if (hidden > 0) out += fmt::format(" and {} more", hidden);
  return out;
}

// The random step chose among every usable macro, the others among candidates.
std::string choiceAmong(const marie::TraceEvent& e, bool random) {
  auto count = static_cast<int>(e.candidates.size()) + e.moreCandidates;
  std::string_view what = random ? "usable macro" : "candidate";
  if (count == 1) return fmt::format("the only {}", what);
  std::string_view how = e.strategy == "first" ? "the first of" : "drawn from";
  return fmt::format("{} {} {}s: {}", how, count, what, someNames(e.candidates, e.moreCandidates));
}

}  // namespace

std::string LiveView::reason(const marie::TraceEvent& e) {
  using marie::EventKind;
  if (e.kind == EventKind::ReplanFailed) {
    if (e.why == "budget") {
      return e.budget == "mission"
                 ? fmt::format("{}: the mission's replan budget ({}) is used up", e.node, e.limit)
                 : fmt::format("{}: the node's replan budget ({}) is used up", e.node, e.limit);
    }
    std::vector<std::string> parts;
    if (!e.context.empty())
      parts.push_back(fmt::format("the node's during needs {}", joined(e.context)));
    if (!e.unachievable.empty())
      parts.push_back(fmt::format("no macro achieves {}", joined(e.unachievable)));
    for (const marie::BlockedMacroText& blocked : e.blocked)
      parts.push_back(fmt::format("{} needs {}", blocked.macro, joined(blocked.unmet)));
    if (!e.excluded.empty())
      parts.push_back(fmt::format("{} already run{} above", joined(e.excluded),
                                  e.excluded.size() == 1 ? "s" : ""));
    if (parts.empty()) return fmt::format("{}: no macro (the planner said no more)", e.node);
    std::string out = e.node + ": no macro: ";
    for (std::size_t i = 0; i < parts.size(); ++i) out += (i > 0 ? "; " : "") + parts[i];
    return out;
  }
  if (e.candidates.empty()) {
    return fmt::format("{}: inserted {} ({} step; the planner gave no reason)", e.node, e.macro,
                       e.step);
  }
  std::string step = e.remoteStep.empty() ? e.step : e.remoteStep;
  std::string why;
  if (step == "goal") {
    why = "goal " + e.forLiteral;
  } else if (step == "regression") {
    why = "precondition " + e.forLiteral + (e.from.empty() ? "" : " of " + e.from);
  } else if (step == "random") {
    why = "random: no usable macro achieves a goal or an unmet precondition";
  } else {
    why = step + " step";
  }
  if (!e.remoteStep.empty()) why = "remote: " + why;
  return fmt::format("{}: inserted {} ({}; {})", e.node, e.macro, why,
                     choiceAmong(e, step == "random"));
}

void LiveView::event(const marie::TraceEvent& e) {
  if (error_ != 0) return;
  using marie::EventKind;
  auto paint = [&](const char* code, std::string_view text) {
    return colour_ ? fmt::format("\x1b[{}m{}\x1b[0m", code, text) : std::string(text);
  };
  std::string time = paint("2", fmt::format("{:8.2f}s", static_cast<double>(e.t) / 1000.0));
  std::string indent(static_cast<std::size_t>(e.depth) * 2, ' ');
  std::string line;
  switch (e.kind) {
    case EventKind::Start:
      line = fmt::format("{} {}{} {}", time, indent, paint("1", "▸"), lastName(e.node));
      break;
    case EventKind::Success:
      line = fmt::format("{} {}{} {}", time, indent, paint("32", "✓"), lastName(e.node));
      break;
    case EventKind::Skip:
      line = fmt::format("{} {}{} {} {}", time, indent, paint("2", "↷"), lastName(e.node),
                         paint("2", "(final already holds)"));
      break;
    case EventKind::Failure:
      line = fmt::format("{} {}{} {} {}", time, indent, paint("31", "✗"), lastName(e.node),
                         paint("31", fmt::format("({})", e.reason)));
      break;
    case EventKind::Replan:
      line = fmt::format("{} {}  {} planner inserts {} for {} {}", time, indent, paint("36", "⟳"),
                         paint("1;36", e.macro), joined(e.goals),
                         paint("2", fmt::format("[{} step, {}]", e.step, e.strategy)));
      if (!e.note.empty()) {
        // Appended piece by piece: GCC 12 misreports `"\n" + std::string` under -O2 (-Wrestrict).
        line += '\n';
        line.append(10, ' ');
        line += indent;
        line += "  ";
        line += paint("33", e.note);
      }
      break;
    case EventKind::ReplanFailed:
      line = fmt::format("{} {}  {} planner has nothing for {} {}", time, indent, paint("33", "⟳"),
                         joined(e.goals),
                         paint("33", e.why == "budget" ? "(replan budget used up)" : "(no macro)"));
      break;
    case EventKind::PlannerWait:
      line =
          fmt::format("{} {}  {} waiting {:.2f} s for the planner for {} {}", time, indent,
                      paint("35", "…"), static_cast<double>(e.waitMs) / 1000.0, joined(e.goals),
                      paint("2", e.reason == "stale"
                                     ? fmt::format("({} no longer allowed: asked again)", e.macro)
                                     : fmt::format("({})", e.reason == "prepared"
                                                               ? "prepared ahead, still on its way"
                                                               : "asked")));
      break;
    case EventKind::Flag:
      line = fmt::format("{}   {}", time,
                         paint("2", fmt::format("{} = {}  (by {})", e.flag, e.value, e.by)));
      break;
    case EventKind::Mission: {
      std::string outcome =
          e.success ? paint("1;32", "mission succeeded") : paint("1;31", "mission failed");
      line = fmt::format("{} {} after {:.2f} s, {} replan{}{}", time, outcome,
                         static_cast<double>(e.t) / 1000.0, e.replans, e.replans == 1 ? "" : "s",
                         e.reason.empty() ? "" : fmt::format(" ({})", e.reason));
      break;
    }
  }
  if (explain_ && (e.kind == EventKind::Replan || e.kind == EventKind::ReplanFailed)) {
    line += '\n';
    line.append(10, ' ');
    line += indent;
    line += "  ";
    line += paint("2", "why: " + reason(e));
  }
  line += '\n';
  errno = 0;
  bool written = std::fwrite(line.data(), 1, line.size(), out_) == line.size();
  written &= std::fflush(out_) == 0;
  if (!written || std::ferror(out_) != 0) error_ = errno != 0 ? errno : EIO;
}

}  // namespace marie::driver
