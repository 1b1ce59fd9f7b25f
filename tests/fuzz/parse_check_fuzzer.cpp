// libFuzzer target: arbitrary bytes through grammar::parse, then through the
// whole compiler as an in-memory plan (and world) file. Crashes, sanitizer
// reports, hangs and broken parser invariants are findings.
#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>

#include "compiler/compile.hpp"
#include "grammar/parse.hpp"

namespace {

using namespace marie;

// A finding: libFuzzer reports the input that broke an invariant.
void require(bool holds) {
  if (!holds) __builtin_trap();
}

void requireInside(const Span& span, FileId file, std::size_t size) {
  require(span.file == file);
  require(span.begin <= span.end && span.end <= size);
}

void checkNode(const ast::Node& node, FileId file, std::size_t size) {
  requireInside(node.span, file, size);
  requireInside(node.keyword(), file, size);
  for (const ast::Clause& clause : node.clauses) requireInside(clause.span, file, size);
  for (const ast::Node& successor : node.successors()) checkNode(successor, file, size);
}

// The parser's contract: spans lie in the file, and the parser recovers from
// syntax errors up to its limit (grammar/parse.hpp), counting each.
void checkParse(const std::string& text) {
  SourceManager sources;
  Diagnostics diags;
  FileId file = sources.add("fuzz.plan", text);
  ast::File parsed = grammar::parse(sources, file, diags);
  std::size_t stops = 0;
  for (const Diagnostic& d : diags.all()) {
    if (d.span.valid()) requireInside(d.span, file, text.size());
    switch (d.kind) {
      case DiagKind::syntax_error:
      case DiagKind::reserved_word:
      case DiagKind::nesting_too_deep:
      case DiagKind::unterminated_comment:
      case DiagKind::unterminated_string:
      case DiagKind::invalid_utf8:
      case DiagKind::nul_byte:
      case DiagKind::file_too_large:
        ++stops;
        break;
      default:
        break;
    }
  }
  require(stops <= grammar::kMaxSyntaxErrors);
  if (parsed.complete) require(stops <= parsed.syntaxErrors);
  for (const ast::Declaration& declaration : parsed.declarations) {
    if (const auto* tree = std::get_if<ast::Tree>(&declaration)) {
      requireInside(tree->span, file, text.size());
      for (const ast::Node& node : tree->successors) checkNode(node, file, text.size());
    }
  }
  for (const ast::Comment& comment : parsed.comments) {
    requireInside(comment.span, file, text.size());
    require(sources.text(comment.span) == comment.text);
  }
  // Rendering reads the source lines around every span.
  (void)renderText(sources, diags);
}

void checkCompile(const std::string& text, const std::string& path) {
  compiler::CompileOptions options;
  options.overlays[path] = text;
  compiler::Compilation compilation = compiler::compileFile(path, options);
  (void)renderText(compilation.sources, compilation.diagnostics);
  (void)renderJson(compilation.sources, compilation.diagnostics);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  checkParse(text);
  checkCompile(text, "/marie-fuzz/input.plan");
  if (text.find("world") != std::string::npos) checkCompile(text, "/marie-fuzz/input.world");
  return 0;
}
