// The parser: checks that the bytes are UTF-8 text, runs the PEGTL grammar of
// grammar.hpp with actions that build the syntax tree directly, and turns the
// first syntax error into one diagnostic in the language's own terms.
#include "grammar/parse.hpp"

#include <algorithm>
#include <charconv>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "grammar/grammar.hpp"

namespace marie::grammar {

namespace {

// ---------------------------------------------------------------------------
// Errors that stop the parse. Thrown from the control and caught once in parse().

struct ParseStop {
  DiagKind kind;
  Span span;
  std::string message;   // syntax_error only
  std::string argument;  // the formatted argument of other kinds
  // syntax_error: a fix-it that writes `fix` over `fixAt` (an insertion when empty).
  std::string fix = {};
  Span fixAt = {};
  std::string fixMessage = {};
  // An unclosed block: a note at the `{` that opened it.
  Span noteAt = {};
};

// Thrown once the parser has reported kMaxSyntaxErrors errors: it stops there.
struct TooManyErrors {};

// The declaration being parsed, for keeping what parsed of it after an error.
enum class DeclarationKind : std::uint8_t { None, Import, Flags, Enum, Operation, Tree, World };

// ---------------------------------------------------------------------------
// The parse state: the file being built, the last token, and scratch values
// that actions fill and the enclosing production's action consumes. Lists are
// gathered in scratch vectors, reused from one declaration to the next, and
// copied into the file's arena once complete.

// A composite or leaf being parsed: its clauses and finished successors are
// at the top of ParseState::clauses and ParseState::successors, from these
// indexes on.
struct OpenNode {
  ast::Node node;
  ast::Call call;    // a leaf's, until the node ends
  ast::Ident label;  // when hasLabel, until the node ends
  bool hasLabel = false;
  std::uint32_t clausesBegin = 0;
  std::uint32_t successorsBegin = 0;
};

// The nodes being built, innermost last. A slot is reused from one node to
// the next: startNode sets what a node needs instead of zeroing a whole
// record, and the actions set the rest before finishNode reads it.
class OpenNodes {
 public:
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  OpenNode& back() { return slots_[size_ - 1]; }
  OpenNode& push() {
    if (size_ == made_) {
      slots_.emplace_back();
      ++made_;
    }
    return slots_[size_++];
  }
  void pop() { --size_; }
  // Drops the innermost nodes down to `n` (at most size()).
  void truncate(std::size_t n) { size_ = n; }

 private:
  std::vector<OpenNode> slots_;
  std::size_t size_ = 0;
  std::size_t made_ = 0;  // slots_.size()
};

struct ParseState {
  ParseState(FileId id, const char* text, ast::File& file, Diagnostics& diagnostics)
      : file(id), base(text), out(file), arena(file.arena), diags(diagnostics) {}

  FileId file;
  const char* base;
  ast::File& out;
  ast::Arena& arena;
  Diagnostics& diags;

  std::uint32_t tokenBegin = 0;  // the token being tried
  std::uint32_t lastBegin = 0;   // the last token that matched
  std::uint32_t lastEnd = 0;
  std::uint32_t commentBegin = 0;

  // Recovery: the `{` of every block being parsed, innermost last; whether a
  // block left open at a declaration keyword or the end of the file has been
  // reported (the blocks around it then close without another error); the
  // errors reported so far.
  std::vector<std::uint32_t> braces;
  bool unclosedReported = false;
  std::uint32_t syntaxErrors = 0;
  DeclarationKind declaration = DeclarationKind::None;

  ast::Import import;
  ast::FlagBlock flagBlock;
  std::vector<ast::FlagDeclaration> flagDeclarations;
  ast::EnumDeclaration enumeration;
  std::vector<ast::Ident> enumValues;
  ast::OperationDeclaration operation;
  std::vector<ast::Parameter> parameters;
  ast::Tree tree;
  OpenNodes open;                     // the nodes being built, innermost last
  std::vector<ast::Clause> clauses;   // of the tree and every open node, innermost last
  std::vector<ast::Node> successors;  // finished, of the tree and every open node
  ast::Clause clause;
  std::vector<ast::Literal> literals;  // of the clause being parsed
  std::vector<ast::Ident> turnFlags;   // of the clause being parsed
  bool negated = false;
  bool dropClause = false;
  std::uint32_t bangBegin = 0;
  ast::Ident argumentName;
  std::vector<ast::Argument> arguments;
  ast::Value value;
  std::uint32_t numberBegin = 0;
  std::uint32_t numberEnd = 0;
  bool hasUnit = false;  // a unit followed the number
  ast::World world;
  std::vector<ast::WorldItem> worldItems;
  ast::InitRule init;
  ast::TimedRule timed;
  ast::OperationRule rule;
  std::vector<ast::SensorAssignment> assignments;
  std::vector<ast::OutcomeChoice> choices;  // of the operation rule being parsed
  std::vector<ast::Outcome> outcomes;       // of the outcome choice being parsed
  ast::Outcome outcome;

  std::uint32_t offset(const char* p) const { return static_cast<std::uint32_t>(p - base); }
  Span span(std::uint32_t begin, std::uint32_t end) const { return Span{file, begin, end}; }
  Span lastSpan() const { return span(lastBegin, lastEnd); }
  std::string_view lastText() const {
    return std::string_view(base + lastBegin, lastEnd - lastBegin);
  }
  ast::Ident lastIdent() const { return ast::Ident(lastText(), lastSpan()); }
  std::string_view text(Span s) const { return std::string_view(base + s.begin, s.end - s.begin); }
};

// ---------------------------------------------------------------------------
// Literal values

// The text of a string literal without its quotes and escapes: a view of the
// source when it has no escape, else a copy in the arena.
std::string_view unescape(ParseState& st, std::string_view quoted) {
  std::string_view inner = quoted.substr(1, quoted.size() >= 2 ? quoted.size() - 2 : 0);
  if (inner.find('\\') == std::string_view::npos) return inner;
  std::string text;
  text.reserve(inner.size());
  for (std::size_t i = 0; i < inner.size(); ++i) {
    char c = inner[i];
    if (c == '\\') {
      c = inner[++i];
      if (c == 'n') c = '\n';
      if (c == 't') c = '\t';
    }
    text.push_back(c);
  }
  return st.arena.copy(std::string_view(text));
}

// A number's text is an integer unless it has a fraction or an exponent.
bool isIntegerText(std::string_view text) {
  for (char c : text)
    if (c == '.' || c == 'e' || c == 'E') return false;
  return true;
}

// The value of a short integer's text (an optional `-` and up to 18 digits,
// which cannot overflow), or false for any other text.
bool shortInteger(std::string_view text, std::int64_t& out) {
  std::size_t i = !text.empty() && text[0] == '-' ? 1 : 0;
  if (i == text.size() || text.size() - i > 18) return false;
  std::int64_t magnitude = 0;
  for (; i < text.size(); ++i) {
    auto digit = static_cast<unsigned>(text[i] - '0');
    if (digit > 9) return false;
    magnitude = magnitude * 10 + static_cast<std::int64_t>(digit);
  }
  out = text[0] == '-' ? -magnitude : magnitude;
  return true;
}

std::int64_t parseInteger(ParseState& st, std::string_view text, Span where) {
  std::int64_t result = 0;
  if (shortInteger(text, result)) return result;
  auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), result);
  if (error != std::errc() || end != text.data() + text.size()) {
    st.diags.integer_out_of_range(where, text);
    return 0;
  }
  return result;
}

double parseNumber(std::string_view text) {
  // Most numbers are short integers, exact as doubles: no need for from_chars.
  if (text.size() <= 15) {
    std::int64_t value = 0;
    // `-0` is -0.0, as the sign is applied to the magnitude.
    if (shortInteger(text, value)) {
      double magnitude = static_cast<double>(value < 0 ? -value : value);
      return text[0] == '-' ? -magnitude : magnitude;
    }
  }
  double result = 0;
  std::from_chars(text.data(), text.data() + text.size(), result);
  return result;
}

