// The PEGTL grammar of MARIE sources (.plan, .macro and .world files): one
// empty struct per production, named and ordered like docs/reference.md sections 1-3 and
// docs/worlds.md. Actions and error messages live in parse.cpp; this header is the grammar alone.
#pragma once

#include <array>
#include <bit>
#include <cassert>
#include <cstdint>
#include <cstring>
#include <string_view>

#include <tao/pegtl.hpp>
#include <tao/pegtl/contrib/analyze_traits.hpp>  // for the custom rules

namespace marie::grammar {

namespace peg = tao::pegtl;

// ---------------------------------------------------------------------------
// 1. Files: whitespace, comments, identifiers, reserved words, literals

// The reserved words of docs/reference.md section 1.
inline constexpr std::string_view kReservedWords[] = {
    "import",  "flags", "sensors", "enum",     "operation",   "mission",     "macro",
    "world",   "and",   "or",      "action",   "simple",      "elementary",  "initial",
    "during",  "final", "turn_on", "turn_off", "max_retries", "concurrency", "max_replans",
    "timeout", "true",  "false",   "init",     "at",          "on",          "after"};

// Bit n of kReservedLengths[c] is set when a reserved word of n letters
// begins with c: most names fail this test, and are compared with none.
inline constexpr std::array<std::uint32_t, 256> kReservedLengths = [] {
  std::array<std::uint32_t, 256> table{};
  for (std::string_view w : kReservedWords)
    table[static_cast<unsigned char>(w[0])] |= std::uint32_t{1} << w.size();
  return table;
}();

// False for most words that are not reserved, true for every reserved word:
// one lookup by the first letter and a test of the length's bit, inline. (A
// word of 32 letters or more is tested as if it were 32 shorter: it is then
// compared, and found not reserved.)
inline bool mayBeReservedWord(std::string_view w) {
  if (w.empty()) return false;
  return ((kReservedLengths[static_cast<unsigned char>(w[0])] >> (w.size() % 32)) & 1u) != 0;
}

// True for the reserved words, given a word that mayBeReservedWord let
// through (rare): compared a byte at a time, without a call, so that the scan
// of a name it is inlined in saves and restores no registers.
[[gnu::always_inline]] inline bool isReservedWordOfList(std::string_view w) {
  for (std::string_view reserved : kReservedWords) {
    if (reserved.size() != w.size()) continue;
    std::size_t i = 0;
    while (i != w.size() && reserved[i] == w[i]) ++i;
    if (i == w.size()) return true;
  }
  return false;
}
[[gnu::always_inline]] inline bool isReservedWord(std::string_view w) {
  return mayBeReservedWord(w) && isReservedWordOfList(w);
}

// Marks a rule that is one whole token. The parser's control records where
// the last token began and ended: a syntax error is reported just after it.
struct token_tag {};
template <typename Rule>
struct token : Rule, token_tag {};

// Error recovery (docs/reference.md, "Syntax errors"). Inside `resync<Item,
// Closer>`, a syntax error in Item is reported and the parser skips to the
// next `;`, `}` or keyword that starts a clause, a node or a declaration,
// then goes on; text that is no Item at all is reported with Closer's
// message and skipped the same way. A `block_close` that meets the end of
// the file or a declaration keyword closes its block after one error, with a
// note at the `{` it closes. The parser's control gives both their behaviour.
struct resync_tag {};
template <typename Item, typename Closer>
struct resync : Item, resync_tag {
  using closer = Closer;  // whose message a stray text gets
};
struct block_close_tag {};
template <typename Rule>
struct block_close : Rule, block_close_tag {};

// One table lookup per byte for the character classes of the tokens.
namespace chars {
// kSpaceStart: a blank, or the `/` that may begin a comment; what follows a
// token needs ws::skip only when its first byte has it.
inline constexpr std::uint8_t kBlank = 1, kIdentifierStart = 2, kIdentifierChar = 4,
                              kSpaceStart = 8;
inline constexpr std::array<std::uint8_t, 256> kClass = [] {
  std::array<std::uint8_t, 256> table{};
  for (unsigned char c : {' ', '\t', '\n', '\r', '\f', '\v'}) table[c] = kBlank | kSpaceStart;
  table['/'] = kSpaceStart;
  for (int c = 0; c < 256; ++c) {
    bool letter = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    if (letter) table[c] = kIdentifierStart | kIdentifierChar;
    if (c >= '0' && c <= '9') table[c] = kIdentifierChar;
  }
  return table;
}();
inline bool is(char c, std::uint8_t kind) {
  return (kClass[static_cast<unsigned char>(c)] & kind) != 0;
}
}  // namespace chars

struct line_comment : peg::seq<peg::two<'/'>, peg::star<peg::not_one<'\n'>>> {};
struct block_comment_end : peg::until<peg::string<'*', '/'>> {};
struct block_comment : peg::if_must<peg::string<'/', '*'>, block_comment_end> {};
struct comment : peg::sor<line_comment, block_comment> {};
// Whitespace and comments between tokens; every token rule below consumes
// the whitespace that follows it. Blanks are skipped by the table; a comment
// is matched by `comment`, whose action keeps it.
struct ws {
  using rule_t = ws;
  using subs_t = peg::type_list<comment>;

  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::always_inline]] static bool match(ParseInput& in, States&&... st) {
    // Most tokens are followed by nothing or by one space: inline. The NUL
    // after the input (name_core) is neither.
    const char* p = in.current();
    if (*p == ' ') ++p;
    if (!chars::is(*p, chars::kSpaceStart)) {
      in.bump(static_cast<std::size_t>(p - in.current()));
      return true;
    }
    return skip<A, Action, Control>(in, st...);
  }

  template <peg::apply_mode A, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::noinline]] static bool skip(ParseInput& in, States&&... st) {
    // Blanks only: a comment hands over to skipWithComments, so that this
    // loop makes no call and saves no registers. It ends at the NUL after
    // the input (name_core), which is no blank.
    const char* p = in.current();
    const char* end = in.end();
    while (true) {
      const char c = *p;
      if (c == ' ') {
        ++p;
      } else if (c == '\n') {
        p = skipIndentation(p + 1, end);
        if (!chars::is(*p, chars::kSpaceStart)) break;  // most lines: a token begins
      } else if (chars::is(c, chars::kBlank)) {
        ++p;
      } else if (c == '/' && end - p >= 2 && (p[1] == '/' || p[1] == '*')) {
        in.bump(static_cast<std::size_t>(p - in.current()));
        return skipWithComments<A, Action, Control>(in, st...);
      } else {
        break;
      }
    }
    in.bump(static_cast<std::size_t>(p - in.current()));
    return true;
  }

  // Blanks and comments: comments are rare.
  template <peg::apply_mode A, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::noinline]] static bool skipWithComments(ParseInput& in, States&&... st) {
    const char* p = in.current();
    const char* end = in.end();
    while (p != end) {
      const char c = *p;
      if (c == ' ') {
        ++p;
      } else if (c == '\n') {
        p = skipIndentation(p + 1, end);
      } else if (chars::is(c, chars::kBlank)) {
        ++p;
      } else if (c == '/' && end - p >= 2 && (p[1] == '/' || p[1] == '*')) {
        in.bump(static_cast<std::size_t>(p - in.current()));
        if (!matchComment<A, Action, Control>(in, st...)) return true;
        p = in.current();
      } else {
        break;
      }
    }
    in.bump(static_cast<std::size_t>(p - in.current()));
    return true;
  }

  // The spaces that begin a line, eight bytes at a time: the first byte
  // that is no space ends them.
  static const char* skipIndentation(const char* p, const char* end) {
    while (end - p >= 8) {
      std::uint64_t word;
      std::memcpy(&word, p, sizeof word);
      word ^= 0x2020202020202020ull;  // a space becomes a zero byte
      if (word != 0) {
        if constexpr (std::endian::native == std::endian::little)
          return p + std::countr_zero(word) / 8;
        else
          return p + std::countl_zero(word) / 8;
      }
      p += 8;
    }
    while (p != end && *p == ' ') ++p;
    return p;
  }

  // Out of line: comments are rare, and the loop above stays small.
  template <peg::apply_mode A, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::noinline]] static bool matchComment(ParseInput& in, States&&... st) {
    return Control<comment>::template match<A, peg::rewind_mode::required, Action, Control>(in,
                                                                                            st...);
  }
};

