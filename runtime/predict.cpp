#include "runtime/predict.hpp"

#include <stdexcept>

#include <nlohmann/json.hpp>

namespace marie::runtime {

Preparer::~Preparer() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::shared_ptr<PreparedChoice> Preparer::submit(OwnedPlanRequest request, std::uint64_t seed) {
  auto prepared = std::make_shared<PreparedChoice>(std::move(request), seed);
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(prepared);
    if (!thread_.joinable()) thread_ = std::thread([this] { work(); });
  }
  wake_.notify_one();
  return prepared;
}

std::pair<std::optional<PlanChoice>, std::string> Preparer::answer(PreparedChoice& prepared) {
  std::unique_lock lock(mutex_);
  answered_.wait(lock, [&] { return prepared.answered_; });
  return {prepared.choice_, prepared.noteOfNoChoice_};
}

void Preparer::work() {
  for (;;) {
    std::shared_ptr<PreparedChoice> next;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      next = std::move(queue_.front());
      queue_.pop_front();
    }
    Random random(next->seed_);
    std::optional<PlanChoice> choice = planner_.choose(next->request_.view(), random);
    std::string note = choice ? std::string() : planner_.noteOfNoChoice();
    {
      std::lock_guard lock(mutex_);
      next->choice_ = std::move(choice);
      next->noteOfNoChoice_ = std::move(note);
      next->answered_ = true;
    }
    answered_.notify_all();
  }
}

std::string failureModelJson(const FailureModel& model) {
  nlohmann::ordered_json nodes = nlohmann::ordered_json::object();
  for (const auto& [path, stats] : model.nodes) {
    nlohmann::ordered_json entry;
    entry["failed"] = stats.failed;
    entry["reasons"] = stats.reasons;
    entry["flags"] = stats.flagsTrue;
    nodes[path] = std::move(entry);
  }
  nlohmann::ordered_json document;
  document["marie_failure_model"] = kFailureModelVersion;
  document["trials"] = model.trials;
  document["nodes"] = std::move(nodes);
  return document.dump(2) + "\n";
}

namespace {

std::uint64_t count(const nlohmann::json& value, const std::string& where) {
  if (!value.is_number_unsigned() && !(value.is_number_integer() && value.get<std::int64_t>() >= 0))
    throw std::runtime_error(where + " must be a whole number, 0 or more");
  return value.get<std::uint64_t>();
}

std::map<std::string, std::uint64_t> counts(const nlohmann::json& entry, const char* key,
                                            const std::string& where, std::uint64_t most) {
  std::map<std::string, std::uint64_t> out;
  if (!entry.contains(key)) return out;
  const nlohmann::json& object = entry[key];
  if (!object.is_object()) throw std::runtime_error(where + "." + key + " must be an object");
  for (const auto& [name, value] : object.items()) {
    std::string at = where + "." + key + "." + name;
    std::uint64_t n = count(value, at);
    if (n > most) throw std::runtime_error(at + " is more than the node's `failed`");
    out[name] = n;
  }
  return out;
}

}  // namespace

FailureModel parseFailureModel(const std::string& text) {
  nlohmann::json document = nlohmann::json::parse(text, nullptr, false);
  if (document.is_discarded()) throw std::runtime_error("not a JSON document");
  if (!document.is_object() || !document.contains("marie_failure_model"))
    throw std::runtime_error("not a failure model (no `marie_failure_model` key)");
  if (document["marie_failure_model"] != kFailureModelVersion)
    throw std::runtime_error("`marie_failure_model` must be " +
                             std::to_string(kFailureModelVersion));
  FailureModel model;
  if (!document.contains("trials")) throw std::runtime_error("`trials` is missing");
  model.trials = count(document["trials"], "`trials`");
  if (!document.contains("nodes") || !document["nodes"].is_object())
    throw std::runtime_error("`nodes` must be an object of node paths");
  for (const auto& [path, entry] : document["nodes"].items()) {
    std::string where = "nodes.`" + path + "`";
    if (!entry.is_object()) throw std::runtime_error(where + " must be an object");
    if (!entry.contains("failed")) throw std::runtime_error(where + ".failed is missing");
    NodeFailures stats;
    stats.failed = count(entry["failed"], where + ".failed");
    stats.reasons = counts(entry, "reasons", where, stats.failed);
    stats.flagsTrue = counts(entry, "flags", where, stats.failed);
    model.nodes[path] = std::move(stats);
  }
  return model;
}

}  // namespace marie::runtime
