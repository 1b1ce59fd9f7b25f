// The language server: message framing, UTF-16 positions, each request on
// documents held in memory, the protocol's error rules, and robustness on
// every prefix of an example plan.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "lsp/analysis.hpp"
#include "lsp/server.hpp"
#include "lsp/text.hpp"
#include "lsp/transport.hpp"

namespace {

using namespace marie::lsp;
using nlohmann::json;

// A reader over `input` that hands out at most `chunk` bytes per read.
MessageReader readerOf(std::string input, std::size_t chunk) {
  auto data = std::make_shared<std::string>(std::move(input));
  auto at = std::make_shared<std::size_t>(0);
  return MessageReader([data, at, chunk](char* buffer, std::size_t size) -> long {
    std::size_t n = std::min({size, chunk, data->size() - *at});
    std::copy_n(data->data() + *at, n, buffer);
    *at += n;
    return static_cast<long>(n);
  });
}

TEST_CASE("lsp framing: messages split across reads, extra headers, bad headers") {
  std::string input =
      frameMessage(R"({"a":1})") +
      "content-length: 7\r\nContent-Type: application/vscode-jsonrpc; charset=utf-8\r\n\r\n"
      R"({"b":2})" +
      "Content-Type: x\r\n\r\n" + "Content-Length: 12x\r\n\r\n" + frameMessage("{}") +
      "Content-Length: 10\r\n\r\n{\"c\"";
  for (std::size_t chunk : {std::size_t{1}, std::size_t{5}, std::size_t{4096}}) {
    CAPTURE(chunk);
    MessageReader reader = readerOf(input, chunk);
    std::string body, error;
    REQUIRE(reader.next(body, error) == MessageReader::Status::Message);
    CHECK(body == R"({"a":1})");
    REQUIRE(reader.next(body, error) == MessageReader::Status::Message);
    CHECK(body == R"({"b":2})");
    CHECK(reader.next(body, error) == MessageReader::Status::BadHeader);
    CHECK(error == "a header without Content-Length");
    CHECK(reader.next(body, error) == MessageReader::Status::BadHeader);
    CHECK(error == "a Content-Length that is not a number");
    REQUIRE(reader.next(body, error) == MessageReader::Status::Message);
    CHECK(body == "{}");
    // The stream ends inside a body.
    CHECK(reader.next(body, error) == MessageReader::Status::End);
  }
  CHECK(frameMessage("{}") == "Content-Length: 2\r\n\r\n{}");
}

TEST_CASE("lsp framing: a message over the size limit is skipped") {
  std::string huge = "Content-Length: " + std::to_string(kMaxMessageBytes + 1) + "\r\n\r\n" +
                     std::string(kMaxMessageBytes + 1, ' ') + frameMessage("{}");
  MessageReader reader = readerOf(huge, 1 << 20);
  std::string body, error;
  CHECK(reader.next(body, error) == MessageReader::Status::TooLarge);
  CHECK(error.find("more than the limit of 16 MB") != std::string::npos);
  REQUIRE(reader.next(body, error) == MessageReader::Status::Message);
  CHECK(body == "{}");
}

TEST_CASE("lsp positions count UTF-16 code units") {
  // `é` is 2 bytes and 1 unit, `😀` 4 bytes and 2 units; lines end in \n, \r\n and \r.
  std::string text = "aé😀b\r\nx\ry\n";
  LineIndex lines(text);
  CHECK(lines.lineCount() == 4);
  CHECK(lines.position(0) == Position{0, 0});
  CHECK(lines.position(1) == Position{0, 1});   // é
  CHECK(lines.position(3) == Position{0, 2});   // 😀
  CHECK(lines.position(7) == Position{0, 4});   // b
  CHECK(lines.position(8) == Position{0, 5});   // end of line 0
  CHECK(lines.position(5) == Position{0, 2});   // inside 😀: its start
  CHECK(lines.position(10) == Position{1, 0});  // x after \r\n
  CHECK(lines.position(12) == Position{2, 0});  // y after a lone \r
  CHECK(lines.position(14) == Position{3, 0});
  CHECK(lines.position(1000) == Position{3, 0});
  CHECK(lines.offset({0, 2}) == 3);
  CHECK(lines.offset({0, 4}) == 7);
  CHECK(lines.offset({0, 99}) == 8);  // clamped to the line's end
  CHECK(lines.offset({1, 1}) == 11);
  CHECK(lines.offset({9, 0}) == text.size());
  for (std::uint32_t offset : {0u, 1u, 3u, 7u, 8u, 10u, 12u}) {
    CHECK(lines.offset(lines.position(offset)) == offset);
  }
}

TEST_CASE("lsp edits and URIs") {
  std::string text = "flags { a😀, b }\nmission m {}\n";
  applyEdit(text, {{0, 13}, {0, 14}}, "c");  // `b`, after the emoji (2 units)
  CHECK(text == "flags { a😀, c }\nmission m {}\n");
  applyEdit(text, {{1, 8}, {1, 9}}, "hallway");
  CHECK(text == "flags { a😀, c }\nmission hallway {}\n");
  applyEdit(text, {{2, 0}, {2, 0}}, "// end\n");
  CHECK(text == "flags { a😀, c }\nmission hallway {}\n// end\n");

  CHECK(pathToUri("/a b/é.plan") == "file:///a%20b/%C3%A9.plan");
  CHECK(uriToPath("file:///a%20b/%C3%A9.plan") == "/a b/é.plan");
  CHECK(uriToPath("file://localhost/x.plan") == "/x.plan");
  CHECK(uriToPath("untitled:Untitled-1") == std::nullopt);
  CHECK(uriToPath("file://otherhost/x.plan") == std::nullopt);
}

// --- the server, driven message by message

class Client {
 public:
  Client() : server_(ServerOptions{"test", {}, {}}) {}

