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

// What a node does at run time. A node of the program's own trees reads what
// it is (its kind, conditions, links) from its IR node; an instance node
// (made from a macro's tree) keeps its own links.
struct RtNode {
  State state = State::Idle;
  bool busy = false;           // its drive loop is on the stack: it sees its children end itself
  bool tried = false;          // run by its `or` parent (a skip counts)
  bool listDone = false;       // and: no further successor of its own to run
  bool stopped = false;        // and: the list stopped (a successor failed or could not start)
  bool operationLive = false;  // leaf: started in the world and neither finished nor aborted
  bool waiting = false;        // and/or: waits for a planner answer (Executor::pending_)
  std::uint16_t depth = 0;     // set when it starts or is refused (Executor::enter)
  // The first and last instance node below it: an instance's own children, or
  // those inserted after a program node's own successors.
  std::uint32_t firstChild = kNone, lastChild = kNone;
  CondId effectiveInitial = kNone;      // kNone: not known yet (Executor::effectiveInitial)
  CondId effectiveDuring = ir::kEmpty;  // set by Executor::enter
  std::uint32_t cursor = kNone;         // and: the successor considered last; or: first untried
  std::uint32_t lastEnded = kNone;      // and/or: the successor that just ended
  std::int32_t runs = 0;                // or: successors run
  std::int32_t replans = 0;
  ir::MacroId macro = kNone;  // an instance root: the macro it instantiates
  std::uint32_t serial = 0;   // increments at each start; stale watch entries differ
  std::uint32_t handle = 0;   // leaf: its operation's handle (OperationHandle), 0 for none
};

// What an instance node keeps that a program node reads from its IR node.
struct InstanceLinks {
  std::uint32_t parent = kNone, nextSibling = kNone;
  std::uint32_t source = kNone;  // the IR node it was made from
  std::uint32_t name = kNone;    // see Executor::nameOf
};

// goNoFurther and replan: the node waits for a planner answer and runs on.
constexpr std::uint32_t kWaiting = kNone - 1;

// A planner answer on its way to a waiting node.
struct PendingAnswer {
  std::uint32_t node;
  std::uint32_t serial;
  Millis askedAt;
  Millis at;  // when it arrives
  std::optional<PlanChoice> choice;
  std::string note;                          // of no choice
  std::shared_ptr<PreparedChoice> prepared;  // a preparation still on its way: its answer
};