// `[A-Za-z_][A-Za-z0-9_]*` that is not a reserved word.
struct name_core {
  using rule_t = name_core;
  using subs_t = peg::empty_list;

  // The input ends with a NUL byte (the parser's input is a std::string's
  // text, with no NUL in it): the scan stops there without comparing with
  // the end at every byte.
  template <typename ParseInput>
  [[gnu::always_inline]] static bool match(ParseInput& in) {
    const char* begin = in.current();
    assert(*in.end() == '\0');
    if (!isIdentifierStart(*begin)) return false;
    const char* p = begin + 1;
    while (isIdentifierChar(*p)) ++p;
    if (isReservedWord(std::string_view(begin, static_cast<std::size_t>(p - begin)))) return false;
    in.bump_in_this_line(static_cast<std::size_t>(p - begin));
    return true;
  }

  static bool isIdentifierStart(char c) { return chars::is(c, chars::kIdentifierStart); }
  static bool isIdentifierChar(char c) { return chars::is(c, chars::kIdentifierChar); }
};

// An ordered choice among rules that each begin with a known character (a
// keyword's first letter): only those whose character is next are tried,
// in order, so that a clause or a node costs one keyword match, not eleven.
template <char C, typename Rule>
struct starting_with {
  static constexpr char first = C;
  using rule = Rule;
};
template <typename... Branches>
struct first_char_sor {
  using rule_t = first_char_sor;
  using subs_t = peg::type_list<typename Branches::rule...>;