// The number most recently matched, as a value, written over `v`.
void setNumberValue(ParseState& st, ast::Value& v) {
  Span where = st.span(st.numberBegin, st.numberEnd);
  std::string_view text = st.text(where);
  v = ast::Value{};
  v.span = where;
  std::int64_t integer = 0;
  if (shortInteger(text, integer)) {
    v.kind = ast::Value::Kind::Int;
    v.setInteger(integer);
  } else if (isIntegerText(text)) {
    v.kind = ast::Value::Kind::Int;
    v.setInteger(parseInteger(st, text, where));
  } else {
    v.kind = ast::Value::Kind::Number;
    v.setNumber(parseNumber(text));
  }
}

ast::Value numberValue(ParseState& st) {
  ast::Value v;
  setNumberValue(st, v);
  return v;
}

// Moves the scratch items from `begin` on into the arena.
template <typename T>
[[gnu::always_inline]] inline ast::List<T> take(ParseState& st, std::vector<T>& items,
                                                std::size_t begin = 0) {
  const std::size_t count = items.size() - begin;
  ast::List<T> list = st.arena.copy(items.data() + begin, count);
  if constexpr (std::is_same_v<T, ast::Node>) st.out.counts.nodes += count;
  items.erase(items.begin() + static_cast<std::ptrdiff_t>(begin), items.end());
  return list;
}

// ---------------------------------------------------------------------------
// Building the tree

// A clause belongs to the innermost node being built, or to the mission or
// macro: their clauses are at the top of st.clauses.
void finishClause(ParseState& st) {
  ast::Clause& c = st.clause;
  c.span = st.span(c.span.begin, st.lastEnd);
  // Only one of the two lists can be filled: that of the clause's kind.
  if (!st.literals.empty()) {
    st.out.counts.literals += st.literals.size();
    c.setCondition(ast::Condition{take(st, st.literals)});
  } else if (!st.turnFlags.empty()) {
    st.out.counts.literals += st.turnFlags.size();
    c.setFlags(take(st, st.turnFlags));
  }
  if (st.dropClause) {
    st.dropClause = false;
    return;
  }
  std::size_t begin = 0, successorsBegin = 0;
  if (!st.open.empty()) {
    begin = st.open.back().clausesBegin;
    successorsBegin = st.open.back().successorsBegin;
  }
  if (st.successors.size() > successorsBegin)
    st.diags.clause_after_successor(c.keyword(), ast::keyword(c.kind));
  for (std::size_t i = begin, end = st.clauses.size(); i < end; ++i) {
    const ast::Clause& earlier = st.clauses[i];
    if (earlier.kind == c.kind) [[unlikely]] {
      std::string_view keyword = ast::keyword(c.kind);
      st.diags.duplicate_clause(c.keyword(), keyword)
          .note(earlier.keyword(), fmt::format("`{}` is first given here", keyword));
      return;  // the first one stands
    }
  }
  st.clauses.push_back(c);
}

[[gnu::always_inline]] inline void startNode(ParseState& st, ast::NodeKind kind) {
  // The mission or macro is level 1; its successors are level 2.
  if (st.open.size() + 2 > kMaxNesting) {
    throw ParseStop{DiagKind::nesting_too_deep, st.lastSpan(), {}, std::to_string(kMaxNesting)};
  }
  OpenNode& open = st.open.push();
  open.node.kind = kind;
  open.node.hasBody = false;
  open.node.span = st.lastSpan();  // the keyword, until the node ends
  open.hasLabel = false;
  open.clausesBegin = static_cast<std::uint32_t>(st.clauses.size());
  open.successorsBegin = static_cast<std::uint32_t>(st.successors.size());
}

// A leaf has a call and no successors, a composite successors and no call.
template <bool IsLeaf>
void finishNode(ParseState& st) {
  OpenNode& open = st.open.back();
  ast::Node& node = open.node;
  const ast::Clause* clauses = st.clauses.data() + open.clausesBegin;
  const ast::Clause* clausesEnd = st.clauses.data() + st.clauses.size();
  node.setClauses(st.arena, clauses, static_cast<std::size_t>(clausesEnd - clauses),
                  open.hasLabel ? &open.label : nullptr);
  st.clauses.erase(st.clauses.begin() + open.clausesBegin, st.clauses.end());
  if constexpr (IsLeaf) {
    node.setCall(open.call);
  } else {
    node.setSuccessors(take(st, st.successors, open.successorsBegin));
  }
  node.span = st.span(node.span.begin, st.lastEnd);
  st.successors.push_back(node);
  st.open.pop();
}

// ---------------------------------------------------------------------------
// Actions: one per production that contributes to the tree.

template <typename Rule>
struct action : peg::nothing<Rule> {};

template <>
struct action<comment> {
  template <typename ActionInput>
  static void apply(const ActionInput& in, ParseState& st) {
    std::uint32_t begin = st.offset(in.begin());
    // A comment is matched again after a backtrack; keep it once.
    if (!st.out.comments.empty() && st.out.comments.back().span.begin >= begin) return;
    std::string_view text = in.string_view();
    bool block = text.size() > 1 && text[1] == '*';
    if (!block && !text.empty() && text.back() == '\r') text.remove_suffix(1);
    st.out.comments.push_back(
        ast::Comment{block, text, st.span(begin, begin + static_cast<std::uint32_t>(text.size()))});
  }
};

// Values: each alternative leaves its result in st.value.
template <>
struct action<number> {
  static void apply0(ParseState& st) {
    st.numberBegin = st.lastBegin;
    st.numberEnd = st.lastEnd;
    st.hasUnit = false;
  }
};
template <>
struct action<value_unit> {
  static void apply0(ParseState& st) { st.hasUnit = true; }
};
template <>
struct action<bool_value> {
  static void apply0(ParseState& st) {
    st.value = ast::Value{};
    st.value.kind = ast::Value::Kind::Bool;
    st.value.boolean = st.lastText() == "true";
    st.value.span = st.lastSpan();
  }
};
// The number most recently matched and the unit just after it, as a quantity.
[[gnu::always_inline]] inline void quantityValue(ParseState& st) {
  st.value = ast::Value{};
  st.value.kind = ast::Value::Kind::Quantity;
  // The unit ends the span.
  st.value.setQuantity(st.arena, parseNumber(st.text(st.span(st.numberBegin, st.numberEnd))),
                       st.lastText());
  st.value.span = st.span(st.numberBegin, st.lastEnd);
}
template <>
struct action<quantity> {
  static void apply0(ParseState& st) { quantityValue(st); }
};
template <>
struct action<numeric_value> {
  static void apply0(ParseState& st) {
    if (st.hasUnit) {
      quantityValue(st);
    } else {
      setNumberValue(st, st.value);
    }
  }
};
template <>
struct action<string_value> {
  static void apply0(ParseState& st) {
    st.value = ast::Value{};
    st.value.kind = ast::Value::Kind::String;
    st.value.setText(unescape(st, st.lastText()));
    st.value.span = st.lastSpan();
  }
};
template <>
struct action<name_value> {
  static void apply0(ParseState& st) {
    st.value = ast::Value{};
    st.value.kind = ast::Value::Kind::Name;
    st.value.setText(st.lastText());
    st.value.span = st.lastSpan();
  }
};

// import "file";
template <>
struct action<import_keyword> {
  static void apply0(ParseState& st) {
    st.import = ast::Import{};
    st.import.keyword = st.lastSpan();
    st.declaration = DeclarationKind::Import;
  }
};
template <>
struct action<import_path> {
  static void apply0(ParseState& st) {
    st.import.path = unescape(st, st.lastText());
    st.import.pathSpan = st.lastSpan();
  }
};
template <>
struct action<import_declaration> {
  static void apply0(ParseState& st) {
    st.import.span = st.span(st.import.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.import);
  }
};

