// The executor of docs/runtime.md. Nodes live in one flat vector
// (the program's trees first, macro instances appended as the planner inserts
// them); conditions are bitsets; a flag change re-checks only the during
// conditions that mention that flag.
#include "runtime/executor.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <queue>
#include <thread>
#include <unordered_map>

namespace marie::runtime {
namespace {

using ir::CondId;
using ir::kNone;
using ir::NodeKind;

enum class State : std::uint8_t { Idle, Running, Succeeded, Failed };

struct RtNode {
  NodeKind kind = NodeKind::And;
  State state = State::Idle;
  bool concurrencyAny = false;
  bool busy = false;      // its drive loop is on the stack: it sees its children end itself
  bool tried = false;     // run by its `or` parent (a skip counts)
  bool listDone = false;  // and: no further successor of its own to run
  bool stopped = false;   // and: the list stopped (a successor failed or could not start)
  bool hasFinal = false;
  bool hasDuring = false;
  bool hasTurns = false;
  bool operationLive = false;  // leaf: started in the world and neither finished nor aborted
  std::uint16_t depth = 0;
  std::uint32_t parent = kNone, firstChild = kNone, nextSibling = kNone, lastChild = kNone;
  std::uint32_t source = kNone;  // the IR node it was made from
  std::uint32_t name = kNone;    // see Executor::nameOf
  CondId effectiveInitial = ir::kEmpty;
  CondId effectiveDuring = ir::kEmpty;
  std::uint32_t cursor = kNone;     // and: the successor considered last; or: first untried
  std::uint32_t lastEnded = kNone;  // and/or: the successor that just ended
  std::int32_t runs = 0;            // or: successors run
  std::int32_t replans = 0;
  ir::MacroId macro = kNone;  // an instance root: the macro it instantiates
  std::uint32_t serial = 0;   // increments at each start; stale watch entries differ
  OperationHandle handle = 0;
};

struct Deadline {
  Millis at;
  std::uint32_t node;
  std::uint32_t serial;
  bool operator>(const Deadline& other) const { return at > other.at; }
};

}  // namespace

class Executor {
 public:
  Executor(const ir::Program& program, World& world, Planner& planner, const RunOptions& options,
           TraceSink* trace)
      : program_(program),
        world_(world),
        planner_(planner),
        options_(options),
        trace_(trace),
        words_(program.flagWords),
        random_(options.seed),
        conditions_(program.conditionWords),
        status_(program.initialStatus()),
        changed_(words_, 0),
        watchers_(program.flags.size()),
        watchLimit_(program.flags.size(), 64),
        macroMarks_(program.macros.size(), false) {
    if (conditions_.empty()) conditions_.assign(2 * words_, 0);
    emptyCondition_.resize(program.conditionCount());
    for (CondId c = 0; c < emptyCondition_.size(); ++c) emptyCondition_[c] = program.empty(c);
    strategy_ = planner_.name();
  }

  // The mission's life, as MissionRun exposes it (executor.hpp).
  void begin();
  void tick(Millis now);
  RunResult end(const char* cutReason);
  bool missionRunning() const { return running(root_); }
  Millis now() const { return now_; }
  const std::uint64_t* status() const { return status_.data(); }
  void flushTrace();

 private:
  // --- conditions
  const std::uint64_t* mustTrue(CondId c) const { return &conditions_[2 * c * words_]; }
  const std::uint64_t* mustFalse(CondId c) const { return &conditions_[(2 * c + 1) * words_]; }
  bool holds(CondId c) const {
    const std::uint64_t* t = mustTrue(c);
    const std::uint64_t* f = mustFalse(c);
    for (std::uint32_t w = 0; w < words_; ++w) {
      if ((status_[w] & t[w]) != t[w] || (status_[w] & f[w]) != 0) return false;
    }
    return true;
  }
  bool isEmpty(CondId c) const {
    const std::uint64_t* t = mustTrue(c);
    for (std::uint32_t w = 0; w < 2 * words_; ++w) {
      if (t[w] != 0) return false;
    }
    return true;
  }
  CondId conjunction(CondId a, CondId b);

  // --- nodes
  const ir::Node& irNode(std::uint32_t n) const { return program_.nodes[nodes_[n].source]; }
  std::uint32_t addNode(std::uint32_t source, std::uint32_t parent, std::uint32_t name);
  std::uint32_t instantiate(ir::MacroId macro, std::uint32_t parent);
  std::uint32_t copySubtree(std::uint32_t source, std::uint32_t parent, std::uint32_t name);
  std::string_view nameOf(std::uint32_t n) const;
  const std::string& pathOf(std::uint32_t n);
  bool running(std::uint32_t n) const { return nodes_[n].state == State::Running; }