  // Inline: no branch begins with most characters it sees (a clause is
  // tried before each node of a body), and the branches' code saves registers.
  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::always_inline]] static bool match(ParseInput& in, States&&... st) {
    if (in.empty()) return false;
    const char c = *in.current();
    if (!((c == Branches::first) || ...)) return false;
    return matchBranches<A, Action, Control>(in, c, st...);
  }

  template <peg::apply_mode A, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  [[gnu::noinline]] static bool matchBranches(ParseInput& in, char c, States&&... st) {
    return ((c == Branches::first &&
             Control<typename Branches::rule>::template match<A, peg::rewind_mode::required, Action,
                                                              Control>(in, st...)) ||
            ...);
  }
};

// A token and the whitespace after it: `seq<token<Rule>, ws>`, with the
// common case of the whitespace (nothing or one space) inline.
template <typename Rule>
struct padded {
  using rule_t = padded;
  using subs_t = peg::type_list<token<Rule>, ws>;

  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  static bool match(ParseInput& in, States&&... st) {
    if (!Control<token<Rule>>::template match<A, M, Action, Control>(in, st...)) return false;
    return ws::match<A, M, Action, Control>(in, st...);
  }
};

// `TAO_PEGTL_KEYWORD`: the word, not followed by a letter, a digit or `_`;
// compared at once rather than a character at a time.
template <char... Cs>
struct keyword_core {
  using rule_t = keyword_core;
  using subs_t = peg::empty_list;

  template <typename ParseInput>
  static bool match(ParseInput& in) {
    static constexpr char kText[] = {Cs...};
    constexpr std::size_t n = sizeof...(Cs);
    const char* p = in.current();
    const char* end = in.end();
    if (static_cast<std::size_t>(end - p) < n || std::memcmp(p, kText, n) != 0) return false;
    if (chars::is(p[n], chars::kIdentifierChar)) return false;  // at the end, the NUL after it
    in.bump_in_this_line(n);
    return true;
  }
};
template <char C>
struct punct : padded<peg::one<C>> {};
struct arrow : padded<peg::string<'-', '>'>> {};
// A word that is a keyword only where it stands (`ok`, `all`, ...) or a reserved word.
template <typename Keyword>
struct word : padded<Keyword> {};
struct name : padded<name_core> {};

