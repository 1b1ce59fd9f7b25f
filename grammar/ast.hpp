// The syntax tree of one source file (.plan, .macro or .world), as written:
// names are unresolved and every piece keeps its span. Produced by
// grammar::parse, consumed by the compiler, the formatter and the LSP.
//
// The tree lives in its File's arena: every list (successors, clauses,
// literals, arguments, ...) is one contiguous array there, and every name is
// a view of the source text, so that parsing allocates per block of memory,
// not per token. Names and comments view the SourceManager's text and string
// literals with escapes view the arena: a tree is valid while its File and
// the SourceManager it was parsed from live.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "diagnostics/source.hpp"

namespace marie::ast {

// A read-only array of the tree, in its File's arena. Twelve bytes, aligned
// on four, so that a record holding lists and spans has no padding: the
// pointer is kept as bytes.
template <typename T>
class List {
 public:
  List() = default;
  List(const T* data, std::size_t size) : size_(static_cast<std::uint32_t>(size)) {
    std::memcpy(data_, &data, sizeof data);
  }

  const T* begin() const { return data(); }
  const T* end() const { return data() + size_; }
  const T* data() const {
    const T* out;
    std::memcpy(&out, data_, sizeof out);
    return out;
  }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T& operator[](std::size_t i) const { return data()[i]; }
  const T& at(std::size_t i) const {
    if (i >= size_) throw std::out_of_range("ast::List::at");
    return data()[i];
  }
  const T& front() const { return data()[0]; }
  const T& back() const { return data()[size_ - 1]; }

 private:
  unsigned char data_[sizeof(const T*)] = {};
  std::uint32_t size_ = 0;
};

// Memory for a tree's lists and unescaped strings, taken from blocks that are
// freed together. Only trivially destructible types are stored: nothing in the
// tree owns anything.
class Arena {
 public:
  Arena() = default;
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;
  Arena(Arena&&) = default;
  Arena& operator=(Arena&&) = default;

  template <typename T>
  List<T> copy(const T* first, std::size_t count) {
    static_assert(std::is_trivially_destructible_v<T>, "the arena runs no destructors");
    if (count == 0) return {};
    T* out = static_cast<T*>(allocate(count * sizeof(T), alignof(T)));
    if constexpr (std::is_trivially_copyable_v<T>) {
      std::memcpy(static_cast<void*>(out), first, count * sizeof(T));
    } else {
      for (std::size_t i = 0; i < count; ++i) new (out + i) T(first[i]);
    }
    return List<T>(out, count);
  }
  template <typename T>
  List<T> copy(const std::vector<T>& items) {
    return copy(items.data(), items.size());
  }
  std::string_view copy(std::string_view text) {
    if (text.empty()) return {};
    char* out = static_cast<char*>(allocate(text.size(), 1));
    text.copy(out, text.size());
    return std::string_view(out, text.size());
  }
  // Bytes taken from the system, for measurements.
  std::size_t reserved() const { return reserved_; }

 private:
  // `align` is a power of two. The common case, room in the current block, is inline.
  void* allocate(std::size_t bytes, std::size_t align) {
    auto address = reinterpret_cast<std::uintptr_t>(next_);
    auto pad = static_cast<std::size_t>((~address + 1) & (align - 1));
    if (next_ == nullptr || bytes + pad > left_) return allocateInNewBlock(bytes, align);
    void* out = next_ + pad;
    next_ += pad + bytes;
    left_ -= pad + bytes;
    return out;
  }
  void* allocateInNewBlock(std::size_t bytes, std::size_t align);

  // One block of memory: from the heap when small, mapped on its own when
  // large (grammar/ast.cpp).
  class Block {
   public:
    explicit Block(std::size_t size);
    Block(Block&& other) noexcept
        : data_(std::exchange(other.data_, nullptr)), size_(other.size_) {}
    Block& operator=(Block&&) = delete;
    Block(const Block&) = delete;
    Block& operator=(const Block&) = delete;
    ~Block();
    std::byte* data() const { return data_; }

