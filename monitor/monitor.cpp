#include "monitor/monitor.hpp"

#include <algorithm>
#include <charconv>

#include <nlohmann/json.hpp>

#include "monitor/http.hpp"
#include "monitor/web_files.hpp"

namespace marie::monitor {
namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// How often the world's path and echoes are read: reading copies them.
constexpr auto kWorldSampleEvery = std::chrono::milliseconds(100);
// A stream that has nothing to send says so this often, which also finds
// a page that went away.
constexpr auto kKeepAliveEvery = std::chrono::seconds(2);
constexpr std::size_t kEchoesPerSample = 400;
constexpr const char* kJson = "application/json; charset=utf-8";

// The literals of condition `c` as the language writes them: `a, !b`.
std::string conditionText(const ir::Program& p, ir::CondId c, bool trueHalf, bool falseHalf) {
  std::string out;
  if (c == ir::kEmpty) return out;
  p.forEachLiteral(c, [&](ir::FlagId flag, bool value) {
    if ((value && !trueHalf) || (!value && !falseHalf)) return;
    if (!out.empty()) out += ", ";
    if (!value && trueHalf) out += '!';
    out += p.str(p.flags[flag].name);
  });
  return out;
}

// One node as the page reads it: [parent, name, kind, initial, during,
// final, turn_on, turn_off], the parent an index into the same list (-1 for
// the root).
Json treeOf(const ir::Program& p, ir::NodeId root) {
  Json nodes = Json::array();
  std::vector<std::pair<ir::NodeId, int>> stack{{root, -1}};
  while (!stack.empty()) {
    auto [n, parent] = stack.back();
    stack.pop_back();
    const ir::Node& node = p.nodes[n];
    int index = static_cast<int>(nodes.size());
    std::string kind(ir::kindName(node.kind));
    if (node.kind == ir::NodeKind::Action && node.concurrencyAny) kind += " any";
    nodes.push_back(Json::array(
        {parent, std::string(p.str(node.name)), kind, conditionText(p, node.initial, true, true),
         conditionText(p, node.during, true, true), conditionText(p, node.final, true, true),
         conditionText(p, node.turns, true, false), conditionText(p, node.turns, false, true)}));
    // Children pushed last first, so that they come out in order.
    std::vector<ir::NodeId> children;
    for (ir::NodeId c = node.firstChild; c != ir::kNone; c = p.nodes[c].nextSibling) {
      children.push_back(c);
    }
    for (auto c = children.rbegin(); c != children.rend(); ++c) stack.emplace_back(*c, index);
  }
  return nodes;
}

Json mapOf(const runtime::MapDrawing& m) {
  auto rect = [](const runtime::MapRect& r) {
    return Json::array({r.min.x, r.min.y, r.max.x, r.max.y});
  };
  Json styles = Json::array();
  for (const auto& s : m.styles) styles.push_back({{"name", s.name}, {"colour", s.colour}});
  Json areas = Json::array();
  for (const auto& a : m.areas) areas.push_back({{"name", a.name}, {"rect", rect(a.rect)}});
  Json blocks = Json::array();
  for (const auto& b : m.blocks) {
    blocks.push_back({{"label", b.label}, {"rect", rect(b.rect)}, {"style", b.style}});
  }
  Json lines = Json::array();
  for (const auto& l : m.lines) {
    lines.push_back({{"a", {l.a.x, l.a.y}}, {"b", {l.b.x, l.b.y}}, {"style", l.style}});
  }
  Json places = Json::array();
  for (const auto& p : m.places) {
    places.push_back({{"name", p.name}, {"at", {p.at.x, p.at.y}}, {"start", p.start}});
  }
  return {{"bounds", rect(m.bounds)}, {"styles", styles}, {"areas", areas},
          {"blocks", blocks},         {"lines", lines},   {"places", places}};
}

std::string sseMessage(std::string_view name, const std::string& data) {
  std::string out = "event: ";
  out += name;
  out += "\ndata: ";
  out += data;  // JSON from nlohmann has no raw line breaks
  out += "\n\n";
  return out;
}

}  // namespace