#define MARIE_KEYWORD(Name, Text) \
  struct Name : word<TAO_PEGTL_INTERNAL_STRING(::marie::grammar::keyword_core, Text)> {}

MARIE_KEYWORD(true_keyword, "true");
MARIE_KEYWORD(false_keyword, "false");

struct digits : peg::plus<peg::digit> {};
// `2`, `-2`, `0.4`, `1e3`: an integer unless it has a fraction or an exponent.
// `seq<opt<one<'-'>>, digits, opt<'.' digits>, opt<[eE] opt<[+-]> digits>>`,
// scanned in one loop.
struct number_core {
  using rule_t = number_core;
  using subs_t = peg::empty_list;

  template <typename ParseInput>
  static bool match(ParseInput& in) {
    // Like name_core, relies on the NUL after the input, which is no digit.
    const char* p = in.current();
    if (*p == '-') ++p;
    const char* q = skipDigits(p);
    if (q == p) return false;
    if (*q == '.') {
      const char* r = skipDigits(q + 1);
      if (r != q + 1) q = r;
    }
    if (*q == 'e' || *q == 'E') {
      const char* e = q + 1;
      if (*e == '+' || *e == '-') ++e;
      const char* r = skipDigits(e);
      if (r != e) q = r;
    }
    in.bump_in_this_line(static_cast<std::size_t>(q - in.current()));
    return true;
  }

  static const char* skipDigits(const char* p) {
    while (static_cast<unsigned>(*p - '0') <= 9) ++p;
    return p;
  }
};
struct number : padded<number_core> {};
struct integer_core : peg::seq<peg::opt<peg::one<'-'>>, digits,
                               peg::not_at<peg::sor<peg::one<'.'>, peg::identifier_other>>> {};
struct integer : padded<integer_core> {};
// The unit of a quantity, stored as written (`m`, `m/s`); the compiler knows the units.
struct unit_core : peg::seq<name_core, peg::opt<peg::one<'/'>, name_core>> {};
struct unit : padded<unit_core> {};

struct escape_code : peg::one<'"', '\\', 'n', 't'> {};
struct escape : peg::if_must<peg::one<'\\'>, escape_code> {};
struct string_char : peg::sor<escape, peg::not_one<'"', '\\', '\n', '\r'>> {};
struct string_body : peg::seq<peg::star<string_char>, peg::one<'"'>> {};
struct string_core : peg::if_must<peg::one<'"'>, string_body> {};

struct boolean_literal : peg::sor<true_keyword, false_keyword> {};
struct quantity : peg::seq<number, unit> {};  // `3 m`, `0.4 m/s`, `90 deg`
struct string_literal : padded<string_core> {};
struct bool_value : peg::seq<boolean_literal> {};
// A number, and a quantity when a unit follows: the number is read once.
struct value_unit : unit {};
// Looks ahead, consuming nothing: a unit can begin here (most numbers have none).
struct unit_ahead {
  using rule_t = unit_ahead;
  using subs_t = peg::empty_list;

  template <typename ParseInput>
  static bool match(ParseInput& in) {
    return !in.empty() && chars::is(*in.current(), chars::kIdentifierStart);
  }
};
struct numeric_value : peg::seq<number, peg::opt<unit_ahead, value_unit>> {};
struct string_value : peg::seq<string_literal> {};
struct name_value : peg::seq<name> {};  // an enum value
// `sor<bool_value, numeric_value, string_value, name_value>`, tried by the
// first character: only a name can begin like `true` or `false`.
struct value {
  using rule_t = value;
  using subs_t = peg::type_list<bool_value, numeric_value, string_value, name_value>;

