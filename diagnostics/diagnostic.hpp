// Diagnostics as data: every error and warning is a `Diagnostic` value made by
// an emitter and rendered by a consumer (terminal, JSON, LSP).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>  // compile-time checked message formats

#include "diagnostics/source.hpp"

namespace marie {

enum class Severity : std::uint8_t { Error, Warning, Note };

enum class DiagKind : std::uint16_t {
#define MARIE_DIAG(Name, Code, Sev, Format) Name,
#include "diagnostics/kinds.def"
};

struct DiagKindInfo {
  std::string_view name;
  std::string_view code;
  Severity severity;
};

const DiagKindInfo& info(DiagKind kind);
// Every kind in registry order; used by the coverage test.
const std::vector<DiagKind>& allDiagKinds();
std::string_view severityName(Severity severity);

struct DiagNote {
  Span span;  // may be invalid: a note without a location
  std::string message;
};

// A suggested edit: replace the text of `span` by `replacement`.
struct FixIt {
  Span span;
  std::string replacement;
  std::string message;  // e.g. "did you mean `battery_ok`?"
};

struct Diagnostic {
  DiagKind kind;
  Severity severity;
  Span span;
  std::string message;
  std::vector<DiagNote> notes;
  std::vector<FixIt> fixes;

  Diagnostic& note(Span where, std::string text) {
    notes.push_back({where, std::move(text)});
    return *this;
  }
  Diagnostic& fix(Span where, std::string replacement, std::string text) {
    fixes.push_back({where, std::move(replacement), std::move(text)});
    return *this;
  }
};

// Collects diagnostics. One emitter method per kind, generated from kinds.def,
// so that a message format is checked against its arguments where it is used:
//   diags.undeclared_flag(span, name).fix(span, "battery_ok", "did you mean `battery_ok`?");
class Diagnostics {
 public:
#define MARIE_DIAG(Name, Code, Sev, Format)                                              \
  template <typename... Args>                                                            \
  Diagnostic& Name(Span where, Args&&... args) {                                         \
    return add(DiagKind::Name, where, fmt::format(Format, std::forward<Args>(args)...)); \
  }
#include "diagnostics/kinds.def"

  Diagnostic& add(DiagKind kind, Span where, std::string message);

  const std::vector<Diagnostic>& all() const {
    return items_;
  }
  std::vector<Diagnostic>& all() {
    return items_;
  }
  std::size_t errorCount() const;
  std::size_t warningCount() const;
  bool hasErrors() const {
    return errorCount() > 0;
  }
  // Sorts by file, then position, keeping the emission order of equal positions.
  void sort();
  void clear() {
    items_.clear();
  }

 private:
  std::vector<Diagnostic> items_;
};

struct RenderOptions {
  bool colour = false;
  bool werror = false;  // render warnings as errors
};

// clang-style text: `file:line:col: error: message [code]`, the source line,
// a caret underline as wide as the span, then the notes and fix-its.
std::string renderText(const SourceManager& sources, const Diagnostic& diagnostic,
                       const RenderOptions& options = {});
std::string renderText(const SourceManager& sources, const Diagnostics& diagnostics,
                       const RenderOptions& options = {});
// `{"diagnostics": [...]}` with 1-based line and column.
std::string renderJson(const SourceManager& sources, const Diagnostics& diagnostics,
                       const RenderOptions& options = {});

// The closest candidate by edit distance, for "did you mean" fix-its; empty
// when none is close enough to be a plausible misspelling.
std::string closestName(std::string_view name, const std::vector<std::string_view>& candidates);

}  // namespace marie
