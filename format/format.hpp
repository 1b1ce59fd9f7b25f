// The formatter behind `marie fmt`: prints a syntax tree in the canonical
// layout (docs/tools.md), keeping every comment and the spelling of numbers.
#pragma once

#include <optional>
#include <string>

#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"

namespace marie::format {

// Lines longer than this are wrapped where the layout allows it.
inline constexpr std::size_t kLineWidth = 100;

// The canonical text of `file`, which must have parsed without a syntax error
// (its spans point into `sources`). Idempotent: formatting the result again
// gives the same text, and parsing it gives the same tree.
std::string formatFile(const ast::File& file, const SourceManager& sources);

// Parses `file` and formats it. On a syntax error the diagnostic is in `diags`
// and the result is empty: a file that does not parse is never rewritten.
std::optional<std::string> formatSource(const SourceManager& sources, FileId file,
                                        Diagnostics& diags);

}  // namespace marie::format