  // --- execution (returns whether the node is still running)
  bool start(std::uint32_t n);
  bool drive(std::uint32_t n);
  bool driveAnd(std::uint32_t n);
  bool driveOr(std::uint32_t n);
  std::uint32_t goNoFurther(std::uint32_t n, bool successWithoutFinal);
  bool startAction(std::uint32_t n);
  bool evaluateAction(std::uint32_t n);
  void complete(std::uint32_t n);
  void fail(std::uint32_t n, const char* reason);
  void haltChildren(std::uint32_t n);
  void abortOperation(std::uint32_t n);
  void finish(std::uint32_t n, State state, const char* reason, EventKind kind);
  void propagate(std::uint32_t n);
  std::uint32_t replan(std::uint32_t n);
  // The planner's explanation as the names of a replan or replan_failed event.
  void explainChoice(TraceEvent& event, const PlanExplanation& explanation) const;
  void explainNoChoice(TraceEvent& event, const NoChoiceExplanation& explanation) const;

  // --- status
  void setFlag(ir::FlagId flag, bool value, std::uint32_t byNode);
  bool takeChanged();
  void checkDuring();
  void watch(std::uint32_t n);

  // --- the tick
  void settle(Millis now);
  void cut();
  void emit(EventKind kind, std::uint32_t n, const char* reason = nullptr);
  std::string literalText(ir::FlagId flag, bool value) const {
    std::string text = value ? "" : "!";  // built in place: GCC 12 misreports `"!" + string`
    text += program_.str(program_.flags[flag].name);
    return text;
  }

  const ir::Program& program_;
  World& world_;
  Planner& planner_;
  RunOptions options_;
  TraceSink* trace_;
  std::uint32_t words_;
  Random random_;
  std::string strategy_;

  std::vector<std::uint64_t> conditions_;  // the program's conditions, then conjunctions made here
  std::unordered_map<std::uint64_t, CondId> conjunctions_;
  std::vector<std::uint8_t> emptyCondition_;  // by the program's CondId: no literal at all
  std::vector<std::uint64_t> status_;
  std::vector<std::uint64_t> changed_;  // flags changed since the last during check
  bool anyChanged_ = false;

  std::vector<RtNode> nodes_;
  std::vector<std::string> extraNames_;  // instance names like `find_path#2`
  std::vector<std::string> paths_;       // filled on demand for the trace
  std::uint32_t root_ = kNone;

  // watchers_[flag]: running nodes whose own during mentions flag, with the
  // serial of the start that registered them; stale entries are dropped lazily.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> watchers_;
  std::vector<std::size_t> watchLimit_;
  std::vector<std::uint64_t> checking_;  // scratch of checkDuring
  std::vector<std::uint32_t> failing_;   // scratch of checkDuring

  std::vector<std::uint32_t> handleNodes_;  // handle - 1 -> node
  std::priority_queue<Deadline, std::vector<Deadline>, std::greater<>> deadlines_;
  std::vector<SensorChange> sensorBuffer_;
  std::vector<FinishedOperation> finishedBuffer_;
  std::vector<bool> macroMarks_;
  std::vector<bool> canStart_;