  template <peg::apply_mode A, peg::rewind_mode M, template <typename...> class Action,
            template <typename...> class Control, typename ParseInput, typename... States>
  static bool match(ParseInput& in, States&&... st) {
    if (in.empty()) return false;
    const char c = *in.current();
    if (c == '"') return Control<string_value>::template match<A, M, Action, Control>(in, st...);
    if (c == '-' || (c >= '0' && c <= '9'))
      return Control<numeric_value>::template match<A, M, Action, Control>(in, st...);
    if ((c == 't' || c == 'f') &&
        Control<bool_value>::template match<A, peg::rewind_mode::required, Action, Control>(in,
                                                                                            st...))
      return true;
    return Control<name_value>::template match<A, M, Action, Control>(in, st...);
  }
};

// ---------------------------------------------------------------------------
// 2. Declarations

MARIE_KEYWORD(import_keyword, "import");
struct import_path : peg::seq<string_literal> {};
struct import_end : punct<';'> {};
struct import_declaration : peg::if_must<import_keyword, import_path, import_end> {};

MARIE_KEYWORD(flags_keyword, "flags");
MARIE_KEYWORD(sensors_keyword, "sensors");
struct flag_name : name {};
struct flag_equals : punct<'='> {};
struct flag_initial_value : peg::seq<boolean_literal> {};
struct flag_declaration
    : peg::seq<flag_name, peg::opt<peg::if_must<flag_equals, flag_initial_value>>> {};
struct flag_comma : punct<','> {};
struct flag_list
    : peg::seq<flag_declaration, peg::star<peg::if_must<flag_comma, flag_declaration>>> {};
struct flag_block_open : punct<'{'> {};
struct flag_block_close : block_close<punct<'}'>> {};
struct flag_block : peg::if_must<peg::sor<flags_keyword, sensors_keyword>, flag_block_open,
                                 peg::opt<flag_list>, flag_block_close> {};

MARIE_KEYWORD(enum_keyword, "enum");
struct enum_name : name {};
struct enum_open : punct<'{'> {};
struct enum_value : name {};
struct enum_comma : punct<','> {};
struct enum_values : peg::seq<enum_value, peg::star<peg::if_must<enum_comma, enum_value>>> {};
struct enum_close : block_close<punct<'}'>> {};
struct enum_declaration
    : peg::if_must<enum_keyword, enum_name, enum_open, peg::opt<enum_values>, enum_close> {};

MARIE_KEYWORD(operation_keyword, "operation");
struct operation_name : name {};
struct parameter_list_open : punct<'('> {};
struct parameter_name : name {};
struct parameter_colon : punct<':'> {};
struct parameter_type : name {};
struct parameter_equals : punct<'='> {};
struct parameter_default : peg::seq<value> {};
struct parameter : peg::seq<parameter_name, peg::must<parameter_colon, parameter_type>,
                            peg::opt<peg::if_must<parameter_equals, parameter_default>>> {};
struct parameter_comma : punct<','> {};
struct parameters : peg::seq<parameter, peg::star<peg::if_must<parameter_comma, parameter>>> {};
struct parameter_list_close : punct<')'> {};
struct operation_end : punct<';'> {};
struct operation_declaration
    : peg::if_must<operation_keyword, operation_name, parameter_list_open, peg::opt<parameters>,
                   parameter_list_close, operation_end> {};

// ---------------------------------------------------------------------------
// 3. Nodes: clauses, conditions, calls, leaves, composites, missions and macros

struct clause_colon : punct<':'> {};
struct clause_end : punct<';'> {};

// COND := LITERAL (',' LITERAL)*    LITERAL := '!'? FLAG
struct literal_bang : punct<'!'> {};
struct literal_flag : name {};
struct literal : peg::sor<peg::if_must<literal_bang, literal_flag>, literal_flag> {};
struct condition_comma : punct<','> {};
struct condition : peg::seq<literal, peg::star<peg::if_must<condition_comma, literal>>> {};

struct turn_flag : name {};
struct turn_comma : punct<','> {};
struct turn_list : peg::seq<turn_flag, peg::star<peg::if_must<turn_comma, turn_flag>>> {};

