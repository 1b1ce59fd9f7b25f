// The canonical layout of MARIE sources. A Printer walks the syntax tree and
// hands tokens, each with its place in the source, to an Emitter; the Emitter
// decides the whitespace between them and writes the comments of the source
// back where they stood relative to the tokens.
#include "format/format.hpp"

#include <algorithm>
#include <functional>
#include <limits>

#include "grammar/parse.hpp"

namespace marie::format {
namespace {

enum class Break : std::uint8_t { None, Space, Line, Blank };

constexpr std::uint32_t kIndentWidth = 2;
constexpr std::uint32_t kContinuationWidth = 4;
constexpr std::size_t kTrailingCommentGap = 2;
constexpr std::uint32_t kEndOfSource = std::numeric_limits<std::uint32_t>::max();

bool isBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

// Writes tokens and comments. The whitespace before a token is requested
// (space(), line(), blank()) and only written when the next token or comment
// arrives, so that a comment that ended a source line can still be put at the
// end of the output line.
class Emitter {
 public:
  Emitter(std::string_view source, const std::vector<ast::Comment>& comments)
      : source_(source), comments_(comments) {}

  void space() { pending_ = std::max(pending_, Break::Space); }
  // A line break; with keepBlank, an empty line at this place in the source is kept.
  void line(bool keepBlank) {
    if (pending_ < Break::Line) {
      pending_ = Break::Line;
      keepBlank_ = keepBlank;
      continuation_ = false;
    } else {
      keepBlank_ = keepBlank_ || keepBlank;
    }
  }
  // A line break before a closing bracket: never after an empty line.
  void closingLine() {
    pending_ = std::max(pending_, Break::Line);
    keepBlank_ = false;
    continuation_ = false;
  }
  void blank() {
    pending_ = Break::Blank;
    continuation_ = false;
  }
  void indent() { ++depth_; }
  void dedent() { --depth_; }

  // `text` standing at `where` in the source.
  void token(std::string_view text, Span where) {
    flushComments(where.begin);
    writeBreak(where.begin);
    out_ += text;
    lastEnd_ = where.end;
    cursor_ = std::max(cursor_, where.end);
  }

  // Punctuation or a keyword without a span of its own: it is the next thing
  // in the source after the last token. A token the source does not have
  // (the layout adds it) is written without touching the comments.
  void punct(std::string_view text) {
    std::uint32_t at = nextSignificant(cursor_);
    if (source_.substr(at, text.size()) == text) {
      token(text, {kNoFile, at, at + static_cast<std::uint32_t>(text.size())});
    } else {
      writeBreak(cursor_);
      out_ += text;
    }
  }

  // A token of the source that the layout leaves out (`()` after a world
  // rule's operation, `{}` of an empty leaf body).
  void skip(std::string_view text) {
    std::uint32_t at = nextSignificant(cursor_);
    if (source_.substr(at, text.size()) == text)
      cursor_ = at + static_cast<std::uint32_t>(text.size());
  }

  // Where the next token after the cursor starts, and where the last one ended.
  std::uint32_t peek() const { return nextSignificant(cursor_); }
  std::uint32_t cursor() const { return cursor_; }

  // Writes the comments that end at or before `before`.
  void flushComments(std::uint32_t before) {
    while (next_ < comments_.size() && comments_[next_].span.end <= before) {
      writeComment(comments_[next_++]);
    }
  }

  std::uint32_t column() const {
    std::size_t lineStart = out_.rfind('\n');
    std::size_t col = lineStart == std::string::npos ? out_.size() : out_.size() - lineStart - 1;
    if (pending_ == Break::Space) ++col;
    if (pending_ >= Break::Line) col = depth_ * kIndentWidth;
    return static_cast<std::uint32_t>(col);
  }

  std::string finish() {
    line(true);
    flushComments(kEndOfSource);
    if (!out_.empty()) out_ += '\n';
    alignTrailingComments();
    return std::move(out_);
  }

  const std::string& text() const { return out_; }

 private:
  bool newlineBetween(std::uint32_t from, std::uint32_t to) const {
    to = std::min<std::uint32_t>(to, static_cast<std::uint32_t>(source_.size()));
    return from < to && source_.substr(from, to - from).find('\n') != std::string_view::npos;
  }