// A choice prepared ahead for a node, assuming the flags `assumed`.
struct Preparation {
  std::uint32_t node;
  std::uint32_t serial;
  std::vector<std::uint64_t> assumed;
  Millis readyAt;
  std::shared_ptr<PreparedChoice> choice;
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
        irNodes_(program.nodes.data()),
        calls_(program.calls.data()),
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
        unfiled_(unfiledLimit_ + 1),
        macroMarks_(program.macros.size(), false) {
    if (conditions_.empty()) conditions_.assign(2 * words_, 0);
    own_ = static_cast<std::uint32_t>(program.nodes.size());
    emptyCondition_.resize(program.conditionCount());
    for (CondId c = 0; c < emptyCondition_.size(); ++c) emptyCondition_[c] = program.empty(c);
    strategy_ = planner_.name();
    if (Planner* preparer = planner_.preparer()) {
      preparer_ = std::make_unique<Preparer>(*preparer);
      // A stream of its own: what is prepared never shifts the draws of the
      // world or of the choices made on demand.
      predictRandom_.seed(options.seed ^ 0x9e3779b97f4a7c15ULL);
    }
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
  bool holds(CondId c) const { return c == ir::kEmpty || holdsLiterals(c); }
  // holds(), with the check of one word of flags written out at the call.
  [[gnu::always_inline]] bool holdsInPlace(CondId c) const {
    if (words_ != 1) return holds(c);
    const std::uint64_t* t = &conditions_[2 * c];  // mustTrue(c), and mustFalse(c) after it
    return (status_[0] & t[0]) == t[0] && (status_[0] & t[1]) == 0;
  }
  bool holdsLiterals(CondId c) const {
    const std::uint64_t* t = mustTrue(c);
    const std::uint64_t* f = mustFalse(c);
    if (words_ == 1) return (status_[0] & t[0]) == t[0] && (status_[0] & f[0]) == 0;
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
  CondId conjunction(CondId a, CondId b) {
    if (b == ir::kEmpty || a == b) return a;
    if (a == ir::kEmpty) return b;
    return madeConjunction(a, b);
  }
  CondId madeConjunction(CondId a, CondId b);

  // --- nodes
  bool own(std::uint32_t n) const { return n < own_; }
  const InstanceLinks& links(std::uint32_t n) const { return instances_[n - own_]; }
  std::uint32_t sourceOf(std::uint32_t n) const { return own(n) ? n : links(n).source; }
  const ir::Node& irNode(std::uint32_t n) const { return irNodes_[sourceOf(n)]; }
  std::uint32_t parentOf(std::uint32_t n) const {
    return own(n) ? irNodes_[n].parent : links(n).parent;
  }
  std::uint32_t firstChildOf(std::uint32_t n) const {
    if (own(n) && irNodes_[n].firstChild != kNone) return irNodes_[n].firstChild;
    return nodes_[n].firstChild;
  }
  std::uint32_t nextSiblingOf(std::uint32_t n) const {
    if (!own(n)) return links(n).nextSibling;
    const ir::Node& ir = irNodes_[n];
    if (ir.nextSibling != kNone) return ir.nextSibling;
    return ir.parent == kNone ? kNone : nodes_[ir.parent].firstChild;  // its instances
  }
  bool hasFinal(std::uint32_t n) const { return !emptyCondition_[irNode(n).final]; }
  bool hasDuring(std::uint32_t n) const { return !emptyCondition_[irNode(n).during]; }
  bool hasTurns(std::uint32_t n) const { return !emptyCondition_[irNode(n).turns]; }
  // The node's initial and the during of its ancestors: what it needs to
  // start. Asked of a node whose parent runs.
  CondId effectiveInitial(std::uint32_t n) {
    CondId& known = nodes_[n].effectiveInitial;
    if (known == kNone) {
      std::uint32_t parent = parentOf(n);
      known = parent == kNone ? irNode(n).initial
                              : conjunction(irNode(n).initial, nodes_[parent].effectiveDuring);
    }
    return known;
  }
  void enter(std::uint32_t n);
  std::uint32_t addNode(std::uint32_t source, std::uint32_t parent, std::uint32_t name);
  std::uint32_t instantiate(ir::MacroId macro, std::uint32_t parent);
  std::uint32_t copySubtree(std::uint32_t source, std::uint32_t parent, std::uint32_t name);
  std::string_view nameOf(std::uint32_t n) const;
  bool failsBefore(std::uint32_t a, std::uint32_t b);
  const std::string& pathOf(std::uint32_t n);
  bool running(std::uint32_t n) const { return nodes_[n].state == State::Running; }

  // --- execution (returns whether the node is still running)
  bool start(std::uint32_t n);
  bool drive(std::uint32_t n) {
    nodes_[n].busy = true;
    bool stillRunning = irNode(n).kind == NodeKind::And ? driveAnd(n) : driveOr(n);
    nodes_[n].busy = false;
    return stillRunning;
  }
  bool driveAnd(std::uint32_t n);
  bool driveOr(std::uint32_t n);
  std::uint32_t goNoFurther(std::uint32_t n, bool successWithoutFinal);
  bool startAction(std::uint32_t n);
  bool evaluateAction(std::uint32_t n);
  void complete(std::uint32_t n);
  // complete() of a leaf whose operation finished well, its common case (no
  // final, no flag turned) written out at the call.
  [[gnu::always_inline]] void completeLeaf(std::uint32_t n) {
    if (!own(n)) {
      complete(n);
      return;
    }
    const ir::Node& ir = irNodes_[n];
    if (!emptyCondition_[ir.final] || (!emptyCondition_[ir.turns] && turnsChange(ir.turns))) {
      complete(n);
      return;
    }
    finish(n, State::Succeeded, nullptr, EventKind::Success);
    checkDuring();
  }
  void fail(std::uint32_t n, const char* reason);
  void haltChildren(std::uint32_t n);
  void abortOperation(std::uint32_t n);
  [[gnu::always_inline]] void finish(std::uint32_t n, State state, const char* reason,
                                     EventKind kind) {
    if (nodes_[n].waiting) dropAnswer(n);
    ++changes_;
    nodes_[n].state = state;
    // A node that ends before any flag changed was never filed: it needs no watching.
    if (unfiledCount_ != 0 && unfiled_[unfiledCount_ - 1].first == n) --unfiledCount_;
    emit(kind, n, reason);
  }
  void dropAnswer(std::uint32_t n);
  // n ended outside its parent's drive loop: let the ancestors react.
  [[gnu::always_inline]] void propagate(std::uint32_t n) {
    if (!startNextInPlace(n)) propagateUp(n);
  }
  // The common case of propagate() in short: a program node n, successor of
  // an `and` without a final that runs it, succeeded, and the next successor
  // starts. Returns false, having done nothing, in every other case.
  [[gnu::always_inline]] bool startNextInPlace(std::uint32_t n) {
    if (!own(n)) return false;
    const ir::Node& ir = irNodes_[n];
    std::uint32_t p = ir.parent;
    std::uint32_t next = ir.nextSibling;
    if (p == kNone || next == kNone) return false;
    RtNode& node = nodes_[p];
    const ir::Node& parent = irNodes_[p];
    if (node.state != State::Running || node.busy || parent.kind != NodeKind::And ||
        !emptyCondition_[parent.final] || node.listDone || node.cursor != n ||
        nodes_[n].state != State::Succeeded)
      return false;
    // An IR link, between program nodes, as every read of irNodes_ assumes.
    if (!own(next)) __builtin_unreachable();
    if (!startNextOfAnd(p, next)) propagateUp(p);
    return true;
  }
  // p, an `and` without a final, saw its cursor succeed: starts `next`, the
  // successor after it (kNone: there is none), the way its drive loop would.
  // Returns whether p still runs.
  [[gnu::always_inline]] bool startNextOfAnd(std::uint32_t p, std::uint32_t next) {
    if (next == kNone) {
      // What its drive loop would do: with an empty final and a list that
      // ran to its end, p completes. Its children have all ended: none
      // can end during its completion and look for p's drive loop.
      nodes_[p].listDone = true;
      complete(p);
      return false;
    }
    nodes_[p].cursor = next;
    if (own(next) && startLeafInPlace(next, p)) return true;
    nodes_[p].busy = true;
    bool childRunning = start(next);  // may add nodes: no reference into nodes_ lives across it
    nodes_[p].busy = false;
    if (!running(p)) return false;
    if (childRunning) return true;
    nodes_[p].lastEnded = next;
    return drive(p);
  }
  // start() of n, a program leaf whose parent p runs with an empty during,
  // when it starts and keeps running: its common case written out. Returns
  // false, having done nothing, in every other case.
  [[gnu::always_inline]] bool startLeafInPlace(std::uint32_t n, std::uint32_t p) {
    const ir::Node& ir = irNodes_[n];
    const RtNode& parent = nodes_[p];
    if (!ir::isLeaf(ir.kind) || parent.effectiveDuring != ir::kEmpty ||
        !emptyCondition_[ir.final] || (ir.initial != ir::kEmpty && !holdsInPlace(ir.initial)) ||
        !holdsInPlace(ir.during))
      return false;
    // What start() does for such a leaf: with no inherited during, its
    // effective conditions are its own.
    RtNode& node = nodes_[n];
    node.depth = static_cast<std::uint16_t>(parent.depth + 1);
    node.effectiveDuring = ir.during;
    node.effectiveInitial = ir.initial;
    node.state = State::Running;
    ++node.serial;
    ++changes_;
    emit(EventKind::Start, n);
    startOperation(n, n, node, ir, !emptyCondition_[ir.during]);
    return true;
  }
  // A leaf that started asks the world to start its operation.
  // `source` is the IR node of n (n itself for a program node); `watchDuring`:
  // n's own during is still to be watched (watch()).
  [[gnu::always_inline]] void startOperation(std::uint32_t n, std::uint32_t source, RtNode& node,
                                             const ir::Node& ir, bool watchDuring = false) {
    std::uint32_t handle = ++handles_;
    node.handle = handle;
    if (ir.timeoutMs != ir::kNoTimeout) deadlines_.push({now_ + ir.timeoutMs, n, node.serial});
    node.operationLive = true;
    StartOutcome outcome = world_.start(OperationStart{handle, source, &calls_[ir.call], now_});
    // A world that answers at once has nothing else to report until it is called again.
    worldQuiet_ = outcome != StartOutcome::Running;
    if (worldQuiet_ && atStartHandle_ == 0) {
      // The common case: the slot, where the node is known without the
      // handle table, and is filed under its during only if a flag changes
      // before the next round (fileWatchers).
      atStartHandle_ = handle;
      atStartNode_ = n;
      atStartOk_ = outcome == StartOutcome::Succeeded;
      atStartWatch_ = watchDuring;
      return;
    }
    if (watchDuring) watch(n);
    // Only an operation the world may still report needs its node found from its handle.
    if (handle > handleNodes_.size())
      handleNodes_.resize(std::max<std::size_t>(1024, 2 * std::size_t{handle}));
    handleNodes_[handle - 1] = n;
    if (worldQuiet_) finishedAtStart_.push_back({handle, outcome == StartOutcome::Succeeded});
  }
  // The world reported the operation `handle` finished: its leaf completes
  // or fails, and its ancestors react.
  [[gnu::always_inline]] void reactToFinished(OperationHandle handle, bool ok) {
    if (handle == 0 || handle > handleNodes_.size()) return;
    reactToFinished(handleNodes_[handle - 1], handle, ok);
  }
  // The same, for the leaf n that runs it.
  [[gnu::always_inline]] void reactToFinished(std::uint32_t n, OperationHandle handle, bool ok) {
    if (!running(n) || nodes_[n].handle != handle) return;
    nodes_[n].operationLive = false;
    if (ok) {
      completeLeaf(n);
    } else {
      fail(n, "operation");
    }
    propagate(n);
  }
  void takeFinishedAtStart();
  void reactToFinishedAtStart();
  void propagateUp(std::uint32_t n);
  std::uint32_t replan(std::uint32_t n);
  // The planner bounds of n and its ancestors (docs/reference.md, "Planner bounds").
  bool replanOffAt(std::uint32_t n) const;
  void excludeUnlisted(std::uint32_t n, std::vector<bool>& excluded) const;
  PlanRequest requestFor(std::uint32_t n, const std::uint64_t* status);
  std::optional<PlanChoice> ask(const PlanRequest& request, std::string& note);
  std::uint32_t await(std::uint32_t n, PendingAnswer answer, const char* reason,
                      const PlanRequest& request, std::string staleMacro = {});
  void answerDue(Millis now, bool& happened);
  bool allowedNow(ir::MacroId macro, const PlanRequest& request);

  // --- working ahead (docs/runtime.md, "Working ahead")
  struct Hypothesis {
    double score;
    std::uint32_t node;  // the node that would replan
    std::vector<std::uint64_t> assumed;
  };
  void refreshPreparations();
  void hypothesesFor(std::uint32_t failing, std::vector<std::uint64_t> assumed, double score,
                     std::vector<Hypothesis>& out);
  std::uint32_t replannerOf(std::uint32_t failing, const std::vector<std::uint64_t>& assumed);
  std::uint32_t replannerAfterSuccess(std::uint32_t done, std::vector<std::uint64_t>& assumed);
  void applyTurns(std::uint32_t n, std::vector<std::uint64_t>& status) const;
  bool holdsIn(CondId c, const std::vector<std::uint64_t>& status) const;
  // The planner's explanation as the names of a replan or replan_failed event.
  void explainChoice(TraceEvent& event, const PlanExplanation& explanation) const;
  void explainNoChoice(TraceEvent& event, const NoChoiceExplanation& explanation) const;

  // --- status
  void setFlag(ir::FlagId flag, bool value, std::uint32_t byNode) {
    std::uint64_t bit = std::uint64_t{1} << (flag % 64);
    if (((status_[flag / 64] & bit) != 0) != value) changeFlag(flag, value, byNode);
  }
  void changeFlag(ir::FlagId flag, bool value, std::uint32_t byNode);
  void turnFlags(std::uint32_t n, CondId turns);
  // Whether the turn list `turns` changes any flag now: most find their flags set already.
  [[gnu::always_inline]] bool turnsChange(CondId turns) const {
    if (words_ == 1) {
      const std::uint64_t* t = &conditions_[2 * turns];  // mustTrue, then mustFalse
      return ((t[1] & status_[0]) | (t[0] & ~status_[0])) != 0;
    }
    const std::uint64_t* on = mustTrue(turns);
    const std::uint64_t* off = mustFalse(turns);
    std::uint64_t changes = 0;
    for (std::uint32_t w = 0; w < words_; ++w)
      changes |= (off[w] & status_[w]) | (on[w] & ~status_[w]);
    return changes != 0;
  }
  bool takeChanged();
  void checkDuring() {
    if (anyChanged_) checkChangedDuring();
  }
  void checkChangedDuring();
  // A node whose own during must be watched from its start on: filed under
  // its flags only when a flag changes, by which time most are done.
  [[gnu::always_inline]] void watch(std::uint32_t n) {
    unfiled_[unfiledCount_++] = {n, nodes_[n].serial};
    if (unfiledCount_ > unfiledLimit_) dropUnfiled();
  }
  void dropUnfiled();
  void fileWatchers();
  void compactWatchers(ir::FlagId flag);

  // --- the tick
  void settle(Millis now);
  void cut();
  void emit(EventKind kind, std::uint32_t n, const char* reason = nullptr) {
    if (trace_ != nullptr) emitEvent(kind, n, reason);
  }
  void emitEvent(EventKind kind, std::uint32_t n, const char* reason);
  std::string literalText(ir::FlagId flag, bool value) const {
    std::string text = value ? "" : "!";  // built in place: GCC 12 misreports `"!" + string`
    text += program_.str(program_.flags[flag].name);
    return text;
  }

  const ir::Program& program_;
  const ir::Node* irNodes_;  // program_.nodes.data(): one load fewer on the hot paths
  const ir::Call* calls_;    // program_.calls.data()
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
  std::uint32_t own_ = 0;  // the program's own nodes (program.nodes.size()); instances follow
  std::vector<std::uint64_t> status_;
  std::vector<std::uint64_t> changed_;  // flags changed since the last during check
  bool anyChanged_ = false;

  // One node per IR node, at the IR node's own index: the program's own trees
  // are never copied. Macro instances are appended past them as the planner
  // inserts them.
  std::vector<RtNode> nodes_;
  std::vector<InstanceLinks> instances_;  // by node - own_
  std::vector<std::uint32_t> preorder_;   // see failsBefore; built on first need
  std::vector<std::string> extraNames_;   // instance names like `find_path#2`
  std::vector<std::string> paths_;        // filled on demand for the trace
  std::uint32_t root_ = kNone;

  // watchers_[flag]: running nodes whose own during mentions flag, with the
  // serial of the start that registered them; stale entries are dropped lazily.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> watchers_;
  std::vector<std::size_t> watchLimit_;
  // See watch(): the first unfiledCount_ entries, with room for one past the limit.
  std::size_t unfiledLimit_ = 4096;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> unfiled_;
  std::size_t unfiledCount_ = 0;
  std::vector<std::uint64_t> checking_;  // scratch of checkDuring
  std::vector<std::uint32_t> failing_;   // scratch of checkDuring

  // handle - 1 -> node, for the handles of operations the world may report
  // (not the slot's: see startOperation); 0 where none.
  std::vector<std::uint32_t> handleNodes_;
  std::uint32_t handles_ = 0;  // operations started: the last handle given
  std::priority_queue<Deadline, std::vector<Deadline>, std::greater<>> deadlines_;
  std::vector<SensorChange> sensorBuffer_;
  std::vector<FinishedOperation> finishedBuffer_;
  // Operations the world said finished as they started, in the order they
  // started, for the next round: before anything finished() reports then.
  // The first in a slot of its own (handle 0: none), the others after it:
  // with the slot empty, there are no others.
  OperationHandle atStartHandle_ = 0;
  std::uint32_t atStartNode_ = kNone;
  bool atStartOk_ = false;
  bool atStartWatch_ = false;  // the slot's node is not yet watched (see fileWatchers)
  std::vector<FinishedOperation> finishedAtStart_;
  // The world's last call was a start answered at once: its next round of
  // sensorChanges and finished would report nothing more, and is skipped.
  bool worldQuiet_ = false;
  std::vector<bool> macroMarks_;
  std::vector<bool> canStart_;

  Millis now_ = 0;
  int missionReplans_ = 0;
  double plannerSeconds_ = 0;

  // Planner latency and working ahead; unused (and the library never built)
  // at zero latency without +predict.
  std::optional<MacroLibrary> library_;
  std::vector<PendingAnswer> pending_;
  std::optional<PendingAnswer> arrived_;  // the answer replan() takes for its node
  Millis plannerWaitMs_ = 0;
  int rechosen_ = 0;
  std::unique_ptr<Preparer> preparer_;
  Random predictRandom_;
  std::vector<Preparation> held_;
  std::uint64_t changes_ = 0, changesPrepared_ = ~std::uint64_t{0};
  PredictionCounts prediction_;
};

// ---------------------------------------------------------------- nodes

CondId Executor::madeConjunction(CondId a, CondId b) {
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

// What n needs once it runs or is refused: its depth and the during it must
// keep, its own and its ancestors'.
void Executor::enter(std::uint32_t n) {
  std::uint32_t parent = parentOf(n);
  RtNode& node = nodes_[n];
  if (parent == kNone) {
    node.effectiveDuring = irNode(n).during;
    return;
  }
  node.depth = static_cast<std::uint16_t>(nodes_[parent].depth + 1);
  node.effectiveDuring = conjunction(irNode(n).during, nodes_[parent].effectiveDuring);
}

// An instance node, linked as the last child of `parent`.
std::uint32_t Executor::addNode(std::uint32_t source, std::uint32_t parent, std::uint32_t name) {
  auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.emplace_back();
  instances_.push_back({parent, kNone, source, name});
  if (parent != kNone) {
    RtNode& p = nodes_[parent];
    if (p.lastChild == kNone) {
      p.firstChild = id;
    } else {
      instances_[p.lastChild - own_].nextSibling = id;
    }
    p.lastChild = id;
  }
  return id;
}

std::uint32_t Executor::copySubtree(std::uint32_t source, std::uint32_t parent,
                                    std::uint32_t name) {
  // Iterative pre-order copy: program trees may be deep and wide.
  std::uint32_t top = addNode(source, parent, name);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> stack;  // (IR child, runtime parent)
  stack.emplace_back(irNodes_[source].firstChild, top);
  while (!stack.empty()) {
    auto [child, into] = stack.back();
    if (child == kNone) {
      stack.pop_back();
      continue;
    }
    stack.back().first = irNodes_[child].nextSibling;
    std::uint32_t copy = addNode(child, into, irNodes_[child].name);
    stack.emplace_back(irNodes_[child].firstChild, copy);
  }
  return top;
}

std::uint32_t Executor::instantiate(ir::MacroId macro, std::uint32_t parent) {
  // Named after its macro, numbered like any sibling (`name#2`, `name#3`...).
  std::string_view base = program_.str(program_.macros[macro].name);
  int sameName = 0;
  for (std::uint32_t c = firstChildOf(parent); c != kNone; c = nextSiblingOf(c)) {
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
  std::uint32_t name = own(n) ? irNodes_[n].name : links(n).name;
  if (name < program_.strings.size()) return program_.str(name);
  return extraNames_[name - program_.strings.size()];
}

// The order in which nodes that fail together fail: highest first, then the
// program's own nodes in preorder, then instance nodes in the order they were
// made (docs/runtime.md).
bool Executor::failsBefore(std::uint32_t a, std::uint32_t b) {
  if (nodes_[a].depth != nodes_[b].depth) return nodes_[a].depth < nodes_[b].depth;
  if (!own(a) || !own(b)) return a < b;
  if (preorder_.empty()) {
    // The compiler numbers the mission tree in preorder; an IR read from a
    // file need not be.
    preorder_.assign(own_, kNone);
    std::uint32_t rank = 0;
    std::vector<std::uint32_t> stack{root_};
    while (!stack.empty()) {
      std::uint32_t n = stack.back();
      stack.pop_back();
      preorder_[n] = rank++;
      std::size_t mark = stack.size();
      for (std::uint32_t c = irNodes_[n].firstChild; c != kNone; c = irNodes_[c].nextSibling)
        stack.push_back(c);
      std::reverse(stack.begin() + static_cast<std::ptrdiff_t>(mark), stack.end());
    }
  }
  return preorder_[a] < preorder_[b];
}

const std::string& Executor::pathOf(std::uint32_t n) {
  if (paths_.size() < nodes_.size()) paths_.resize(nodes_.size());
  std::string& path = paths_[n];
  if (path.empty()) {
    std::uint32_t parent = parentOf(n);
    if (parent != kNone) {
      path = pathOf(parent);
      path += '/';
    }
    path += nameOf(n);
  }
  return paths_[n];
}

// ---------------------------------------------------------------- trace

void Executor::emitEvent(EventKind kind, std::uint32_t n, const char* reason) {
  TraceEvent event;
  event.kind = kind;
  event.t = now_;
  event.node = pathOf(n);
  event.depth = nodes_[n].depth;
  if (reason != nullptr) event.reason = reason;
  trace_->event(event);
}

// ---------------------------------------------------------------- status

void Executor::changeFlag(ir::FlagId flag, bool value, std::uint32_t byNode) {
  std::uint64_t bit = std::uint64_t{1} << (flag % 64);
  status_[flag / 64] ^= bit;
  changed_[flag / 64] |= bit;
  ++changes_;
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

// Files the nodes watched since the last change under the flags of their own
// during; those that stopped meanwhile need no watching any more.
void Executor::fileWatchers() {
  auto file = [&](std::uint32_t n, std::uint32_t serial) {
    CondId during = irNode(n).during;
    const std::uint64_t* t = mustTrue(during);
    const std::uint64_t* f = mustFalse(during);
    for (std::uint32_t w = 0; w < words_; ++w) {
      for (std::uint64_t bits = t[w] | f[w]; bits != 0; bits &= bits - 1) {
        auto flag = static_cast<std::uint32_t>(w * 64 + __builtin_ctzll(bits));
        auto& list = watchers_[flag];
        list.emplace_back(n, serial);
        if (list.size() > watchLimit_[flag]) compactWatchers(flag);
      }
    }
  };
  for (std::size_t i = 0; i < unfiledCount_; ++i) {
    auto [n, serial] = unfiled_[i];
    if (running(n) && nodes_[n].serial == serial) file(n, serial);
  }
  unfiledCount_ = 0;
  // The leaf in the slot of what finished as it started still runs until the next round.
  if (atStartWatch_) {
    atStartWatch_ = false;
    std::uint32_t n = atStartNode_;
    if (running(n) && nodes_[n].handle == atStartHandle_) file(n, nodes_[n].serial);
  }
}

// A long stretch without any change: forgets the nodes that stopped.
void Executor::dropUnfiled() {
  auto end = std::remove_if(
      unfiled_.begin(), unfiled_.begin() + static_cast<std::ptrdiff_t>(unfiledCount_),
      [&](const auto& e) { return !running(e.first) || nodes_[e.first].serial != e.second; });
  unfiledCount_ = static_cast<std::size_t>(end - unfiled_.begin());
  unfiledLimit_ = std::max<std::size_t>(4096, 2 * unfiledCount_);
  unfiled_.resize(unfiledLimit_ + 1);
}

// Drops the entries of nodes that stopped since; amortised O(1) per entry.
void Executor::compactWatchers(ir::FlagId flag) {
  auto& list = watchers_[flag];
  std::erase_if(
      list, [&](const auto& e) { return !running(e.first) || nodes_[e.first].serial != e.second; });
  watchLimit_[flag] = std::max<std::size_t>(64, 2 * list.size());
}

// Takes the set of flags changed since the last check; true if any changed.
bool Executor::takeChanged() {
  if (!anyChanged_) return false;
  anyChanged_ = false;
  return true;
}

// Fails, highest first, every running node whose own during mentions a
// changed flag and no longer holds (docs/runtime.md, "Starting, completing, failing").
void Executor::checkChangedDuring() {
  while (takeChanged()) {
    // Failing a node may change flags again (its parent reacts): take this
    // round's changes out first, and loop while there are new ones.
    checking_.assign(changed_.begin(), changed_.end());
    std::fill(changed_.begin(), changed_.end(), 0);
    if (unfiledCount_ != 0 || atStartWatch_) fileWatchers();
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
    std::sort(failing.begin(), failing.end(),
              [&](std::uint32_t a, std::uint32_t b) { return failsBefore(a, b); });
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
  // What enter() and effectiveInitial() do, in place: this is the hot path.
  std::uint32_t parent = own(n) ? ir.parent : links(n).parent;
  if (parent == kNone) {
    node.effectiveDuring = ir.during;
    node.effectiveInitial = ir.initial;
  } else {
    const RtNode& p = nodes_[parent];
    node.depth = static_cast<std::uint16_t>(p.depth + 1);
    node.effectiveDuring = conjunction(ir.during, p.effectiveDuring);
    if (node.effectiveInitial == kNone)
      node.effectiveInitial = conjunction(ir.initial, p.effectiveDuring);
  }
  if (!holds(node.effectiveInitial)) {
    finish(n, State::Failed, "initial", EventKind::Failure);
    return false;
  }
  if (!emptyCondition_[ir.final] && holds(ir.final)) {
    finish(n, State::Succeeded, nullptr, EventKind::Skip);
    return false;
  }
  node.state = State::Running;
  ++node.serial;
  ++changes_;
  emit(EventKind::Start, n);
  if (!emptyCondition_[ir.during]) {
    if (!holdsInPlace(ir.during)) {
      fail(n, "during");
      return false;
    }
    watch(n);
  }
  switch (ir.kind) {
    case NodeKind::Simple:
    case NodeKind::Elementary:
      startOperation(n, sourceOf(n), node, ir);
      return true;
    case NodeKind::And:
    case NodeKind::Or:
      return drive(n);
    case NodeKind::Action:
      return startAction(n);
  }
  return true;
}

bool Executor::driveAnd(std::uint32_t n) {
  for (;;) {
    if (std::uint32_t ended = nodes_[n].lastEnded; ended != kNone) {
      nodes_[n].lastEnded = kNone;
      if (hasFinal(n) && holds(irNode(n).final)) {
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
      next = cursor == kNone ? firstChildOf(n) : nextSiblingOf(cursor);
      if (next == kNone) nodes_[n].listDone = true;
    }
    if (next == kNone) {
      // The list stopped or ran out.
      next = goNoFurther(n, !nodes_[n].stopped);
      if (next == kNone) return false;
      if (next == kWaiting) return true;
    }
    nodes_[n].cursor = next;
    if (own(next) && startLeafInPlace(next, n)) return true;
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
      bool done = hasFinal(n) ? holds(ir.final) : nodes_[ended].state == State::Succeeded;
      if (done) {
        complete(n);
        return false;
      }
    }
    std::uint32_t next = kNone;
    if (ir.maxRetries == ir::kNoRetryLimit || nodes_[n].runs < ir.maxRetries) {
      // The first successor not yet run whose effective initial holds.
      std::uint32_t c = nodes_[n].cursor == kNone ? firstChildOf(n) : nodes_[n].cursor;
      while (c != kNone && nodes_[c].tried) c = nextSiblingOf(c);
      nodes_[n].cursor = c;
      for (; c != kNone; c = nextSiblingOf(c)) {
        if (!nodes_[c].tried && nodes_[c].macro == kNone && holds(effectiveInitial(c))) {
          next = c;
          ++nodes_[n].runs;
          break;
        }
      }
    }
    if (next == kNone) {
      next = goNoFurther(n, false);
      if (next == kNone) return false;
      if (next == kWaiting) return true;
    }
    nodes_[next].tried = true;
    if (own(next) && startLeafInPlace(next, n)) return true;
    bool childRunning = start(next);
    if (!running(n)) return false;
    if (childRunning) return true;
    nodes_[n].lastEnded = next;
  }
}

// n can go no further with its own successors. With an empty final it ends
// (completing when `successWithoutFinal`); otherwise the planner gives it a
// macro instance to run next. Returns that instance, kNone when n ended, or
// kWaiting when n waits for the planner's answer.
std::uint32_t Executor::goNoFurther(std::uint32_t n, bool successWithoutFinal) {
  if (!hasFinal(n) || holds(irNode(n).final)) {
    if (hasFinal(n) || successWithoutFinal) {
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
  for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c)) {
    enter(c);  // refused, it is reported at its depth
    bool can = holds(effectiveInitial(c));
    canStart_.push_back(can);
    startable += can;
    ++total;
  }
  bool all = !irNode(n).concurrencyAny;
  if ((all && startable < total) || startable == 0) {
    // Nothing starts: those that cannot start fail, then the action.
    std::size_t i = 0;
    for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c), ++i) {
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
  for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c), ++i) {
    if (!can[i]) finish(c, State::Failed, "initial", EventKind::Failure);
  }
  i = 0;
  for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c), ++i) {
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
  for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c)) {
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
  if (!irNode(n).concurrencyAny) {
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

// Sets the flags of the turn list `turns` that it changes, those it turns off first.
void Executor::turnFlags(std::uint32_t n, CondId turns) {
  const std::uint64_t* on = mustTrue(turns);
  const std::uint64_t* off = mustFalse(turns);
  // Only the literals that change the flags: the others are no change at all.
  for (std::uint32_t w = 0; w < words_; ++w) {
    for (std::uint64_t bits = off[w] & status_[w]; bits != 0; bits &= bits - 1)
      changeFlag(static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), false, n);
  }
  for (std::uint32_t w = 0; w < words_; ++w) {
    for (std::uint64_t bits = on[w] & ~status_[w]; bits != 0; bits &= bits - 1)
      changeFlag(static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), true, n);
  }
}

void Executor::complete(std::uint32_t n) {
  const ir::Node& ir = irNode(n);
  if (!emptyCondition_[ir.turns] && turnsChange(ir.turns)) turnFlags(n, ir.turns);
  if (ir::isLeaf(ir.kind) && !emptyCondition_[ir.final] && !holds(ir.final)) {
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
  worldQuiet_ = false;
  world_.abort(nodes_[n].handle, now_);
}

// Halts the running nodes below n, deepest first, siblings in order.
void Executor::haltChildren(std::uint32_t n) {
  for (std::uint32_t c = firstChildOf(n); c != kNone; c = nextSiblingOf(c)) {
    if (!running(c)) continue;
    haltChildren(c);
    abortOperation(c);
    finish(c, State::Failed, "aborted", EventKind::Failure);
  }
}

// n ended while it waited for the planner: its answer is dropped.
void Executor::dropAnswer(std::uint32_t n) {
  nodes_[n].waiting = false;
  for (const PendingAnswer& p : pending_) {
    if (p.node != n || p.serial != nodes_[n].serial) continue;
    plannerWaitMs_ += now_ - p.askedAt;
    if (p.prepared) ++prediction_.discarded;
  }
  std::erase_if(pending_, [&](const PendingAnswer& p) { return p.node == n; });
}

// n ended outside its parent's drive loop: let the ancestors react, upwards
// while they end too. A busy ancestor sees the change itself when the call
// that is under way returns.
void Executor::propagateUp(std::uint32_t n) {
  for (;;) {
    std::uint32_t p = parentOf(n);
    if (p == kNone || !running(p) || nodes_[p].busy) return;
    bool stillRunning;
    const ir::Node& parent = irNode(p);
    RtNode& node = nodes_[p];
    if (parent.kind == NodeKind::Action) {
      stillRunning = evaluateAction(p);
    } else if (parent.kind == NodeKind::And && emptyCondition_[parent.final] && !node.listDone &&
               node.cursor == n && nodes_[n].state == State::Succeeded) {
      // The common case of driveAnd, in short: a successor succeeded and the
      // next one starts. Anything else goes through the drive loop.
      std::uint32_t next = own(n) ? irNodes_[n].nextSibling : kNone;
      if (next == kNone) next = nextSiblingOf(n);
      stillRunning = startNextOfAnd(p, next);
    } else if (parent.kind == NodeKind::Or && emptyCondition_[parent.final] &&
               nodes_[n].state == State::Succeeded) {
      // driveOr's, in short: an `or` without a final completes when a
      // successor succeeds. It runs one successor at a time: none other can
      // end during its completion and look for its drive loop.
      complete(p);
      stillRunning = false;
    } else {
      node.lastEnded = n;
      stillRunning = drive(p);
    }
    if (stillRunning) return;
    n = p;
  }
}

// The request for a macro under n, were the flags `status`.
PlanRequest Executor::requestFor(std::uint32_t n, const std::uint64_t* status) {
  const ir::Node& ir = irNode(n);
  PlanRequest request;
  request.status = status;
  request.duringMustTrue = mustTrue(nodes_[n].effectiveDuring);
  request.duringMustFalse = mustFalse(nodes_[n].effectiveDuring);
  const std::uint64_t* t = mustTrue(ir.final);
  const std::uint64_t* f = mustFalse(ir.final);
  for (std::uint32_t w = 0; w < words_; ++w) {
    for (std::uint64_t bits = t[w] & ~status[w]; bits != 0; bits &= bits - 1)
      request.goals.push_back({static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), true});
    for (std::uint64_t bits = f[w] & status[w]; bits != 0; bits &= bits - 1)
      request.goals.push_back({static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits)), false});
  }
  std::sort(request.goals.begin(), request.goals.end(),
            [](const Goal& a, const Goal& b) { return a.flag < b.flag; });

