// Completion. The text before the cursor is usually not a complete program,
// so the context (which block, which clause, which call's parentheses) is read
// from its tokens; the names come from the document's analysis.
#include <algorithm>
#include <cctype>
#include <set>

#include "lsp/features.hpp"

namespace marie::lsp {
using nlohmann::json;

namespace {

// LSP CompletionItemKind values.
enum : int {
  kItemFunction = 3,
  kItemField = 5,
  kItemVariable = 6,
  kItemKeyword = 14,
  kItemEnumMember = 20,
  kItemTypeParameter = 25,
};
constexpr int kSnippet = 2;  // InsertTextFormat

struct Token {
  enum Kind { Ident, Punct, Other } kind;
  std::string text;
  std::uint32_t end;
};

bool identStart(char c) {
  return std::isalpha(static_cast<unsigned char>(c)) || c == '_';
}
bool identChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
}

// Tokens of text[0, end): identifiers, punctuation, and the rest (numbers,
// strings) as Other; comments are dropped.
std::vector<Token> tokenize(const std::string& text, std::uint32_t end) {
  std::vector<Token> tokens;
  std::uint32_t i = 0;
  while (i < end) {
    char c = text[i];
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (c == '/' && i + 1 < end && text[i + 1] == '/') {
      while (i < end && text[i] != '\n') ++i;
    } else if (c == '/' && i + 1 < end && text[i + 1] == '*') {
      std::size_t close = text.find("*/", i + 2);
      i = close == std::string::npos || close + 2 > end ? end
                                                        : static_cast<std::uint32_t>(close + 2);
    } else if (c == '"') {
      ++i;
      while (i < end && text[i] != '"' && text[i] != '\n') i += text[i] == '\\' ? 2 : 1;
      i = std::min(i + 1, end);
      tokens.push_back({Token::Other, "\"", i});
    } else if (identStart(c)) {
      std::uint32_t start = i;
      while (i < end && identChar(text[i])) ++i;
      tokens.push_back({Token::Ident, text.substr(start, i - start), i});
    } else if (std::isdigit(static_cast<unsigned char>(c))) {
      while (i < end && (identChar(text[i]) || text[i] == '.')) ++i;
      tokens.push_back({Token::Other, "0", i});
    } else {
      tokens.push_back({Token::Punct, std::string(1, c), i + 1});
      ++i;
    }
  }
  return tokens;
}

enum class Block { Top, Flags, Enum, Mission, Macro, And, Or, Action, Leaf, World, Other };

Block blockOpenedBy(const std::vector<Token>& statement) {
  if (statement.empty() || statement.front().kind != Token::Ident) return Block::Other;
  const std::string& first = statement.front().text;
  if (first == "flags" || first == "sensors") return Block::Flags;
  if (first == "enum") return Block::Enum;
  if (first == "mission") return Block::Mission;
  if (first == "macro") return Block::Macro;
  if (first == "and") return Block::And;
  if (first == "or") return Block::Or;
  if (first == "action") return Block::Action;
  if (first == "simple" || first == "elementary") return Block::Leaf;
  if (first == "world") return Block::World;
  return Block::Other;
}

class Completer {
 public:
  Completer(const Analysis& analysis) : analysis_(analysis) {}

  json run(const std::string& text, std::uint32_t offset) {
    std::vector<Token> tokens = tokenize(text, offset);
    // The word being typed is what the editor filters by, not part of the context.
    if (!tokens.empty() && tokens.back().kind == Token::Ident && tokens.back().end == offset) {
      tokens.pop_back();
    }
    std::vector<Block> blocks{Block::Top};
    std::vector<Token> statement;
    for (const Token& token : tokens) {
      if (token.kind == Token::Punct && token.text == "{") {
        blocks.push_back(blockOpenedBy(statement));
        statement.clear();
      } else if (token.kind == Token::Punct && token.text == "}") {
        if (blocks.size() > 1) blocks.pop_back();
        statement.clear();
      } else if (token.kind == Token::Punct && token.text == ";") {
        statement.clear();
      } else {
        statement.push_back(token);
      }
    }
    complete(blocks.back(), statement);
    return {{"isIncomplete", false}, {"items", items_}};
  }

