// The editor features over one analysed document, each returning the result
// object of its LSP request (or the params of publishDiagnostics).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "lsp/analysis.hpp"

namespace marie::lsp {

// LSP DiagnosticSeverity, CompletionItemKind and SymbolKind values used here.
namespace lsp_kind {
inline constexpr int kError = 1, kWarning = 2, kInformation = 3;
}

// The document's diagnostics: its own, and those of its imports, which are
// shown at the import that brought them in (with the real place as related
// information).
nlohmann::json publishDiagnostics(const Analysis& analysis, std::optional<int> version);

// Quick fixes: the fix-its of the document's diagnostics that touch `range`.
nlohmann::json codeActions(const Analysis& analysis, const Range& range);

nlohmann::json hover(const Analysis& analysis, Position position);
nlohmann::json definition(const Analysis& analysis, Position position);
nlohmann::json references(const Analysis& analysis, Position position, bool includeDeclaration);
nlohmann::json documentSymbols(const Analysis& analysis);
// One edit replacing the whole text by its canonical layout; none when the
// text is already formatted or does not parse.
nlohmann::json formatDocument(const std::string& path, const std::string& text);
// What may be typed at `position` of `text` (the document as the editor has
// it), with the names known to `analysis` of that same text.
nlohmann::json completion(const Analysis& analysis, const std::string& text, Position position);

nlohmann::json toJson(const Range& range);
nlohmann::json toJson(const Position& position);

}  // namespace marie::lsp
