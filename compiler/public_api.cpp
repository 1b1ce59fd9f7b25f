// The compiler of marie/compiler.hpp: compileFile with the diagnostics
// resolved to lines and columns, as `marie check` renders them.
#include <marie/compiler.hpp>

#include <memory>

#include "compiler/compile.hpp"

namespace marie {
namespace {

DiagnosticMessage::Level levelOf(Severity severity) {
  switch (severity) {
    case Severity::Error:
      return DiagnosticMessage::Level::Error;
    case Severity::Warning:
      return DiagnosticMessage::Level::Warning;
    case Severity::Note:
      return DiagnosticMessage::Level::Note;
  }
  return DiagnosticMessage::Level::Error;
}

void place(const SourceManager& sources, Span span, DiagnosticMessage& out) {
  if (!span.valid() || span.file >= sources.size()) return;
  out.file = sources.file(span.file).path;
  const LineColumn at = sources.lineColumn(span.file, span.begin);
  out.line = at.line;
  out.column = at.column;
}

CompileResult resultOf(compiler::Compilation&& compilation) {
  CompileResult result;
  const SourceManager& sources = compilation.sources;
  for (const Diagnostic& d : compilation.diagnostics.all()) {
    DiagnosticMessage message;
    message.level = levelOf(d.severity);
    message.code = std::string(info(d.kind).code);
    message.message = d.message;
    place(sources, d.span, message);
    for (const DiagNote& n : d.notes) {
      DiagnosticMessage note;
      note.level = DiagnosticMessage::Level::Note;
      note.message = n.message;
      place(sources, n.span, note);
      message.notes.push_back(std::move(note));
    }
    result.diagnostics.push_back(std::move(message));
  }
  result.errors = compilation.diagnostics.errorCount();
  result.warnings = compilation.diagnostics.warningCount();
  result.text = renderText(sources, compilation.diagnostics);
  if (compilation.program) {
    result.program = Program(std::make_shared<const ir::Program>(std::move(*compilation.program)));
  }
  return result;
}

compiler::CompileOptions internalOptions(const CompileOptions& options) {
  compiler::CompileOptions internal;
  internal.includeDirs = options.includeDirs;
  internal.stdlibDir = options.stdlibDir;
  internal.libraryFiles = options.libraryFiles;
  return internal;
}

}  // namespace

CompileResult compileFile(const std::string& path, const CompileOptions& options) {
  return resultOf(compiler::compileFile(path, internalOptions(options)));
}

CompileResult compileSource(std::string_view source, const std::string& name,
                            const CompileOptions& options) {
  compiler::CompileOptions internal = internalOptions(options);
  internal.overlays.emplace(name, std::string(source));
  return resultOf(compiler::compileFile(name, internal));
}

}  // namespace marie