  // An empty line (only blanks) between two line breaks in [from, to).
  bool emptyLineBetween(std::uint32_t from, std::uint32_t to) const {
    to = std::min<std::uint32_t>(to, static_cast<std::uint32_t>(source_.size()));
    bool sawBreak = false;
    bool onlyBlanks = false;
    for (std::uint32_t i = from; i < to; ++i) {
      char c = source_[i];
      if (c == '\n') {
        if (sawBreak && onlyBlanks) return true;
        sawBreak = true;
        onlyBlanks = true;
      } else if (!isBlank(c)) {
        onlyBlanks = false;
      }
    }
    return false;
  }

  std::uint32_t nextSignificant(std::uint32_t from) const {
    std::uint32_t at = from;
    auto size = static_cast<std::uint32_t>(source_.size());
    for (;;) {
      while (at < size && (isBlank(source_[at]) || source_[at] == '\n')) ++at;
      auto comment = std::lower_bound(
          comments_.begin(), comments_.end(), at,
          [](const ast::Comment& c, std::uint32_t offset) { return c.span.begin < offset; });
      if (comment == comments_.end() || comment->span.begin != at) return at;
      at = comment->span.end;
    }
  }

  void writeBreak(std::uint32_t nextAt) {
    if (out_.empty()) {
      pending_ = Break::None;
      return;
    }
    switch (pending_) {
      case Break::None:
        break;
      case Break::Space:
        out_ += ' ';
        break;
      case Break::Line:
      case Break::Blank: {
        bool emptyLine =
            pending_ == Break::Blank || (keepBlank_ && emptyLineBetween(lastEnd_, nextAt));
        out_ += emptyLine ? "\n\n" : "\n";
        out_.append(depth_ * kIndentWidth + (continuation_ ? kContinuationWidth : 0), ' ');
        break;
      }
    }
    pending_ = Break::None;
    keepBlank_ = false;
    continuation_ = false;
  }

  // A break the layout did not ask for: continue the construct on the next line.
  void forceLine() {
    if (pending_ >= Break::Line) return;
    pending_ = Break::Line;
    keepBlank_ = false;
    continuation_ = true;
  }

  void writeComment(const ast::Comment& comment) {
    std::string_view text = comment.text;
    if (!comment.block) {
      while (!text.empty() && isBlank(text.back())) text.remove_suffix(1);
    }
    bool endsSourceLine = !comment.block;
    if (comment.block) {
      std::uint32_t after = comment.span.end;
      while (after < source_.size() && isBlank(source_[after])) ++after;
      endsSourceLine = after >= source_.size() || source_[after] == '\n';
    }

    bool trailing = !out_.empty() && !newlineBetween(lastEnd_, comment.span.begin);
    if (trailing) {
      if (!comment.block) trailingLineComments_.push_back(out_.size());
      out_ += ' ';
      out_ += text;
      if (comment.block) {
        space();
      } else {
        forceLine();
      }
    } else {
      Break requested = pending_;
      bool keepBlank = keepBlank_;
      bool continuation = continuation_;
      forceLine();
      writeBreak(comment.span.begin);
      out_ += text;
      if (!endsSourceLine) {
        pending_ = Break::Space;
      } else if (requested >= Break::Line) {
        pending_ = Break::Line;
        keepBlank_ = true;
        continuation_ = continuation;
      } else {
        pending_ = Break::Line;
        keepBlank_ = keepBlank;
        continuation_ = true;
      }
    }
    lastEnd_ = comment.span.end;
  }

  // Line comments that end consecutive lines start in one column, two
  // spaces after the longest of those lines.
  void alignTrailingComments() {
    const std::vector<std::size_t>& at = trailingLineComments_;
    auto lineStart = [&](std::size_t offset) { return out_.rfind('\n', offset - 1) + 1; };
    auto nextLineStart = [&](std::size_t offset) { return out_.find('\n', offset) + 1; };
    std::string aligned;
    std::size_t copied = 0;
    for (std::size_t first = 0; first < at.size();) {
      std::size_t last = first + 1;
      while (last < at.size() && lineStart(at[last]) == nextLineStart(at[last - 1])) ++last;
      std::size_t widest = 0;
      for (std::size_t i = first; i < last; ++i)
        widest = std::max(widest, at[i] - lineStart(at[i]));
      for (std::size_t i = first; i < last; ++i) {
        aligned.append(out_, copied, at[i] - copied);
        aligned.append(widest - (at[i] - lineStart(at[i])) + kTrailingCommentGap, ' ');
        copied = at[i] + 1;  // the one space written before the comment
      }
      first = last;
    }
    aligned.append(out_, copied);
    out_ = std::move(aligned);
  }

