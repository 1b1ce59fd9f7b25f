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

#include <cassert>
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
      // Most lists of a tree have one to four items: copied inline.
      switch (count) {
        case 1:
          std::memcpy(static_cast<void*>(out), first, sizeof(T));
          break;
        case 2:
          std::memcpy(static_cast<void*>(out), first, 2 * sizeof(T));
          break;
        case 3:
          std::memcpy(static_cast<void*>(out), first, 3 * sizeof(T));
          break;
        case 4:
          std::memcpy(static_cast<void*>(out), first, 4 * sizeof(T));
          break;
        default:
          std::memcpy(static_cast<void*>(out), first, count * sizeof(T));
      }
    } else {
      for (std::size_t i = 0; i < count; ++i) new (out + i) T(first[i]);
    }
    return List<T>(out, count);
  }
  template <typename T>
  List<T> copy(const std::vector<T>& items) {
    return copy(items.data(), items.size());
  }
  // `head`, then the items just after it: the list's data follows a copy of
  // `head`, even when there are no items.
  template <typename Head, typename T>
  List<T> copyAfter(const Head& head, const T* first, std::size_t count) {
    static_assert(std::is_trivially_copyable_v<Head> && std::is_trivially_copyable_v<T>);
    static_assert(sizeof(Head) % alignof(T) == 0 && alignof(Head) >= alignof(T));
    auto* out =
        static_cast<unsigned char*>(allocate(sizeof(Head) + count * sizeof(T), alignof(Head)));
    std::memcpy(out, static_cast<const void*>(&head), sizeof(Head));
    if (count != 0)
      std::memcpy(out + sizeof(Head), static_cast<const void*>(first), count * sizeof(T));
    return List<T>(reinterpret_cast<const T*>(out + sizeof(Head)), count);
  }
  std::string_view copy(std::string_view text) {
    if (text.empty()) return {};
    char* out = static_cast<char*>(allocate(text.size(), 1));
    text.copy(out, text.size());
    return std::string_view(out, text.size());
  }
  // Bytes taken from the system, for measurements.
  std::size_t reserved() const { return reserved_; }
  // Gives back the pages of the last block past what it holds, once the
  // tree is built: a large block's first touch made its huge page resident
  // whole. More lists may still be added; their pages come back zeroed.
  void releaseUnusedTail();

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

  // One block of memory: in huge pages when large (grammar/ast.cpp).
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
    std::size_t size() const { return size_; }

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

// A pointer kept as bytes, so that a record holding one aligns on four and
// has no padding around its spans.
template <typename T>
class PackedPointer {
 public:
  PackedPointer() = default;
  PackedPointer(const T* pointer) { std::memcpy(bytes_, &pointer, sizeof pointer); }
  const T* get() const {
    const T* out;
    std::memcpy(&out, bytes_, sizeof out);
    return out;
  }

 private:
  unsigned char bytes_[sizeof(const T*)] = {};
};

// A name as written. Twenty bytes: the text is the source between the span's
// ends, so only where it starts is kept.
struct Ident {
  Ident() = default;
  // `text` is the source text of `span`.
  Ident(std::string_view text, Span span) : span(span), data_(text.data()) {
    assert(text.size() == span.end - span.begin);
  }

  std::string_view text() const { return std::string_view(data_.get(), span.end - span.begin); }

  Span span;

 private:
  PackedPointer<char> data_;
};

// `!flag` or `flag`.
struct Literal {
  Literal() = default;
  // `span` covers the `!` when there is one.
  Literal(Ident flag, bool negated, Span span)
      : flag(flag), bang_(negated ? flag.span.begin - span.begin : 0) {}

  Ident flag;

  bool negated() const { return bang_ != 0; }
  // The `!` to the flag's end.
  Span span() const { return Span{flag.span.file, flag.span.begin - bang_, flag.span.end}; }

 private:
  std::uint32_t bang_ = 0;  // bytes from the `!` to the flag; 0 without a `!`
};

// A conjunction of literals.
struct Condition {
  List<Literal> literals;

  // First literal to last; invalid when there are none.
  Span span() const {
    if (literals.empty()) return Span{};
    return Span{literals.front().span().file, literals.front().span().begin,
                literals.back().span().end};
  }
};

// A literal value in an argument, a default or a world rule.
// Twenty-eight bytes, aligned on four: the integer, the number and the text's
// pointer share eight bytes (a kind has one of them); a quantity, which has a
// magnitude and a unit, keeps both in the arena.
struct Value {
  enum class Kind : std::uint8_t { Bool, Int, Number, String, Quantity, Name };
  Kind kind = Kind::Int;
  bool boolean = false;
  Span span;  // the whole literal, unit included