   private:
    std::byte* data_ = nullptr;
    std::size_t size_ = 0;
  };

  std::vector<Block> blocks_;
  std::byte* next_ = nullptr;
  std::size_t left_ = 0;
  std::size_t lastBlock_ = 0;
  std::size_t reserved_ = 0;
};

struct Ident {
  std::string_view text;
  Span span;
};

// `!flag` or `flag`. `span` covers the `!` when there is one.
struct Literal {
  Ident flag;
  bool negated = false;
  Span span;
};

// A conjunction of literals.
struct Condition {
  List<Literal> literals;

  // First literal to last; invalid when there are none.
  Span span() const {
    if (literals.empty()) return Span{};
    return Span{literals.front().span.file, literals.front().span.begin, literals.back().span.end};
  }
};

// A literal value in an argument, a default or a world rule.
struct Value {
  enum class Kind : std::uint8_t { Bool, Int, Number, String, Quantity, Name };
  Kind kind = Kind::Int;
  bool boolean = false;
  Span span;                 // the whole literal, unit included
  std::int64_t integer = 0;  // Int
  double number = 0;         // Number, and the magnitude of a Quantity
  std::string_view text;     // String (unescaped), Name (an enum value), Quantity (the unit)

  // Quantity only: the unit, which ends the literal; invalid otherwise.
  Span unitSpan() const {
    if (kind != Kind::Quantity) return Span{};
    return Span{span.file, span.end - static_cast<std::uint32_t>(text.size()), span.end};
  }
};

// What a clause without a value points at.
inline constexpr Value kNoValue{};

enum class ClauseKind : std::uint8_t {
  Initial,
  During,
  Final,
  TurnOn,
  TurnOff,
  MaxRetries,
  Concurrency,
  MaxReplans,
  Timeout,
  Replan,  // `replan: off;`, the only value
  Macros,
};

struct Clause {
  ClauseKind kind = ClauseKind::Initial;
  bool concurrencyAny = false;  // Concurrency: `any` (true) or `all`
  Span keyword;                 // the clause's keyword, e.g. `initial`
  Span span;                    // keyword to `;`
  Condition condition;          // Initial, During, Final
  List<Ident> flags;            // TurnOn, TurnOff; Macros: the macro names (macroNames())
  // MaxRetries, MaxReplans (Int), Timeout (Quantity), Concurrency (the
  // `all`/`any` word as a Name); kNoValue for the other kinds. In the arena,
  // since most clauses have none.
  const Value* value = &kNoValue;