  std::string_view source_;
  const std::vector<ast::Comment>& comments_;
  std::vector<std::size_t> trailingLineComments_;  // offsets in out_ of the space before each
  std::size_t next_ = 0;                           // the first comment not yet written
  std::string out_;
  Break pending_ = Break::Line;  // the start of the file keeps a blank line after a header comment
  bool keepBlank_ = true;
  bool continuation_ = false;
  std::uint32_t depth_ = 0;
  std::uint32_t lastEnd_ = 0;  // source end of the last token or comment written
  std::uint32_t cursor_ = 0;   // source end of the last token consumed
};

std::string_view clauseKeyword(ast::ClauseKind kind) {
  switch (kind) {
    case ast::ClauseKind::Initial:
      return "initial";
    case ast::ClauseKind::During:
      return "during";
    case ast::ClauseKind::Final:
      return "final";
    case ast::ClauseKind::TurnOn:
      return "turn_on";
    case ast::ClauseKind::TurnOff:
      return "turn_off";
    case ast::ClauseKind::MaxRetries:
      return "max_retries";
    case ast::ClauseKind::Concurrency:
      return "concurrency";
    case ast::ClauseKind::MaxReplans:
      return "max_replans";
    case ast::ClauseKind::Timeout:
      return "timeout";
    case ast::ClauseKind::Replan:
      return "replan";
    case ast::ClauseKind::Macros:
      return "macros";
  }
  return "initial";
}

// A string literal with the escapes the lexer reads back.
std::string quoted(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        out += c;
    }
  }
  out += '"';
  return out;
}

class Printer {
 public:
  Printer(std::string_view source, const std::vector<ast::Comment>& comments, bool flat)
      : source_(source), comments_(comments), em_(source, comments), flat_(flat) {}

  std::string file(const ast::File& file) {
    const ast::Declaration* previous = nullptr;
    for (const ast::Declaration& declaration : file.declarations) {
      if (previous != nullptr) {
        if (isBlock(*previous) || isBlock(declaration)) {
          em_.blank();
        } else {
          em_.line(true);
        }
      }
      std::visit([this](const auto& d) { print(d); }, declaration);
      previous = &declaration;
    }
    return em_.finish();
  }

 private:
  static bool isBlock(const ast::Declaration& declaration) {
    return std::holds_alternative<ast::Tree>(declaration) ||
           std::holds_alternative<ast::World>(declaration);
  }

  std::string_view text(Span span) const {
    return source_.substr(span.begin, span.end - span.begin);
  }

  bool hasComment(std::uint32_t begin, std::uint32_t end) const {
    auto it = std::lower_bound(
        comments_.begin(), comments_.end(), begin,
        [](const ast::Comment& c, std::uint32_t offset) { return c.span.begin < offset; });
    return it != comments_.end() && it->span.end <= end;
  }
  bool hasComment(Span span) const { return hasComment(span.begin, span.end); }

  // The width of `print` laid out on one line, comments left out.
  std::size_t flatWidth(const std::function<void(Printer&)>& print) const {
    static const std::vector<ast::Comment> kNoComments;
    Printer scratch(source_, kNoComments, true);
    print(scratch);
    return scratch.em_.text().size();
  }

  bool fits(std::size_t width) const { return em_.column() + width <= kLineWidth; }

  void ident(const ast::Ident& name) { em_.token(name.text(), name.span); }

  // `open item, item close` on one line, or one item per line.
  void list(std::string_view open, std::string_view close, std::size_t count, bool oneLine,
            bool spaceInside, const std::function<void(std::size_t)>& item) {
    em_.punct(open);
    if (count == 0 && oneLine) {
      em_.punct(close);
      return;
    }
    if (oneLine) {
      if (spaceInside) em_.space();
      for (std::size_t i = 0; i < count; ++i) {
        if (i > 0) {
          em_.punct(",");
          em_.space();
        }
        item(i);
      }
      if (spaceInside) em_.space();
      em_.punct(close);
      return;
    }
    em_.indent();
    for (std::size_t i = 0; i < count; ++i) {
      em_.line(i > 0);
      item(i);
      if (i + 1 < count) em_.punct(",");
    }
    closeBlock(close);
  }