  Millis now_ = 0;
  int missionReplans_ = 0;
  double plannerSeconds_ = 0;
};

// ---------------------------------------------------------------- nodes

CondId Executor::conjunction(CondId a, CondId b) {
  if (b == ir::kEmpty || a == b) return a;
  if (a == ir::kEmpty) return b;
  std::uint64_t key = (std::uint64_t{a} << 32) | b;
  auto found = conjunctions_.find(key);
  if (found != conjunctions_.end()) return found->second;
  auto id = static_cast<CondId>(conditions_.size() / (2 * words_));
  conditions_.resize(conditions_.size() + 2 * words_);
  for (std::uint32_t w = 0; w < 2 * words_; ++w) {
    conditions_[2 * id * words_ + w] =
        conditions_[2 * a * words_ + w] | conditions_[2 * b * words_ + w];
  }
  conjunctions_.emplace(key, id);
  return id;
}

std::uint32_t Executor::addNode(std::uint32_t source, std::uint32_t parent, std::uint32_t name) {
  const ir::Node& ir = program_.nodes[source];
  RtNode node;
  node.kind = ir.kind;
  node.concurrencyAny = ir.concurrencyAny;
  node.source = source;
  node.name = name;
  node.parent = parent;
  node.hasFinal = !emptyCondition_[ir.final];
  node.hasDuring = !emptyCondition_[ir.during];
  node.hasTurns = !emptyCondition_[ir.turns];
  CondId inherited = parent == kNone ? ir::kEmpty : nodes_[parent].effectiveDuring;
  node.effectiveInitial = conjunction(ir.initial, inherited);
  node.effectiveDuring = conjunction(ir.during, inherited);
  auto id = static_cast<std::uint32_t>(nodes_.size());
  if (parent != kNone) {
    node.depth = static_cast<std::uint16_t>(nodes_[parent].depth + 1);
    RtNode& p = nodes_[parent];
    if (p.lastChild == kNone) {
      p.firstChild = id;
    } else {
      nodes_[p.lastChild].nextSibling = id;
    }
    p.lastChild = id;
  }
  nodes_.push_back(node);
  return id;
}

std::uint32_t Executor::copySubtree(std::uint32_t source, std::uint32_t parent,
                                    std::uint32_t name) {
  // Iterative pre-order copy: program trees may be deep and wide.
  std::uint32_t top = addNode(source, parent, name);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stack;  // (IR child, runtime parent)
  stack.emplace_back(program_.nodes[source].firstChild, top);
  while (!stack.empty()) {
    auto [child, into] = stack.back();
    if (child == kNone) {
      stack.pop_back();
      continue;
    }
    stack.back().first = program_.nodes[child].nextSibling;
    std::uint32_t copy = addNode(child, into, program_.nodes[child].name);
    stack.emplace_back(program_.nodes[child].firstChild, copy);
  }
  return top;
}

std::uint32_t Executor::instantiate(ir::MacroId macro, std::uint32_t parent) {
  // Named after its macro, numbered like any sibling (`name#2`, `name#3`...).
  std::string_view base = program_.str(program_.macros[macro].name);
  int sameName = 0;
  for (std::uint32_t c = nodes_[parent].firstChild; c != kNone; c = nodes_[c].nextSibling) {
    std::string_view name = nameOf(c);
    if (name == base || (name.size() > base.size() + 1 && name.substr(0, base.size()) == base &&
                         name[base.size()] == '#')) {
      ++sameName;
    }
  }
  std::uint32_t name = program_.macros[macro].name;
  if (sameName > 0) {
    extraNames_.push_back(std::string(base) + "#" + std::to_string(sameName + 1));
    name = static_cast<std::uint32_t>(program_.strings.size() + extraNames_.size() - 1);
  }
  std::uint32_t instance = copySubtree(program_.macros[macro].root, parent, name);
  nodes_[instance].macro = macro;
  return instance;
}

std::string_view Executor::nameOf(std::uint32_t n) const {
  std::uint32_t name = nodes_[n].name;
  if (name < program_.strings.size()) return program_.str(name);
  return extraNames_[name - program_.strings.size()];
}

const std::string& Executor::pathOf(std::uint32_t n) {
  if (paths_.size() < nodes_.size()) paths_.resize(nodes_.size());
  std::string& path = paths_[n];
  if (path.empty()) {
    std::uint32_t parent = nodes_[n].parent;
    if (parent != kNone) {
      path = pathOf(parent);
      path += '/';
    }
    path += nameOf(n);
  }
  return paths_[n];
}

// ---------------------------------------------------------------- trace

void Executor::emit(EventKind kind, std::uint32_t n, const char* reason) {
  if (trace_ == nullptr) return;
  TraceEvent event;
  event.kind = kind;
  event.t = now_;
  event.node = pathOf(n);
  event.depth = nodes_[n].depth;
  if (reason != nullptr) event.reason = reason;
  trace_->event(event);
}

// ---------------------------------------------------------------- status

void Executor::setFlag(ir::FlagId flag, bool value, std::uint32_t byNode) {
  std::uint64_t bit = std::uint64_t{1} << (flag % 64);
  bool current = (status_[flag / 64] & bit) != 0;
  if (current == value) return;
  status_[flag / 64] ^= bit;
  changed_[flag / 64] |= bit;
  anyChanged_ = true;
  if (trace_ != nullptr) {
    TraceEvent event;
    event.kind = EventKind::Flag;
    event.t = now_;
    event.flag = program_.str(program_.flags[flag].name);
    event.value = value;
    event.by = byNode == kNone ? std::string("world") : pathOf(byNode);
    trace_->event(event);
  }
}

void Executor::watch(std::uint32_t n) {
  const RtNode& node = nodes_[n];
  CondId during = irNode(n).during;
  const std::uint64_t* t = mustTrue(during);
  const std::uint64_t* f = mustFalse(during);
  for (std::uint32_t w = 0; w < words_; ++w) {
    for (std::uint64_t bits = t[w] | f[w]; bits != 0; bits &= bits - 1) {
      auto flag = static_cast<std::uint32_t>(w * 64 + __builtin_ctzll(bits));
      auto& list = watchers_[flag];
      list.emplace_back(n, node.serial);
      if (list.size() > watchLimit_[flag]) {
        // Drop entries of nodes that stopped since; amortised O(1) per entry.
        std::erase_if(list, [&](const auto& e) {
          return !running(e.first) || nodes_[e.first].serial != e.second;
        });
        watchLimit_[flag] = std::max<std::size_t>(64, 2 * list.size());
      }
    }
  }
}

// Takes the set of flags changed since the last check; true if any changed.
bool Executor::takeChanged() {
  if (!anyChanged_) return false;
  anyChanged_ = false;
  return true;
}

// Fails, highest first, every running node whose own during mentions a
// changed flag and no longer holds (docs/runtime.md, "Starting, completing, failing").
void Executor::checkDuring() {
  while (takeChanged()) {
    // Failing a node may change flags again (its parent reacts): take this
    // round's changes out first, and loop while there are new ones.
    checking_.assign(changed_.begin(), changed_.end());
    std::fill(changed_.begin(), changed_.end(), 0);
    // A nested check (a failure makes a parent react) finds the scratch taken and makes its own.
    std::vector<std::uint32_t> failing = std::move(failing_);
    failing.clear();
    for (std::uint32_t w = 0; w < words_; ++w) {
      for (std::uint64_t bits = checking_[w]; bits != 0; bits &= bits - 1) {
        auto flag = static_cast<std::uint32_t>(w * 64 + __builtin_ctzll(bits));
        auto& list = watchers_[flag];
        std::erase_if(list, [&](const auto& e) {
          return !running(e.first) || nodes_[e.first].serial != e.second;
        });
        for (const auto& [n, serial] : list) {
          if (!holds(irNode(n).during)) failing.push_back(n);
        }
      }
    }
    if (failing.empty()) {
      failing_ = std::move(failing);
      continue;
    }
    std::sort(failing.begin(), failing.end(), [&](std::uint32_t a, std::uint32_t b) {
      return nodes_[a].depth != nodes_[b].depth ? nodes_[a].depth < nodes_[b].depth : a < b;
    });
    failing.erase(std::unique(failing.begin(), failing.end()), failing.end());
    for (std::uint32_t n : failing) {
      if (!running(n) || holds(irNode(n).during)) continue;
      fail(n, "during");
      propagate(n);
    }
    failing_ = std::move(failing);
  }
}

// ---------------------------------------------------------------- execution

bool Executor::start(std::uint32_t n) {
  RtNode& node = nodes_[n];
  const ir::Node& ir = irNode(n);
  if (!holds(node.effectiveInitial)) {
    finish(n, State::Failed, "initial", EventKind::Failure);
    return false;
  }
  if (node.hasFinal && holds(ir.final)) {
    finish(n, State::Succeeded, nullptr, EventKind::Skip);
    return false;
  }
  node.state = State::Running;
  ++node.serial;
  emit(EventKind::Start, n);
  if (node.hasDuring) {
    if (!holds(ir.during)) {
      fail(n, "during");
      return false;
    }
    watch(n);
  }
  switch (node.kind) {
    case NodeKind::Simple:
    case NodeKind::Elementary: {
      node.handle = handleNodes_.size() + 1;
      handleNodes_.push_back(n);
      if (ir.timeoutMs != ir::kNoTimeout) deadlines_.push({now_ + ir.timeoutMs, n, node.serial});
      node.operationLive = true;
      world_.start(OperationStart{node.handle, node.source, &program_.calls[ir.call], now_});
      return true;
    }
    case NodeKind::And:
    case NodeKind::Or:
      return drive(n);
    case NodeKind::Action:
      return startAction(n);
  }
  return true;
}

bool Executor::drive(std::uint32_t n) {
  nodes_[n].busy = true;
  bool stillRunning = nodes_[n].kind == NodeKind::And ? driveAnd(n) : driveOr(n);
  nodes_[n].busy = false;
  return stillRunning;
}

bool Executor::driveAnd(std::uint32_t n) {
  for (;;) {
    if (std::uint32_t ended = nodes_[n].lastEnded; ended != kNone) {
      nodes_[n].lastEnded = kNone;
      if (nodes_[n].hasFinal && holds(irNode(n).final)) {
        complete(n);
        return false;
      }
      if (nodes_[n].state == State::Running && nodes_[ended].state == State::Failed &&
          !nodes_[n].listDone) {
        nodes_[n].listDone = nodes_[n].stopped = true;
      }
    }
    std::uint32_t next = kNone;
    if (!nodes_[n].listDone) {
      std::uint32_t cursor = nodes_[n].cursor;
      next = cursor == kNone ? nodes_[n].firstChild : nodes_[cursor].nextSibling;
      if (next == kNone) nodes_[n].listDone = true;
    }
    if (next == kNone) {
      // The list stopped or ran out.
      next = goNoFurther(n, !nodes_[n].stopped);
      if (next == kNone) return false;
    }
    nodes_[n].cursor = next;
    bool childRunning = start(next);
    if (!running(n)) return false;
    if (childRunning) return true;
    nodes_[n].lastEnded = next;
  }
}

bool Executor::driveOr(std::uint32_t n) {
  const ir::Node& ir = irNode(n);
  for (;;) {
    if (std::uint32_t ended = nodes_[n].lastEnded; ended != kNone) {
      nodes_[n].lastEnded = kNone;
      bool done = nodes_[n].hasFinal ? holds(ir.final) : nodes_[ended].state == State::Succeeded;
      if (done) {
        complete(n);
        return false;
      }
    }
    std::uint32_t next = kNone;
    if (ir.maxRetries == ir::kNoRetryLimit || nodes_[n].runs < ir.maxRetries) {
      // The first successor not yet run whose effective initial holds.
      std::uint32_t c = nodes_[n].cursor == kNone ? nodes_[n].firstChild : nodes_[n].cursor;
      while (c != kNone && nodes_[c].tried) c = nodes_[c].nextSibling;
      nodes_[n].cursor = c;
      for (; c != kNone; c = nodes_[c].nextSibling) {
        if (!nodes_[c].tried && nodes_[c].macro == kNone && holds(nodes_[c].effectiveInitial)) {
          next = c;
          ++nodes_[n].runs;
          break;
        }
      }
    }
    if (next == kNone) {
      next = goNoFurther(n, false);
      if (next == kNone) return false;
    }
    nodes_[next].tried = true;
    bool childRunning = start(next);
    if (!running(n)) return false;
    if (childRunning) return true;
    nodes_[n].lastEnded = next;
  }
}

// n can go no further with its own successors. With an empty final it ends
// (completing when `successWithoutFinal`); otherwise the planner gives it a
// macro instance to run next. Returns that instance, or kNone when n ended.
std::uint32_t Executor::goNoFurther(std::uint32_t n, bool successWithoutFinal) {
  if (!nodes_[n].hasFinal || holds(irNode(n).final)) {
    if (nodes_[n].hasFinal || successWithoutFinal) {
      complete(n);
    } else {
      fail(n, "exhausted");
    }
    return kNone;
  }
  std::uint32_t instance = replan(n);
  if (instance == kNone) fail(n, "exhausted");
  return instance;
}

bool Executor::startAction(std::uint32_t n) {
  nodes_[n].busy = true;
  canStart_.clear();
  std::size_t startable = 0, total = 0;
  for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling) {
    bool can = holds(nodes_[c].effectiveInitial);
    canStart_.push_back(can);
    startable += can;
    ++total;
  }
  bool all = !nodes_[n].concurrencyAny;
  if ((all && startable < total) || startable == 0) {
    // Nothing starts: those that cannot start fail, then the action.
    std::size_t i = 0;
    for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling, ++i) {
      if (!canStart_[i]) finish(c, State::Failed, "initial", EventKind::Failure);
    }
    nodes_[n].busy = false;
    fail(n, "exhausted");
    return false;
  }
  // The check comes first: those that cannot start fail, then the rest start
  // in order before any outcome is looked at.
  std::vector<bool> can(canStart_);  // starting a child may not reuse the scratch vector
  std::size_t i = 0;
  for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling, ++i) {
    if (!can[i]) finish(c, State::Failed, "initial", EventKind::Failure);
  }
  i = 0;
  for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling, ++i) {
    if (!can[i]) continue;
    start(c);
    if (!running(n)) {
      nodes_[n].busy = false;
      return false;
    }
  }
  nodes_[n].busy = false;
  return evaluateAction(n);
}

