// `marie planner serve`: the on-line planner as a network service, for
// `marie run --planner remote:HOST:PORT` (the paper's planner ran remotely).
#include <atomic>
#include <csignal>
#include <cstdint>
#include <iostream>

#include "driver/command.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "remote/remote_planner.hpp"

namespace marie::driver {
namespace {

std::atomic<bool> stopServing{false};
extern "C" void onStop(int) {
  stopServing.store(true);
}

struct ServeOptions {
  std::string plan;
  std::string strategy = "marie2001";
  remote::PlannerServerOptions server;
  compiler::CompileOptions compile;
};

ExitStatus serve(ServeOptions& o) {
  std::optional<compiler::Compilation> plan = compilePlan(o.plan, o.compile);
  if (!plan) return ExitStatus::DidNotCompile;
  Made<std::unique_ptr<runtime::Planner>> planner =
      makePlannerFor("planner", o.strategy, *plan->program);
  if (!planner) return planner.status();
  o.server.stop = &stopServing;
  o.server.onListening = [](int port, void* context) {
    auto* options = static_cast<ServeOptions*>(context);
    std::cout << "marie planner: serving " << options->strategy << " for `" << options->plan
              << "` on " << options->server.host << ":" << port << " (Ctrl-C stops)" << std::endl;
  };
  o.server.context = &o;
  std::signal(SIGINT, onStop);
  std::signal(SIGTERM, onStop);
  try {
    remote::servePlanner(*plan->program, **planner, o.server);
  } catch (const std::exception& e) {
    std::cerr << "marie planner: " << e.what() << "\n";
    return ExitStatus::RunError;
  }
  return ExitStatus::Ok;
}

}  // namespace

CommandRun setupPlanner(CLI::App& command) {
  auto options = std::make_shared<ServeOptions>();
  command.require_subcommand(1);
  CLI::App* serveCommand = command.add_subcommand(
      "serve", "Answer `--planner remote:HOST:PORT` requests for the macros of PLAN");
  serveCommand->add_option("plan", options->plan, "The plan (or macro library) to plan for")
      ->required();
  serveCommand->add_option("--host", options->server.host,
                           "IPv4 address to listen on (default 127.0.0.1)");
  serveCommand
      ->add_option("--port", options->server.port, "TCP port (default 7411; 0: any free port)")
      ->transform(wholeNumberIn(0, 65535));
  serveCommand->add_option("--planner", options->strategy,
                           "Strategy that answers: marie2001 (default), first, regress, none");
  serveCommand->add_option("--seed", options->server.seed, "Seed of the server's generator")
      ->transform(wholeNumberIn(0, UINT64_MAX));
  addCompileOptions(*serveCommand, options->compile);
  return [options] { return serve(*options); };
}

}  // namespace marie::driver