  // The closing bracket of an expanded block: comments before it stay inside.
  void closeBlock(std::string_view close) {
    em_.line(false);
    em_.flushComments(em_.peek());
    em_.dedent();
    em_.closingLine();
    em_.punct(close);
  }

  // --- values

  // The end of the number that starts at `begin`: `-`? digits (`.` digits)?
  // (`e` (`+`|`-`)? digits)?, as the grammar reads it.
  std::uint32_t numberEnd(std::uint32_t begin) const {
    auto size = static_cast<std::uint32_t>(source_.size());
    auto digitsFrom = [&](std::uint32_t at) {
      while (at < size && source_[at] >= '0' && source_[at] <= '9') ++at;
      return at;
    };
    std::uint32_t at = begin;
    if (at < size && source_[at] == '-') ++at;
    at = digitsFrom(at);
    if (at + 1 < size && source_[at] == '.' && digitsFrom(at + 1) > at + 1) at = digitsFrom(at + 1);
    if (at < size && (source_[at] == 'e' || source_[at] == 'E')) {
      std::uint32_t exponent = at + 1;
      if (exponent < size && (source_[exponent] == '+' || source_[exponent] == '-')) ++exponent;
      if (digitsFrom(exponent) > exponent) at = digitsFrom(exponent);
    }
    return at;
  }

  void value(const ast::Value& v) {
    switch (v.kind) {
      case ast::Value::Kind::Bool:
        em_.token(v.boolean ? "true" : "false", v.span);
        break;
      case ast::Value::Kind::Int:
      case ast::Value::Kind::Number:
        em_.token(text(v.span), v.span);
        break;
      case ast::Value::Kind::String:
        em_.token(quoted(v.text()), v.span);
        break;
      case ast::Value::Kind::Name:
        em_.token(v.text(), v.span);
        break;
      case ast::Value::Kind::Quantity: {
        std::uint32_t end = numberEnd(v.span.begin);
        em_.token(text({v.span.file, v.span.begin, end}), {v.span.file, v.span.begin, end});
        em_.space();
        em_.token(v.text(), v.unitSpan());
        break;
      }
    }
  }

  // --- declarations

  void print(const ast::Import& import) {
    em_.token("import", import.keyword);
    em_.space();
    em_.token(quoted(import.path), import.pathSpan);
    em_.punct(";");
  }

  void flagDeclaration(const ast::FlagDeclaration& flag) {
    ident(flag.name);
    if (flag.initialSpan) {
      em_.space();
      em_.punct("=");
      em_.space();
      em_.token(flag.initial ? "true" : "false", *flag.initialSpan);
    }
  }

  void print(const ast::FlagBlock& block) {
    em_.token(block.sensors ? "sensors" : "flags", block.keyword);
    em_.space();
    auto items = [&](Printer& p) {
      p.list("{", "}", block.flags.size(), true, true,
             [&](std::size_t i) { p.flagDeclaration(block.flags[i]); });
    };
    bool oneLine = flat_ || (!hasComment(block.span) && fits(flatWidth(items)));
    list("{", "}", block.flags.size(), oneLine, true,
         [&](std::size_t i) { flagDeclaration(block.flags[i]); });
  }

  void print(const ast::EnumDeclaration& declaration) {
    em_.token("enum", declaration.keyword);
    em_.space();
    ident(declaration.name);
    em_.space();
    auto items = [&](Printer& p) {
      p.list("{", "}", declaration.values.size(), true, true,
             [&](std::size_t i) { p.ident(declaration.values[i]); });
    };
    bool oneLine = flat_ || (!hasComment(declaration.span) && fits(flatWidth(items)));
    list("{", "}", declaration.values.size(), oneLine, true,
         [&](std::size_t i) { ident(declaration.values[i]); });
  }

  void parameter(const ast::Parameter& p) {
    ident(p.name);
    em_.punct(":");
    em_.space();
    ident(p.type);
    if (p.defaultValue) {
      em_.space();
      em_.punct("=");
      em_.space();
      value(*p.defaultValue);
    }
  }