bool Executor::evaluateAction(std::uint32_t n) {
  int succeeded = 0, failed = 0, stillRunning = 0;
  for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling) {
    switch (nodes_[c].state) {
      case State::Succeeded:
        ++succeeded;
        break;
      case State::Failed:
        ++failed;
        break;
      case State::Running:
        ++stillRunning;
        break;
      case State::Idle:
        break;
    }
  }
  if (!nodes_[n].concurrencyAny) {
    if (failed > 0) {
      fail(n, "exhausted");
      return false;
    }
    if (stillRunning == 0) {
      complete(n);
      return false;
    }
  } else {
    if (succeeded > 0) {
      haltChildren(n);
      complete(n);
      return false;
    }
    if (stillRunning == 0) {
      fail(n, "exhausted");
      return false;
    }
  }
  return true;
}

void Executor::complete(std::uint32_t n) {
  const ir::Node& ir = irNode(n);
  if (nodes_[n].hasTurns) {
    const std::uint64_t* on = mustTrue(ir.turns);
    const std::uint64_t* off = mustFalse(ir.turns);
    for (std::uint32_t w = 0; w < words_; ++w) {
      for (std::uint64_t bits = off[w]; bits != 0; bits &= bits - 1)
        setFlag(static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), false, n);
    }
    for (std::uint32_t w = 0; w < words_; ++w) {
      for (std::uint64_t bits = on[w]; bits != 0; bits &= bits - 1)
        setFlag(static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), true, n);
    }
  }
  if (ir::isLeaf(nodes_[n].kind) && nodes_[n].hasFinal && !holds(ir.final)) {
    finish(n, State::Failed, "final", EventKind::Failure);
  } else {
    finish(n, State::Succeeded, nullptr, EventKind::Success);
  }
  checkDuring();
}