  // Int; 0 for the other kinds.
  std::int64_t integer() const { return kind == Kind::Int ? load<std::int64_t>() : 0; }
  // Number, and the magnitude of a Quantity; an Int as a double; 0 otherwise.
  double number() const {
    if (kind == Kind::Int) return static_cast<double>(load<std::int64_t>());
    if (kind == Kind::Number) return load<double>();
    if (kind == Kind::Quantity) return quantity()->magnitude();
    return 0;
  }
  // String (unescaped), Name (an enum value), Quantity (the unit); empty otherwise.
  std::string_view text() const {
    if (kind == Kind::String || kind == Kind::Name)
      return std::string_view(load<const char*>(), size_);
    if (kind == Kind::Quantity) return std::string_view(quantity()->unit.get(), size_);
    return {};
  }

  // For an Int.
  void setInteger(std::int64_t value) { store(value); }
  // For a Number.
  void setNumber(double value) {
    assert(kind != Kind::Quantity);
    store(value);
  }
  // For a String or a Name.
  void setText(std::string_view text) {
    assert(kind != Kind::Quantity);
    store(text.data());
    size_ = static_cast<std::uint32_t>(text.size());
  }
  // For a Quantity: its magnitude and unit, kept in `arena`.
  void setQuantity(Arena& arena, double magnitude, std::string_view unit) {
    QuantityRecord record;
    std::memcpy(record.magnitude_, &magnitude, sizeof magnitude);
    record.unit = unit.data();
    store(arena.copy(&record, 1).data());
    size_ = static_cast<std::uint32_t>(unit.size());
  }

  // Quantity only: the unit, which ends the literal; invalid otherwise.
  Span unitSpan() const {
    if (kind != Kind::Quantity) return Span{};
    return Span{span.file, span.end - size_, span.end};
  }

 private:
  struct QuantityRecord {
    unsigned char magnitude_[8] = {};
    PackedPointer<char> unit;
    double magnitude() const {
      double out;
      std::memcpy(&out, magnitude_, sizeof out);
      return out;
    }
  };
  const QuantityRecord* quantity() const { return load<const QuantityRecord*>(); }
  template <typename T>
  T load() const {
    T out;
    std::memcpy(static_cast<void*>(&out), slot_, sizeof out);
    return out;
  }
  template <typename T>
  void store(const T& item) {
    static_assert(sizeof(T) == sizeof slot_);
    std::memcpy(slot_, static_cast<const void*>(&item), sizeof item);
  }

  unsigned char slot_[8] = {};  // the integer, the number, the text or the quantity, by kind
  std::uint32_t size_ = 0;      // the text's or the unit's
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

// The keyword that writes a clause of this kind.
inline std::string_view keyword(ClauseKind kind) {
  switch (kind) {
    case ClauseKind::Initial:
      return "initial";
    case ClauseKind::During:
      return "during";
    case ClauseKind::Final:
      return "final";
    case ClauseKind::TurnOn:
      return "turn_on";
    case ClauseKind::TurnOff:
      return "turn_off";
    case ClauseKind::MaxRetries:
      return "max_retries";
    case ClauseKind::Concurrency:
      return "concurrency";
    case ClauseKind::MaxReplans:
      return "max_replans";
    case ClauseKind::Timeout:
      return "timeout";
    case ClauseKind::Replan:
      return "replan";
    case ClauseKind::Macros:
      return "macros";
  }
  return "initial";
}

// Twenty-eight bytes: a clause has a condition, a list of names or a value,
// by its kind, and these share their bytes.
struct Clause {
  ClauseKind kind = ClauseKind::Initial;
  bool concurrencyAny = false;  // Concurrency: `any` (true) or `all`
  Span span;                    // keyword to `;`

  // The clause's keyword, e.g. `initial`, which begins its span.
  Span keyword() const {
    return Span{span.file, span.begin,
                span.begin + static_cast<std::uint32_t>(ast::keyword(kind).size())};
  }
  // Initial, During, Final; empty for the other kinds.
  Condition condition() const {
    return hasCondition() ? Condition{load<List<Literal>>()} : Condition{};
  }
  // TurnOn, TurnOff; Macros: the macro names (macroNames()); empty for the other kinds.
  List<Ident> flags() const { return hasFlags() ? load<List<Ident>>() : List<Ident>{}; }
  // MaxRetries, MaxReplans (Int), Timeout (Quantity), Concurrency (the
  // `all`/`any` word as a Name), Replan (`off`); kNoValue for the other
  // kinds. In the arena, since most clauses have none.
  const Value& value() const {
    const Value* out = hasFlags() || hasCondition() ? nullptr : load<PackedPointer<Value>>().get();
    return out != nullptr ? *out : kNoValue;
  }