  json request(const std::string& method, json params) {
    int id = ++lastId_;
    server_.receive(
        json{{"jsonrpc", "2.0"}, {"id", id}, {"method", method}, {"params", params}}.dump());
    for (const json& message : drain()) {
      if (message.contains("id") && message["id"] == id) return message;
    }
    FAIL("no response to " << method);
    return nullptr;
  }
  json result(const std::string& method, json params) {
    json response = request(method, std::move(params));
    REQUIRE_MESSAGE(response.contains("result"), response.dump());
    return response["result"];
  }
  void notify(const std::string& method, json params) {
    server_.receive(json{{"jsonrpc", "2.0"}, {"method", method}, {"params", params}}.dump());
  }
  void raw(const std::string& body) { server_.receive(body); }

  void initialize() { result("initialize", {{"capabilities", json::object()}}); }
  void open(const std::string& uri, const std::string& text, int version = 1) {
    notify("textDocument/didOpen",
           {{"textDocument",
             {{"uri", uri}, {"languageId", "marie"}, {"version", version}, {"text", text}}}});
  }
  // The diagnostics published for `uri` by the next re-check.
  json diagnostics(const std::string& uri) {
    server_.publishPending();
    json found;
    for (const json& message : drain()) {
      if (message.value("method", "") == "textDocument/publishDiagnostics" &&
          message["params"]["uri"] == uri)
        found = message["params"];
    }
    REQUIRE_MESSAGE(!found.is_null(), "no diagnostics for " << uri);
    return found;
  }
  std::vector<json> drain() {
    for (const std::string& text : server_.takeOutgoing()) pending_.push_back(json::parse(text));
    std::vector<json> taken;
    taken.swap(pending_);
    return taken;
  }
  Server& server() { return server_; }

 private:
  Server server_;
  int lastId_ = 0;
  std::vector<json> pending_;
};

json at(const std::string& uri, std::uint32_t line, std::uint32_t character) {
  return {{"textDocument", {{"uri", uri}}},
          {"position", {{"line", line}, {"character", character}}}};
}

// The position of the `nth` occurrence of `needle` in `text` (ASCII text).
json positionOf(const std::string& text, const std::string& needle, int nth = 0) {
  std::size_t at = text.find(needle);
  for (int i = 0; i < nth; ++i) at = text.find(needle, at + 1);
  REQUIRE_MESSAGE(at != std::string::npos, needle);
  Position p = LineIndex(text).position(static_cast<std::uint32_t>(at));
  return {{"line", p.line}, {"character", p.character}};
}

const std::string kUri = "file:///tmp/marie-lsp-unit/hall.plan";
const std::string kLibUri = "file:///tmp/marie-lsp-unit/nav.macro";

const std::string kLibrary =
    "flags { path_found }\n"
    "enum place { hall, p2 }\n"
    "operation plan_path(target: place);\n"
    "macro replan {\n"
    "  initial: !path_found;\n"
    "  final: path_found;\n"
    "  simple plan_path(target: hall) { turn_on: path_found; }\n"
    "}\n";

const std::string kPlan =
    "import \"nav.macro\";\n"
    "flags { localized = true, at_end }\n"
    "sensors { obstacle }\n"
    "operation drive_path(speed: speed = 0.4 m/s, careful: bool = false);\n"
    "mission hallway {\n"
    "  initial: localized;\n"
    "  final: at_end;\n"
    "  and go {\n"
    "    simple plan_path(target: p2) { turn_on: path_found; }\n"
    "    simple drive_path() { initial: path_found, !obstacle; turn_on: at_end; }\n"
    "  }\n"
    "}\n";

json request(Client& client, const std::string& method, const std::string& text,
             const std::string& needle, int nth = 0, int shift = 0) {
  json params = {{"textDocument", {{"uri", kUri}}}, {"position", positionOf(text, needle, nth)}};
  params["position"]["character"] = params["position"]["character"].get<int>() + shift;
  return client.result(method, params);
}

TEST_CASE("lsp server: diagnostics with code, range and related information") {
  Client client;
  client.initialize();
  std::string text = "flags { path_found }\nmission m {\n  final: pth_found;\n}\n";
  client.open(kUri, text);
  json published = client.diagnostics(kUri);
  CHECK(published["version"] == 1);
  json error;
  for (const json& d : published["diagnostics"]) {
    if (d["severity"] == 1) error = d;
  }
  REQUIRE(error.is_object());
  CHECK(error["source"] == "marie");
  CHECK(error["code"].get<std::string>().size() == 5);
  CHECK(error["range"] == json{{"start", {{"line", 2}, {"character", 9}}},
                               {"end", {{"line", 2}, {"character", 18}}}});
  REQUIRE(error.contains("relatedInformation"));
  CHECK(error["relatedInformation"][0]["message"].get<std::string>().find("path_found") !=
        std::string::npos);

  // The fix-it is a quick fix.
  json actions =
      client.result("textDocument/codeAction", {{"textDocument", {{"uri", kUri}}},
                                                {"range", error["range"]},
                                                {"context", {{"diagnostics", json::array()}}}});
  REQUIRE(actions.size() == 1);
  CHECK(actions[0]["kind"] == "quickfix");
  json edit = actions[0]["edit"]["changes"][kUri][0];
  CHECK(edit["newText"] == "path_found");
  CHECK(edit["range"] == error["range"]);
  json firstLine = {{"start", {{"line", 0}, {"character", 0}}},
                    {"end", {{"line", 0}, {"character", 1}}}};
  json elsewhere = client.result("textDocument/codeAction",
                                 {{"textDocument", {{"uri", kUri}}}, {"range", firstLine}});
  CHECK(elsewhere.empty());

  // A syntax error, then the fix: diagnostics follow each version.
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", kUri}, {"version", 2}}},
                 {"contentChanges", json::array({{{"text", "mission m {\n  final: \n"}}})}});
  // The text ends in the clause: one error, not one more for the open mission.
  json broken = client.diagnostics(kUri);
  CHECK(broken["version"] == 2);
  REQUIRE(broken["diagnostics"].size() == 1);
  CHECK(broken["diagnostics"][0]["message"] == "expected a condition after `final:`");
  client.notify(
      "textDocument/didChange",
      {{"textDocument", {{"uri", kUri}, {"version", 3}}},
       {"contentChanges", json::array({{{"text", "flags { a }\nmission m { turn_on: a; }\n"}}})}});
  json fixed = client.diagnostics(kUri);
  for (const json& d : fixed["diagnostics"]) CHECK(d["severity"] != 1);

  client.notify("textDocument/didClose", {{"textDocument", {{"uri", kUri}}}});
  json closed = client.drain();
  REQUIRE(closed.size() == 1);
  CHECK(closed[0]["params"]["diagnostics"].empty());
}