struct count_value : integer {};
MARIE_KEYWORD(all_word, "all");
MARIE_KEYWORD(any_word, "any");
struct concurrency_value : peg::sor<all_word, any_word> {};
// A bare number parses too: the checker reports the missing unit and offers it.
struct timeout_value : peg::seq<numeric_value> {};
// `replan: off;` and `macros: a, b;` bound the planner (docs/reference.md, "Planner bounds");
// `replan`, `macros` and `off` are keywords only here, not reserved words.
MARIE_KEYWORD(off_word, "off");
struct replan_value : peg::seq<off_word> {};
struct macro_list_name : name {};
struct macro_list_comma : punct<','> {};
struct macro_list
    : peg::seq<macro_list_name, peg::star<peg::if_must<macro_list_comma, macro_list_name>>> {};

MARIE_KEYWORD(initial_keyword, "initial");
MARIE_KEYWORD(during_keyword, "during");
MARIE_KEYWORD(final_keyword, "final");
MARIE_KEYWORD(turn_on_keyword, "turn_on");
MARIE_KEYWORD(turn_off_keyword, "turn_off");
MARIE_KEYWORD(max_retries_keyword, "max_retries");
MARIE_KEYWORD(concurrency_keyword, "concurrency");
MARIE_KEYWORD(max_replans_keyword, "max_replans");
MARIE_KEYWORD(timeout_keyword, "timeout");
MARIE_KEYWORD(replan_keyword, "replan");
MARIE_KEYWORD(macros_keyword, "macros");

template <typename Keyword, typename Content>
struct clause_form : peg::if_must<Keyword, clause_colon, Content, clause_end> {};
struct initial_clause : clause_form<initial_keyword, condition> {};
struct during_clause : clause_form<during_keyword, condition> {};
struct final_clause : clause_form<final_keyword, condition> {};
struct turn_on_clause : clause_form<turn_on_keyword, turn_list> {};
struct turn_off_clause : clause_form<turn_off_keyword, turn_list> {};
struct max_retries_clause : clause_form<max_retries_keyword, count_value> {};
struct concurrency_clause : clause_form<concurrency_keyword, concurrency_value> {};
struct max_replans_clause : clause_form<max_replans_keyword, count_value> {};
struct timeout_clause : clause_form<timeout_keyword, timeout_value> {};
struct replan_clause : clause_form<replan_keyword, replan_value> {};
struct macros_clause : clause_form<macros_keyword, macro_list> {};
struct clause
    : first_char_sor<starting_with<'i', initial_clause>, starting_with<'d', during_clause>,
                     starting_with<'f', final_clause>, starting_with<'t', turn_on_clause>,
                     starting_with<'t', turn_off_clause>, starting_with<'m', max_retries_clause>,
                     starting_with<'c', concurrency_clause>, starting_with<'m', max_replans_clause>,
                     starting_with<'t', timeout_clause>, starting_with<'r', replan_clause>,
                     starting_with<'m', macros_clause>> {};

// CALL := IDENT '(' (IDENT ':' VALUE (',' IDENT ':' VALUE)*)? ')'
struct argument_name : name {};
struct argument_colon : punct<':'> {};
struct argument_value : peg::seq<value> {};
struct argument : peg::seq<argument_name, peg::must<argument_colon, argument_value>> {};
struct argument_comma : punct<','> {};
struct arguments : peg::seq<argument, peg::star<peg::if_must<argument_comma, argument>>> {};
struct call_operation : name {};
struct call_open : punct<'('> {};
struct call_close : punct<')'> {};
// What follows the operation's name.
struct call_arguments : peg::must<call_open, peg::opt<arguments>, call_close> {};
struct call : peg::seq<call_operation, call_arguments> {};

struct node;