  // Concurrency: the `all`/`any` word; Replan: the `off` word.
  Span valueSpan() const { return value().span; }
  // Macros: the names listed.
  List<Ident> macroNames() const { return flags(); }

  // What the clause holds; each is kept only for the kinds that have it.
  void setCondition(Condition literals) {
    if (hasCondition()) store(literals.literals);
  }
  void setFlags(List<Ident> names) {
    if (hasFlags()) store(names);
  }
  void setValue(const Value* given) {
    if (!hasFlags() && !hasCondition()) store(PackedPointer<Value>(given));
  }

 private:
  bool hasCondition() const {
    return kind == ClauseKind::Initial || kind == ClauseKind::During || kind == ClauseKind::Final;
  }
  bool hasFlags() const {
    return kind == ClauseKind::TurnOn || kind == ClauseKind::TurnOff || kind == ClauseKind::Macros;
  }
  template <typename T>
  T load() const {
    static_assert(sizeof(T) <= sizeof payload_ && std::is_trivially_copyable_v<T>);
    T out;
    std::memcpy(static_cast<void*>(&out), payload_, sizeof out);
    return out;
  }
  template <typename T>
  void store(const T& item) {
    static_assert(sizeof(T) <= sizeof payload_ && std::is_trivially_copyable_v<T>);
    std::memcpy(payload_, static_cast<const void*>(&item), sizeof item);
  }

  unsigned char payload_[12] = {};  // List<Literal>, List<Ident> or PackedPointer<Value>
};

struct Argument {
  Ident name;
  Value value;
};

struct Call {
  Ident operation;
  List<Argument> arguments;
  std::uint32_t end = 0;  // after the `)`

  // The operation's name to the `)`.
  Span span() const { return Span{operation.span.file, operation.span.begin, end}; }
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

// Sixty-four bytes: a leaf's call and a composite's successors share theirs.
// A composite keeps its label beside its successors; a leaf's label is in
// the arena just before its clauses.
struct Node {
  NodeKind kind = NodeKind::And;
  bool hasBody = false;  // leaves: `{ ... }` rather than `;`

 private:
  bool hasLabel_ = false;  // here, in what would be padding

 public:
  List<Clause> clauses;
  Span span;  // keyword to the closing `}` or `;`

  // `and`, `or`, `action`, `simple`, `elementary`, which begins the span.
  Span keyword() const {
    return Span{span.file, span.begin,
                span.begin + static_cast<std::uint32_t>(ast::keyword(kind).size())};
  }
  // Leaves only; an empty call for a composite.
  const Call& call() const;
  // Composites only; empty for a leaf.
  List<Node> successors() const {
    return isLeaf(kind) ? List<Node>{} : payload_.composite.successors;
  }
  // Composites: `and go {`; leaves: `simple go: op()`. Null when the node has
  // none (most have none). A composite's points into the node itself.
  const Ident* label() const {
    if (!hasLabel_) return nullptr;
    if (!isLeaf(kind)) return &payload_.composite.label;
    return reinterpret_cast<const Ident*>(clauses.data()) - 1;
  }

  // Each is kept only for the kinds that have it.
  void setCall(const Call& call) {
    if (isLeaf(kind)) payload_.call = call;
  }
  void setSuccessors(List<Node> successors) {
    if (!isLeaf(kind)) payload_.composite.successors = successors;
  }
  // The clauses and the label (or null), copied into `arena`.
  void setClauses(Arena& arena, const Clause* first, std::size_t count, const Ident* label) {
    hasLabel_ = label != nullptr;
    if (label == nullptr) {
      if (!isLeaf(kind)) payload_.composite.label = Ident{};
      clauses = arena.copy(first, count);
    } else if (isLeaf(kind)) {
      clauses = arena.copyAfter(*label, first, count);
    } else {
      payload_.composite.label = *label;
      clauses = arena.copy(first, count);
    }
  }

 private:
  struct Composite {
    List<Node> successors;
    Ident label;
  };
  union Payload {
    Payload() : call() {}
    Call call;
    Composite composite;
  } payload_;
};

// What a composite's call() is.
inline constexpr Call kNoCall{};

inline const Call& Node::call() const {
  return isLeaf(kind) ? payload_.call : kNoCall;
}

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
  // Records of the trees, counted as the parser builds them, so that the
  // checker sizes its vectors to them without a walk of the whole tree.
  struct Counts {
    std::size_t nodes = 0;      // in successor lists: every node but the roots
    std::size_t literals = 0;   // in conditions and turn lists
    std::size_t arguments = 0;  // of calls, as written
  } counts;
};

}  // namespace marie::ast
