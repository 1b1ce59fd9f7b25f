// Working ahead (docs/runtime.md, "Working ahead"): the choices a planner
// prepares while nodes run, answered on a thread of their own so that a slow
// planner (a remote one) never holds the tick loop, and what experiments
// learned about where a plan fails, which ranks what to prepare.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "runtime/planner.hpp"

namespace marie::runtime {

// A PlanRequest that owns what it points to, so that it outlives the state
// it was made from.
struct OwnedPlanRequest {
  std::vector<std::uint64_t> status;
  std::vector<std::uint64_t> duringMustTrue;
  std::vector<std::uint64_t> duringMustFalse;
  std::vector<Goal> goals;
  std::vector<bool> excluded;

  PlanRequest view() const {
    PlanRequest request;
    request.status = status.data();
    request.duringMustTrue = duringMustTrue.data();
    request.duringMustFalse = duringMustFalse.data();
    request.goals = goals;
    request.excluded = excluded;
    return request;
  }
};

// One preparation: the request, the seed of the generator it draws from, and
// once answered the choice (or none, with the planner's note).
class PreparedChoice {
 public:
  PreparedChoice(OwnedPlanRequest request, std::uint64_t seed)
      : request_(std::move(request)), seed_(seed) {}
  const OwnedPlanRequest& request() const { return request_; }

 private:
  friend class Preparer;
  OwnedPlanRequest request_;
  std::uint64_t seed_;
  bool answered_ = false;  // guarded by the Preparer's mutex
  std::optional<PlanChoice> choice_;
  std::string noteOfNoChoice_;
};

// Answers preparations in order on one thread of its own, with a planner of
// its own (a second instance of the run's strategy), each from a generator
// seeded by the preparation: the answer depends on the request and the seed
// only, never on when the thread got to it.
class Preparer {
 public:
  explicit Preparer(Planner& planner) : planner_(planner) {}
  ~Preparer();
  Preparer(const Preparer&) = delete;
  Preparer& operator=(const Preparer&) = delete;

  std::shared_ptr<PreparedChoice> submit(OwnedPlanRequest request, std::uint64_t seed);
  // The answer, waiting for the thread when it has not got to it yet. The
  // note is the planner's noteOfNoChoice() when there is no choice.
  std::pair<std::optional<PlanChoice>, std::string> answer(PreparedChoice& prepared);

 private:
  void work();

  Planner& planner_;
  std::mutex mutex_;
  std::condition_variable wake_, answered_;
  std::deque<std::shared_ptr<PreparedChoice>> queue_;
  bool stopping_ = false;
  std::thread thread_;  // started with the first preparation
};

// How often a node path failed in earlier trials, for which reason, and
// which flags held at those failures (docs/experiment.md, "Learning where a
// plan fails"). Written by `marie experiment --learn`, read by
// `--predict-model`.
struct NodeFailures {
  std::uint64_t failed = 0;
  std::map<std::string, std::uint64_t> reasons;    // by failure reason
  std::map<std::string, std::uint64_t> flagsTrue;  // by flag: failures at which it held
};

struct FailureModel {
  std::uint64_t trials = 0;
  std::map<std::string, NodeFailures> nodes;  // by node path
};

// The model file's format version (`marie_failure_model`).
inline constexpr int kFailureModelVersion = 1;

std::string failureModelJson(const FailureModel& model);
// Throws std::runtime_error saying which key is missing or malformed.
FailureModel parseFailureModel(const std::string& text);

}  // namespace marie::runtime