 private:
  void complete(Block block, const std::vector<Token>& statement) {
    if (inParentheses(statement)) return;
    if (statement.empty()) return statementStart(block);
    const Token& first = statement.front();
    bool afterColon = statement.size() >= 2 && statement[1].text == ":";
    if (first.kind == Token::Ident && afterColon && block != Block::World) {
      const std::string& clause = first.text;
      if (clause == "initial" || clause == "during" || clause == "final") return flags(true);
      if (clause == "turn_on" || clause == "turn_off") return flags(false);
      if (clause == "macros") return macros(statement);
      if (clause == "replan" && statement.size() == 2) {
        keyword("off", "the planner inserts nothing under this node or below it");
        return;
      }
      if (clause == "concurrency" && statement.size() == 2) {
        keyword("all", "every successor must succeed");
        keyword("any", "one successor must succeed");
        return;
      }
    }
    if (first.text == "simple" || first.text == "elementary") {
      // `simple |` or `simple label: |`
      bool atCall =
          statement.size() == 1 ||
          (statement.size() == 3 && statement[1].kind == Token::Ident && statement[2].text == ":");
      if (atCall) operations(true);
      return;
    }
    if (block == Block::World) return worldStatement(statement);
  }

  // Inside a call's (or an operation declaration's) parentheses.
  bool inParentheses(const std::vector<Token>& statement) {
    int depth = 0;
    std::size_t open = statement.size();
    for (std::size_t i = statement.size(); i-- > 0;) {
      if (statement[i].text == ")") ++depth;
      if (statement[i].text == "(") {
        if (depth == 0) {
          open = i;
          break;
        }
        --depth;
      }
    }
    if (open == statement.size()) return false;
    std::vector<Token> segment;
    std::set<std::string> named;
    for (std::size_t i = open + 1; i < statement.size(); ++i) {
      if (statement[i].text == ",") {
        if (segment.size() >= 2 && segment[1].text == ":") named.insert(segment[0].text);
        segment.clear();
      } else {
        segment.push_back(statement[i]);
      }
    }
    if (!statement.empty() && statement.front().text == "operation") {
      // `operation op(name: |` takes a type.
      if (segment.size() == 2 && segment[1].text == ":") types();
      return true;
    }
    if (open == 0 || statement[open - 1].kind != Token::Ident) return true;
    std::size_t operation = analysis_.lookup(statement[open - 1].text);
    if (operation == kNoSymbol || analysis_.symbol(operation).kind != SymbolKind::Operation) {
      return true;
    }
    if (segment.empty()) {
      for (std::size_t child : analysis_.symbol(operation).children) {
        const Symbol& parameter = analysis_.symbol(child);
        if (named.count(parameter.name)) continue;
        std::string detail(parameter.parameter->type.text());
        if (parameter.parameter->defaultValue) {
          detail += " = " +
                    std::string(analysis_.sources().text(parameter.parameter->defaultValue->span));
        }
        items_.push_back({{"label", parameter.name},
                          {"kind", kItemField},
                          {"detail", detail},
                          {"insertText", parameter.name + ": "}});
      }
    } else if (segment.size() == 2 && segment[1].text == ":") {
      argumentValues(operation, segment[0].text);
    }
    return true;
  }

  void argumentValues(std::size_t operation, const std::string& name) {
    for (std::size_t child : analysis_.symbol(operation).children) {
      const Symbol& parameter = analysis_.symbol(child);
      if (parameter.name != name) continue;
      const std::string type(parameter.parameter->type.text());
      if (type == "bool") {
        keyword("true", "bool");
        keyword("false", "bool");
        return;
      }
      std::size_t enumeration = analysis_.lookup(type);
      if (enumeration == kNoSymbol || analysis_.symbol(enumeration).kind != SymbolKind::Enum)
        return;
      for (std::size_t value : analysis_.symbol(enumeration).children) {
        items_.push_back({{"label", analysis_.symbol(value).name},
                          {"kind", kItemEnumMember},
                          {"detail", "enum " + type}});
      }
    }
  }

  void statementStart(Block block) {
    switch (block) {
      case Block::Top:
        if (analysis_.isWorld()) return keyword("world", "declaration");  // all a `.world` holds
        for (const char* word :
             {"import", "flags", "sensors", "enum", "operation", "mission", "macro", "world"})
          keyword(word, "declaration");
        return;
      case Block::Mission:
      case Block::Macro:
      case Block::And:
      case Block::Or:
      case Block::Action: {
        for (const char* word : {"initial", "during", "final", "turn_on", "turn_off"})
          clauseKeyword(word);
        if (block == Block::Or) clauseKeyword("max_retries");
        if (block == Block::Action) {
          clauseKeyword("concurrency");
          keyword("elementary", "node kind: a leaf run alongside its siblings");
        } else {
          clauseKeyword("max_replans");
          clauseKeyword("replan");
          clauseKeyword("macros");
          keyword("and", "node kind: successors in order");
          keyword("or", "node kind: the first successor that can start");
          keyword("action", "node kind: elementary leaves at once");
          keyword("simple", "node kind: a leaf that runs an operation");
        }
        return;
      }
      case Block::Leaf:
        for (const char* word : {"initial", "during", "final", "turn_on", "turn_off", "timeout"})
          clauseKeyword(word);
        return;
      case Block::World:
        keyword("init", "initial sensor values");
        keyword("at", "a sensor change at an absolute time");
        keyword("on", "a sensor change after each start of an operation");
        operations(false);
        return;
      default:
        return;
    }
  }

