// The parser: one source file in, one syntax tree out.
#pragma once

#include "diagnostics/diagnostic.hpp"
#include "grammar/ast.hpp"

namespace marie::grammar {

// Nodes and blocks nested deeper than this are a clean error, not a stack
// overflow. Real plans nest a dozen levels; 200 leaves ample room.
inline constexpr std::size_t kMaxNesting = 200;

// Sources larger than this are refused before parsing (a plan of 100,000
// nodes is about 6 MB, one of 1,000,000 about 62 MB).
inline constexpr std::size_t kMaxSourceBytes = 64u << 20;

// After this many syntax errors in one file the parser stops, with a note.
inline constexpr std::size_t kMaxSyntaxErrors = 50;

// Parses `file` of `sources`. After a syntax error the parser reports it,
// skips to the next `;`, `}` or keyword that starts a clause, a node or a
// declaration, and goes on (docs/reference.md, "Syntax errors"): the tree
// holds every declaration that parsed, and File::syntaxErrors counts the
// errors. The tree views the file's text: it is valid while `sources` lives
// (grammar/ast.hpp).
ast::File parse(const SourceManager& sources, FileId file, Diagnostics& diags);

}  // namespace marie::grammar
