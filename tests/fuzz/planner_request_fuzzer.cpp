// libFuzzer target: arbitrary bytes as the request lines a client of `marie
// planner serve` sends (docs/runtime.md, "The planner service"), each
// answered as the server answers it, for the plan of the quick start. Crashes,
// sanitizer reports, and an answer that is not one line of the protocol are
// findings; so is escaped text that still holds a control character or a
// byte that is not UTF-8.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "compiler/compile.hpp"
#include "remote/remote_planner.hpp"
#include "runtime/planner.hpp"

namespace {

using namespace marie;

// examples/quickstart/delivery.plan, without its comments.
constexpr const char* kDelivery = R"(
flags { localized = true, route_planned, at_room, delivered }
sensors { person_ahead }
operation plan_route(to: string);
operation drive_route(speed: speed = 0.5 m/s);
operation wait(time: duration);
operation hand_over();
macro replan_route { initial: localized; final: route_planned;
  simple plan_route(to: "room 2") { turn_on: route_planned; } }
macro let_pass { initial: person_ahead; final: !person_ahead; simple wait(time: 2 s); }
macro drive_rest { initial: route_planned, !person_ahead; during: !person_ahead; final: at_room;
  simple drive_route(speed: 0.3 m/s) { turn_on: at_room; } }
macro hand_over_parcel { initial: at_room; final: delivered;
  simple hand_over() { turn_on: delivered; } }
mission deliver { initial: localized; final: delivered; max_replans: 8;
  simple plan_route(to: "room 2") { turn_on: route_planned; }
  simple drive_route() { initial: route_planned; during: !person_ahead; turn_on: at_room; }
  simple hand_over() { initial: at_room; turn_on: delivered; } }
)";

void require(bool holds) {
  if (!holds) __builtin_trap();
}

struct Service {
  Service() {
    compiler::CompileOptions options;
    options.overlays["/fuzz/delivery.plan"] = kDelivery;
    compilation = std::make_unique<compiler::Compilation>(
        compiler::compileFile("/fuzz/delivery.plan", options));
    require(compilation->program.has_value());
    planner = runtime::makePlanner("marie2001", *compilation->program);
    answerer = std::make_unique<remote::RequestAnswerer>(*compilation->program, *planner);
  }
  std::unique_ptr<compiler::Compilation> compilation;
  std::unique_ptr<runtime::Planner> planner;
  std::unique_ptr<remote::RequestAnswerer> answerer;
};

// One line of the protocol: a JSON object, UTF-8, no newline, an answer or an
// error. An error may quote the request (an unknown flag's name), so the JSON
// library's wording is a finding only when the request does not carry it.
void checkAnswer(const std::string& answer, std::string_view request) {
  require(answer.size() >= 2 && answer.front() == '{' && answer.back() == '}');
  require(answer.find('\n') == std::string::npos);
  require(remote::validUtf8(answer));
  require(answer.find("\"error\":") != std::string::npos ||
          answer.find("\"macro\":") != std::string::npos);
  require(request.find("json.exception") != std::string_view::npos ||
          answer.find("json.exception") == std::string::npos);
}

void checkEscaped(std::string_view text) {
  std::string escaped = remote::escapeText(text, 64);
  require(remote::validUtf8(escaped));
  for (char c : escaped) require(static_cast<unsigned char>(c) >= 0x20 && c != 0x7f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Service service;
  runtime::Random random(0);
  std::string_view input(reinterpret_cast<const char*>(data), size);
  // As the server splits what it receives: one request per line.
  for (std::size_t start = 0; start <= input.size();) {
    std::size_t end = input.find('\n', start);
    if (end == std::string_view::npos) end = input.size();
    std::string_view line = input.substr(start, end - start);
    checkAnswer(service.answerer->answer(line, random), line);
    start = end + 1;
  }
  checkEscaped(input);
  return 0;
}