// flags { a = true, b }   sensors { obstacle }
template <bool Sensors>
struct start_flag_block {
  static void apply0(ParseState& st) {
    st.flagBlock = ast::FlagBlock{};
    st.flagBlock.sensors = Sensors;
    st.flagBlock.keyword = st.lastSpan();
    st.flagDeclarations.clear();
    st.declaration = DeclarationKind::Flags;
  }
};
template <>
struct action<flags_keyword> : start_flag_block<false> {};
template <>
struct action<sensors_keyword> : start_flag_block<true> {};
template <>
struct action<flag_name> {
  static void apply0(ParseState& st) {
    st.flagDeclarations.push_back(ast::FlagDeclaration{st.lastIdent(), false, std::nullopt});
  }
};
template <>
struct action<flag_initial_value> {
  static void apply0(ParseState& st) {
    st.flagDeclarations.back().initial = st.lastText() == "true";
    st.flagDeclarations.back().initialSpan = st.lastSpan();
  }
};
template <>
struct action<flag_block> {
  static void apply0(ParseState& st) {
    st.flagBlock.flags = take(st, st.flagDeclarations);
    st.flagBlock.span = st.span(st.flagBlock.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.flagBlock);
  }
};

// enum place { hall, p2 }
template <>
struct action<enum_keyword> {
  static void apply0(ParseState& st) {
    st.enumeration = ast::EnumDeclaration{};
    st.enumeration.keyword = st.lastSpan();
    st.enumValues.clear();
    st.declaration = DeclarationKind::Enum;
  }
};
template <>
struct action<enum_name> {
  static void apply0(ParseState& st) { st.enumeration.name = st.lastIdent(); }
};
template <>
struct action<enum_value> {
  static void apply0(ParseState& st) { st.enumValues.push_back(st.lastIdent()); }
};
template <>
struct action<enum_declaration> {
  static void apply0(ParseState& st) {
    st.enumeration.values = take(st, st.enumValues);
    st.enumeration.span = st.span(st.enumeration.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.enumeration);
  }
};

// operation drive(speed: speed = 0.4 m/s);
template <>
struct action<operation_keyword> {
  static void apply0(ParseState& st) {
    st.operation = ast::OperationDeclaration{};
    st.operation.keyword = st.lastSpan();
    st.parameters.clear();
    st.declaration = DeclarationKind::Operation;
  }
};
template <>
struct action<operation_name> {
  static void apply0(ParseState& st) { st.operation.name = st.lastIdent(); }
};
template <>
struct action<parameter_name> {
  static void apply0(ParseState& st) {
    st.parameters.push_back(ast::Parameter{st.lastIdent(), {}, std::nullopt});
  }
};
template <>
struct action<parameter_type> {
  static void apply0(ParseState& st) { st.parameters.back().type = st.lastIdent(); }
};
template <>
struct action<parameter_default> {
  static void apply0(ParseState& st) { st.parameters.back().defaultValue = st.value; }
};
template <>
struct action<operation_declaration> {
  static void apply0(ParseState& st) {
    st.operation.parameters = take(st, st.parameters);
    st.operation.span = st.span(st.operation.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.operation);
  }
};

// Clauses
template <ast::ClauseKind Kind>
struct start_clause {
  static void apply0(ParseState& st) {
    st.clause = ast::Clause{};
    st.clause.kind = Kind;
    st.clause.span = st.lastSpan();  // the keyword, until the clause ends
    st.literals.clear();
    st.turnFlags.clear();
  }
};
template <>
struct action<initial_keyword> : start_clause<ast::ClauseKind::Initial> {};
template <>
struct action<during_keyword> : start_clause<ast::ClauseKind::During> {};
template <>
struct action<final_keyword> : start_clause<ast::ClauseKind::Final> {};
template <>
struct action<turn_on_keyword> : start_clause<ast::ClauseKind::TurnOn> {};
template <>
struct action<turn_off_keyword> : start_clause<ast::ClauseKind::TurnOff> {};
template <>
struct action<max_retries_keyword> : start_clause<ast::ClauseKind::MaxRetries> {};
template <>
struct action<concurrency_keyword> : start_clause<ast::ClauseKind::Concurrency> {};
template <>
struct action<max_replans_keyword> : start_clause<ast::ClauseKind::MaxReplans> {};
template <>
struct action<timeout_keyword> : start_clause<ast::ClauseKind::Timeout> {};
template <>
struct action<replan_keyword> : start_clause<ast::ClauseKind::Replan> {};
template <>
struct action<macros_keyword> : start_clause<ast::ClauseKind::Macros> {};

template <>
struct action<literal_bang> {
  static void apply0(ParseState& st) {
    st.negated = true;
    st.bangBegin = st.lastBegin;
  }
};
template <>
struct action<literal_flag> {
  static void apply0(ParseState& st) {
    std::uint32_t begin = st.negated ? st.bangBegin : st.lastBegin;
    st.literals.push_back(ast::Literal(st.lastIdent(), st.negated, st.span(begin, st.lastEnd)));
    st.negated = false;
  }
};
template <>
struct action<turn_flag> {
  static void apply0(ParseState& st) { st.turnFlags.push_back(st.lastIdent()); }
};
template <>
struct action<count_value> {
  static void apply0(ParseState& st) {
    st.numberBegin = st.lastBegin;
    st.numberEnd = st.lastEnd;
    std::size_t errors = st.diags.errorCount();
    ast::Value count = numberValue(st);
    // A count out of range is reported; the clause is left out rather than
    // checked with a count the file does not say.
    st.dropClause = st.diags.errorCount() != errors;
    st.clause.setValue(st.arena.copy(&count, 1).data());
  }
};
// A clause whose value is one word (`any`, `off`): kept as a name value.
void keepWordValue(ParseState& st) {
  ast::Value word;
  word.kind = ast::Value::Kind::Name;
  word.setText(st.lastText());
  word.span = st.lastSpan();
  st.clause.setValue(st.arena.copy(&word, 1).data());
}
template <>
struct action<concurrency_value> {
  static void apply0(ParseState& st) {
    st.clause.concurrencyAny = st.lastText() == "any";
    keepWordValue(st);
  }
};
template <>
struct action<timeout_value> {
  static void apply0(ParseState& st) { st.clause.setValue(st.arena.copy(&st.value, 1).data()); }
};
template <>
struct action<replan_value> {
  static void apply0(ParseState& st) { keepWordValue(st); }
};
template <>
struct action<macro_list_name> {
  static void apply0(ParseState& st) { st.turnFlags.push_back(st.lastIdent()); }
};
template <>
struct action<clause> {
  static void apply0(ParseState& st) { finishClause(st); }
};

// Calls
template <>
struct action<argument_name> {
  static void apply0(ParseState& st) { st.argumentName = st.lastIdent(); }
};
template <>
struct action<argument> {
  static void apply0(ParseState& st) {
    st.arguments.push_back(ast::Argument{st.argumentName, st.value});
  }
};
template <>
struct action<call_operation> {
  static void apply0(ParseState& st) {
    st.open.back().call.operation = st.lastIdent();
    st.arguments.clear();
  }
};
template <>
struct action<call_arguments> {
  static void apply0(ParseState& st) {
    ast::Call& call = st.open.back().call;
    st.out.counts.arguments += st.arguments.size();
    call.arguments = take(st, st.arguments);
    call.end = st.lastEnd;
  }
};