TEST_CASE("lsp server: diagnostics of an import are shown at the import") {
  Client client;
  client.initialize();
  client.open(kLibUri, "flags { a, }\n");
  client.open(kUri, "import \"nav.macro\";\nmission m {}\n");
  json published = client.diagnostics(kUri);
  REQUIRE(published["diagnostics"].size() >= 1);
  json d = published["diagnostics"][0];
  CHECK(d["range"]["start"] == json{{"line", 0}, {"character", 7}});
  CHECK(d["relatedInformation"][0]["location"]["uri"] == kLibUri);
}

TEST_CASE("lsp analysis: node paths and turn lists name nodes as the IR does") {
  const std::string path = "/tmp/marie-lsp-unit/paths.plan";
  AnalysisOptions options;
  options.overlays[path] =
      "flags { a, b }\n"
      "operation go();\n"
      "mission m {\n"
      "  and {\n"
      "    simple go();\n"
      "    simple go() { turn_on: a; }\n"
      "    or {\n"
      "      simple go() { turn_off: b; }\n"
      "      and { simple go() { turn_on: b; } }\n"
      "      and { simple go(); }\n"
      "    }\n"
      "  }\n"
      "  and x { simple go() { turn_on: a; } }\n"
      "}\n";
  Analysis analysis("file://" + path, path, options);
  auto paths = [&](const std::vector<std::size_t>& nodes) {
    std::vector<std::string> out;
    for (std::size_t node : nodes) out.push_back(analysis.path(node));
    return out;
  };
  const Symbol& a = analysis.symbol(analysis.lookup("a"));
  const Symbol& b = analysis.symbol(analysis.lookup("b"));
  CHECK(paths(a.turnedOnBy) == std::vector<std::string>{"m/and/go#2", "m/x/go"});
  CHECK(paths(b.turnedOnBy) == std::vector<std::string>{"m/and/or/and/go"});
  CHECK(paths(b.turnedOffBy) == std::vector<std::string>{"m/and/or/go"});
  CHECK(analysis.path(analysis.lookup("m")) == "m");
  // Every node's path, in preorder, is the path the IR gives it.
  marie::compiler::CompileOptions compile;
  compile.overlays = options.overlays;
  marie::compiler::Compilation compiled = marie::compiler::compileFile(path, compile);
  REQUIRE(compiled.program);
  std::vector<std::string> fromIndex, fromIr;
  for (std::size_t s = 0; s < analysis.symbols().size(); ++s) {
    if (analysis.symbol(s).kind == SymbolKind::Node) fromIndex.push_back(analysis.path(s));
  }
  for (marie::ir::NodeId n = 1; n < compiled.program->nodes.size(); ++n)
    fromIr.push_back(compiled.program->path(n));
  CHECK(fromIndex == fromIr);
  CHECK(fromIndex.size() == 11);
}

TEST_CASE("lsp server: hover") {
  Client client;
  client.initialize();
  client.open(kLibUri, kLibrary);
  client.open(kUri, kPlan);
  std::string flag =
      request(client, "textDocument/hover", kPlan, "path_found", 1)["contents"]["value"];
  CHECK(flag.find("plan flag, initially `false`") != std::string::npos);
  CHECK(flag.find("turned on by: `hallway/go/plan_path`, `replan/plan_path`") != std::string::npos);
  CHECK(flag.find("turned off by: no node") != std::string::npos);
  std::string sensor =
      request(client, "textDocument/hover", kPlan, "obstacle", 1)["contents"]["value"];
  CHECK(sensor.find("sensor flag") != std::string::npos);
  std::string initial =
      request(client, "textDocument/hover", kPlan, "localized")["contents"]["value"];
  CHECK(initial.find("initially `true`") != std::string::npos);
  std::string operation =
      request(client, "textDocument/hover", kPlan, "drive_path", 1)["contents"]["value"];
  CHECK(operation.find("operation drive_path(speed: speed = 0.4 m/s, careful: bool = false);") !=
        std::string::npos);
  std::string value = request(client, "textDocument/hover", kPlan, "p2")["contents"]["value"];
  CHECK(value.find("a value of enum `place`") != std::string::npos);
  std::string node = request(client, "textDocument/hover", kPlan, "go")["contents"]["value"];
  CHECK(node.find("and hallway/go") != std::string::npos);
  std::string import =
      request(client, "textDocument/hover", kPlan, "nav.macro")["contents"]["value"];
  CHECK(import == "imports `/tmp/marie-lsp-unit/nav.macro`");
  // The cursor just after a name still hovers it; whitespace hovers nothing.
  CHECK(request(client, "textDocument/hover", kPlan, "localized;", 0, 9).contains("contents"));
  CHECK(request(client, "textDocument/hover", kPlan, "  initial").is_null());

  json macroParams = {{"textDocument", {{"uri", kLibUri}}},
                      {"position", positionOf(kLibrary, "replan")}};
  std::string macro = client.result("textDocument/hover", macroParams)["contents"]["value"];
  CHECK(macro.find("preconditions: initial `!path_found`, during none") != std::string::npos);
  CHECK(macro.find("achieves (final): `path_found`") != std::string::npos);
}