void Executor::fail(std::uint32_t n, const char* reason) {
  haltChildren(n);
  abortOperation(n);
  finish(n, State::Failed, reason, EventKind::Failure);
}

// A leaf that stops before its operation finished stops the operation too.
void Executor::abortOperation(std::uint32_t n) {
  if (!nodes_[n].operationLive) return;
  nodes_[n].operationLive = false;
  world_.abort(nodes_[n].handle, now_);
}

// Halts the running nodes below n, deepest first, siblings in order.
void Executor::haltChildren(std::uint32_t n) {
  for (std::uint32_t c = nodes_[n].firstChild; c != kNone; c = nodes_[c].nextSibling) {
    if (!running(c)) continue;
    haltChildren(c);
    abortOperation(c);
    finish(c, State::Failed, "aborted", EventKind::Failure);
  }
}

void Executor::finish(std::uint32_t n, State state, const char* reason, EventKind kind) {
  nodes_[n].state = state;
  emit(kind, n, reason);
}

// n ended outside its parent's drive loop: let the ancestors react, upwards
// while they end too. A busy ancestor sees the change itself when the call
// that is under way returns.
void Executor::propagate(std::uint32_t n) {
  for (;;) {
    std::uint32_t p = nodes_[n].parent;
    if (p == kNone || !running(p) || nodes_[p].busy) return;
    bool stillRunning;
    if (nodes_[p].kind == NodeKind::Action) {
      stillRunning = evaluateAction(p);
    } else {
      nodes_[p].lastEnded = n;
      stillRunning = drive(p);
    }
    if (stillRunning) return;
    n = p;
  }
}