  void print(const ast::OperationDeclaration& operation) {
    em_.token("operation", operation.keyword);
    em_.space();
    ident(operation.name);
    auto items = [&](Printer& p) {
      p.list("(", ")", operation.parameters.size(), true, false,
             [&](std::size_t i) { p.parameter(operation.parameters[i]); });
    };
    bool oneLine = flat_ || (!hasComment(operation.span) && fits(flatWidth(items) + 1));
    list("(", ")", operation.parameters.size(), oneLine, false,
         [&](std::size_t i) { parameter(operation.parameters[i]); });
    em_.punct(";");
  }

  void print(const ast::Tree& tree) {
    em_.token(tree.isMission ? "mission" : "macro", tree.keyword);
    em_.space();
    ident(tree.name);
    em_.space();
    body(tree.clauses, tree.successors, tree.span);
  }

  // --- nodes

  // `{ clauses successors }`, one per line; `{}` when there is nothing inside.
  void body(ast::List<ast::Clause> clauses, ast::List<ast::Node> successors, Span owner) {
    em_.punct("{");
    if (clauses.empty() && successors.empty() && !hasComment(em_.cursor(), owner.end)) {
      em_.punct("}");
      return;
    }
    em_.indent();
    bool first = true;
    for (const ast::Clause& c : clauses) {
      em_.line(!first);
      first = false;
      clause(c);
    }
    for (const ast::Node& n : successors) {
      em_.line(!first);
      first = false;
      node(n);
    }
    closeBlock("}");
  }

  void condition(const ast::Condition& condition) {
    for (std::size_t i = 0; i < condition.literals.size(); ++i) {
      const ast::Literal& literal = condition.literals[i];
      if (i > 0) {
        em_.punct(",");
        em_.space();
      }
      if (literal.negated())
        em_.token("!", {literal.span().file, literal.span().begin, literal.span().begin + 1});
      ident(literal.flag);
    }
  }

  void clause(const ast::Clause& c) {
    em_.token(clauseKeyword(c.kind), c.keyword());
    em_.punct(":");
    em_.space();
    switch (c.kind) {
      case ast::ClauseKind::Initial:
      case ast::ClauseKind::During:
      case ast::ClauseKind::Final:
        condition(c.condition());
        break;
      case ast::ClauseKind::TurnOn:
      case ast::ClauseKind::TurnOff:
      case ast::ClauseKind::Macros:  // its names are kept in `flags`
        for (std::size_t i = 0; i < c.flags().size(); ++i) {
          if (i > 0) {
            em_.punct(",");
            em_.space();
          }
          ident(c.flags()[i]);
        }
        break;
      case ast::ClauseKind::MaxRetries:
      case ast::ClauseKind::MaxReplans:
      case ast::ClauseKind::Timeout:
        value(c.value());
        break;
      case ast::ClauseKind::Concurrency:
        em_.token(c.concurrencyAny ? "any" : "all", c.valueSpan());
        break;
      case ast::ClauseKind::Replan:
        em_.token("off", c.valueSpan());
        break;
    }
    em_.punct(";");
  }

  void argument(const ast::Argument& a) {
    ident(a.name);
    em_.punct(":");
    em_.space();
    value(a.value);
  }

  void arguments(ast::List<ast::Argument> args, bool oneLine) {
    list("(", ")", args.size(), oneLine, false, [&](std::size_t i) { argument(args[i]); });
  }

  void call(const ast::Call& c) {
    ident(c.operation);
    auto items = [&](Printer& p) { p.arguments(c.arguments, true); };
    // Room for the ` {` or `;` that follows.
    bool oneLine = flat_ || (!hasComment(c.span()) && fits(flatWidth(items) + 2));
    arguments(c.arguments, oneLine);
  }

  void leafHead(const ast::Node& n) {
    em_.token(ast::keyword(n.kind), n.keyword());
    em_.space();
    if (n.label()) {
      ident(*n.label());
      em_.punct(":");
      em_.space();
    }
    call(n.call());
  }

  void leaf(const ast::Node& n) {
    std::size_t start = em_.column();
    bool commentInBody = n.hasBody && hasComment(n.call().span().end, n.span.end);
    leafHead(n);
    if (n.clauses.empty() && !commentInBody) {
      if (n.hasBody) {
        em_.skip("{");
        em_.skip("}");
      }
      em_.punct(";");
      return;
    }
    auto oneLineText = [&](Printer& p) {
      p.leafHead(n);
      p.leafBodyOnOneLine(n);
    };
    bool oneLine = flat_ || (!hasComment(n.span) && start + flatWidth(oneLineText) <= kLineWidth);
    if (oneLine) {
      leafBodyOnOneLine(n);
    } else {
      em_.space();
      body(n.clauses, {}, n.span);
    }
  }