TEST_CASE("lsp server: definition and references across an import") {
  Client client;
  client.initialize();
  client.open(kLibUri, kLibrary);
  client.open(kUri, kPlan);
  json flag = request(client, "textDocument/definition", kPlan, "path_found");
  CHECK(flag["uri"] == kLibUri);
  CHECK(flag["range"]["start"] == json{{"line", 0}, {"character", 8}});
  json operation = request(client, "textDocument/definition", kPlan, "plan_path");
  CHECK(operation["uri"] == kLibUri);
  CHECK(operation["range"]["start"] == json{{"line", 2}, {"character", 10}});
  json value = request(client, "textDocument/definition", kPlan, "p2");
  CHECK(value["range"]["start"] == json{{"line", 1}, {"character", 19}});
  json parameter = request(client, "textDocument/definition", kPlan, "target");
  CHECK(parameter["range"]["start"] == json{{"line", 2}, {"character", 20}});
  json import = request(client, "textDocument/definition", kPlan, "nav.macro");
  CHECK(import["uri"] == kLibUri);
  CHECK(import["range"]["start"] == json{{"line", 0}, {"character", 0}});
  json local = request(client, "textDocument/definition", kPlan, "at_end", 1);
  CHECK(local["uri"] == kUri);
  CHECK(local["range"]["start"] == positionOf(kPlan, "at_end"));

  json params = {{"textDocument", {{"uri", kUri}}},
                 {"position", positionOf(kPlan, "path_found")},
                 {"context", {{"includeDeclaration", true}}}};
  json all = client.result("textDocument/references", params);
  // Declared and used three times in the library, used twice in the plan.
  CHECK(all.size() == 6);
  CHECK(all[0]["uri"] == kLibUri);
  params["context"]["includeDeclaration"] = false;
  CHECK(client.result("textDocument/references", params).size() == 5);
  json enumRefs = request(client, "textDocument/references", kPlan, "p2");
  CHECK(enumRefs.size() == 2);  // its declaration and the argument
}

std::vector<std::string> labels(const json& completion) {
  std::vector<std::string> names;
  for (const json& item : completion["items"]) names.push_back(item["label"]);
  return names;
}