std::uint32_t Executor::replan(std::uint32_t n) {
  const ir::Node& ir = irNode(n);
  PlanRequest request;
  request.status = status_.data();
  request.duringMustTrue = mustTrue(nodes_[n].effectiveDuring);
  request.duringMustFalse = mustFalse(nodes_[n].effectiveDuring);
  const std::uint64_t* t = mustTrue(ir.final);
  const std::uint64_t* f = mustFalse(ir.final);
  for (std::uint32_t w = 0; w < words_; ++w) {
    for (std::uint64_t bits = t[w] & ~status_[w]; bits != 0; bits &= bits - 1)
      request.goals.push_back({static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), true});
    for (std::uint64_t bits = f[w] & status_[w]; bits != 0; bits &= bits - 1)
      request.goals.push_back({static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), false});
  }
  std::sort(request.goals.begin(), request.goals.end(),
            [](const Goal& a, const Goal& b) { return a.flag < b.flag; });

  auto goalTexts = [&] {
    std::vector<std::string> texts;
    for (const Goal& g : request.goals) texts.push_back(literalText(g.flag, g.value));
    return texts;
  };
  auto replanFailed = [&](const char* why, std::string note, const auto& explain) {
    if (trace_ == nullptr) return;
    TraceEvent event;
    event.kind = EventKind::ReplanFailed;
    event.t = now_;
    event.node = pathOf(n);
    event.depth = nodes_[n].depth;
    event.goals = goalTexts();
    event.why = why;
    event.note = std::move(note);
    explain(event);
    trace_->event(event);
  };
  if (nodes_[n].replans >= ir.maxReplans || missionReplans_ >= options_.maxReplans) {
    bool ofNode = nodes_[n].replans >= ir.maxReplans;
    replanFailed("budget", {}, [&](TraceEvent& event) {
      event.budget = ofNode ? "node" : "mission";
      event.limit = ofNode ? ir.maxReplans : options_.maxReplans;
    });
    return kNone;
  }

  // A macro never goes under an instance of itself, however deep.
  std::vector<ir::MacroId> marked;
  for (std::uint32_t a = n; a != kNone; a = nodes_[a].parent) {
    if (nodes_[a].macro != kNone && !macroMarks_[nodes_[a].macro]) {
      macroMarks_[nodes_[a].macro] = true;
      marked.push_back(nodes_[a].macro);
    }
  }
  request.excluded = macroMarks_;
  for (ir::MacroId m : marked) macroMarks_[m] = false;

  auto began = std::chrono::steady_clock::now();
  std::optional<PlanChoice> choice = planner_.choose(request, random_);
  plannerSeconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  if (!choice) {
    replanFailed("no_macro", planner_.noteOfNoChoice(), [&](TraceEvent& event) {
      if (auto missing = planner_.explainNoChoice(request)) explainNoChoice(event, *missing);
    });
    return kNone;
  }
  ++nodes_[n].replans;
  ++missionReplans_;
  std::uint32_t instance = instantiate(choice->macro, n);
  if (trace_ != nullptr) {
    TraceEvent event;
    event.kind = EventKind::Replan;
    event.t = now_;
    event.node = pathOf(n);
    event.depth = nodes_[n].depth;
    event.goals = goalTexts();
    event.macro = program_.str(program_.macros[choice->macro].name);
    event.step = stepName(choice->step);
    event.strategy = choice->strategy.empty() ? strategy_ : choice->strategy;
    event.note = choice->note;
    explainChoice(event, choice->explanation);
    trace_->event(event);
  }
  return instance;
}