bool parseListenAddress(const std::string& text, MonitorOptions& options, std::string& error) {
  std::string host = "127.0.0.1";
  std::string port = text;
  if (auto colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
      host = host.substr(1, host.size() - 2);
    }
    if (host.empty()) {
      error = "expects [HOST:]PORT such as `8080` or `0.0.0.0:8080`, found `" + text + "`";
      return false;
    }
  }
  int value = -1;
  auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value < 0 ||
      value > 65535 || port.front() == '+' || port.front() == '-') {
    error = "expects a port from 0 to 65535 (0: a free one), found `" + port + "`";
    return false;
  }
  options.host = host;
  options.port = value;
  return true;
}

// A page's stream: the batches waiting for it, and whether it fell behind.
struct Monitor::Client {
  std::deque<std::string> queue;
  std::size_t bytes = 0;
  bool resync = true;  // the first message is always a snapshot
  bool gone = false;
};

Monitor::Monitor(const ir::Program* program, MonitorOptions options)
    : program_(program), options_(std::move(options)) {
  paused_ = options_.control && options_.startPaused;
  if (program_ != nullptr) {
    for (const ir::Flag& f : program_->flags) {
      flagNames_.emplace_back(program_->str(f.name));
      flags_[flagNames_.back()] = FlagState{f.initial, "", 0};
    }
  }
}

Monitor::~Monitor() {
  close();
}

void Monitor::watchWorld(runtime::Observable* world) {
  world_ = world;
  if (world_ != nullptr) world_->recordEchoes(true);
}

void Monitor::onStop(std::function<void()> stop) {
  stop_ = std::move(stop);
}

void Monitor::onHold(std::function<void(bool held)> hold) {
  hold_ = std::move(hold);
}

void Monitor::replay(std::vector<std::string> events) {
  replayMode_ = true;
  replayEvents_ = std::move(events);
}

std::string Monitor::url() const {
  std::string host =
      options_.host == "0.0.0.0" || options_.host.empty() ? "127.0.0.1" : options_.host;
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return "http://" + host + ":" + std::to_string(port_) + "/";
}