  void leafBodyOnOneLine(const ast::Node& n) {
    em_.space();
    em_.punct("{");
    for (const ast::Clause& c : n.clauses) {
      em_.space();
      clause(c);
    }
    em_.space();
    em_.punct("}");
  }

  void node(const ast::Node& n) {
    if (ast::isLeaf(n.kind)) {
      leaf(n);
      return;
    }
    em_.token(ast::keyword(n.kind), n.keyword());
    if (n.label()) {
      em_.space();
      ident(*n.label());
    }
    em_.space();
    body(n.clauses, n.successors(), n.span);
  }

  // --- worlds

  void assignments(ast::List<ast::SensorAssignment> list) {
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (i > 0) {
        em_.punct(",");
        em_.space();
      }
      ident(list[i].flag);
      em_.space();
      em_.punct("=");
      em_.space();
      em_.token(list[i].value ? "true" : "false", list[i].valueSpan);
    }
  }

  void outcome(const ast::Outcome& o) {
    em_.token(o.ok ? "ok" : "fail", o.word);
    if (o.after) {
      em_.space();
      em_.punct("after");
      em_.space();
      value(*o.after);
    }
    if (o.probability) {
      em_.space();
      em_.punct("@");
      em_.space();
      value(*o.probability);
    }
  }

  void worldItem(const ast::OperationRule& rule) {
    ident(rule.operation);
    if (rule.hasArguments) {
      auto items = [&](Printer& p) { p.arguments(rule.arguments, true); };
      bool oneLine = flat_ || (!hasComment(rule.span) && fits(flatWidth(items)));
      arguments(rule.arguments, oneLine);
    } else {
      em_.skip("(");
      em_.skip(")");
    }
    em_.space();
    em_.punct("->");
    em_.space();
    for (std::size_t i = 0; i < rule.sequence.size(); ++i) {
      if (i > 0) {
        em_.punct(",");
        em_.space();
      }
      const ast::OutcomeChoice& choice = rule.sequence[i];
      for (std::size_t j = 0; j < choice.alternatives.size(); ++j) {
        if (j > 0) {
          em_.space();
          em_.punct("|");
          em_.space();
        }
        outcome(choice.alternatives[j]);
      }
    }
    em_.punct(";");
  }

  void worldItem(const ast::InitRule& rule) {
    em_.token("init", rule.keyword);
    em_.punct(":");
    em_.space();
    assignments(rule.assignments);
    em_.punct(";");
  }

  void worldItem(const ast::TimedRule& rule) {
    em_.token(rule.relative ? "on" : "at", rule.keyword);
    em_.space();
    if (rule.relative && rule.operation) {
      ident(*rule.operation);
      em_.space();
      em_.punct("+");
      em_.space();
    }
    value(rule.time);
    em_.punct(":");
    em_.space();
    assignments(rule.assignments);
    em_.punct(";");
  }

  void print(const ast::World& world) {
    em_.token("world", world.keyword);
    em_.space();
    ident(world.name);
    em_.space();
    em_.punct("{");
    if (world.items.empty() && !hasComment(em_.cursor(), world.span.end)) {
      em_.punct("}");
      return;
    }
    em_.indent();
    for (std::size_t i = 0; i < world.items.size(); ++i) {
      em_.line(i > 0);
      std::visit([this](const auto& item) { worldItem(item); }, world.items[i]);
    }
    closeBlock("}");
  }

  std::string_view source_;
  const std::vector<ast::Comment>& comments_;
  Emitter em_;
  bool flat_;  // measuring: everything on one line
};

}  // namespace

std::string formatFile(const ast::File& file, const SourceManager& sources) {
  std::string_view source =
      file.file == kNoFile ? std::string_view{} : std::string_view(sources.file(file.file).text);
  Printer printer(source, file.comments, false);
  return printer.file(file);
}

std::optional<std::string> formatSource(const SourceManager& sources, FileId file,
                                        Diagnostics& diags) {
  std::size_t errorsBefore = diags.errorCount();
  ast::File tree = grammar::parse(sources, file, diags);
  if (diags.errorCount() > errorsBefore) return std::nullopt;
  return formatFile(tree, sources);
}

}  // namespace marie::format
