// The wire format of the planner service (docs/runtime.md, "The planner
// service"): the request a client encodes, the server's decoding of it and
// its answer, and the escaping of text that comes from the other side.
#include <cstdio>
#include <exception>
#include <vector>

#include "remote/remote_planner.hpp"
#include "remote/wire.hpp"

namespace marie::remote {
namespace {

using wire::Json;

bool bit(const std::uint64_t* words, ir::FlagId f) {
  return (words[f / 64] >> (f % 64)) & 1u;
}

void setBit(std::vector<std::uint64_t>& words, ir::FlagId f) {
  words[f / 64] |= std::uint64_t{1} << (f % 64);
}

std::string literal(const ir::Program& program, ir::FlagId flag, bool value) {
  std::string text = value ? "" : "!";  // built in place: GCC 12 misreports `"!" + string`
  text += program.str(program.flags[flag].name);
  return text;
}

// The length of the UTF-8 sequence that starts `text`, 0 when it is not one.
std::size_t sequenceLength(std::string_view text) {
  auto byte = [&](std::size_t i) { return static_cast<unsigned char>(text[i]); };
  auto continuation = [&](std::size_t i, unsigned char low = 0x80, unsigned char high = 0xbf) {
    return i < text.size() && byte(i) >= low && byte(i) <= high;
  };
  unsigned char lead = byte(0);
  if (lead < 0x80) return 1;
  if (lead >= 0xc2 && lead <= 0xdf) return continuation(1) ? 2 : 0;
  if (lead >= 0xe0 && lead <= 0xef) {
    unsigned char low = lead == 0xe0 ? 0xa0 : 0x80;   // no overlong form
    unsigned char high = lead == 0xed ? 0x9f : 0xbf;  // no surrogate
    return continuation(1, low, high) && continuation(2) ? 3 : 0;
  }
  if (lead >= 0xf0 && lead <= 0xf4) {
    unsigned char low = lead == 0xf0 ? 0x90 : 0x80;
    unsigned char high = lead == 0xf4 ? 0x8f : 0xbf;  // at most U+10FFFF
    return continuation(1, low, high) && continuation(2) && continuation(3) ? 4 : 0;
  }
  return 0;
}

char32_t decode(std::string_view sequence) {
  auto byte = [&](std::size_t i) {
    return static_cast<char32_t>(static_cast<unsigned char>(sequence[i]));
  };
  switch (sequence.size()) {
    case 1:
      return byte(0);
    case 2:
      return (byte(0) & 0x1f) << 6 | (byte(1) & 0x3f);
    case 3:
      return (byte(0) & 0x0f) << 12 | (byte(1) & 0x3f) << 6 | (byte(2) & 0x3f);
    default:
      return (byte(0) & 0x07) << 18 | (byte(1) & 0x3f) << 12 | (byte(2) & 0x3f) << 6 |
             (byte(3) & 0x3f);
  }
}

// C1 controls, line and paragraph separators, bidirectional overrides and
// isolates: shown escaped, since a terminal would act on them.
bool invisible(char32_t c) {
  return (c >= 0x80 && c < 0xa0) || c == 0x2028 || c == 0x2029 || (c >= 0x202a && c <= 0x202e) ||
         (c >= 0x2066 && c <= 0x2069);
}

std::string backticked(std::string_view text) {
  std::string out = "`";
  out += escapeText(text, 80);
  out += '`';
  return out;
}

// The value a request line carries for `key`, as a list of strings; an error
// message when it is not one.
std::optional<std::string> stringList(const Json& request, const char* key, bool required,
                                      const char* what, std::vector<std::string_view>& out) {
  auto found = request.find(key);
  if (found == request.end()) {
    if (!required) return std::nullopt;
    return std::string("the request has no `") + key + "` (" + what + ")";
  }
  if (!found->is_array()) return std::string("`") + key + "` must be " + what;
  for (const Json& item : *found) {
    if (!item.is_string()) return std::string("`") + key + "` must be " + what;
    out.push_back(item.get_ref<const std::string&>());
  }
  return std::nullopt;
}

std::string errorAnswer(const std::string& message) {
  return Json{{"version", kProtocolVersion}, {"error", message}}.dump();
}

}  // namespace

std::string escapeText(std::string_view text, std::size_t maxBytes) {
  std::string out;
  char hex[16];
  for (std::size_t i = 0; i < text.size();) {
    if (out.size() >= maxBytes) {
      out += "...";
      break;
    }
    std::size_t length = sequenceLength(text.substr(i));
    if (length == 0) {
      std::snprintf(hex, sizeof hex, "\\x%02X", static_cast<unsigned char>(text[i]));
      out += hex;
      ++i;
      continue;
    }
    std::string_view sequence = text.substr(i, length);
    char32_t c = decode(sequence);
    if (c < 0x20 || c == 0x7f) {
      std::snprintf(hex, sizeof hex, "\\x%02X", static_cast<unsigned>(c));
      out += hex;
    } else if (invisible(c)) {
      std::snprintf(hex, sizeof hex, "\\u{%04X}", static_cast<unsigned>(c));
      out += hex;
    } else {
      out += sequence;
    }
    i += length;
  }
  return out;
}

bool validUtf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    std::size_t length = sequenceLength(text.substr(i));
    if (length == 0) return false;
    i += length;
  }
  return true;
}