void Executor::explainChoice(TraceEvent& event, const PlanExplanation& explanation) const {
  auto macroName = [&](ir::MacroId m) {
    return std::string(program_.str(program_.macros[m].name));
  };
  std::size_t listed = std::min(explanation.candidates.size(), kMostCandidatesListed);
  for (std::size_t i = 0; i < listed; ++i)
    event.candidates.push_back(macroName(explanation.candidates[i]));
  event.moreCandidates = static_cast<int>(explanation.candidates.size() - listed);
  if (explanation.forLiteral)
    event.forLiteral = literalText(explanation.forLiteral->flag, explanation.forLiteral->value);
  if (explanation.from != kNoMacro) event.from = macroName(explanation.from);
  if (explanation.remoteStep) event.remoteStep = stepName(*explanation.remoteStep);
}

void Executor::explainNoChoice(TraceEvent& event, const NoChoiceExplanation& explanation) const {
  auto macroName = [&](ir::MacroId m) {
    return std::string(program_.str(program_.macros[m].name));
  };
  for (const Goal& g : explanation.unachievable)
    event.unachievable.push_back(literalText(g.flag, g.value));
  for (const BlockedMacro& blocked : explanation.blocked) {
    BlockedMacroText text{macroName(blocked.macro), {}};
    for (const Goal& g : blocked.unmet) text.unmet.push_back(literalText(g.flag, g.value));
    event.blocked.push_back(std::move(text));
  }
  for (ir::MacroId m : explanation.excluded) event.excluded.push_back(macroName(m));
  for (const Goal& g : explanation.context) event.context.push_back(literalText(g.flag, g.value));
}

// ---------------------------------------------------------------- the tick

// Reacts until nothing more happens at `now`: sensor changes, finished
// operations, timeouts, and the work they start that takes no time.
void Executor::settle(Millis now) {
  for (;;) {
    // A mission that is over asks the world nothing more: what it still had
    // pending is dropped when it is halted (docs/worlds.md).
    if (!running(root_)) return;
    bool happened = false;
    sensorBuffer_.clear();
    world_.sensorChanges(now, sensorBuffer_);
    for (const SensorChange& change : sensorBuffer_) setFlag(change.flag, change.value, kNone);
    happened |= !sensorBuffer_.empty();
    checkDuring();
    if (!running(root_)) return;

    finishedBuffer_.clear();
    world_.finished(now, finishedBuffer_);
    happened |= !finishedBuffer_.empty();
    for (const FinishedOperation& op : finishedBuffer_) {
      if (op.handle == 0 || op.handle > handleNodes_.size()) continue;
      std::uint32_t n = handleNodes_[op.handle - 1];
      if (!running(n) || nodes_[n].handle != op.handle) continue;
      nodes_[n].operationLive = false;
      if (op.ok) {
        complete(n);
      } else {
        fail(n, "operation");
      }
      propagate(n);
    }
    if (!running(root_)) return;
    // A timeout is judged only once the world has reported everything that
    // finished at `now`: an operation started by what just happened may end
    // at this very instant, and must not lose to its own `timeout: 0 s`.
    if (happened) continue;

    while (!deadlines_.empty() && deadlines_.top().at <= now) {
      Deadline due = deadlines_.top();
      deadlines_.pop();
      if (!running(due.node) || nodes_[due.node].serial != due.serial) continue;
      happened = true;
      fail(due.node, "timeout");
      propagate(due.node);
    }
    if (!happened) return;
  }
}

