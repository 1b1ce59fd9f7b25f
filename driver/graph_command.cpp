// `marie graph`: writes a program's plan tree as Graphviz DOT, or renders it
// through Graphviz's `dot` for .svg, .png and .pdf outputs.
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "compiler/compile.hpp"
#include "diagnostics/file_read.hpp"
#include "driver/command.hpp"
#include "driver/options.hpp"
#include "driver/setup.hpp"
#include "study/graph.hpp"

extern char** environ;

namespace marie::driver {
namespace {

struct GraphOptions {
  std::string plan;
  std::string trace;
  std::string output;
  compiler::CompileOptions compile;  // -I and --library, as for `marie check`
};

// The Graphviz output format for the extension of `path`; "dot" writes DOT
// itself, empty means the extension is not one we know.
std::string outputFormat(const std::string& path) {
  if (path.empty() || path == "-") return "dot";
  std::size_t dot = path.rfind('.');
  std::size_t slash = path.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return {};
  std::string extension = path.substr(dot + 1);
  if (extension == "dot" || extension == "gv") return "dot";
  if (extension == "svg" || extension == "png" || extension == "pdf") return extension;
  return {};
}

bool writeText(const std::string& path, const std::string& text) {
  if (path.empty() || path == "-") {
    std::cout << text;
    std::cout.flush();
    return static_cast<bool>(std::cout);
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

// Runs `dot -T<format> -o <path>` with the graph on its standard input.
ExitStatus renderWithDot(const std::string& dotText, const std::string& format,
                         const std::string& path) {
  int pipeFds[2];
  if (::pipe(pipeFds) != 0) {
    std::cerr << "marie graph: cannot create a pipe to `dot`: " << std::strerror(errno) << '\n';
    return ExitStatus::Failed;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipeFds[0], STDIN_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipeFds[1]);
  std::string formatFlag = "-T" + format;
  std::vector<char*> argv{const_cast<char*>("dot"), formatFlag.data(), const_cast<char*>("-o"),
                          const_cast<char*>(path.c_str()), nullptr};
  pid_t child = 0;
  int spawnError = ::posix_spawnp(&child, "dot", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipeFds[0]);
  if (spawnError != 0) {
    ::close(pipeFds[1]);
    if (spawnError == ENOENT) {
      std::cerr << "marie graph: Graphviz `dot` is not on the PATH, so `" << path
                << "` cannot be rendered; install Graphviz, or write DOT with `-o FILE.dot`\n";
    } else {
      std::cerr << "marie graph: cannot run Graphviz `dot`: " << std::strerror(spawnError) << '\n';
    }
    return ExitStatus::Failed;
  }
  // A `dot` that dies early must not kill us with SIGPIPE.
  auto previous = std::signal(SIGPIPE, SIG_IGN);
  std::size_t written = 0;
  bool writeFailed = false;
  while (written < dotText.size()) {
    ssize_t n = ::write(pipeFds[1], dotText.data() + written, dotText.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      writeFailed = true;
      break;
    }
    written += static_cast<std::size_t>(n);
  }
  ::close(pipeFds[1]);
  std::signal(SIGPIPE, previous);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
    std::cerr << "marie graph: Graphviz `dot` could not be started; install Graphviz, or write "
                 "DOT with `-o FILE.dot`\n";
    return ExitStatus::Failed;
  }
  if (writeFailed || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::cerr << "marie graph: Graphviz `dot` failed to render `" << path << "`\n";
    return ExitStatus::Failed;
  }
  return ExitStatus::Ok;
}

ExitStatus runGraph(const GraphOptions& options) {
  std::string format = outputFormat(options.output);
  if (format.empty()) {
    std::cerr << "marie graph: cannot tell the format of `" << options.output
              << "`: name it .dot or .gv for DOT, or .svg, .png or .pdf to render it with "
                 "Graphviz\n";
    return ExitStatus::Usage;
  }

  std::vector<marie::TraceEvent> events;
  if (!options.trace.empty()) {
    // A trace of a long run is large, but not this large.
    constexpr std::size_t kMaxTraceBytes = std::size_t{1} << 30;
    FileRead trace = readBoundedFile(options.trace, kMaxTraceBytes);
    if (!trace.ok()) {
      std::cerr << "marie graph: cannot read trace `" << options.trace
                << "`: " << trace.why(kMaxTraceBytes) << '\n';
      return ExitStatus::Failed;
    }
    try {
      events = study::parseTraceJsonLines(trace.text);
    } catch (const study::TraceReadError& e) {
      std::cerr << options.trace << ':' << e.line << ": error: " << e.what() << '\n';
      return ExitStatus::Failed;
    }
  }

  std::optional<compiler::Compilation> compilation = compilePlan(options.plan, options.compile);
  if (!compilation) return ExitStatus::Failed;

  study::PlanGraph graph =
      study::planGraph(*compilation->program, options.trace.empty() ? nullptr : &events);
  constexpr std::size_t kShownUnknown = 5;
  for (std::size_t i = 0; i < graph.unknownNodes.size() && i < kShownUnknown; ++i) {
    std::cerr << "marie graph: warning: the trace names `" << graph.unknownNodes[i]
              << "`, which is not a node of this plan: is it a trace of another plan?\n";
  }
  if (graph.unknownNodes.size() > kShownUnknown) {
    std::cerr << "marie graph: warning: ... and " << graph.unknownNodes.size() - kShownUnknown
              << " more unknown nodes\n";
  }

  if (format == "dot") {
    if (!writeText(options.output, graph.dot)) {
      std::cerr << "marie graph: cannot write `" << options.output << "`: " << std::strerror(errno)
                << '\n';
      return ExitStatus::Failed;
    }
    return ExitStatus::Ok;
  }
  return renderWithDot(graph.dot, format, options.output);
}

}  // namespace

CommandRun setupGraph(CLI::App& command) {
  auto options = std::make_shared<GraphOptions>();
  command.add_option("PLAN", options->plan, "The .plan or .macro file to draw")->required();
  command.add_option("--trace", options->trace,
                     "A trace of `marie run --trace`: colour each node by its outcome and "
                     "draw the macro instances the planner inserted");
  command.add_option("-o,--output", options->output,
                     "OUT.dot (or .gv) for DOT, OUT.svg, .png or .pdf to render with "
                     "Graphviz `dot`; default: DOT on standard output");
  addCompileOptions(command, options->compile);
  return [options] { return runGraph(*options); };
}

}  // namespace marie::driver