std::optional<Json> wire::parseLine(std::string_view line, std::string& why) {
  if (!validUtf8(line)) {
    why = "is not valid UTF-8";
    return std::nullopt;
  }
  bool tooDeep = false;
  Json::parser_callback_t limitDepth = [&tooDeep](int depth, Json::parse_event_t event, Json&) {
    if ((event == Json::parse_event_t::object_start || event == Json::parse_event_t::array_start) &&
        depth >= kMaxDepth) {
      tooDeep = true;
    }
    return !tooDeep;
  };
  try {
    Json value = Json::parse(line.begin(), line.end(), limitDepth);
    if (tooDeep) {
      why = "nests deeper than " + std::to_string(kMaxDepth) + " levels";
      return std::nullopt;
    }
    return value;
  } catch (const Json::parse_error& e) {
    why = "is not JSON (at byte " + std::to_string(e.byte) + ")";
  } catch (const std::exception&) {
    why = "is not JSON";  // a number out of range
  }
  return std::nullopt;
}

std::string encodeRequest(const ir::Program& program, const runtime::PlanRequest& request) {
  Json status = Json::array(), goals = Json::array(), during = Json::array(),
       excluded = Json::array();
  for (ir::FlagId f = 0; f < program.flags.size(); ++f) {
    if (bit(request.status, f)) status.push_back(program.str(program.flags[f].name));
    if (bit(request.duringMustTrue, f)) during.push_back(literal(program, f, true));
    if (bit(request.duringMustFalse, f)) during.push_back(literal(program, f, false));
  }
  for (const runtime::Goal& g : request.goals) goals.push_back(literal(program, g.flag, g.value));
  for (ir::MacroId m = 0; m < request.excluded.size(); ++m) {
    if (request.excluded[m]) excluded.push_back(program.str(program.macros[m].name));
  }
  Json j = {{"version", kProtocolVersion},
            {"status", status},
            {"goals", goals},
            {"during", during},
            {"excluded", excluded}};
  return j.dump();
}

RequestAnswerer::RequestAnswerer(const ir::Program& program, runtime::Planner& planner)
    : program_(program), planner_(planner) {
  for (ir::FlagId f = 0; f < program.flags.size(); ++f)
    flags_.emplace(program.str(program.flags[f].name), f);
  for (ir::MacroId m = 0; m < program.macros.size(); ++m)
    macros_.emplace(program.str(program.macros[m].name), m);
}