// A run cut short halts every running node, the root included.
void Executor::cut() {
  if (running(root_)) {
    haltChildren(root_);
    finish(root_, State::Failed, "aborted", EventKind::Failure);
  }
}

void Executor::begin() {
  nodes_.reserve(program_.nodes.size());
  root_ = copySubtree(program_.mission, kNone, program_.nodes[program_.mission].name);

  world_.bind(program_, random_);
  sensorBuffer_.clear();
  world_.initialSensors(sensorBuffer_);
  for (const SensorChange& change : sensorBuffer_) setFlag(change.flag, change.value, kNone);
  std::fill(changed_.begin(), changed_.end(), 0);
  anyChanged_ = false;

  now_ = 0;
  world_.advance(0);
  sensorBuffer_.clear();
  world_.sensorChanges(0, sensorBuffer_);
  for (const SensorChange& change : sensorBuffer_) setFlag(change.flag, change.value, kNone);
  anyChanged_ = false;
  std::fill(changed_.begin(), changed_.end(), 0);
  start(root_);
  settle(0);
}

void Executor::tick(Millis now) {
  now_ = now;
  world_.advance(now_);
  settle(now_);
}

// The trace is written out at the end of each tick, and before a world error
// goes up, so that every event is on disk by the end of its tick.
void Executor::flushTrace() {
  if (trace_ != nullptr) trace_->flush();
}

RunResult Executor::end(const char* cutReason) {
  if (cutReason != nullptr) cut();
  world_.halt();

  RunResult result;
  result.success = nodes_[root_].state == State::Succeeded;
  result.reason = cutReason == nullptr ? "" : cutReason;
  result.replans = missionReplans_;
  result.endTimeMs = now_;
  result.plannerSeconds = plannerSeconds_;
  result.finalStatus = status_;
  if (trace_ != nullptr) {
    TraceEvent event;
    event.kind = EventKind::Mission;
    event.t = now_;
    event.success = result.success;
    event.reason = result.reason;
    event.replans = missionReplans_;
    for (ir::FlagId f = 0; f < program_.flags.size(); ++f) {
      event.flags.emplace_back(std::string(program_.str(program_.flags[f].name)),
                               ((status_[f / 64] >> (f % 64)) & 1u) != 0);
    }
    trace_->event(event);
  }
  flushTrace();
  return result;
}

MissionRun::MissionRun(const ir::Program& program, World& world, Planner& planner,
                       const RunOptions& options, TraceSink* trace)
    : executor_(std::make_unique<Executor>(program, world, planner, options, trace)) {}

MissionRun::~MissionRun() = default;

void MissionRun::begin() {
  try {
    executor_->begin();
  } catch (...) {
    executor_->flushTrace();
    throw;
  }
  executor_->flushTrace();
}

void MissionRun::tick(Millis now) {
  try {
    executor_->tick(now);
  } catch (...) {
    executor_->flushTrace();
    throw;
  }
  executor_->flushTrace();
}

bool MissionRun::running() const {
  return executor_->missionRunning();
}

Millis MissionRun::now() const {
  return executor_->now();
}

const std::uint64_t* MissionRun::status() const {
  return executor_->status();
}

RunResult MissionRun::end(const char* cutReason) {
  try {
    return executor_->end(cutReason);
  } catch (...) {
    executor_->flushTrace();
    throw;
  }
}

const char* interruptReason(int number) {
  switch (number) {
    case SIGTERM:
      return "terminated";
    case SIGHUP:
      return "hangup";
    case SIGPIPE:
      return "broken_pipe";
    case Interrupt::kOutputFailed:
      return "output_error";
    default:
      return "interrupted";
  }
}

// The executor's own loop: simulated time in steps of the tick, or paced by
// the wall clock, until the mission ends or is cut.
RunResult runMission(const ir::Program& program, World& world, Planner& planner,
                     const RunOptions& options, TraceSink* trace) {
  MissionRun run(program, world, planner, options, trace);
  run.begin();
  auto wallStart = std::chrono::steady_clock::now();
  const char* cutReason = nullptr;
  Millis now = 0;
  while (run.running()) {
    if (options.tickHook != nullptr) wallStart += options.tickHook->betweenTicks(now);
    if (options.interrupt != nullptr && options.interrupt->requested()) {
      cutReason = interruptReason(options.interrupt->signal.load());
      break;
    }
    if (options.maxTimeMs >= 0 && now >= options.maxTimeMs) {
      cutReason = "max_time";
      break;
    }
    now += options.tickMs;
    if (options.realtime) std::this_thread::sleep_until(wallStart + std::chrono::milliseconds(now));
    run.tick(now);
  }
  return run.end(cutReason);
}

}  // namespace marie::runtime
