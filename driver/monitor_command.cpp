// `marie monitor`: replays a finished run's trace in the live monitor's
// page, with a time slider (docs/monitor.md).
#include <pthread.h>

#include <csignal>
#include <iostream>
#include <memory>
#include <optional>

#include "diagnostics/file_read.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "monitor/monitor.hpp"
#include "study/graph.hpp"

namespace marie::driver {
namespace {

struct MonitorCommandOptions {
  std::string trace;
  std::string plan;
  std::string address = "8080";
  compiler::CompileOptions compile;
};

ExitStatus runReplay(const MonitorCommandOptions& o) {
  monitor::MonitorOptions options;
  std::string error;
  if (!monitor::parseListenAddress(o.address, options, error)) {
    std::cerr << "marie monitor: --listen " << error << "\n";
    return ExitStatus::Usage;
  }
  // A trace of a long run is large, but not this large.
  constexpr std::size_t kMaxTraceBytes = std::size_t{1} << 30;
  FileRead trace = readBoundedFile(o.trace, kMaxTraceBytes);
  if (!trace.ok()) {
    std::cerr << "marie monitor: cannot read trace `" << o.trace
              << "`: " << trace.why(kMaxTraceBytes) << '\n';
    return ExitStatus::Failed;
  }
  std::vector<std::string> lines;
  try {
    // Read and written again: the page sees the trace's own keys, checked.
    for (const marie::TraceEvent& e : study::parseTraceJsonLines(trace.text)) {
      lines.push_back(marie::JsonTraceWriter::toJson(e));
    }
  } catch (const study::TraceReadError& e) {
    std::cerr << o.trace << ':' << e.line << ": error: " << e.what() << '\n';
    return ExitStatus::Failed;
  }
  std::optional<compiler::Compilation> compilation;
  if (!o.plan.empty()) {
    compilation = compilePlan(o.plan, o.compile);
    if (!compilation) return ExitStatus::Failed;
  }
  options.title = o.trace;
  monitor::Monitor server(compilation && compilation->program ? &*compilation->program : nullptr,
                          options);
  server.replay(std::move(lines));

  // The server's threads inherit the blocked signals; this thread waits for one.
  sigset_t stops;
  sigemptyset(&stops);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&stops, s);
  pthread_sigmask(SIG_BLOCK, &stops, nullptr);
  if (!server.listen(error)) {
    std::cerr << "marie monitor: --listen: " << error << "\n";
    return ExitStatus::Usage;
  }
  std::cerr << "marie monitor: replaying " << o.trace << " at " << server.url()
            << " (Ctrl-C ends)\n";
  int signal = 0;
  sigwait(&stops, &signal);
  server.close();
  pthread_sigmask(SIG_UNBLOCK, &stops, nullptr);
  return ExitStatus::Ok;
}

}  // namespace

CommandRun setupMonitor(CLI::App& command) {
  auto options = std::make_shared<MonitorCommandOptions>();
  command.description(
      "Replay the trace of a finished run (`marie run --trace TRACE`) in the monitor's\n"
      "page, with a time slider, until Ctrl-C. With PLAN the page shows every node of\n"
      "the tree with its kind and conditions; without it, the nodes the trace names.\n"
      "Exit status: 0 served until a signal, 1 the trace or the plan cannot be read,\n"
      "2 a bad command line or an address that cannot be listened on.");
  command.add_option("TRACE", options->trace, "The JSON-lines trace of a run")->required();
  command.add_option("PLAN", options->plan, "The .plan file that ran");
  command
      .add_option("--listen", options->address,
                  "Serve the page on [HOST:]PORT (default 8080, on loopback; 0: a free port)")
      ->type_name("[HOST:]PORT");
  addCompileOptions(command, options->compile);
  return [options] { return runReplay(*options); };
}

}  // namespace marie::driver
