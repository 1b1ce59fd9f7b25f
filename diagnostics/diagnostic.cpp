#include "diagnostics/diagnostic.hpp"

#include <algorithm>
#include <array>

#include <nlohmann/json.hpp>

namespace marie {
namespace {

constexpr std::array kKindInfos = {
#define MARIE_DIAG(Name, Code, Sev, Format) DiagKindInfo{#Name, Code, Severity::Sev},
#include "diagnostics/kinds.def"
};

Severity effectiveSeverity(const Diagnostic& d, const RenderOptions& options) {
  return options.werror && d.severity == Severity::Warning ? Severity::Error : d.severity;
}

struct Style {
  bool on;
  std::string_view bold() const { return on ? "\x1b[1m" : ""; }
  std::string_view reset() const { return on ? "\x1b[0m" : ""; }
  std::string_view severity(Severity s) const {
    if (!on) return "";
    switch (s) {
      case Severity::Error:
        return "\x1b[1;31m";
      case Severity::Warning:
        return "\x1b[1;35m";
      case Severity::Note:
        return "\x1b[1;36m";
    }
    return "";
  }
  std::string_view caret() const { return on ? "\x1b[1;32m" : ""; }
};

// Appends the source line of `span` and a caret underline as wide as the span
// (clipped to the first line of a multi-line span).
void appendSnippet(std::string& out, const SourceManager& sources, Span span, const Style& style) {
  if (!span.valid()) return;
  LineColumn at = sources.lineColumn(span.file, span.begin);
  std::string_view line = sources.lineText(span.file, at.line);
  std::string gutter = fmt::format("{:>5} | ", at.line);
  out += gutter;
  out += line;
  out += '\n';
  out.append(gutter.size() - 2, ' ');
  out += "| ";
  std::uint32_t start = at.column - 1;
  for (std::uint32_t i = 0; i < start && i < line.size(); ++i) out += line[i] == '\t' ? '\t' : ' ';
  std::uint32_t width = span.end > span.begin ? span.end - span.begin : 1;
  if (start + width > line.size())
    width = std::max<std::uint32_t>(1, line.size() > start ? line.size() - start : 1);
  out += style.caret();
  out += '^';
  out.append(width - 1, '~');
  out += style.reset();
  out += '\n';
}

std::string location(const SourceManager& sources, Span span) {
  if (!span.valid()) return "marie";
  LineColumn at = sources.lineColumn(span.file, span.begin);
  return fmt::format("{}:{}:{}", sources.file(span.file).path, at.line, at.column);
}

nlohmann::json spanJson(const SourceManager& sources, Span span) {
  nlohmann::json out = nlohmann::json::object();
  if (!span.valid()) {
    out["file"] = nullptr;
    return out;
  }
  LineColumn begin = sources.lineColumn(span.file, span.begin);
  LineColumn end = sources.lineColumn(span.file, std::max(span.end, span.begin));
  out["file"] = sources.file(span.file).path;
  out["line"] = begin.line;
  out["column"] = begin.column;
  out["end_line"] = end.line;
  out["end_column"] = end.column;
  return out;
}

}  // namespace

const DiagKindInfo& info(DiagKind kind) {
  return kKindInfos[static_cast<std::size_t>(kind)];
}

const std::vector<DiagKind>& allDiagKinds() {
  static const std::vector<DiagKind> kinds = [] {
    std::vector<DiagKind> out;
    for (std::size_t i = 0; i < kKindInfos.size(); ++i) out.push_back(static_cast<DiagKind>(i));
    return out;
  }();
  return kinds;
}

std::string_view severityName(Severity severity) {
  switch (severity) {
    case Severity::Error:
      return "error";
    case Severity::Warning:
      return "warning";
    case Severity::Note:
      return "note";
  }
  return "error";
}

Diagnostic& Diagnostics::add(DiagKind kind, Span where, std::string message) {
  items_.push_back(Diagnostic{kind, info(kind).severity, where, std::move(message), {}, {}});
  return items_.back();
}

std::size_t Diagnostics::errorCount() const {
  return std::count_if(items_.begin(), items_.end(),
                       [](const Diagnostic& d) { return d.severity == Severity::Error; });
}

std::size_t Diagnostics::warningCount() const {
  return std::count_if(items_.begin(), items_.end(),
                       [](const Diagnostic& d) { return d.severity == Severity::Warning; });
}

void Diagnostics::sort() {
  std::stable_sort(items_.begin(), items_.end(), [](const Diagnostic& a, const Diagnostic& b) {
    if (a.span.file != b.span.file) return a.span.file < b.span.file;
    return a.span.begin < b.span.begin;
  });
}

std::string renderText(const SourceManager& sources, const Diagnostic& d,
                       const RenderOptions& options) {
  Style style{options.colour};
  Severity severity = effectiveSeverity(d, options);
  std::string out;
  out += style.bold();
  out += location(sources, d.span);
  out += ": ";
  out += style.severity(severity);
  out += severityName(severity);
  out += ": ";
  out += style.reset();
  out += style.bold();
  out += d.message;
  out += fmt::format(" [{}]", info(d.kind).code);
  out += style.reset();
  out += '\n';
  appendSnippet(out, sources, d.span, style);
  for (const DiagNote& note : d.notes) {
    out += style.bold();
    if (note.span.valid()) out += location(sources, note.span) + ": ";
    out += style.severity(Severity::Note);
    out += "note: ";
    out += style.reset();
    out += note.message;
    out += '\n';
    appendSnippet(out, sources, note.span, style);
  }
  for (const FixIt& fix : d.fixes) {
    out += style.severity(Severity::Note);
    out += "help: ";
    out += style.reset();
    out += fix.message;
    out += '\n';
  }
  return out;
}

std::string renderText(const SourceManager& sources, const Diagnostics& diagnostics,
                       const RenderOptions& options) {
  std::string out;
  for (const Diagnostic& d : diagnostics.all()) out += renderText(sources, d, options);
  std::size_t errors = 0, warnings = 0;
  for (const Diagnostic& d : diagnostics.all()) {
    Severity s = effectiveSeverity(d, options);
    errors += s == Severity::Error;
    warnings += s == Severity::Warning;
  }
  if (errors + warnings > 0) {
    out += fmt::format("{} error{}, {} warning{}\n", errors, errors == 1 ? "" : "s", warnings,
                       warnings == 1 ? "" : "s");
  }
  return out;
}

std::string renderJson(const SourceManager& sources, const Diagnostics& diagnostics,
                       const RenderOptions& options) {
  nlohmann::json list = nlohmann::json::array();
  for (const Diagnostic& d : diagnostics.all()) {
    nlohmann::json item = spanJson(sources, d.span);
    item["severity"] = severityName(effectiveSeverity(d, options));
    item["code"] = info(d.kind).code;
    item["kind"] = info(d.kind).name;
    item["message"] = d.message;
    nlohmann::json notes = nlohmann::json::array();
    for (const DiagNote& note : d.notes) {
      nlohmann::json n = spanJson(sources, note.span);
      n["message"] = note.message;
      notes.push_back(std::move(n));
    }
    item["notes"] = std::move(notes);
    nlohmann::json fixes = nlohmann::json::array();
    for (const FixIt& fix : d.fixes) {
      nlohmann::json f = spanJson(sources, fix.span);
      f["replacement"] = fix.replacement;
      f["message"] = fix.message;
      fixes.push_back(std::move(f));
    }
    item["fixes"] = std::move(fixes);
    list.push_back(std::move(item));
  }
  nlohmann::json out = {{"diagnostics", std::move(list)}};
  return out.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string closestName(std::string_view name, const std::vector<std::string_view>& candidates) {
  // Damerau-free Levenshtein distance; a candidate is plausible within a third
  // of the name's length (at least one edit).
  std::size_t limit = std::max<std::size_t>(1, name.size() / 3);
  std::string_view best;
  std::size_t bestDistance = limit + 1;
  std::vector<std::size_t> row;
  for (std::string_view candidate : candidates) {
    if (candidate == name) continue;
    std::size_t lengthGap = candidate.size() > name.size() ? candidate.size() - name.size()
                                                           : name.size() - candidate.size();
    if (lengthGap > limit) continue;
    row.resize(candidate.size() + 1);
    for (std::size_t j = 0; j <= candidate.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= name.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= candidate.size(); ++j) {
        std::size_t above = row[j];
        std::size_t cost = name[i - 1] == candidate[j - 1] ? 0 : 1;
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + cost});
        diagonal = above;
      }
    }
    if (row[candidate.size()] < bestDistance) {
      bestDistance = row[candidate.size()];
      best = candidate;
    }
  }
  return std::string(best);
}

}  // namespace marie