// Nodes
template <ast::NodeKind Kind>
struct start_node {
  static void apply0(ParseState& st) { startNode(st, Kind); }
};
template <>
struct action<and_keyword> : start_node<ast::NodeKind::And> {};
template <>
struct action<or_keyword> : start_node<ast::NodeKind::Or> {};
template <>
struct action<action_keyword> : start_node<ast::NodeKind::Action> {};
template <>
struct action<simple_keyword> : start_node<ast::NodeKind::Simple> {};
template <>
struct action<elementary_keyword> : start_node<ast::NodeKind::Elementary> {};
template <>
struct action<composite_label> {
  static void apply0(ParseState& st) {
    st.open.back().label = st.lastIdent();
    st.open.back().hasLabel = true;
  }
};
// The word read as the operation's name was the leaf's label: the call follows.
template <>
struct action<leaf_label_colon> {
  static void apply0(ParseState& st) {
    OpenNode& open = st.open.back();
    open.label = open.call.operation;
    open.hasLabel = true;
  }
};
template <>
struct action<leaf_open> {
  static void apply0(ParseState& st) {
    st.open.back().node.hasBody = true;
    st.braces.push_back(st.lastBegin);
  }
};
// The `{` of every other block, for the note when it is left open.
struct open_brace {
  static void apply0(ParseState& st) { st.braces.push_back(st.lastBegin); }
};
template <>
struct action<node_open> : open_brace {};
template <>
struct action<tree_open> : open_brace {};
template <>
struct action<flag_block_open> : open_brace {};
template <>
struct action<enum_open> : open_brace {};
template <>
struct action<world_open> : open_brace {};
template <>
struct action<composite> {
  static void apply0(ParseState& st) { finishNode<false>(st); }
};
template <>
struct action<leaf> {
  static void apply0(ParseState& st) { finishNode<true>(st); }
};

// Missions and macros
template <bool IsMission>
struct start_tree {
  static void apply0(ParseState& st) {
    st.tree = ast::Tree{};
    st.tree.isMission = IsMission;
    st.tree.keyword = st.lastSpan();
    st.declaration = DeclarationKind::Tree;
    st.open.truncate(0);
    st.clauses.clear();
    st.successors.clear();
  }
};
template <>
struct action<mission_keyword> : start_tree<true> {};
template <>
struct action<macro_keyword> : start_tree<false> {};
template <>
struct action<tree_name> {
  static void apply0(ParseState& st) { st.tree.name = st.lastIdent(); }
};
struct finish_tree {
  static void apply0(ParseState& st) {
    st.tree.clauses = take(st, st.clauses);
    st.tree.successors = take(st, st.successors);
    st.tree.span = st.span(st.tree.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.tree);
  }
};
template <>
struct action<mission> : finish_tree {};
template <>
struct action<macro> : finish_tree {};

// Worlds
template <>
struct action<world_keyword> {
  static void apply0(ParseState& st) {
    st.world = ast::World{};
    st.world.keyword = st.lastSpan();
    st.worldItems.clear();
    st.declaration = DeclarationKind::World;
  }
};
template <>
struct action<world_name> {
  static void apply0(ParseState& st) { st.world.name = st.lastIdent(); }
};
template <>
struct action<assignment_flag> {
  static void apply0(ParseState& st) {
    st.assignments.push_back(ast::SensorAssignment{st.lastIdent(), false, {}});
  }
};
template <>
struct action<assignment_value> {
  static void apply0(ParseState& st) {
    st.assignments.back().value = st.lastText() == "true";
    st.assignments.back().valueSpan = st.lastSpan();
  }
};
template <>
struct action<init_keyword> {
  static void apply0(ParseState& st) {
    st.init = ast::InitRule{};
    st.init.keyword = st.lastSpan();
    st.assignments.clear();
  }
};
template <>
struct action<init_rule> {
  static void apply0(ParseState& st) {
    st.init.assignments = take(st, st.assignments);
    st.init.span = st.span(st.init.keyword.begin, st.lastEnd);
    st.worldItems.emplace_back(st.init);
  }
};
template <bool Relative>
struct start_timed {
  static void apply0(ParseState& st) {
    st.timed = ast::TimedRule{};
    st.timed.relative = Relative;
    st.timed.keyword = st.lastSpan();
    st.assignments.clear();
  }
};
template <>
struct action<at_keyword> : start_timed<false> {};
template <>
struct action<on_keyword> : start_timed<true> {};
template <>
struct action<on_operation> {
  static void apply0(ParseState& st) { st.timed.operation = st.lastIdent(); }
};
struct set_timed_time {
  static void apply0(ParseState& st) { st.timed.time = st.value; }
};
template <>
struct action<at_time> : set_timed_time {};
template <>
struct action<on_time> : set_timed_time {};
struct finish_timed {
  static void apply0(ParseState& st) {
    st.timed.assignments = take(st, st.assignments);
    st.timed.span = st.span(st.timed.keyword.begin, st.lastEnd);
    st.worldItems.emplace_back(st.timed);
  }
};
template <>
struct action<at_rule> : finish_timed {};
template <>
struct action<on_rule> : finish_timed {};
template <>
struct action<rule_operation> {
  static void apply0(ParseState& st) {
    st.rule = ast::OperationRule{};
    st.rule.operation = st.lastIdent();
    st.arguments.clear();
    st.choices.clear();
    st.outcomes.clear();
  }
};
template <>
struct action<rule_arguments> {
  static void apply0(ParseState& st) {
    st.rule.arguments = take(st, st.arguments);
    st.rule.hasArguments = !st.rule.arguments.empty();
  }
};
template <>
struct action<outcome_word> {
  static void apply0(ParseState& st) {
    st.outcome = ast::Outcome{};
    st.outcome.ok = st.lastText() == "ok";
    st.outcome.word = st.lastSpan();
  }
};
template <>
struct action<outcome_after> {
  static void apply0(ParseState& st) { st.outcome.after = st.value; }
};
template <>
struct action<outcome_probability> {
  static void apply0(ParseState& st) {
    ast::Value p = numberValue(st);
    p.setNumber(p.number());  // an integer written as a probability
    p.kind = ast::Value::Kind::Number;
    st.outcome.probability = p;
  }
};
template <>
struct action<outcome> {
  static void apply0(ParseState& st) {
    st.outcome.span = st.span(st.outcome.word.begin, st.lastEnd);
    st.outcomes.push_back(st.outcome);
  }
};
template <>
struct action<outcome_choice> {
  static void apply0(ParseState& st) {
    ast::OutcomeChoice choice;
    choice.span = st.span(st.outcomes.front().span.begin, st.lastEnd);
    choice.alternatives = take(st, st.outcomes);
    st.choices.push_back(choice);
  }
};
template <>
struct action<operation_rule> {
  static void apply0(ParseState& st) {
    st.rule.sequence = take(st, st.choices);
    st.rule.span = st.span(st.rule.operation.span.begin, st.lastEnd);
    st.worldItems.emplace_back(st.rule);
  }
};
template <>
struct action<world> {
  static void apply0(ParseState& st) {
    st.world.items = take(st, st.worldItems);
    st.world.span = st.span(st.world.keyword.begin, st.lastEnd);
    st.out.declarations.emplace_back(st.world);
  }
};

// ---------------------------------------------------------------------------
// Error points: each rule that a `must` requires has a message saying what was
// expected, in the language's terms. The error is placed just after the last
// token that matched.

enum class Subject : std::uint8_t {
  None,
  LastToken,  // `{}` is the text of the last token
  Clause,     // `{}` is the keyword of the clause being parsed
  Tree,       // `{}` is `mission` or `macro`
};

// When a reserved word stands where a name belongs, the error is
// `reserved_word` instead: always, only right after `{`/`(`, or only right
// after a keyword.
enum class NameHere : std::uint8_t { No, Yes, AfterOpen, AfterKeyword };

struct ErrorPoint {
  std::string_view message;
  Subject subject = Subject::None;
  NameHere name = NameHere::No;
  std::string_view afterOpen = {};  // the message when the last token is `{` or `(`
  std::string_view insert = {};     // what a fix-it inserts: the token that ends a statement
};

template <typename Rule>
inline constexpr ErrorPoint kErrorPoint{};

#define MARIE_ERROR_POINT(Rule, ...)              \
  template <>                                     \
  inline constexpr ErrorPoint kErrorPoint<Rule> { \
    __VA_ARGS__                                   \
  }