// COMPOSITE := ('and' | 'or' | 'action') LABEL? '{' CLAUSE* NODE* '}'
MARIE_KEYWORD(and_keyword, "and");
MARIE_KEYWORD(or_keyword, "or");
MARIE_KEYWORD(action_keyword, "action");
struct composite_keyword : peg::sor<and_keyword, or_keyword, action_keyword> {};
struct composite_label : name {};
struct node_open : punct<'{'> {};
// Clauses and successors interleave here so that a clause after a successor
// is reported as `clause_after_successor` rather than as a syntax error.
struct node_close : block_close<punct<'}'>> {};
struct node_items : peg::star<resync<peg::sor<clause, node>, node_close>> {};
struct composite : peg::if_must<composite_keyword, peg::opt<composite_label>, node_open, node_items,
                                node_close> {};

// LEAF := ('simple' | 'elementary') (LABEL ':')? CALL (';' | '{' CLAUSE* '}')
MARIE_KEYWORD(simple_keyword, "simple");
MARIE_KEYWORD(elementary_keyword, "elementary");
struct leaf_keyword : peg::sor<simple_keyword, elementary_keyword> {};
struct leaf_label_colon : punct<':'> {};
// `(LABEL ':')? CALL` with the first word read once: it is the operation's
// name unless a `:` follows it, and then the leaf's label, and a whole call
// follows the `:`. Fails only where `call` fails at its first word, with
// `call`'s error.
struct leaf_relabel : peg::if_must<leaf_label_colon, call> {};
struct leaf_call
    : peg::seq<call_operation,
               peg::sor<first_char_sor<starting_with<':', leaf_relabel>>, call_arguments>> {};
struct leaf_end : punct<';'> {};
struct leaf_open : punct<'{'> {};
struct leaf_close : block_close<punct<'}'>> {};
// (`seq<clause>`: a `resync` matches as its item, without the item's action.)
struct leaf_body
    : peg::seq<leaf_open, peg::star<resync<peg::seq<clause>, leaf_close>>, peg::must<leaf_close>> {
};
struct leaf_tail : peg::sor<leaf_end, leaf_body> {};
struct leaf : peg::if_must<leaf_keyword, leaf_call, leaf_tail> {};

struct node : first_char_sor<starting_with<'a', composite>, starting_with<'o', composite>,
                             starting_with<'s', leaf>, starting_with<'e', leaf>> {};

// `mission NAME { CLAUSE* NODE* }` and `macro NAME { CLAUSE* NODE* }`
MARIE_KEYWORD(mission_keyword, "mission");
MARIE_KEYWORD(macro_keyword, "macro");
struct tree_name : name {};
struct tree_open : punct<'{'> {};
struct tree_close : block_close<punct<'}'>> {};
struct mission : peg::if_must<mission_keyword, tree_name, tree_open, node_items, tree_close> {};
struct macro : peg::if_must<macro_keyword, tree_name, tree_open, node_items, tree_close> {};

// ---------------------------------------------------------------------------
// 7. Scripted worlds

struct rule_end : punct<';'> {};

// `obstacle = true`
struct assignment_flag : name {};
struct assignment_equals : punct<'='> {};
struct assignment_value : peg::seq<boolean_literal> {};
struct assignment : peg::seq<assignment_flag, peg::must<assignment_equals, assignment_value>> {};
struct assignment_comma : punct<','> {};
struct assignments : peg::seq<assignment, peg::star<peg::if_must<assignment_comma, assignment>>> {};

// `init: obstacle = false;`
MARIE_KEYWORD(init_keyword, "init");
struct init_colon : punct<':'> {};
struct init_rule : peg::if_must<init_keyword, init_colon, assignments, rule_end> {};

// `at 2 s: obstacle = true;`
MARIE_KEYWORD(at_keyword, "at");
struct time_colon : punct<':'> {};
struct at_time : peg::seq<quantity> {};
struct at_rule : peg::if_must<at_keyword, at_time, time_colon, assignments, rule_end> {};

// `on drive_path + 1 s: obstacle = true;`
MARIE_KEYWORD(on_keyword, "on");
struct on_operation : name {};
struct on_plus : punct<'+'> {};
struct on_time : peg::seq<quantity> {};
struct on_rule
    : peg::if_must<on_keyword, on_operation, on_plus, on_time, time_colon, assignments, rule_end> {
};