  // Concurrency: the `all`/`any` word; Replan: the `off` word.
  Span valueSpan() const { return value->span; }
  // Macros: the names listed.
  List<Ident> macroNames() const { return flags; }
};

struct Argument {
  Ident name;
  Value value;
};

struct Call {
  Ident operation;
  List<Argument> arguments;
  Span span;  // name to `)`
};

enum class NodeKind : std::uint8_t { And, Or, Action, Simple, Elementary };

// The keyword that writes a node of this kind.
inline std::string_view keyword(NodeKind kind) {
  switch (kind) {
    case NodeKind::And:
      return "and";
    case NodeKind::Or:
      return "or";
    case NodeKind::Action:
      return "action";
    case NodeKind::Simple:
      return "simple";
    case NodeKind::Elementary:
      return "elementary";
  }
  return "and";
}

inline bool isLeaf(NodeKind kind) {
  return kind == NodeKind::Simple || kind == NodeKind::Elementary;
}

struct Node {
  NodeKind kind = NodeKind::And;
  bool hasBody = false;  // leaves: `{ ... }` rather than `;`
  Span keyword;          // `and`, `or`, `action`, `simple`, `elementary`
  // Composites: `and go {`; leaves: `simple go: op()`. Null when the node has
  // none (most have none), else in the arena.
  const Ident* label = nullptr;
  Call call;  // leaves only
  List<Clause> clauses;
  List<Node> successors;  // composites only
  Span span;              // keyword to the closing `}` or `;`
};

struct Import {
  std::string_view path;  // unescaped
  Span keyword;
  Span pathSpan;  // the string literal, quotes included
  Span span;
};

struct FlagDeclaration {
  Ident name;
  bool initial = false;
  std::optional<Span> initialSpan;  // the `true`/`false` after `=`
};

// `flags { ... }` or `sensors { ... }`.
struct FlagBlock {
  bool sensors = false;
  Span keyword;
  List<FlagDeclaration> flags;
  Span span;
};

struct EnumDeclaration {
  Span keyword;
  Ident name;
  List<Ident> values;
  Span span;
};

struct Parameter {
  Ident name;
  Ident type;
  std::optional<Value> defaultValue;
};

struct OperationDeclaration {
  Span keyword;
  Ident name;
  List<Parameter> parameters;
  Span span;
};

// `mission NAME { ... }` or `macro NAME { ... }`: an `and` node named NAME.
struct Tree {
  bool isMission = false;
  Span keyword;
  Ident name;
  List<Clause> clauses;
  List<Node> successors;
  Span span;
};

// --- Scripted worlds (`.world` files)

// `ok after 3 s @ 0.7`
struct Outcome {
  bool ok = true;
  Span word;                         // `ok` or `fail`
  std::optional<Value> after;        // a duration
  std::optional<Value> probability;  // a number in [0, 1]
  Span span;
};

// One call's outcome: alternatives separated by `|`.
struct OutcomeChoice {
  List<Outcome> alternatives;
  Span span;
};

// `plan_path(target: p2) -> fail, ok;`
struct OperationRule {
  Ident operation;
  bool hasArguments =
      false;  // `op(a: v)`: matches calls with these arguments; `op` and `op()` match every call
  List<Argument> arguments;
  List<OutcomeChoice> sequence;  // the n-th call takes the n-th; the last repeats
  Span span;
};

// `obstacle = true` in `init:`, `at` and `on`.
struct SensorAssignment {
  Ident flag;
  bool value = false;
  Span valueSpan;
};

// `init: obstacle = false, door_open = true;`
struct InitRule {
  Span keyword;
  List<SensorAssignment> assignments;
  Span span;
};

// `at 2 s: obstacle = true;` or `on drive_path + 1 s: obstacle = true;`
struct TimedRule {
  bool relative = false;  // `on OP + DURATION` when true, `at DURATION` otherwise
  Span keyword;
  std::optional<Ident> operation;  // relative only
  Value time;                      // a duration
  List<SensorAssignment> assignments;
  Span span;
};

using WorldItem = std::variant<InitRule, OperationRule, TimedRule>;

struct World {
  Span keyword;
  Ident name;
  List<WorldItem> items;
  Span span;
};

using Declaration =
    std::variant<Import, FlagBlock, EnumDeclaration, OperationDeclaration, Tree, World>;

// A comment as written, kept for the formatter and the LSP.
struct Comment {
  bool block = false;     // `/* */` rather than `//`
  std::string_view text;  // including the delimiters
  Span span;
};

struct File {
  FileId file = kNoFile;
  std::vector<Declaration> declarations;
  std::vector<Comment> comments;  // in source order
  Arena arena;                    // every list of the declarations
  // The errors the parser reported: syntax errors, which it recovers from
  // (`declarations` holds what parsed), and those it reports as it goes
  // (clause order, duplicate clauses, integers out of range). And whether it
  // read the file to its end: not when the text is refused before parsing
  // (not UTF-8, a NUL byte, too large) or after too many errors.
  std::uint32_t syntaxErrors = 0;
  bool complete = true;
};

}  // namespace marie::ast