bool has(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

TEST_CASE("lsp server: completion by context") {
  Client client;
  client.initialize();
  client.open(kLibUri, kLibrary);
  // Half-typed: the mission is cut in the middle of the work.
  std::string text = kPlan;
  client.open(kUri, text);
  auto complete = [&](const std::string& needle, int nth = 0, int shift = 0) {
    return labels(request(client, "textDocument/completion", text, needle, nth, shift));
  };
  std::vector<std::string> condition = complete("localized;");
  CHECK(has(condition, "localized"));
  CHECK(has(condition, "obstacle"));
  CHECK(has(condition, "path_found"));
  CHECK(!has(condition, "initial"));
  std::vector<std::string> turn = complete("at_end; }");
  CHECK(has(turn, "at_end"));
  CHECK(!has(turn, "obstacle"));  // sensors are never turned on
  std::vector<std::string> call = complete("drive_path()", 0, 11);
  CHECK(call == std::vector<std::string>{"speed", "careful"});
  CHECK(complete("p2)") == std::vector<std::string>{"hall", "p2"});
  std::vector<std::string> operations = complete("plan_path(target");
  CHECK(has(operations, "plan_path"));
  CHECK(has(operations, "drive_path"));
  std::vector<std::string> body = complete("simple plan_path");
  CHECK(has(body, "initial"));
  CHECK(has(body, "max_replans"));
  CHECK(has(body, "simple"));
  CHECK(!has(body, "max_retries"));
  CHECK(!has(body, "localized"));
  std::vector<std::string> top = complete("mission");
  CHECK(has(top, "operation"));
  CHECK(has(top, "import"));

  std::string partial =
      "flags { a, b }\nsensors { s }\noperation go(careful: bool, side: side);\n"
      "mission m {\n  or {\n    max_retries: 2;\n    simple go(careful: ";
  client.notify("textDocument/didChange", {{"textDocument", {{"uri", kUri}, {"version", 2}}},
                                           {"contentChanges", json::array({{{"text", partial}}})}});
  Position last = LineIndex(partial).position(static_cast<std::uint32_t>(partial.size()));
  auto completeAt = [&](const std::string& suffix) {
    std::string edited = partial + suffix;
    client.notify("textDocument/didChange",
                  {{"textDocument", {{"uri", kUri}, {"version", 3}}},
                   {"contentChanges", json::array({{{"text", edited}}})}});
    Position p = LineIndex(edited).position(static_cast<std::uint32_t>(edited.size()));
    return labels(client.result("textDocument/completion", at(kUri, p.line, p.character)));
  };
  CHECK(last.line == 6);
  CHECK(completeAt("") == std::vector<std::string>{"true", "false"});
  CHECK(completeAt("true, side: ") == std::vector<std::string>{"left", "right"});
  CHECK(completeAt("true, ") == std::vector<std::string>{"side"});
  std::vector<std::string> orBody = completeAt("true, side: left);\n    ");
  CHECK(has(orBody, "max_retries"));
  CHECK(has(orBody, "and"));
  std::vector<std::string> action = completeAt("true, side: left);\n    action {\n      con");
  CHECK(has(action, "concurrency"));
  CHECK(has(action, "elementary"));
  CHECK(!has(action, "simple"));
  CHECK(completeAt("true, side: left);\n    action {\n      concurrency: ") ==
        std::vector<std::string>{"all", "any"});
  CHECK(completeAt("true);\n  }\n  final: !") == std::vector<std::string>{"a", "b", "s"});
}

TEST_CASE("lsp server: completion of the planner bounds") {
  Client client;
  client.initialize();
  const std::string head =
      "flags { a }\noperation go();\nmacro fix_a { final: a; simple go(); }\n"
      "macro fetch { simple go(); }\nmission m {\n  and {\n    ";
  client.open(kUri, head);
  int version = 1;
  auto completeAt = [&](const std::string& suffix) {
    std::string edited = head + suffix;
    client.notify("textDocument/didChange",
                  {{"textDocument", {{"uri", kUri}, {"version", ++version}}},
                   {"contentChanges", json::array({{{"text", edited}}})}});
    Position p = LineIndex(edited).position(static_cast<std::uint32_t>(edited.size()));
    return labels(client.result("textDocument/completion", at(kUri, p.line, p.character)));
  };
  std::vector<std::string> body = completeAt("");
  CHECK(has(body, "replan"));
  CHECK(has(body, "macros"));
  std::vector<std::string> listed = completeAt("macros: ");
  CHECK(listed.size() == 2);
  CHECK(has(listed, "fix_a"));
  CHECK(has(listed, "fetch"));
  CHECK(completeAt("macros: fix_a, ") == std::vector<std::string>{"fetch"});
  CHECK(completeAt("replan: ") == std::vector<std::string>{"off"});
  std::vector<std::string> action = completeAt("action {\n      ");
  CHECK(!has(action, "replan"));
  CHECK(!has(action, "macros"));
  std::vector<std::string> leaf = completeAt("simple go() { ");
  CHECK(!has(leaf, "macros"));
}

TEST_CASE("lsp server: document symbols are the plan tree with paths") {
  Client client;
  client.initialize();
  client.open(kLibUri, kLibrary);
  client.open(kUri, kPlan);
  json symbols = client.result("textDocument/documentSymbol", {{"textDocument", {{"uri", kUri}}}});
  std::vector<std::string> names;
  for (const json& s : symbols) names.push_back(s["name"]);
  CHECK(names ==
        std::vector<std::string>{"nav.macro", "flags", "sensors", "drive_path", "hallway"});
  const json& mission = symbols[4];
  CHECK(mission["detail"] == "mission");
  REQUIRE(mission["children"].size() == 1);
  const json& go = mission["children"][0];
  CHECK(go["name"] == "go");
  CHECK(go["detail"] == "and hallway/go");
  REQUIRE(go["children"].size() == 2);
  CHECK(go["children"][1]["detail"] == "simple hallway/go/drive_path");
  CHECK(symbols[1]["children"][0]["name"] == "localized");
  CHECK(go["selectionRange"]["start"] == positionOf(kPlan, "go {"));
}

TEST_CASE("lsp server: sibling names are numbered") {
  Client client;
  client.initialize();
  std::string text =
      "operation op();\nmission m {\n  simple op();\n  simple op();\n  and { simple op(); }\n}\n";
  client.open(kUri, text);
  json symbols = client.result("textDocument/documentSymbol", {{"textDocument", {{"uri", kUri}}}});
  const json& children = symbols[1]["children"];
  REQUIRE(children.size() == 3);
  CHECK(children[0]["name"] == "op");
  CHECK(children[1]["name"] == "op#2");
  CHECK(children[2]["children"][0]["detail"] == "simple m/and/op");
}

TEST_CASE("lsp server: formatting") {
  Client client;
  client.initialize();
  std::string text = "flags{a}\nmission m{turn_on:a;}\n";
  client.open(kUri, text);
  json edits = client.result("textDocument/formatting",
                             {{"textDocument", {{"uri", kUri}}}, {"options", json::object()}});
  REQUIRE(edits.size() == 1);
  CHECK(edits[0]["range"]["start"] == json{{"line", 0}, {"character", 0}});
  CHECK(edits[0]["range"]["end"] == json{{"line", 2}, {"character", 0}});
  std::string formatted = edits[0]["newText"];
  CHECK(formatted.find("flags { a }") != std::string::npos);
  // Already canonical: no edit.
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", kUri}, {"version", 2}}},
                 {"contentChanges", json::array({{{"text", formatted}}})}});
  CHECK(client.result("textDocument/formatting", {{"textDocument", {{"uri", kUri}}}}).empty());
  // A syntax error: never rewritten.
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", kUri}, {"version", 3}}},
                 {"contentChanges", json::array({{{"text", "flags{a"}}})}});
  CHECK(client.result("textDocument/formatting", {{"textDocument", {{"uri", kUri}}}}).empty());
}

TEST_CASE("lsp server: incremental changes in UTF-16 columns") {
  Client client;
  client.initialize();
  std::string text =
      "flags { a }\noperation say(t: string);\nmission m {\n  simple say(t: \"😀\") { turn_on: b; "
      "}\n}\n";
  client.open(kUri, text);
  json first = client.diagnostics(kUri);
  json error;
  for (const json& d : first["diagnostics"]) {
    if (d["severity"] == 1) error = d;
  }
  REQUIRE(error.is_object());
  // `b` is at byte 35 of its line, UTF-16 column 33.
  CHECK(error["range"]["start"] == json{{"line", 3}, {"character", 33}});
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", kUri}, {"version", 2}}},
                 {"contentChanges", json::array({{{"range",
                                                   {{"start", {{"line", 3}, {"character", 33}}},
                                                    {"end", {{"line", 3}, {"character", 34}}}}},
                                                  {"text", "a"}}})}});
  json fixed = client.diagnostics(kUri);
  for (const json& d : fixed["diagnostics"]) CHECK(d["severity"] != 1);
}