  // A macro never goes under an instance of itself, however deep.
  std::vector<ir::MacroId> marked;
  for (std::uint32_t a = n; a != kNone; a = parentOf(a)) {
    if (nodes_[a].macro != kNone && !macroMarks_[nodes_[a].macro]) {
      macroMarks_[nodes_[a].macro] = true;
      marked.push_back(nodes_[a].macro);
    }
  }
  request.excluded = macroMarks_;
  for (ir::MacroId m : marked) macroMarks_[m] = false;
  excludeUnlisted(n, request.excluded);
  return request;
}

// The run's own planner, on the tick's thread, drawing from the run's generator.
std::optional<PlanChoice> Executor::ask(const PlanRequest& request, std::string& note) {
  auto began = std::chrono::steady_clock::now();
  std::optional<PlanChoice> choice = planner_.choose(request, random_);
  plannerSeconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  if (!choice) note = planner_.noteOfNoChoice();
  return choice;
}

// n waits for `answer`, which arrives at answer.at: a `planner_wait` event.
std::uint32_t Executor::await(std::uint32_t n, PendingAnswer answer, const char* reason,
                              const PlanRequest& request, std::string staleMacro) {
  if (trace_ != nullptr) {
    TraceEvent event;
    event.kind = EventKind::PlannerWait;
    event.t = now_;
    event.node = pathOf(n);
    event.depth = nodes_[n].depth;
    event.reason = reason;
    for (const Goal& g : request.goals) event.goals.push_back(literalText(g.flag, g.value));
    event.macro = std::move(staleMacro);
    event.waitMs = answer.at - now_;
    trace_->event(event);
  }
  nodes_[n].waiting = true;
  pending_.push_back(std::move(answer));
  return kWaiting;
}