  void worldStatement(const std::vector<Token>& statement) {
    const std::string& first = statement.front().text;
    if (first == "on" && statement.size() == 1) return operations(false);
    // `op -> |`, and after `,` (the next call) or `|` (another alternative).
    bool arrow = false;
    for (std::size_t i = 1; i < statement.size(); ++i)
      arrow = arrow || (statement[i - 1].text == "-" && statement[i].text == ">");
    if (arrow) {
      const std::string& last = statement.back().text;
      if (last == ">" || last == "," || last == "|") {
        keyword("ok", "outcome: the operation succeeds");
        keyword("fail", "outcome: the operation fails");
      }
      return;
    }
    // After `init:`, `at 2 s:` or `on op + 1 s:` come sensor assignments.
    bool assignments = (first == "init" || first == "at" || first == "on") &&
                       std::any_of(statement.begin(), statement.end(),
                                   [](const Token& t) { return t.text == ":"; });
    const Token& last = statement.back();
    if (assignments && (last.text == ":" || last.text == ",")) sensorFlags();
  }

  void flags(bool sensorsToo) {
    for (const Symbol& symbol : analysis_.symbols()) {
      bool sensor = symbol.kind == SymbolKind::SensorFlag;
      if (symbol.kind != SymbolKind::PlanFlag && !(sensor && sensorsToo)) continue;
      items_.push_back({{"label", symbol.name},
                        {"kind", kItemVariable},
                        {"detail", std::string(sensor ? "sensor" : "plan") + " flag, initially " +
                                       (symbol.flag->initial ? "true" : "false")}});
    }
  }

  // After `macros:` and each `,`: the macros of the program not yet listed.
  void macros(const std::vector<Token>& statement) {
    std::set<std::string> listed;
    for (std::size_t i = 2; i < statement.size(); ++i) listed.insert(statement[i].text);
    for (const Symbol& symbol : analysis_.symbols()) {
      if (symbol.kind != SymbolKind::Macro || listed.count(symbol.name)) continue;
      items_.push_back({{"label", symbol.name}, {"kind", kItemFunction}, {"detail", "macro"}});
    }
  }

  void sensorFlags() {
    for (const Symbol& symbol : analysis_.symbols()) {
      if (symbol.kind != SymbolKind::SensorFlag) continue;
      items_.push_back(
          {{"label", symbol.name}, {"kind", kItemVariable}, {"detail", "sensor flag"}});
    }
  }

  // Operations; as a call (with its required arguments to fill in) after a leaf's keyword.
  void operations(bool asCall) {
    for (const Symbol& symbol : analysis_.symbols()) {
      if (symbol.kind != SymbolKind::Operation) continue;
      json item = {{"label", symbol.name}, {"kind", kItemFunction}};
      std::string detail = "(";
      std::string snippet = symbol.name + "(";
      int placeholder = 0;
      for (std::size_t child : symbol.children) {
        const ast::Parameter& parameter = *analysis_.symbol(child).parameter;
        detail += fmt::format("{}{}: {}", detail.size() > 1 ? ", " : "", parameter.name.text(),
                              parameter.type.text());
        if (parameter.defaultValue) continue;
        if (placeholder++ > 0) snippet += ", ";
        snippet += fmt::format("{}: ${{{}:{}}}", parameter.name.text(), placeholder,
                               parameter.type.text());
      }
      item["detail"] = detail + ")";
      if (asCall) {
        item["insertText"] = snippet + ")";
        item["insertTextFormat"] = kSnippet;
      }
      items_.push_back(std::move(item));
    }
  }

  void types() {
    for (const char* type :
         {"bool", "int", "number", "string", "length", "duration", "angle", "speed"})
      items_.push_back({{"label", type}, {"kind", kItemTypeParameter}, {"detail", "type"}});
    for (const Symbol& symbol : analysis_.symbols()) {
      if (symbol.kind == SymbolKind::Enum)
        items_.push_back(
            {{"label", symbol.name}, {"kind", kItemTypeParameter}, {"detail", "enum"}});
    }
  }

  void keyword(const std::string& word, const std::string& detail) {
    items_.push_back({{"label", word}, {"kind", kItemKeyword}, {"detail", detail}});
  }

  void clauseKeyword(const std::string& word) {
    items_.push_back({{"label", word},
                      {"kind", kItemKeyword},
                      {"detail", "clause"},
                      {"insertText", word + ": "}});
  }

  const Analysis& analysis_;
  json items_ = json::array();
};

}  // namespace

json completion(const Analysis& analysis, const std::string& text, Position position) {
  LineIndex lines(text);
  return Completer(analysis).run(text, lines.offset(position));
}

}  // namespace marie::lsp