TEST_CASE("lsp server: protocol errors") {
  Client client;
  CHECK(client.request("textDocument/hover", at(kUri, 0, 0))["error"]["code"] ==
        error_code::kServerNotInitialized);
  client.initialize();
  CHECK(client.request("initialize", json::object())["error"]["code"] ==
        error_code::kInvalidRequest);
  CHECK(client.request("no/such/method", json::object())["error"]["code"] ==
        error_code::kMethodNotFound);
  CHECK(client.request("textDocument/hover", at("file:///not/open.plan", 0, 0))["error"]["code"] ==
        error_code::kInvalidParams);
  CHECK(client.request("textDocument/hover", {{"textDocument", {{"uri", 3}}}})["error"]["code"] ==
        error_code::kInvalidParams);
  client.drain();

  auto errorOf = [&](const std::string& body) {
    client.raw(body);
    std::vector<json> replies = client.drain();
    REQUIRE(replies.size() == 1);
    return replies[0]["error"]["code"].get<int>();
  };
  CHECK(errorOf("{\"jsonrpc\":") == error_code::kParseError);
  CHECK(errorOf("[]") == error_code::kInvalidRequest);
  CHECK(errorOf(R"({"jsonrpc":"1.0","id":1,"method":"shutdown"})") == error_code::kInvalidRequest);
  CHECK(errorOf(R"({"jsonrpc":"2.0","id":1,"method":7})") == error_code::kInvalidRequest);
  CHECK(errorOf(R"({"jsonrpc":"2.0","id":{},"method":"shutdown"})") == error_code::kInvalidRequest);
  CHECK(errorOf(R"({"jsonrpc":"2.0","id":1,"method":"shutdown","params":3})") ==
        error_code::kInvalidRequest);
  client.raw(R"({"jsonrpc":"2.0","method":"no/such/notification"})");
  client.raw(R"({"jsonrpc":"2.0","id":99,"result":null})");  // a response: ignored
  CHECK(client.drain().empty());

  CHECK(client.result("shutdown", nullptr).is_null());
  CHECK(client.request("textDocument/hover", at(kUri, 0, 0))["error"]["code"] ==
        error_code::kInvalidRequest);
  CHECK(!client.server().exitRequested());
  client.notify("exit", nullptr);
  CHECK(client.server().exitRequested());
  CHECK(client.server().exitCode() == 0);

  Client abrupt;
  abrupt.initialize();
  abrupt.notify("exit", nullptr);
  CHECK(abrupt.server().exitRequested());
  CHECK(abrupt.server().exitCode() == 1);
}

TEST_CASE("lsp server: nesting and value limits, and no library text in replies") {
  Client client;
  client.initialize();
  auto refusal = [&](const std::string& body) {
    client.raw(body);
    std::vector<json> replies = client.drain();
    REQUIRE(replies.size() == 1);
    return replies[0]["error"];
  };
  // The limits themselves are accepted; one more is refused before a document is built.
  std::string deepest = std::string(kMaxJsonDepth - 1, '[') + std::string(kMaxJsonDepth - 1, ']');
  client.raw(R"({"jsonrpc":"2.0","method":"$/x","params":)" + deepest + "}");
  CHECK(client.drain().empty());
  json tooDeep = refusal(R"({"jsonrpc":"2.0","method":"$/x","params":[)" + deepest + "]}");
  CHECK(tooDeep["code"] == error_code::kInvalidRequest);
  CHECK(tooDeep["message"] ==
        "the message is nested deeper than 64 levels, more than the server accepts");

  std::string values = "[0";
  for (std::size_t i = 5; i < kMaxJsonValues; ++i) values += ",0";
  values += "]";  // with the object, its two strings and `params`: the limit exactly
  client.raw(R"({"jsonrpc":"2.0","method":"$/x","params":)" + values + "}");
  CHECK(client.drain().empty());
  json tooMany = refusal(R"({"jsonrpc":"2.0","method":"$/x","params":[)" + values + "]}");
  CHECK(tooMany["code"] == error_code::kInvalidRequest);
  CHECK(tooMany["message"] ==
        "the message has more than 100000 JSON values, more than the server accepts");
  CHECK(refusal("[" + values + ",]")["code"] == error_code::kParseError);

  // A parameter of the wrong type is told in the project's words.
  client.open(kUri, kPlan);
  json params = at(kUri, 1, 9);
  params["context"] = {{"includeDeclaration", "yes"}};
  json reply = client.request("textDocument/references", params);
  CHECK(reply["error"]["code"] == error_code::kInvalidParams);
  CHECK(reply["error"]["message"] == "`context.includeDeclaration` is not a boolean");
}

// --- worlds: checked against their plan, which gives them its names

const std::string kWorldUri = "file:///tmp/marie-lsp-unit/hall.world";

const std::string kWorldPlan =
    "flags { at_end }\n"
    "sensors { obstacle }\n"
    "enum place { hall, p2 }\n"
    "operation plan_path(target: place);\n"
    "operation drive_path(speed: speed = 0.4 m/s);\n"
    "mission hallway {\n"
    "  final: at_end;\n"
    "  simple plan_path(target: p2);\n"
    "  simple drive_path() { turn_on: at_end; }\n"
    "}\n";