std::string Monitor::structureJson() const {
  Json j;
  j["mode"] = replayMode_ ? "replay" : "live";
  j["control"] = options_.control && !replayMode_;
  j["title"] = options_.title;
  j["flags"] = Json::array();
  j["tree"] = Json::array();
  j["macros"] = Json::object();
  if (program_ != nullptr) {
    for (const ir::Flag& f : program_->flags) {
      j["flags"].push_back(
          {{"name", program_->str(f.name)}, {"sensor", f.sensor}, {"initial", f.initial}});
    }
    if (program_->mission != ir::kNone) j["tree"] = treeOf(*program_, program_->mission);
    for (const ir::Macro& m : program_->macros) {
      j["macros"][std::string(program_->str(m.name))] = treeOf(*program_, m.root);
    }
  }
  j["map"] = world_ != nullptr ? mapOf(world_->map()) : Json(nullptr);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

std::string Monitor::snapshotJson() const {
  Json j;
  j["seq"] = seq_;
  j["t"] = now_;
  j["paused"] = paused_;
  j["ended"] = closing_;
  Json replans = Json::array();
  for (const std::string& r : replans_) replans.push_back(Json::parse(r));
  j["replans"] = std::move(replans);
  Json nodes = Json::object();
  for (const auto& [path, s] : nodes_) nodes[path] = Json::array({s.state, s.reason});
  j["nodes"] = std::move(nodes);
  Json flags = Json::array();
  for (const std::string& name : flagNames_) {
    const FlagState& f = flags_.at(name);
    flags.push_back(Json::array({name, f.value, f.by, f.t}));
  }
  j["flags"] = std::move(flags);
  Json timeline = Json::array();
  for (const std::string& e : timeline_) timeline.push_back(Json::parse(e));
  j["timeline"] = std::move(timeline);
  j["mission"] = mission_.empty() ? Json(nullptr) : Json::parse(mission_);
  Json path = Json::array();
  for (const auto& p : path_) path.push_back(Json::array({p[0], p[1], p[2]}));
  j["path"] = std::move(path);
  j["echoes"] = Json::parse(echoesJson_);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

void Monitor::event(const marie::TraceEvent& e) {
  std::string line = marie::JsonTraceWriter::toJson(e);
  std::lock_guard lock(mutex_);
  now_ = e.t;
  switch (e.kind) {
    case EventKind::Start:
      nodes_[e.node] = {"running", ""};
      break;
    case EventKind::Success:
      nodes_[e.node] = {"succeeded", ""};
      break;
    case EventKind::Skip:
      nodes_[e.node] = {"skipped", ""};
      break;
    case EventKind::Failure:
      nodes_[e.node] = {"failed", e.reason};
      break;
    case EventKind::Replan:
      replans_.push_back(line);
      break;
    case EventKind::ReplanFailed:
      break;
    case EventKind::PlannerWait:  // the node stays running; the timeline shows the wait
      break;
    case EventKind::Flag: {
      auto [it, added] = flags_.try_emplace(e.flag);
      if (added) flagNames_.push_back(e.flag);
      it->second = FlagState{e.value, e.by, e.t};
      break;
    }
    case EventKind::Mission:
      mission_ = line;
      break;
  }
  timeline_.push_back(line);
  while (timeline_.size() > options_.timelineEvents) timeline_.pop_front();
  pending_.push_back(std::move(line));
}

void Monitor::sampleWorld(Millis now, std::string& robot, bool last) {
  if (world_ == nullptr) return;
  auto wall = Clock::now();
  if (!last && wall - lastSample_ < kWorldSampleEvery) return;
  lastSample_ = wall;
  Json added = Json::array();
  std::vector<runtime::PathSample> trajectory = world_->trajectory();
  for (std::size_t i = std::min(pathSeen_, trajectory.size()); i < trajectory.size(); ++i) {
    const auto& s = trajectory[i];
    added.push_back(Json::array({s.t, s.truth.x, s.truth.y}));
    path_.push_back({static_cast<double>(s.t), s.truth.x, s.truth.y});
  }
  pathSeen_ = trajectory.size();
  // The path is thinned to every other point once it is long: bounded, and
  // still its shape.
  if (path_.size() > options_.pathPoints) {
    std::vector<std::array<double, 3>> thinned;
    for (std::size_t i = 0; i < path_.size(); i += 2) thinned.push_back(path_[i]);
    thinned.push_back(path_.back());
    path_ = std::move(thinned);
  }
  // The echoes of the latest sensor cycles only: what the robot hears now.
  std::vector<runtime::RangeEcho> echoes = world_->echoes();
  std::size_t from = std::max(
      std::min(echoesSeen_, echoes.size()),
      echoes.size() > kEchoesPerSample ? echoes.size() - kEchoesPerSample : std::size_t{0});
  Json recent = Json::array();
  if (!echoes.empty()) {
    Millis last = echoes.back().t;
    for (std::size_t i = from; i < echoes.size(); ++i) {
      const auto& e = echoes[i];
      if (e.t + 500 < last) continue;
      recent.push_back(Json::array({e.from.x, e.from.y, e.to.x, e.to.y, e.wide, e.maxRange}));
    }
  }
  if (echoes.size() > echoesSeen_) echoesJson_ = recent.dump();
  echoesSeen_ = echoes.size();
  runtime::MapPoint at = world_->truePosition();
  Json r = {{"t", now}, {"path", added}, {"at", {at.x, at.y}}};
  if (echoes.size() > 0) r["echoes"] = Json::parse(echoesJson_);
  robot = r.dump();
}

void Monitor::deliver(const std::string& message) {
  for (const auto& client : clients_) {
    if (client->resync) continue;  // it will read a snapshot instead
    if (client->bytes + message.size() > options_.clientQueueBytes) {
      // Too slow: what it has not read is dropped, and a snapshot replaces it.
      client->queue.clear();
      client->bytes = 0;
      client->resync = true;
      continue;
    }
    client->queue.push_back(message);
    client->bytes += message.size();
  }
  changed_.notify_all();
}

void Monitor::publish(Millis now) {
  publishBatch(now, false);
}

void Monitor::publishBatch(Millis now, bool last) {
  std::string robot;
  std::lock_guard lock(mutex_);
  if (now > now_) now_ = now;
  sampleWorld(now_, robot, last);
  // A tick without events still moves the page's clock: always when paused
  // (a step), else at most ten times a second.
  auto wall = Clock::now();
  bool clockDue =
      now_ != publishedTime_ && (last || paused_ || wall - lastPublish_ >= kWorldSampleEvery);
  if (pending_.empty() && robot.empty() && !clockDue) return;
  lastPublish_ = wall;
  publishedTime_ = now_;
  ++seq_;
  std::string batch = "{\"seq\":" + std::to_string(seq_) + ",\"t\":" + std::to_string(now_) +
                      ",\"paused\":" + (paused_ ? "true" : "false") + ",\"events\":[";
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    if (i > 0) batch += ',';
    batch += pending_[i];
  }
  batch += "]";
  if (!robot.empty()) batch += ",\"robot\":" + robot;
  batch += "}";
  pending_.clear();
  deliver(sseMessage("batch", batch));
}

Clock::duration Monitor::betweenTicks(Millis now) {
  publish(now);
  std::unique_lock lock(mutex_);
  if (!paused_ || closing_) return {};
  if (steps_ > 0) {
    --steps_;
    return {};
  }
  auto began = Clock::now();
  deliver(sseMessage("control", "{\"paused\":true,\"t\":" + std::to_string(now_) + "}"));
  // The world is told without the lock: its answer may take a while, and the
  // page's requests must not wait on it.
  if (hold_) {
    lock.unlock();
    hold_(true);
    lock.lock();
  }
  auto interrupted = [&] { return options_.interrupt && options_.interrupt->requested(); };
  while (!changed_.wait_for(lock, std::chrono::milliseconds(100), [&] {
    return !paused_ || steps_ > 0 || stopRequested_ || closing_ || interrupted();
  })) {
  }
  if (steps_ > 0) --steps_;
  const bool goesOn = !stopRequested_ && !closing_ && !interrupted();
  deliver(sseMessage("control", std::string("{\"paused\":") + (paused_ ? "true" : "false") +
                                    ",\"t\":" + std::to_string(now_) + "}"));
  lock.unlock();
  if (hold_ && goesOn) hold_(false);
  return Clock::now() - began;
}

bool Monitor::stopRequested() const {
  std::lock_guard lock(mutex_);
  return stopRequested_;
}

std::string Monitor::control(const std::string& action) {
  std::function<void()> stop;
  {
    std::lock_guard lock(mutex_);
    if (closing_) return "the run is over";
    if (action == "pause") {
      paused_ = true;
      steps_ = 0;
    } else if (action == "resume") {
      paused_ = false;
      steps_ = 0;
    } else if (action == "step") {
      paused_ = true;
      ++steps_;
    } else if (action == "stop") {
      if (!stopRequested_) stop = stop_;
      stopRequested_ = true;
      paused_ = false;
    } else {
      return "unknown action `" + action + "`: pause, resume, step or stop";
    }
    changed_.notify_all();
  }
  if (stop) stop();
  return "";
}

bool Monitor::serveStream(const std::shared_ptr<Client>& client, http::Stream& stream) {
  std::unique_lock lock(mutex_);
  auto lastWrite = Clock::now();
  while (true) {
    changed_.wait_for(lock, std::chrono::milliseconds(250),
                      [&] { return client->resync || !client->queue.empty() || closing_; });
    std::string out;
    if (client->resync) {
      client->resync = false;
      out = sseMessage("snapshot", snapshotJson());
    } else {
      while (!client->queue.empty()) {
        out += client->queue.front();
        client->queue.pop_front();
      }
      client->bytes = 0;
    }
    bool ending = closing_ && out.empty();
    if (ending) out = sseMessage("end", "{}");
    if (out.empty() && Clock::now() - lastWrite < kKeepAliveEvery) continue;
    if (out.empty()) out = ": keep-alive\n\n";
    lock.unlock();
    // Written without the lock: a slow page holds up only its own stream.
    bool written = stream.write(out);
    lastWrite = Clock::now();
    lock.lock();
    if (!written) return false;
    if (ending) return true;
  }
}

http::Response Monitor::answer(const http::Request& request) {
  using http::textResponse;
  auto json = [](std::string body) {
    http::Response r;
    r.type = kJson;
    r.body = std::move(body);
    return r;
  };
  const std::string& path = request.path;
  const WebFile* page = nullptr;
  for (const WebFile& file : webFiles()) {
    bool named =
        !path.empty() && path.front() == '/' && std::string_view(path).substr(1) == file.name;
    if (named || (file.name == "index.html" && path == "/")) {
      page = &file;
    }
  }
  bool post = path == "/api/control";
  if (page == nullptr && !post && path != "/api/structure" && path != "/api/state" &&
      path != "/api/replay" && path != "/api/events") {
    return textResponse(404, "the monitor has no page `" + path + "`\n");
  }
  if (request.method != (post ? "POST" : "GET")) {
    http::Response r =
        textResponse(405, "`" + path + "` answers " + (post ? "POST" : "GET") + " only\n");
    r.headers = {{"Allow", post ? "POST" : "GET"}};
    return r;
  }
  if (page != nullptr) {
    http::Response r;
    r.type = std::string(page->type);
    r.body = std::string(page->content);
    return r;
  }
  if (path == "/api/structure") return json(structure_);
  if (path == "/api/state") {
    std::lock_guard lock(mutex_);
    return json(snapshotJson());
  }
  if (path == "/api/replay") {
    if (!replayMode_) {
      return textResponse(404, "this monitor shows a live run; its events come from /api/events\n");
    }
    std::string body = "[";
    for (std::size_t i = 0; i < replayEvents_.size(); ++i) {
      if (i > 0) body += ",\n";
      body += replayEvents_[i];
    }
    body += "]";
    return json(std::move(body));
  }
  if (path == "/api/events") {
    auto client = std::make_shared<Client>();
    {
      std::lock_guard lock(mutex_);
      if (replayMode_ || streams_ >= options_.maxStreams) {
        return textResponse(503, replayMode_ ? "a replay has no live stream\n"
                                             : "the monitor serves its limit of " +
                                                   std::to_string(options_.maxStreams) +
                                                   " pages at once; try again later\n");
      }
      ++streams_;
      clients_.push_back(client);
    }
    http::Response r;
    r.type = "text/event-stream";
    r.headers = {{"X-Accel-Buffering", "no"}};
    r.stream = [this, client](http::Stream& stream) {
      bool ended = serveStream(client, stream);  // false: the page went away
      std::lock_guard lock(mutex_);
      std::erase(clients_, client);
      --streams_;
      changed_.notify_all();
      return ended;
    };
    return r;
  }
  // POST /api/control
  if (!options_.control || replayMode_) {
    return textResponse(403, replayMode_ ? "a replay has no run to control\n"
                                         : "control from the page is off: start the run with "
                                           "--monitor-control\n");
  }
  std::string why = control(request.param("do"));
  return textResponse(why.empty() ? 200 : 400, why.empty() ? "ok\n" : why + "\n");
}

bool Monitor::listen(std::string& error) {
  structure_ = structureJson();
  http::ServerOptions o;
  // Each page's stream holds a connection; the others answer everything else.
  o.maxConnections = static_cast<std::size_t>(options_.maxStreams) + 28;
  server_ = std::make_unique<http::Server>(
      [this](const http::Request& request) { return answer(request); }, o);
  std::string why;
  if (!server_->listen(options_.host, options_.port, why)) {
    error = "cannot listen on " + options_.host + ":" + std::to_string(options_.port) +
            " (a port in use, or an address not of this machine)";
    server_.reset();
    return false;
  }
  port_ = server_->port();
  return true;
}

void Monitor::close() {
  {
    std::unique_lock lock(mutex_);
    if (closing_ && !server_) return;
  }
  publishBatch(0, true);
  {
    std::unique_lock lock(mutex_);
    closing_ = true;
    changed_.notify_all();
    // The pages read the last batch and the `end`, for at most a second.
    changed_.wait_for(lock, std::chrono::seconds(1), [&] { return streams_ == 0; });
  }
  if (server_) server_->stop();
  server_.reset();
}

std::size_t Monitor::heldBytes() const {
  std::lock_guard lock(mutex_);
  std::size_t bytes = 0;
  for (const auto& r : replans_) bytes += r.size();
  for (const auto& [path, s] : nodes_) bytes += path.size() + s.reason.size() + 48;
  for (const auto& e : timeline_) bytes += e.size();
  bytes += path_.size() * sizeof(path_[0]) + echoesJson_.size();
  for (const auto& c : clients_) bytes += c->bytes;
  return bytes;
}

}  // namespace marie::monitor