using S = Subject;
using N = NameHere;

MARIE_ERROR_POINT(file_end,
                  "expected a declaration: `import`, `flags`, `sensors`, `enum`, `operation`, "
                  "`mission`, `macro` or `world`");
MARIE_ERROR_POINT(import_path, "expected a file name in double quotes after `import`");
MARIE_ERROR_POINT(import_end, "expected `;` after the import", S::None, N::No, {}, ";");
MARIE_ERROR_POINT(flag_block_open, "expected `{` after `{}`", S::LastToken);
MARIE_ERROR_POINT(flag_block_close, "expected `,` or `}` in the flag list", S::None, N::AfterOpen,
                  "expected a flag name or `}` after `{`");
MARIE_ERROR_POINT(flag_declaration, "expected a flag name after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(flag_initial_value, "expected `true` or `false` after `=`");
MARIE_ERROR_POINT(enum_name, "expected the enum's name after `enum`", S::None, N::Yes);
MARIE_ERROR_POINT(enum_open, "expected `{` after the enum's name");
MARIE_ERROR_POINT(enum_value, "expected an enum value after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(enum_close, "expected `,` or `}` in the enum's values", S::None, N::AfterOpen,
                  "expected an enum value or `}` after `{`");
MARIE_ERROR_POINT(operation_name, "expected the operation's name after `operation`", S::None,
                  N::Yes);
MARIE_ERROR_POINT(parameter_list_open, "expected `(` after the operation's name");
MARIE_ERROR_POINT(parameter_colon, "expected `:` after the parameter's name");
MARIE_ERROR_POINT(parameter_type, "expected a type after `:`");
MARIE_ERROR_POINT(parameter_default, "expected a default value after `=`");
MARIE_ERROR_POINT(parameter, "expected a parameter after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(parameter_list_close, "expected `,` or `)` in the parameter list", S::None,
                  N::AfterOpen, "expected a parameter or `)` after `(`");
MARIE_ERROR_POINT(operation_end, "expected `;` after the operation declaration", S::None, N::No, {},
                  ";");
MARIE_ERROR_POINT(clause_colon, "expected `:` after `{}`", S::LastToken);
MARIE_ERROR_POINT(condition, "expected a condition after `{}:`", S::Clause, N::Yes);
MARIE_ERROR_POINT(literal, "expected a flag after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(literal_flag, "expected a flag after `!`", S::None, N::Yes);
MARIE_ERROR_POINT(turn_list, "expected a list of flags after `{}:`", S::Clause, N::Yes);
MARIE_ERROR_POINT(turn_flag, "expected a flag after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(count_value, "expected an integer after `{}:`", S::Clause);
MARIE_ERROR_POINT(concurrency_value, "expected `all` or `any` after `concurrency:`");
MARIE_ERROR_POINT(timeout_value, "expected a duration such as `5 s` after `timeout:`");
MARIE_ERROR_POINT(replan_value,
                  "expected `off` after `replan:`: the planner may insert under every node that "
                  "does not say `replan: off`");
MARIE_ERROR_POINT(macro_list, "expected a list of macro names after `macros:`", S::None, N::Yes);
MARIE_ERROR_POINT(macro_list_name, "expected a macro name after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(clause_end, "expected `;` after the `{}` clause", S::Clause, N::No, {}, ";");
MARIE_ERROR_POINT(argument_colon, "expected `:` after the argument's name");
MARIE_ERROR_POINT(argument_value, "expected a value after `:`");
MARIE_ERROR_POINT(argument, "expected an argument after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(call_open, "expected `(` after the operation's name");
MARIE_ERROR_POINT(call_close, "expected `)` to close the argument list", S::None, N::AfterOpen);
MARIE_ERROR_POINT(call, "expected an operation call after `{}`", S::LastToken, N::Yes);
MARIE_ERROR_POINT(leaf_call, "expected an operation call after `{}`", S::LastToken, N::Yes);
MARIE_ERROR_POINT(node_open, "expected `{` after `{}`", S::LastToken, N::AfterKeyword);
MARIE_ERROR_POINT(node_close, "expected a clause, a node or `}`");
MARIE_ERROR_POINT(node_items, "expected a clause, a node or `}`");  // never fails: a star
MARIE_ERROR_POINT(leaf_tail, "expected `{` or `;` after the call", S::None, N::No, {}, ";");
MARIE_ERROR_POINT(leaf_close, "expected a clause or `}` in the leaf's body");
MARIE_ERROR_POINT(tree_name, "expected a name after `{}`", S::LastToken, N::Yes);
MARIE_ERROR_POINT(tree_open, "expected `{` after the {}'s name", S::Tree);
MARIE_ERROR_POINT(tree_close, "expected a clause, a node or `}`");
MARIE_ERROR_POINT(world_name, "expected the world's name after `world`", S::None, N::Yes);
MARIE_ERROR_POINT(world_open, "expected `{` after the world's name");
MARIE_ERROR_POINT(world_close,
                  "expected a world rule (`init:`, `at`, `on` or `OPERATION -> OUTCOMES;`) or `}`");
MARIE_ERROR_POINT(init_colon, "expected `:` after `init`");
MARIE_ERROR_POINT(time_colon, "expected `:` after the time");
MARIE_ERROR_POINT(assignments, "expected a sensor assignment such as `obstacle = true` after `:`",
                  S::None, N::Yes);
MARIE_ERROR_POINT(assignment, "expected a sensor assignment after `,`", S::None, N::Yes);
MARIE_ERROR_POINT(assignment_equals, "expected `=` after the sensor's name");
MARIE_ERROR_POINT(assignment_value, "expected `true` or `false` after `=`");
MARIE_ERROR_POINT(rule_end, "expected `;` after the world rule", S::None, N::No, {}, ";");
MARIE_ERROR_POINT(at_time, "expected a time such as `2 s` after `at`");
MARIE_ERROR_POINT(on_operation, "expected an operation's name after `on`", S::None, N::Yes);
MARIE_ERROR_POINT(on_plus, "expected `+` after the operation's name");
MARIE_ERROR_POINT(on_time, "expected a duration such as `1 s` after `+`");
MARIE_ERROR_POINT(rule_arrow, "expected `->` after the operation");
MARIE_ERROR_POINT(outcome_sequence, "expected an outcome (`ok` or `fail`) after `->`");
MARIE_ERROR_POINT(outcome, "expected an outcome (`ok` or `fail`) after `|`");
MARIE_ERROR_POINT(outcome_choice, "expected an outcome (`ok` or `fail`) after `,`");
MARIE_ERROR_POINT(outcome_after, "expected a duration such as `3 s` after `after`");
MARIE_ERROR_POINT(outcome_probability, "expected a probability such as `0.7` after `@`");

#undef MARIE_ERROR_POINT

// `if_must<keyword, ..., opt<...>, ...>` requires an `opt` or a `star`, which
// always match: PEGTL instantiates their error point, but it is never reached.
template <typename... Rules>
inline constexpr ErrorPoint kErrorPoint<peg::opt<Rules...>>{"unexpected text here"};
template <typename... Rules>
inline constexpr ErrorPoint kErrorPoint<peg::star<Rules...>>{"unexpected text here"};

// Skips whitespace and comments forward from `p`, for looking at the next word.
const char* skipBlanks(const char* p, const char* end) {
  while (p != end) {
    if (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r' || *p == '\f' || *p == '\v') {
      ++p;
    } else if (end - p >= 2 && p[0] == '/' && p[1] == '/') {
      while (p != end && *p != '\n') ++p;
    } else if (end - p >= 2 && p[0] == '/' && p[1] == '*') {
      const char* close = static_cast<const char*>(memmem(p + 2, end - p - 2, "*/", 2));
      p = close ? close + 2 : end;
    } else {
      break;
    }
  }
  return p;
}

// The syntax error of error point `Rule` at the input's position. At the end
// of a block (`blockEnd`) the next word is the declaration that follows, so it
// is not taken for a misplaced name.
template <typename Rule, typename ParseInput>
ParseStop syntaxError(const ParseInput& in, ParseState& st, bool blockEnd = false) {
  constexpr ErrorPoint point = kErrorPoint<Rule>;
  static_assert(!point.message.empty(), "every error point needs a message");
  std::string_view last = st.lastText();
  bool afterOpen = last == "{" || last == "(";

  // A reserved word where a name belongs gets its own diagnostic, at the word.
  bool nameHere = point.name == NameHere::Yes || (point.name == NameHere::AfterOpen && afterOpen) ||
                  (point.name == NameHere::AfterKeyword && isReservedWord(last));
  if (nameHere && !blockEnd) {
    const char* next = skipBlanks(st.base + st.lastEnd, in.end());
    const char* p = next;
    while (p != in.end() && name_core::isIdentifierChar(*p)) ++p;
    std::string_view word(next, static_cast<std::size_t>(p - next));
    if (!word.empty() && name_core::isIdentifierStart(word[0]) && isReservedWord(word)) {
      return ParseStop{
          DiagKind::reserved_word, st.span(st.offset(next), st.offset(p)), {}, std::string(word)};
    }
  }

  std::string_view message =
      afterOpen && !point.afterOpen.empty() ? point.afterOpen : point.message;
  std::string_view subject;
  if constexpr (point.subject == Subject::LastToken) subject = last;
  if constexpr (point.subject == Subject::Clause) subject = st.text(st.clause.keyword());
  if constexpr (point.subject == Subject::Tree) subject = st.tree.isMission ? "mission" : "macro";
  // Messages quote braces (`{`), so the placeholder is replaced by hand, not by fmt.
  std::string text(message);
  if (auto at = text.find("{}"); at != std::string::npos) text.replace(at, 2, subject);
  Span at = st.span(st.lastEnd, st.lastEnd);
  ParseStop stop{DiagKind::syntax_error, at, std::move(text), {}};
  if (!point.insert.empty()) {
    stop.fix = std::string(point.insert);
    stop.fixAt = at;
    stop.fixMessage = fmt::format("insert `{}`", point.insert);
  }
  // A misspelt outcome: the caret on the word, and the outcome it is closest to.
  if constexpr (std::is_same_v<Rule, outcome_sequence> || std::is_same_v<Rule, outcome> ||
                std::is_same_v<Rule, outcome_choice>) {
    const char* next = skipBlanks(st.base + st.lastEnd, in.end());
    const char* p = next;
    while (p != in.end() && name_core::isIdentifierChar(*p)) ++p;
    std::string_view word(next, static_cast<std::size_t>(p - next));
    if (!word.empty() && name_core::isIdentifierStart(word[0])) {
      stop.span = st.span(st.offset(next), st.offset(p));
      std::string close = closestName(word, {"ok", "fail"});
      for (std::string_view outcome : {"ok", "fail"}) {
        // Letters swapped (`fial`) are one slip, though two edits.
        std::string written(word), wanted(outcome);
        std::sort(written.begin(), written.end());
        std::sort(wanted.begin(), wanted.end());
        if (close.empty() && written == wanted) close = std::string(outcome);
      }
      if (!close.empty()) {
        stop.fix = close;
        stop.fixAt = stop.span;
        stop.fixMessage = fmt::format("did you mean `{}`?", close);
      }
    }
  }
  return stop;
}

template <typename Rule, typename ParseInput>
[[noreturn]] void raiseSyntaxError(const ParseInput& in, ParseState& st) {
  throw syntaxError<Rule>(in, st);
}

// ---------------------------------------------------------------------------
// Recovery (docs/reference.md, "Syntax errors"): each error is reported where
// it is found, the parser skips to a point where the text can make sense
// again and goes on, so that one run shows every syntax error and the
// declarations that parsed are still checked.

// Turns a stop into its diagnostic; stops the parse at the limit of errors.
void report(ParseState& st, const ParseStop& stop) {
  Diagnostic* d = nullptr;
  switch (stop.kind) {
    case DiagKind::reserved_word:
      d = &st.diags.reserved_word(stop.span, stop.argument);
      break;
    case DiagKind::nesting_too_deep:
      d = &st.diags.nesting_too_deep(stop.span, kMaxNesting);
      break;
    case DiagKind::unterminated_comment:
      d = &st.diags.unterminated_comment(stop.span);
      st.unclosedReported = true;  // the comment runs to the end: the blocks it hides close quietly
      break;
    case DiagKind::unterminated_string:
      d = &st.diags.unterminated_string(stop.span);
      break;
    default:
      d = &st.diags.syntax_error(stop.span, stop.message);
      break;
  }
  if (!stop.fixMessage.empty()) d->fix(stop.fixAt, stop.fix, stop.fixMessage);
  if (stop.noteAt.valid()) d->note(stop.noteAt, "this `{` is never closed");
  if (++st.syntaxErrors == kMaxSyntaxErrors) {
    d->note(Span{}, fmt::format("too many syntax errors: the parser stops after {}, so the rest "
                                "of the file is not checked",
                                kMaxSyntaxErrors));
    throw TooManyErrors{};
  }
}

// The word at `p`, or an empty view.
std::string_view wordAt(const char* p, const char* end) {
  if (p == end || !name_core::isIdentifierStart(*p)) return {};
  const char* q = p + 1;
  while (q != end && name_core::isIdentifierChar(*q)) ++q;
  return std::string_view(p, static_cast<std::size_t>(q - p));
}

bool isDeclarationKeyword(std::string_view w) {
  return w == "import" || w == "flags" || w == "sensors" || w == "enum" || w == "operation" ||
         w == "mission" || w == "macro" || w == "world";
}

bool isWorldRuleKeyword(std::string_view w) {
  return w == "init" || w == "at" || w == "on";
}

// A reserved word that begins a clause, a node or a world rule.
bool isItemKeyword(std::string_view w) {
  return isReservedWord(w) && !isDeclarationKeyword(w) && w != "true" && w != "false" &&
         w != "after";
}

// A reserved word that begins an item of a node's body (a clause or a node),
// or of a world's body: `on` after `replan:` is a bad value, not a new rule.
bool isItemKeywordOf(std::string_view w, bool world) {
  return isItemKeyword(w) && isWorldRuleKeyword(w) == world;
}

bool startsDeclaration(const char* p, const char* end) {
  return isDeclarationKeyword(wordAt(p, end));
}

// The end of the file, a `}`, or a keyword that begins a clause, a node, a
// world rule or a declaration.
bool startsSomethingNew(const char* p, const char* end) {
  if (p == end || *p == '}') return true;
  std::string_view w = wordAt(p, end);
  return isDeclarationKeyword(w) || isItemKeyword(w);
}

enum class SkipMode : std::uint8_t {
  Item,         // inside a block: stop before its `}` or before a clause or node keyword
  WorldItem,    // inside a world: stop before its `}` or before a world rule's keyword
  Declaration,  // a declaration that failed: its own `}` is skipped too
  File,         // text between declarations: stop only at a declaration keyword
};

// Skips from `p` to the next synchronisation point: just after a `;` or
// after a `{ ... }` that began in the skipped text, or before a `}` that
// closes the enclosing block, before a keyword that starts an item (Item) or
// before a declaration keyword, whatever the depth. Strings and comments are
// skipped whole. `consumeFirst`: the first token is skipped even when it is a
// sync point, so that stray text always moves the parse on. Updates the last
// token to the last one skipped.
const char* skipToSync(ParseState& st, const char* p, const char* end, SkipMode mode,
                       bool consumeFirst) {
  int depth = 0;
  bool first = true;
  auto token = [&](const char* begin, const char* after) {
    st.lastBegin = st.offset(begin);
    st.lastEnd = st.offset(after);
    first = false;
    return after;
  };
  while (true) {
    p = skipBlanks(p, end);
    if (p == end) return p;
    std::string_view word = wordAt(p, end);
    if (!word.empty()) {
      // `import nav.macro;`: a keyword inside a file name written without quotes starts nothing.
      bool inPath = p != st.base && (p[-1] == '.' || p[-1] == '/');
      if (isDeclarationKeyword(word) && !inPath && !(first && consumeFirst)) return p;
      bool inBlock = mode == SkipMode::Item || mode == SkipMode::WorldItem;
      if (inBlock && depth == 0 && isItemKeywordOf(word, mode == SkipMode::WorldItem) &&
          !(first && consumeFirst))
        return p;
      p = token(p, p + word.size());
      continue;
    }
    const char* at = p;
    char c = *p;
    if (c == '"') {
      ++p;
      while (p != end && *p != '"' && *p != '\n') p += (*p == '\\' && p + 1 != end) ? 2 : 1;
      if (p != end && *p == '"') ++p;
      token(at, p);
      continue;
    }
    if (c >= '0' && c <= '9') {
      while (p != end && (name_core::isIdentifierChar(*p) || *p == '.')) ++p;
      token(at, p);
      continue;
    }
    if (mode == SkipMode::File) {
      token(at, p + 1);
      ++p;
      continue;
    }
    if (c == '{') {
      ++depth;
    } else if (c == '}') {
      bool inBlock = mode == SkipMode::Item || mode == SkipMode::WorldItem;
      if (depth == 0 && inBlock && !(first && consumeFirst)) return p;
      if (depth == 0) return token(at, p + 1);
      if (--depth == 0) return token(at, p + 1);
    } else if (c == ';' && depth == 0) {
      return token(at, p + 1);
    }
    token(at, ++p);
  }
}

// Moves the input to the sync point after `from` and past the blanks there.
template <typename ParseInput>
void resume(ParseInput& in, ParseState& st, std::uint32_t from, SkipMode mode, bool consumeFirst) {
  const char* p = skipToSync(st, st.base + from, in.end(), mode, consumeFirst);
  in.iterator() = skipBlanks(p, in.end());
  // The file ends inside what was skipped: it was cut short, and the blocks
  // still open say so only again.
  if (in.current() == in.end()) st.unclosedReported = true;
}

// What parsed of a declaration that failed, kept so that its names are known
// to the checker: the flags, enum values and parameters before the error.
void keepPartialDeclaration(ParseState& st) {
  switch (st.declaration) {
    case DeclarationKind::Flags:
      st.flagBlock.flags = take(st, st.flagDeclarations);
      st.flagBlock.span = st.span(st.flagBlock.keyword.begin, st.lastEnd);
      st.out.declarations.emplace_back(st.flagBlock);
      break;
    case DeclarationKind::Enum:
      if (st.enumeration.name.text().empty()) break;
      st.enumeration.values = take(st, st.enumValues);
      st.enumeration.span = st.span(st.enumeration.keyword.begin, st.lastEnd);
      st.out.declarations.emplace_back(st.enumeration);
      break;
    case DeclarationKind::Operation:
      if (st.operation.name.text().empty()) break;
      if (!st.parameters.empty() && st.parameters.back().type.text().empty())
        st.parameters.pop_back();
      st.operation.parameters = take(st, st.parameters);
      st.operation.span = st.span(st.operation.keyword.begin, st.lastEnd);
      st.out.declarations.emplace_back(st.operation);
      break;
    default:
      break;  // an import without its path, or a mission, macro or world without its body
  }
  st.declaration = DeclarationKind::None;
}

// The sizes of the parse state's stacks where an item began.
struct RecoveryPoint {
  std::size_t open, clauses, successors, braces, worldItems;
};

// `WorldItems`: whether the item can change the world's items (an item of a
// node's body cannot).
template <bool WorldItems>
RecoveryPoint recoveryPoint(const ParseState& st) {
  return {st.open.size(), st.clauses.size(), st.successors.size(), st.braces.size(),
          WorldItems ? st.worldItems.size() : 0};
}

template <bool WorldItems>
void restore(ParseState& st, const RecoveryPoint& at) {
  st.open.truncate(at.open);
  st.clauses.resize(at.clauses);
  st.successors.resize(at.successors);
  st.braces.resize(at.braces);
  if constexpr (WorldItems) st.worldItems.resize(at.worldItems);
  st.negated = false;
  st.dropClause = false;
}

// The control: records token positions, turns each error point into a
// ParseStop and gives `resync` and `block_close` (grammar.hpp) their recovery.
template <typename Rule>
struct control : peg::normal<Rule> {
  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput>
  static bool match(ParseInput& in, ParseState& st) {
    if constexpr (std::is_base_of_v<resync_tag, Rule>) {
      // The `}` that ends a node's or a leaf's body begins no item of it: the
      // item would fail at its first character, and the block ends, as below.
      if constexpr (std::is_same_v<typename Rule::closer, node_close> ||
                    std::is_same_v<typename Rule::closer, leaf_close>) {
        if (!in.empty() && *in.current() == '}') return false;
      }
      return matchResync<A, M, Action, Control>(in, st);
    } else if constexpr (std::is_base_of_v<block_close_tag, Rule>) {
      return matchBlockClose<A, M, Action, Control>(in, st);
    } else if constexpr (!kErrorPoint<Rule>.insert.empty()) {
      // A missing `;` before what can only begin something new is reported
      // with its fix-it and taken as written: the statement stands.
      if (peg::normal<Rule>::template match<A, M, Action, Control>(in, st)) return true;
      if (!startsSomethingNew(in.current(), in.end())) return false;  // the error point raises
      report(st, syntaxError<Rule>(in, st));
      if (in.current() == in.end()) st.unclosedReported = true;  // cut short, as in resume()
      return true;
    } else {
      return peg::normal<Rule>::template match<A, M, Action, Control>(in, st);
    }
  }

  // An item of a block, or a declaration of the file.
  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput>
  static bool matchResync(ParseInput& in, ParseState& st) {
    constexpr bool isDeclaration = std::is_same_v<typename Rule::closer, file_end>;
    constexpr SkipMode itemMode =
        std::is_same_v<typename Rule::closer, world_close> ? SkipMode::WorldItem : SkipMode::Item;
    // A clause of a leaf's body changes none of the stacks before it ends.
    constexpr bool isClause = std::is_same_v<typename Rule::closer, leaf_close>;
    constexpr bool isNodeItem = std::is_same_v<typename Rule::closer, node_close>;
    std::uint32_t start = st.offset(in.current());
    RecoveryPoint saved{};
    if constexpr (!isClause) saved = recoveryPoint<!isNodeItem>(st);
    if constexpr (isDeclaration) {
      st.unclosedReported = false;
      st.declaration = DeclarationKind::None;
    }
    try {
      if (peg::normal<Rule>::template match<A, M, Action, Control>(in, st)) return true;
    } catch (const ParseStop& stop) {
      report(st, stop);
      if constexpr (isDeclaration) keepPartialDeclaration(st);
      if constexpr (isClause) {
        st.negated = false;
        st.dropClause = false;
      } else {
        restore<!isNodeItem>(st, saved);
      }
      // Past the last token that parsed, and past a reserved word reported as a misplaced name.
      std::uint32_t from = std::max(st.lastEnd, start + 1);
      if (stop.kind == DiagKind::reserved_word) from = std::max(from, stop.span.end);
      resume(in, st, from, isDeclaration ? SkipMode::Declaration : itemMode, false);
      return true;
    }
    // No item here: the end of the block or the file, or stray text.
    const char* p = in.current();
    if (p == in.end()) return false;
    if constexpr (!isDeclaration) {
      if (*p == '}' || startsDeclaration(p, in.end())) return false;
    }
    report(st, syntaxError<typename Rule::closer>(in, st));
    resume(in, st, st.offset(p), isDeclaration ? SkipMode::File : itemMode, true);
    return true;
  }

  // The `}` of a block. At the end of the file or a declaration keyword the
  // block is closed after one error, which points at its `{`.
  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput>
  static bool matchBlockClose(ParseInput& in, ParseState& st) {
    if (peg::normal<Rule>::template match<A, M, Action, Control>(in, st)) {
      if (!st.braces.empty()) st.braces.pop_back();
      return true;
    }
    const char* p = in.current();
    if (p != in.end() && !startsDeclaration(p, in.end())) return false;  // the error point raises
    if (!st.unclosedReported) {
      st.unclosedReported = true;  // the blocks around it close without another error
      ParseStop stop = syntaxError<Rule>(in, st, /*blockEnd=*/true);
      if (!st.braces.empty()) stop.noteAt = st.span(st.braces.back(), st.braces.back() + 1);
      report(st, stop);
    }
    if (!st.braces.empty()) st.braces.pop_back();
    return true;
  }

  template <typename ParseInput>
  static void start(const ParseInput& in, ParseState& st) {
    if constexpr (std::is_base_of_v<token_tag, Rule>) st.tokenBegin = st.offset(in.current());
    if constexpr (std::is_same_v<Rule, block_comment>) st.commentBegin = st.offset(in.current());
  }

  template <typename ParseInput>
  static void success(const ParseInput& in, ParseState& st) {
    if constexpr (std::is_base_of_v<token_tag, Rule>) {
      st.lastBegin = st.tokenBegin;
      st.lastEnd = st.offset(in.current());
    }
  }

  template <typename ParseInput>
  [[noreturn]] static void raise(const ParseInput& in, ParseState& st) {
    if constexpr (std::is_same_v<Rule, block_comment_end>) {
      throw ParseStop{
          DiagKind::unterminated_comment, st.span(st.commentBegin, st.commentBegin + 2), {}, {}};
    } else if constexpr (std::is_same_v<Rule, string_body>) {
      throw ParseStop{
          DiagKind::unterminated_string, st.span(st.tokenBegin, st.tokenBegin + 1), {}, {}};
    } else if constexpr (std::is_same_v<Rule, escape_code>) {
      // `in` is just after the backslash.
      std::uint32_t at = st.offset(in.current());
      if (in.empty() || *in.current() == '\n' || *in.current() == '\r') {
        throw ParseStop{
            DiagKind::unterminated_string, st.span(st.tokenBegin, st.tokenBegin + 1), {}, {}};
      }
      std::uint32_t length = 1;
      // Show the whole character after the backslash, even when it is not ASCII.
      while (at + length < st.offset(in.end()) &&
             (static_cast<unsigned char>(st.base[at + length]) & 0xC0) == 0x80) {
        ++length;
      }
      throw ParseStop{DiagKind::syntax_error,
                      st.span(at - 1, at + length),
                      fmt::format("unknown escape `\\{}` in a string: use `\\\"`, `\\\\`, `\\n` "
                                  "or `\\t`",
                                  std::string_view(st.base + at, length)),
                      {}};
    } else {
      raiseSyntaxError<Rule>(in, st);
    }
  }
};

// ---------------------------------------------------------------------------
// Text checks before parsing

// Sixteen bytes, compared and combined at once (GCC and Clang vector extensions).
using Bytes16 = unsigned char __attribute__((vector_size(16)));

// Returns the offset of the first byte that is not part of a valid UTF-8
// character, or of the first NUL byte, or npos.
std::size_t findInvalidByte(std::string_view text, bool& isNul) {
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  std::size_t size = text.size();
  std::size_t i = 0;
  while (i < size) {
    // Fast path: 64 ASCII bytes, none of them NUL, tested sixteen at a time.
    if (i + 64 <= size) {
      Bytes16 chunk[4];
      std::memcpy(chunk, bytes + i, 64);
      // A byte's top bit: set in `high` for a byte >= 0x80, in `zero` for a NUL.
      Bytes16 high = chunk[0] | chunk[1] | chunk[2] | chunk[3];
      Bytes16 zero = reinterpret_cast<Bytes16>((chunk[0] == 0) | (chunk[1] == 0) | (chunk[2] == 0) |
                                               (chunk[3] == 0));
      Bytes16 flagged = high | zero;
      std::uint64_t halves[2];
      std::memcpy(halves, &flagged, sizeof halves);
      if (((halves[0] | halves[1]) & 0x8080808080808080ull) == 0) {
        i += 64;
        continue;
      }
    }
    unsigned char c = bytes[i];
    if (c == 0) {
      isNul = true;
      return i;
    }
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t length = 0;
    std::uint32_t min = 0;
    std::uint32_t code = 0;
    if (c >= 0xC2 && c <= 0xDF) {
      length = 2, min = 0x80, code = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      length = 3, min = 0x800, code = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      length = 4, min = 0x10000, code = c & 0x07;
    } else {
      return i;
    }
    for (std::size_t k = 1; k < length; ++k) {
      // A character cut short by the end of the file is named by its first byte.
      if (i + k >= size) return i;
      if ((bytes[i + k] & 0xC0) != 0x80) return i + k;
      code = (code << 6) | (bytes[i + k] & 0x3F);
      // Reject overlong forms, surrogates and code points above U+10FFFF as
      // soon as the second byte shows them, so that the offending byte is named.
      if (k == 1) {
        std::uint32_t top = code << (6 * (length - 2));
        std::uint32_t highest = top | ((1u << (6 * (length - 2))) - 1);
        if (highest < min || (top >= 0xD800 && top <= 0xDFFF) || top > 0x10FFFF) return i + 1;
      }
    }
    i += length;
  }
  return std::string_view::npos;
}

}  // namespace

ast::File parse(const SourceManager& sources, FileId file, Diagnostics& diags) {
  ast::File out;
  out.file = file;
  const SourceFile& source = sources.file(file);
  const std::string& text = source.text;

  if (text.size() > kMaxSourceBytes) {
    diags.file_too_large(Span{file, 0, 0}, source.path, text.size(), kMaxSourceBytes);
    out.complete = false;
    return out;
  }
  bool isNul = false;
  std::size_t bad = findInvalidByte(text, isNul);
  if (bad != std::string_view::npos) {
    auto at = static_cast<std::uint32_t>(bad);
    if (isNul) {
      diags.nul_byte(Span{file, at, at + 1});
    } else {
      diags.invalid_utf8(Span{file, at, at + 1},
                         static_cast<unsigned>(static_cast<unsigned char>(text[bad])));
    }
    out.complete = false;
    return out;
  }

  ParseState st(file, text.data(), out, diags);
  std::size_t errorsBefore = diags.errorCount();
  std::size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a byte-order mark
  st.lastBegin = st.lastEnd = static_cast<std::uint32_t>(start);
  // The scans of names stop at the NUL byte that ends a std::string's text
  // (name_core): the text has no other NUL.
  peg::memory_input<peg::tracking_mode::lazy, peg::eol::lf_crlf, const char*> in(
      text.data() + start, text.data() + text.size(), source.path.c_str());
  try {
    peg::parse<grammar::file, action, control>(in, st);
  } catch (const TooManyErrors&) {
    out.complete = false;
  } catch (const ParseStop& stop) {
    // Every error point is inside a `resync`; this is a safety net.
    try {
      report(st, stop);
    } catch (const TooManyErrors&) {
    }
    out.complete = false;
  } catch (const peg::parse_error&) {
    // Every error point raises a ParseStop; this is a safety net that still
    // speaks the language's terms.
    diags.syntax_error(Span{file, st.lastEnd, st.lastEnd}, "unexpected text here");
    ++st.syntaxErrors;
    out.complete = false;
  }
  // Every error of the parser counts, those it reports and goes on from
  // (clause order, duplicate clauses, integers out of range) too.
  out.syntaxErrors = static_cast<std::uint32_t>(diags.errorCount() - errorsBefore);
  out.arena.releaseUnusedTail();
  return out;
}

}  // namespace marie::grammar