const std::string kWorld =
    "world bumpy {\n"
    "  init: obstacle = false;\n"
    "  drive_paht -> ok after 3 s;\n"
    "  plan_path(target: p2) -> fail, ok;\n"
    "  at 2 s: at_end = true;\n"
    "}\n";

// The codes of the published diagnostics, in order.
std::vector<std::string> codes(const json& published) {
  std::vector<std::string> out;
  for (const json& d : published["diagnostics"]) out.push_back(d.value("code", ""));
  return out;
}

json worldRequest(Client& client, const std::string& method, const std::string& needle,
                  int shift = 0) {
  json params = {{"textDocument", {{"uri", kWorldUri}}}, {"position", positionOf(kWorld, needle)}};
  params["position"]["character"] = params["position"]["character"].get<int>() + shift;
  return client.result(method, params);
}

TEST_CASE("lsp server: a world is checked against the plan of its name") {
  Client client;
  client.initialize();
  client.open(kUri, kWorldPlan);
  client.open(kWorldUri, kWorld);
  json published = client.diagnostics(kWorldUri);
  REQUIRE(codes(published) == std::vector<std::string>{"E0701", "E0703"});
  const json& unknown = published["diagnostics"][0];
  CHECK(unknown["severity"] == 1);
  CHECK(unknown["range"]["start"] == positionOf(kWorld, "drive_paht"));
  CHECK(unknown["message"].get<std::string>().find("`drive_paht`") != std::string::npos);
  // The plan flag's note points into the plan.
  const json& planFlag = published["diagnostics"][1];
  CHECK(planFlag["range"]["start"] == positionOf(kWorld, "at_end"));
  REQUIRE(planFlag.contains("relatedInformation"));
  CHECK(planFlag["relatedInformation"][0]["location"]["uri"] == kUri);
  CHECK(planFlag["relatedInformation"][0]["location"]["range"]["start"] ==
        positionOf(kWorldPlan, "at_end"));

  // The fix-it of the misspelt operation is a quick fix in the world.
  json actions =
      client.result("textDocument/codeAction", {{"textDocument", {{"uri", kWorldUri}}},
                                                {"range", unknown["range"]},
                                                {"context", {{"diagnostics", json::array()}}}});
  REQUIRE(actions.size() == 1);
  CHECK(actions[0]["edit"]["changes"][kWorldUri][0]["newText"] == "drive_path");

  // Names of the world lead to the plan.
  json operation = worldRequest(client, "textDocument/definition", "plan_path");
  CHECK(operation["uri"] == kUri);
  CHECK(operation["range"]["start"] == positionOf(kWorldPlan, "plan_path"));
  json value = worldRequest(client, "textDocument/definition", "p2");
  CHECK(value["range"]["start"] == positionOf(kWorldPlan, "p2"));
  std::string sensor = worldRequest(client, "textDocument/hover", "obstacle")["contents"]["value"];
  CHECK(sensor.find("sensor flag") != std::string::npos);

  // The plan's open text is what the world is checked against.
  client.notify(
      "textDocument/didChange",
      {{"textDocument", {{"uri", kUri}, {"version", 2}}},
       {"contentChanges", json::array({{{"text", kWorldPlan + "operation drive_paht();\n"}}})}});
  CHECK(codes(client.diagnostics(kWorldUri)) == std::vector<std::string>{"E0703"});

  // A plan with errors: they are shown at the top of the world, whose rules wait.
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", kUri}, {"version", 3}}},
                 {"contentChanges", json::array({{{"text", kWorldPlan + "flags { at_end }\n"}}})}});
  json planBroken = client.diagnostics(kWorldUri);
  REQUIRE(codes(planBroken) == std::vector<std::string>{"E0306"});
  CHECK(planBroken["diagnostics"][0]["message"].get<std::string>().find("hall.plan") !=
        std::string::npos);
  CHECK(planBroken["diagnostics"][0]["range"]["start"] == json{{"line", 0}, {"character", 0}});
}

TEST_CASE("lsp server: a world without a plan has its syntax checked and says why not more") {
  Client client;
  client.initialize();
  const std::string uri = "file:///tmp/marie-lsp-unit-no-plan/alone.world";
  client.open(uri, kWorld);
  json published = client.diagnostics(uri);
  REQUIRE(published["diagnostics"].size() == 1);
  const json& note = published["diagnostics"][0];
  CHECK(note["severity"] == 3);
  CHECK(note["message"].get<std::string>().find("`alone.plan`") != std::string::npos);
  client.notify("textDocument/didChange",
                {{"textDocument", {{"uri", uri}, {"version", 2}}},
                 {"contentChanges", json::array({{{"text", "world w {\n  drive -> ;\n}\n"}}})}});
  CHECK(codes(client.diagnostics(uri)) == std::vector<std::string>{"E0101", ""});
}

TEST_CASE("lsp: the plan of a world is the one of its name, else the only one in its folder") {
  char pattern[] = "/tmp/marie-lsp-plans-XXXXXX";
  std::string folder = ::mkdtemp(pattern);
  auto touch = [&](const std::string& name) { std::ofstream(folder + "/" + name) << "\n"; };
  touch("a.plan");
  touch("b.plan");
  touch("notes.txt");
  std::map<std::string, std::string> none;
  CHECK(planOfWorld(folder + "/a.world", none) == folder + "/a.plan");
  CHECK(planOfWorld(folder + "/c.world", none).empty());  // two plans, neither of its name
  std::filesystem::remove(folder + "/b.plan");
  CHECK(planOfWorld(folder + "/c.world", none) == folder + "/a.plan");
  // Open documents count as files; one of the world's name wins.
  std::map<std::string, std::string> open = {{folder + "/c.plan", "mission m {}\n"}};
  CHECK(planOfWorld(folder + "/c.world", open) == folder + "/c.plan");
  std::map<std::string, std::string> other = {{folder + "/d.plan", "mission m {}\n"}};
  CHECK(planOfWorld(folder + "/c.world", other).empty());
  CHECK(planOfWorld("untitled:Untitled-1.world", none).empty());
  std::filesystem::remove_all(folder);
}