std::string RequestAnswerer::answer(std::string_view line, runtime::Random& random) {
  std::string why;
  std::optional<Json> request = wire::parseLine(line, why);
  if (!request) return errorAnswer("the request " + why);
  if (!request->is_object()) return errorAnswer("the request must be a JSON object");
  auto version = request->find("version");
  if (version == request->end()) {
    return errorAnswer("the request has no `version`: this server speaks protocol version " +
                       std::to_string(kProtocolVersion));
  }
  if (!version->is_number_integer() || *version != kProtocolVersion) {
    return errorAnswer("the request is of protocol version " + backticked(version->dump()) +
                       ": this server speaks version " + std::to_string(kProtocolVersion));
  }

  std::vector<std::string_view> statusNames, goalTexts, duringTexts, excludedNames;
  for (auto error : {
           stringList(*request, "status", true, "an array of the names of the true flags",
                      statusNames),
           stringList(*request, "goals", true, "an array of flag literals", goalTexts),
           stringList(*request, "during", false, "an array of flag literals", duringTexts),
           stringList(*request, "excluded", false, "an array of macro names", excludedNames),
       }) {
    if (error) return errorAnswer(*error);
  }

  std::optional<std::string> error;
  auto parseLiteral = [&](std::string_view text, const char* key) -> std::optional<runtime::Goal> {
    bool negated = text.starts_with('!');
    auto found = flags_.find(text.substr(negated ? 1 : 0));
    if (found == flags_.end()) {
      error = "unknown flag " + backticked(text) + " in `" + key + "`";
      return std::nullopt;
    }
    return runtime::Goal{found->second, !negated};
  };

  std::vector<std::uint64_t> status(program_.flagWords, 0), duringTrue(program_.flagWords, 0),
      duringFalse(program_.flagWords, 0);
  for (std::string_view name : statusNames) {
    if (name.starts_with('!')) {
      return errorAnswer("`status` lists the flags that are true: " + backticked(name) +
                         " is not a flag name");
    }
    std::optional<runtime::Goal> g = parseLiteral(name, "status");
    if (!g) return errorAnswer(*error);
    setBit(status, g->flag);
  }
  for (std::string_view text : duringTexts) {
    std::optional<runtime::Goal> g = parseLiteral(text, "during");
    if (!g) return errorAnswer(*error);
    setBit(g->value ? duringTrue : duringFalse, g->flag);
  }
  runtime::PlanRequest plan;
  plan.status = status.data();
  plan.duringMustTrue = duringTrue.data();
  plan.duringMustFalse = duringFalse.data();
  for (std::string_view text : goalTexts) {
    std::optional<runtime::Goal> g = parseLiteral(text, "goals");
    if (!g) return errorAnswer(*error);
    plan.goals.push_back(*g);
  }
  // A macro the server does not know cannot be chosen anyway.
  plan.excluded.assign(program_.macros.size(), false);
  for (std::string_view name : excludedNames) {
    auto found = macros_.find(name);
    if (found != macros_.end()) plan.excluded[found->second] = true;
  }

  std::optional<runtime::PlanChoice> choice;
  try {
    choice = planner_.choose(plan, random);
  } catch (const std::exception& e) {
    return errorAnswer("the planner `" + planner_.name() + "` failed: " + escapeText(e.what()));
  }
  Json answer = {{"version", kProtocolVersion}, {"macro", nullptr}};
  auto macroName = [&](ir::MacroId m) { return program_.str(program_.macros[m].name); };
  auto literals = [&](const std::vector<runtime::Goal>& goals) {
    Json list = Json::array();
    for (const runtime::Goal& g : goals) list.push_back(literal(program_, g.flag, g.value));
    return list;
  };
  if (choice) {
    answer["macro"] = macroName(choice->macro);
    answer["step"] = runtime::stepName(choice->step);
    // The explanation (docs/runtime.md, "The planner service"): fields an
    // older client does not read.
    const runtime::PlanExplanation& why = choice->explanation;
    if (!why.candidates.empty()) {
      Json candidates = Json::array();
      for (ir::MacroId m : why.candidates) candidates.push_back(macroName(m));
      answer["candidates"] = std::move(candidates);
    }
    if (why.forLiteral)
      answer["for"] = literal(program_, why.forLiteral->flag, why.forLiteral->value);
    if (why.from != runtime::kNoMacro) answer["from"] = macroName(why.from);
  } else if (std::optional<runtime::NoChoiceExplanation> missing = planner_.explainNoChoice(plan)) {
    if (!missing->unachievable.empty()) answer["unachievable"] = literals(missing->unachievable);
    if (!missing->blocked.empty()) {
      Json blocked = Json::array();
      for (const runtime::BlockedMacro& b : missing->blocked)
        blocked.push_back({{"macro", macroName(b.macro)}, {"unmet", literals(b.unmet)}});
      answer["blocked"] = std::move(blocked);
    }
    if (!missing->excluded.empty()) {
      Json excluded = Json::array();
      for (ir::MacroId m : missing->excluded) excluded.push_back(macroName(m));
      answer["excluded"] = std::move(excluded);
    }
    if (!missing->context.empty()) answer["context"] = literals(missing->context);
  }
  return answer.dump();
}

std::string answerRequest(const ir::Program& program, runtime::Planner& local,
                          runtime::Random& random, const std::string& line) {
  return RequestAnswerer(program, local).answer(line, random);
}

}  // namespace marie::remote