// `follow_wall -> ok after 5 s @ 0.7 | fail after 2 s, ok;`
MARIE_KEYWORD(ok_word, "ok");
MARIE_KEYWORD(fail_word, "fail");
MARIE_KEYWORD(after_keyword, "after");
struct outcome_word : peg::sor<ok_word, fail_word> {};
struct outcome_after : peg::seq<quantity> {};
struct probability_sign : punct<'@'> {};
struct outcome_probability : peg::seq<number> {};
struct outcome : peg::seq<outcome_word, peg::opt<peg::if_must<after_keyword, outcome_after>>,
                          peg::opt<peg::if_must<probability_sign, outcome_probability>>> {};
struct choice_bar : punct<'|'> {};
struct outcome_choice : peg::seq<outcome, peg::star<peg::if_must<choice_bar, outcome>>> {};
struct sequence_comma : punct<','> {};
struct outcome_sequence
    : peg::seq<outcome_choice, peg::star<peg::if_must<sequence_comma, outcome_choice>>> {};
struct rule_operation : name {};
struct rule_arguments_open : punct<'('> {};
struct rule_arguments : peg::if_must<rule_arguments_open, peg::opt<arguments>, call_close> {};
struct rule_arrow : arrow {};
struct operation_rule : peg::seq<rule_operation, peg::opt<rule_arguments>,
                                 peg::must<rule_arrow, outcome_sequence, rule_end>> {};

struct world_item : peg::sor<init_rule, at_rule, on_rule, operation_rule> {};
MARIE_KEYWORD(world_keyword, "world");
struct world_name : name {};
struct world_open : punct<'{'> {};
struct world_close : block_close<punct<'}'>> {};
struct world : peg::if_must<world_keyword, world_name, world_open,
                            peg::star<resync<world_item, world_close>>, world_close> {};

// ---------------------------------------------------------------------------
// The file: any declarations in any order (the compiler checks which kinds
// belong in which file kind).

struct declaration : peg::sor<import_declaration, flag_block, enum_declaration,
                              operation_declaration, mission, macro, world> {};
struct file_end : peg::eof {};
struct file : peg::seq<ws, peg::star<resync<declaration, file_end>>, peg::must<file_end>> {};

#undef MARIE_KEYWORD

}  // namespace marie::grammar

// The identifier rule consumes input whenever it succeeds; whitespace may be
// empty; a first-character choice is a choice.
template <typename Name>
struct tao::pegtl::analyze_traits<Name, marie::grammar::name_core> : analyze_any_traits<> {};
template <typename Name>
struct tao::pegtl::analyze_traits<Name, marie::grammar::ws>
    : analyze_opt_traits<marie::grammar::comment> {};
template <typename Name, typename... Branches>
struct tao::pegtl::analyze_traits<Name, marie::grammar::first_char_sor<Branches...>>
    : analyze_sor_traits<typename Branches::rule...> {};
template <typename Name, typename Rule>
struct tao::pegtl::analyze_traits<Name, marie::grammar::padded<Rule>>
    : analyze_seq_traits<marie::grammar::token<Rule>, marie::grammar::ws> {};
template <typename Name, char... Cs>
struct tao::pegtl::analyze_traits<Name, marie::grammar::keyword_core<Cs...>>
    : analyze_any_traits<> {};
template <typename Name>
struct tao::pegtl::analyze_traits<Name, marie::grammar::number_core> : analyze_any_traits<> {};
template <typename Name>
struct tao::pegtl::analyze_traits<Name, marie::grammar::unit_ahead> : analyze_opt_traits<> {};
template <typename Name>
struct tao::pegtl::analyze_traits<Name, marie::grammar::value>
    : analyze_sor_traits<marie::grammar::bool_value, marie::grammar::numeric_value,
                         marie::grammar::string_value, marie::grammar::name_value> {};