TEST_CASE("lsp server: completion in a world offers the plan's names") {
  Client client;
  client.initialize();
  client.open(kUri, kWorldPlan);
  client.open(kWorldUri, "");
  auto completeAt = [&](const std::string& text) {
    client.notify("textDocument/didChange", {{"textDocument", {{"uri", kWorldUri}, {"version", 2}}},
                                             {"contentChanges", json::array({{{"text", text}}})}});
    Position p = LineIndex(text).position(static_cast<std::uint32_t>(text.size()));
    return labels(client.result("textDocument/completion", at(kWorldUri, p.line, p.character)));
  };
  CHECK(completeAt("") == std::vector<std::string>{"world"});
  std::vector<std::string> start = completeAt("world w {\n  ");
  for (const char* name : {"init", "at", "on", "plan_path", "drive_path"}) CHECK(has(start, name));
  CHECK(!has(start, "at_end"));
  CHECK(!has(start, "hallway"));
  CHECK(completeAt("world w {\n  init: ") == std::vector<std::string>{"obstacle"});
  CHECK(completeAt("world w {\n  at 2 s: obstacle = true, ") ==
        std::vector<std::string>{"obstacle"});
  CHECK(completeAt("world w {\n  on ") == std::vector<std::string>{"plan_path", "drive_path"});
  CHECK(completeAt("world w {\n  drive_path(") == std::vector<std::string>{"speed"});
  CHECK(completeAt("world w {\n  plan_path(target: ") == std::vector<std::string>{"hall", "p2"});
  CHECK(completeAt("world w {\n  plan_path -> ") == std::vector<std::string>{"ok", "fail"});
  CHECK(completeAt("world w {\n  plan_path -> fail after 1 s, ") ==
        std::vector<std::string>{"ok", "fail"});
  CHECK(completeAt("world w {\n  plan_path -> ok @ 0.5 | ") ==
        std::vector<std::string>{"ok", "fail"});
  CHECK(completeAt("world w {\n  plan_path -> ok after ").empty());
}

TEST_CASE("lsp server: every prefix of an example plan") {
  std::ifstream in(std::string(MARIE_SOURCE_DIR) + "/examples/quickstart/delivery.plan");
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string full = buffer.str();
  REQUIRE(full.size() > 500);
  Client client;
  client.initialize();
  client.open(kUri, "");
  const char* methods[] = {"textDocument/hover", "textDocument/definition",
                           "textDocument/references", "textDocument/completion"};
  for (std::size_t length = 0; length <= full.size(); ++length) {
    std::string prefix = full.substr(0, length);
    client.notify("textDocument/didChange",
                  {{"textDocument", {{"uri", kUri}, {"version", static_cast<int>(length)}}},
                   {"contentChanges", json::array({{{"text", prefix}}})}});
    json published = client.diagnostics(kUri);
    CHECK(published["version"] == length);
    LineIndex lines(prefix);
    Position end = lines.position(static_cast<std::uint32_t>(length));
    Position middle = lines.position(static_cast<std::uint32_t>(length / 2));
    for (const char* method : methods) {
      for (Position p : {end, middle}) {
        json response = client.request(method, at(kUri, p.line, p.character));
        REQUIRE_MESSAGE(response.contains("result"),
                        method << " at " << length << ": " << response.dump());
      }
    }
    CHECK(client.request("textDocument/documentSymbol", {{"textDocument", {{"uri", kUri}}}})
              .contains("result"));
    CHECK(client.request("textDocument/formatting", {{"textDocument", {{"uri", kUri}}}})
              .contains("result"));
  }
}

TEST_CASE("lsp server: every prefix of an example world, against its plan") {
  auto read = [](const std::string& name) {
    std::ifstream in(std::string(MARIE_SOURCE_DIR) + "/examples/quickstart/" + name);
    std::stringstream buffer;
    buffer << in.rdbuf();
    return buffer.str();
  };
  std::string full = read("delivery.world");
  REQUIRE(full.size() > 200);
  Client client;
  client.initialize();
  const std::string planUri = "file:///tmp/marie-lsp-unit/delivery.plan";
  const std::string worldUri = "file:///tmp/marie-lsp-unit/delivery.world";
  client.open(planUri, read("delivery.plan"));
  client.open(worldUri, "");
  for (std::size_t length = 0; length <= full.size(); ++length) {
    std::string prefix = full.substr(0, length);
    client.notify("textDocument/didChange",
                  {{"textDocument", {{"uri", worldUri}, {"version", static_cast<int>(length)}}},
                   {"contentChanges", json::array({{{"text", prefix}}})}});
    json published = client.diagnostics(worldUri);
    CHECK(published["version"] == length);
    // The whole world is clean against its plan.
    if (length == full.size()) CHECK(published["diagnostics"].empty());
    Position end = LineIndex(prefix).position(static_cast<std::uint32_t>(length));
    for (const char* method : {"textDocument/hover", "textDocument/definition",
                               "textDocument/completion", "textDocument/documentSymbol"}) {
      json response = client.request(method, at(worldUri, end.line, end.character));
      REQUIRE_MESSAGE(response.contains("result"),
                      method << " at " << length << ": " << response.dump());
    }
  }
}

}  // namespace
