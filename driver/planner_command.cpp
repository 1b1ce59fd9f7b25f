// `marie planner serve`: the on-line planner as a network service, for
// `marie run --planner remote:HOST:PORT` (the paper's planner ran remotely;
// docs/runtime.md, "The planner service").
#include <atomic>
#include <cmath>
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
  double clientTimeoutSeconds = 5;
  compiler::CompileOptions compile;
};

// Without SA_RESTART, so that the signal also cuts the server's poll() short.
void catchStopSignals() {
  struct sigaction action {};
  action.sa_handler = onStop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool loopback(const std::string& host) {
  return host.starts_with("127.");
}

ExitStatus serve(ServeOptions& o) {
  std::optional<compiler::Compilation> plan = compilePlan(o.plan, o.compile);
  if (!plan) return ExitStatus::DidNotCompile;
  Made<std::unique_ptr<runtime::Planner>> planner =
      makePlannerFor("planner", o.strategy, *plan->program);
  if (!planner) return planner.status();
  o.server.stop = &stopServing;
  o.server.clientTimeoutMs = static_cast<int>(std::lround(o.clientTimeoutSeconds * 1000));
  o.server.onListening = [](int port, void* context) {
    auto* options = static_cast<ServeOptions*>(context);
    std::cout << "marie planner: serving " << options->strategy << " for `" << options->plan
              << "` on " << options->server.host << ":" << port << " (Ctrl-C stops)" << std::endl;
    if (!loopback(options->server.host)) {
      std::cerr << "marie planner: warning: the service has no authentication: anyone who can "
                   "reach "
                << options->server.host << ":" << port
                << " can use it (docs/runtime.md, \"The planner service\")\n";
    }
  };
  o.server.context = &o;
  catchStopSignals();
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
                           "IPv4 address to listen on (default 127.0.0.1, this machine only; "
                           "the service has no authentication)");
  serveCommand
      ->add_option("--port", options->server.port, "TCP port (default 7411; 0: any free port)")
      ->transform(wholeNumberIn(0, 65535));
  serveCommand->add_option("--planner", options->strategy,
                           "Strategy that answers: marie2001 (default), first, regress, none");
  serveCommand->add_option("--seed", options->server.seed, "Seed of the server's generator")
      ->transform(wholeNumberIn(0, UINT64_MAX));
  serveCommand
      ->add_option("--client-timeout", options->clientTimeoutSeconds,
                   "Seconds a connection may take to send a whole request line, and to take "
                   "its answers, before it is closed (default 5)")
      ->check(secondsValue(3600));
  serveCommand
      ->add_option("--max-connections", options->server.maxConnections,
                   "Connections served at once; more are refused with an error line (default "
                   "1024)")
      ->transform(wholeNumberIn(1, 65536));
  serveCommand
      ->add_option("--max-request", options->server.maxRequestBytes,
                   "Longest request line in bytes; a longer one is answered with an error and "
                   "the connection closed (default 65536)")
      ->transform(wholeNumberIn(64, 16 * 1024 * 1024));
  addCompileOptions(*serveCommand, options->compile);
  return [options] { return serve(*options); };
}

}  // namespace marie::driver