// Still allowed in the flags of now: what an answer that took time must be.
bool Executor::allowedNow(ir::MacroId macro, const PlanRequest& request) {
  if (!library_) library_.emplace(program_);
  return library_->usable(macro, request);
}

// The planner's answer for n: at once (zero latency, or a choice prepared
// ahead for exactly the flags of now), or kWaiting while it is on its way
// (docs/runtime.md, "Planner latency"). An answer that arrived is taken here,
// when n still goes no further.
std::uint32_t Executor::replan(std::uint32_t n) {
  const ir::Node& ir = irNode(n);
  PlanRequest request = requestFor(n, status_.data());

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
  if (replanOffAt(n)) {
    replanFailed("off", {}, [](TraceEvent&) {});
    return kNone;
  }
  std::optional<PendingAnswer> arrived;
  if (arrived_ && arrived_->node == n) arrived.swap(arrived_);
  if (nodes_[n].replans >= ir.maxReplans || missionReplans_ >= options_.maxReplans) {
    if (arrived && arrived->prepared) ++prediction_.discarded;
    bool ofNode = nodes_[n].replans >= ir.maxReplans;
    replanFailed("budget", {}, [&](TraceEvent& event) {
      event.budget = ofNode ? "node" : "mission";
      event.limit = ofNode ? ir.maxReplans : options_.maxReplans;
    });
    return kNone;
  }

  std::optional<PlanChoice> choice;
  std::string note;
  bool prepared = false;
  std::string stale;
  if (arrived) {
    // An answer that took time: the flags may have changed on its way.
    prepared = arrived->prepared != nullptr;
    if (!arrived->choice || allowedNow(arrived->choice->macro, request)) {
      choice = std::move(arrived->choice);
      note = std::move(arrived->note);
      if (prepared) ++prediction_.used;
    } else {
      if (prepared) ++prediction_.discarded;
      prepared = false;
      ++rechosen_;
      stale = program_.str(program_.macros[arrived->choice->macro].name);
    }
  }
  if (!arrived || !stale.empty()) {
    auto found = std::find_if(held_.begin(), held_.end(), [&](const Preparation& p) {
      return p.node == n && p.serial == nodes_[n].serial && p.assumed == status_;
    });
    if (found != held_.end()) {
      // Prepared for exactly these flags: its draw stands for the one made now.
      Preparation preparation = std::move(*found);
      held_.erase(found);
      if (preparation.readyAt > now_) {
        return await(n,
                     {n, nodes_[n].serial, now_, preparation.readyAt, {}, {}, preparation.choice},
                     "prepared", request);
      }
      std::tie(choice, note) = preparer_->answer(*preparation.choice);
      prepared = true;
      ++prediction_.used;
    } else if (options_.plannerLatencyMs > 0) {
      std::optional<PlanChoice> asked = ask(request, note);
      return await(n,
                   {n, nodes_[n].serial, now_, now_ + options_.plannerLatencyMs, std::move(asked),
                    std::move(note), nullptr},
                   stale.empty() ? "request" : "stale", request, stale);
    } else {
      choice = ask(request, note);
    }
  }
  if (!choice) {
    replanFailed("no_macro", std::move(note), [&](TraceEvent& event) {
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
    event.prepared = prepared;
    explainChoice(event, choice->explanation);
    trace_->event(event);
  }
  return instance;
}

// `replan: off` holds for the node's whole subtree, macro instances inserted
// in it included.
bool Executor::replanOffAt(std::uint32_t n) const {
  for (std::uint32_t a = n; a != kNone; a = parentOf(a)) {
    if (irNode(a).replanOff) return true;
  }
  return false;
}

// Every `macros:` list on the way to the root bounds the choice: a macro not
// in one of them is excluded, as an ancestor's instance is, so that every
// strategy (the remote one and a host's included) honours the lists.
void Executor::excludeUnlisted(std::uint32_t n, std::vector<bool>& excluded) const {
  for (std::uint32_t a = n; a != kNone; a = parentOf(a)) {
    std::uint32_t list = irNode(a).macroList;
    if (list == ir::kNone) continue;
    std::vector<bool> listed(excluded.size(), false);
    for (ir::MacroId m : program_.macroLists[list]) listed[m] = true;
    for (std::size_t m = 0; m < excluded.size(); ++m) {
      if (!listed[m]) excluded[m] = true;
    }
  }
}

// Hands the answers due by `now` to their nodes, in the order they were
// asked, each node going on as its drive loop would have with an answer at once.
void Executor::answerDue(Millis now, bool& happened) {
  while (!pending_.empty()) {
    auto due = std::min_element(pending_.begin(), pending_.end(), [](const auto& a, const auto& b) {
      return a.at != b.at ? a.at < b.at : a.askedAt < b.askedAt;
    });
    if (due->at > now) return;
    PendingAnswer answer = std::move(*due);
    pending_.erase(due);
    std::uint32_t n = answer.node;
    if (!running(n) || nodes_[n].serial != answer.serial) continue;
    happened = true;
    nodes_[n].waiting = false;
    plannerWaitMs_ += now_ - answer.askedAt;
    if (answer.prepared) std::tie(answer.choice, answer.note) = preparer_->answer(*answer.prepared);
    arrived_ = std::move(answer);
    // The drive loop sees n go no further again and replan() takes the
    // answer; a successor that became startable meanwhile, or a final that
    // came to hold, goes first.
    bool stillRunning = drive(n);
    if (arrived_ && arrived_->prepared) ++prediction_.discarded;  // n went on without it
    arrived_.reset();
    if (!stillRunning) propagate(n);
  }
}

// ---------------------------------------------------------------- working ahead

bool Executor::holdsIn(CondId c, const std::vector<std::uint64_t>& status) const {
  const std::uint64_t* t = mustTrue(c);
  const std::uint64_t* f = mustFalse(c);
  for (std::uint32_t w = 0; w < words_; ++w) {
    if ((status[w] & t[w]) != t[w] || (status[w] & f[w]) != 0) return false;
  }
  return true;
}

// The node that would ask the planner were `failing` to fail now with the
// flags `assumed`, as the drive loops would react; kNone when none would
// (a successor goes next, a final holds, no budget is left).
std::uint32_t Executor::replannerOf(std::uint32_t failing,
                                    const std::vector<std::uint64_t>& assumed) {
  // The highest running node whose own during breaks in `assumed` fails first.
  for (std::uint32_t a = failing; a != kNone; a = parentOf(a)) {
    if (hasDuring(a) && !holdsIn(irNode(a).during, assumed)) failing = a;
  }
  for (std::uint32_t x = failing, p = parentOf(x); p != kNone; x = p, p = parentOf(p)) {
    const RtNode& node = nodes_[p];
    if (!running(p) || node.waiting) return kNone;
    const ir::Node& ir = irNode(p);
    if (ir.kind == NodeKind::Action) {
      if (ir.concurrencyAny) {
        for (std::uint32_t c = firstChildOf(p); c != kNone; c = nextSiblingOf(c)) {
          if (c != x && running(c)) return kNone;
        }
      }
      continue;  // it fails with its child
    }
    if (hasFinal(p) && holdsIn(ir.final, assumed)) return kNone;
    if (ir.kind == NodeKind::Or &&
        (ir.maxRetries == ir::kNoRetryLimit || node.runs < ir.maxRetries)) {
      for (std::uint32_t c = firstChildOf(p); c != kNone; c = nextSiblingOf(c)) {
        if (c != x && !nodes_[c].tried && nodes_[c].macro == kNone &&
            holdsIn(effectiveInitial(c), assumed))
          return kNone;
      }
    }
    if (!hasFinal(p)) continue;  // it fails too
    if (node.replans < ir.maxReplans && missionReplans_ < options_.maxReplans && !replanOffAt(p))
      return p;
    // No budget left, or `replan: off`: it fails too.
  }
  return kNone;
}

void Executor::applyTurns(std::uint32_t n, std::vector<std::uint64_t>& status) const {
  if (!hasTurns(n)) return;
  CondId turns = irNode(n).turns;
  for (std::uint32_t w = 0; w < words_; ++w) {
    status[w] &= ~mustFalse(turns)[w];
    status[w] |= mustTrue(turns)[w];
  }
}

// The node that would ask the planner were `done` to complete now: its final
// (which a success needs) and its turn lists, then its parents' reactions as
// the drive loops make them. `assumed` becomes the flags then.
std::uint32_t Executor::replannerAfterSuccess(std::uint32_t done,
                                              std::vector<std::uint64_t>& assumed) {
  if (hasFinal(done)) {
    CondId final = irNode(done).final;
    for (std::uint32_t w = 0; w < words_; ++w) {
      assumed[w] &= ~mustFalse(final)[w];
      assumed[w] |= mustTrue(final)[w];
    }
  }
  applyTurns(done, assumed);
  for (std::uint32_t x = done, p = parentOf(x); p != kNone; x = p, p = parentOf(p)) {
    const RtNode& node = nodes_[p];
    const ir::Node& ir = irNode(p);
    if (ir.kind == NodeKind::Action || node.waiting) return kNone;
    bool finalHolds = hasFinal(p) && holdsIn(ir.final, assumed);
    if (ir.kind == NodeKind::And) {
      if (finalHolds) {
        applyTurns(p, assumed);
        continue;  // it completes
      }
      if (!node.listDone && nextSiblingOf(x) != kNone) return kNone;  // the list goes on
      if (!hasFinal(p) && !node.stopped) {
        applyTurns(p, assumed);
        continue;
      }
    } else {
      if (finalHolds || !hasFinal(p)) {
        applyTurns(p, assumed);
        continue;
      }
      if (ir.maxRetries == ir::kNoRetryLimit || node.runs < ir.maxRetries) {
        for (std::uint32_t c = firstChildOf(p); c != kNone; c = nextSiblingOf(c)) {
          if (c != x && !nodes_[c].tried && nodes_[c].macro == kNone &&
              holdsIn(effectiveInitial(c), assumed))
            return kNone;
        }
      }
    }
    if (!hasFinal(p)) return replannerOf(p, assumed);  // it fails
    if (node.replans < ir.maxReplans && missionReplans_ < options_.maxReplans && !replanOffAt(p))
      return p;
    return replannerOf(p, assumed);  // no budget left or `replan: off`: it fails
  }
  return kNone;
}

void Executor::hypothesesFor(std::uint32_t failing, std::vector<std::uint64_t> assumed,
                             double score, std::vector<Hypothesis>& out) {
  std::uint32_t node = replannerOf(failing, assumed);
  if (node != kNone) out.push_back({score, node, std::move(assumed)});
}

// Brings the preparations to the likeliest next replans of the state of now:
// keeps those still among the first predictBudget, drops the others, asks
// for the new ones. Ranked by the model when there is one (how often the
// failing node failed, with the flags it failed with), else by the plan's
// structure (deepest first; each failing without a change of flags, then
// completing, then failing with one literal of its own during broken, then
// completing with a sensor literal of an initial used up).
void Executor::refreshPreparations() {
  if (!preparer_ || changes_ == changesPrepared_) return;
  changesPrepared_ = changes_;
  std::vector<Hypothesis> hypotheses;
  const FailureModel* model = options_.predictModel;
  std::vector<std::uint32_t> active;  // running nodes, root first
  if (running(root_)) active.push_back(root_);
  for (std::size_t i = 0; i < active.size(); ++i) {
    for (std::uint32_t c = firstChildOf(active[i]); c != kNone; c = nextSiblingOf(c)) {
      if (running(c)) active.push_back(c);
    }
  }
  std::stable_sort(active.begin(), active.end(), [&](std::uint32_t a, std::uint32_t b) {
    return nodes_[a].depth > nodes_[b].depth;
  });
  for (std::uint32_t x : active) {
    double score = 0;
    if (model != nullptr) {
      auto learned = model->nodes.find(pathOf(x));
      if (learned != model->nodes.end() && learned->second.failed > 0) {
        const NodeFailures& stats = learned->second;
        score = static_cast<double>(stats.failed);
        // The flags it failed with: those that held (or not) at nearly every
        // failure take that value; the others keep theirs of now.
        std::vector<std::uint64_t> assumed = status_;
        for (ir::FlagId f = 0; f < program_.flags.size(); ++f) {
          auto seen = stats.flagsTrue.find(std::string(program_.str(program_.flags[f].name)));
          double share = seen == stats.flagsTrue.end() ? 0.0
                                                       : static_cast<double>(seen->second) /
                                                             static_cast<double>(stats.failed);
          std::uint64_t bit = std::uint64_t{1} << (f % 64);
          if (share >= 0.8) assumed[f / 64] |= bit;
          if (share <= 0.2) assumed[f / 64] &= ~bit;
        }
        hypotheses.push_back({score + 0.5, kNone, std::move(assumed)});
        hypotheses.back().node = replannerOf(x, hypotheses.back().assumed);
        if (hypotheses.back().node == kNone) hypotheses.pop_back();
      }
    }
    if (ir::isLeaf(irNode(x).kind)) hypothesesFor(x, status_, score, hypotheses);
    {
      std::vector<std::uint64_t> assumed = status_;
      std::uint32_t node = replannerAfterSuccess(x, assumed);
      if (node != kNone) hypotheses.push_back({score, node, std::move(assumed)});
    }
    if (hasDuring(x)) {
      const ir::Node& ir = irNode(x);
      for (std::uint32_t w = 0; w < words_; ++w) {
        for (std::uint64_t bits = mustTrue(ir.during)[w] | mustFalse(ir.during)[w]; bits != 0;
             bits &= bits - 1) {
          std::vector<std::uint64_t> assumed = status_;
          assumed[w] ^= bits & -bits;
          hypothesesFor(x, std::move(assumed), score, hypotheses);
        }
      }
    }
    // Completing, with a sensor literal of its own initial or of a running
    // ancestor's no longer holding: the world may use up what let it start
    // (a fresh map, once planned on).
    for (std::uint32_t a = x; a != kNone; a = parentOf(a)) {
      CondId initial = irNode(a).initial;
      for (std::uint32_t w = 0; w < words_; ++w) {
        for (std::uint64_t bits = mustTrue(initial)[w] | mustFalse(initial)[w]; bits != 0;
             bits &= bits - 1) {
          std::uint64_t bit = bits & -bits;
          auto flag = static_cast<ir::FlagId>(w * 64 + __builtin_ctzll(bits));
          if (!program_.flags[flag].sensor) continue;
          std::vector<std::uint64_t> assumed = status_;
          assumed[w] ^= bit;
          std::uint32_t node = replannerAfterSuccess(x, assumed);
          if (node != kNone) hypotheses.push_back({score, node, std::move(assumed)});
        }
      }
    }
  }
  if (model != nullptr) {
    std::stable_sort(hypotheses.begin(), hypotheses.end(),
                     [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; });
  }
  // The first predictBudget distinct (node, flags) pairs.
  std::vector<const Hypothesis*> wanted;
  for (const Hypothesis& h : hypotheses) {
    if (wanted.size() >= static_cast<std::size_t>(options_.predictBudget)) break;
    bool again = std::any_of(wanted.begin(), wanted.end(), [&](const Hypothesis* w) {
      return w->node == h.node && w->assumed == h.assumed;
    });
    if (!again) wanted.push_back(&h);
  }
  auto isWanted = [&](std::uint32_t node, std::uint32_t serial, const auto& assumed) {
    return std::any_of(wanted.begin(), wanted.end(), [&](const Hypothesis* w) {
      return w->node == node && nodes_[node].serial == serial && w->assumed == assumed;
    });
  };
  prediction_.discarded += static_cast<int>(std::erase_if(
      held_, [&](const Preparation& p) { return !isWanted(p.node, p.serial, p.assumed); }));
  for (const Hypothesis* w : wanted) {
    bool held = std::any_of(held_.begin(), held_.end(), [&](const Preparation& p) {
      return p.node == w->node && p.serial == nodes_[w->node].serial && p.assumed == w->assumed;
    });
    if (held) continue;
    PlanRequest request = requestFor(w->node, w->assumed.data());
    OwnedPlanRequest owned;
    owned.status = w->assumed;
    owned.duringMustTrue.assign(request.duringMustTrue, request.duringMustTrue + words_);
    owned.duringMustFalse.assign(request.duringMustFalse, request.duringMustFalse + words_);
    owned.goals = std::move(request.goals);
    owned.excluded = std::move(request.excluded);
    std::uint64_t seed = predictRandom_();
    held_.push_back({w->node, nodes_[w->node].serial, w->assumed, now_ + options_.plannerLatencyMs,
                     preparer_->submit(std::move(owned), seed)});
    ++prediction_.made;
  }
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
  // A mission that is over asks the world nothing more: what it still had
  // pending is dropped when it is halted (docs/worlds.md). Every round below
  // that may end it checks again.
  if (!running(root_)) return;
  for (;;) {
    bool happened = false;
    if (!worldQuiet_) {
      sensorBuffer_.clear();
      world_.sensorChanges(now, sensorBuffer_);
      for (const SensorChange& change : sensorBuffer_) setFlag(change.flag, change.value, kNone);
      happened |= !sensorBuffer_.empty();
    }
    if (anyChanged_) {
      checkChangedDuring();
      if (!running(root_)) return;
    }

    // What finished as it started comes first: the world had nothing else
    // to report then, so whatever it reports now finished after it. What
    // this round starts is for the next one.
    if (!worldQuiet_) {
      finishedBuffer_.clear();
      if (atStartHandle_ != 0) takeFinishedAtStart();  // the others only follow the slot's
      world_.finished(now, finishedBuffer_);
      happened |= !finishedBuffer_.empty();
      for (const FinishedOperation& op : finishedBuffer_) reactToFinished(op.handle, op.ok);
    } else if (finishedAtStart_.empty()) {
      // The common round, in short: nothing to report but the slot's.
      if (OperationHandle first = atStartHandle_; first != 0) {
        atStartHandle_ = 0;
        atStartWatch_ = false;
        happened = true;
        reactToFinished(atStartNode_, first, atStartOk_);
      }
    } else {
      happened = true;  // the slot's and those after it
      reactToFinishedAtStart();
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
    answerDue(now, happened);
    if (!happened || !running(root_)) return;
  }
}

// Moves what finished as it started, the slot's first, into finishedBuffer_:
// a round that also asks the world takes them all from there.
void Executor::takeFinishedAtStart() {
  if (atStartHandle_ != 0) {
    OperationHandle handle = atStartHandle_;
    if (handle > handleNodes_.size())
      handleNodes_.resize(std::max<std::size_t>(1024, 2 * std::size_t{handle}));
    handleNodes_[handle - 1] = atStartNode_;
    finishedBuffer_.push_back({handle, atStartOk_});
    atStartHandle_ = 0;
    atStartWatch_ = false;
  }
  finishedBuffer_.insert(finishedBuffer_.end(), finishedAtStart_.begin(), finishedAtStart_.end());
  finishedAtStart_.clear();
}

// A round of a quiet world with several that finished as they started.
void Executor::reactToFinishedAtStart() {
  finishedBuffer_.clear();
  takeFinishedAtStart();
  for (const FinishedOperation& op : finishedBuffer_) reactToFinished(op.handle, op.ok);
}

// A run cut short halts every running node, the root included.
void Executor::cut() {
  if (running(root_)) {
    haltChildren(root_);
    finish(root_, State::Failed, "aborted", EventKind::Failure);
  }
}

void Executor::begin() {
  nodes_.resize(program_.nodes.size());
  root_ = program_.mission;
  enter(root_);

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
  refreshPreparations();
}

void Executor::tick(Millis now) {
  now_ = now;
  worldQuiet_ = false;
  world_.advance(now_);
  settle(now_);
  refreshPreparations();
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
  for (const PendingAnswer& p : pending_) {
    if (running(p.node) && nodes_[p.node].serial == p.serial) {
      result.plannerWaitMs += now_ - p.askedAt;
      if (p.prepared) ++prediction_.discarded;
    }
  }
  result.plannerWaitMs += plannerWaitMs_;
  result.rechosen = rechosen_;
  prediction_.discarded += static_cast<int>(held_.size());
  held_.clear();
  result.prediction = prediction_;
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
