// `marie graph`: writes a program's plan tree as Graphviz DOT, or renders it
// through Graphviz's `dot` for .svg, .png and .pdf outputs.
#include <cerrno>
#include <csignal>
#include <cstdlib>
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
#include "diagnostics/output_file.hpp"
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

// Writes DOT (or a rendered picture) to `path`, atomically, or to standard
// output; OutputError after saying why it cannot.
ExitStatus writeOutput(const std::string& path, const std::string& text) {
  std::string error;
  if (path.empty() || path == "-") {
    std::cout << text;
    if (flushStandardOutput(error)) return ExitStatus::Ok;
    std::cerr << "marie graph: cannot write standard output: " << error << '\n';
    return ExitStatus::OutputError;
  }
  if (writeWholeFile(path, text, error)) return ExitStatus::Ok;
  std::cerr << "marie graph: cannot write `" << path << "`: " << error << '\n';
  return ExitStatus::OutputError;
}

// A file of our own for `dot` to render into, removed when done; the picture
// then reaches its path whole, through writeOutput.
class RenderFile {
 public:
  RenderFile() {
    const char* folder = std::getenv("TMPDIR");
    path_ =
        std::string(folder != nullptr && *folder != '\0' ? folder : "/tmp") + "/marie-graph-XXXXXX";
    int fd = ::mkstemp(path_.data());
    if (fd < 0) {
      path_.clear();
    } else {
      ::close(fd);
    }
  }
  ~RenderFile() {
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  RenderFile(const RenderFile&) = delete;
  RenderFile& operator=(const RenderFile&) = delete;
  // Empty when no file could be made.
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Runs `dot -T<format> -o <into>` with the graph on its standard input;
// messages name `path`, the output it is rendered for.
ExitStatus renderWithDot(const std::string& dotText, const std::string& format,
                         const std::string& into, const std::string& path) {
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
                          const_cast<char*>(into.c_str()), nullptr};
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

  if (format == "dot") return writeOutput(options.output, graph.dot);
  std::string error;
  if (!canWriteFile(options.output, error)) {
    std::cerr << "marie graph: cannot write `" << options.output << "`: " << error << '\n';
    return ExitStatus::OutputError;
  }
  RenderFile rendered;
  if (rendered.path().empty()) {
    std::cerr << "marie graph: cannot make a temporary file for `dot` to render into: "
              << std::strerror(errno) << '\n';
    return ExitStatus::Failed;
  }
  if (ExitStatus status = renderWithDot(graph.dot, format, rendered.path(), options.output);
      status != ExitStatus::Ok)
    return status;
  std::ifstream in(rendered.path(), std::ios::binary);
  std::string picture((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) {
    std::cerr << "marie graph: cannot read what `dot` rendered: " << std::strerror(errno) << '\n';
    return ExitStatus::Failed;
  }
  return writeOutput(options.output, picture);
}

}  // namespace

CommandRun setupGraph(CLI::App& command) {
  auto options = std::make_shared<GraphOptions>();
  command.description(
      "Draw the plan tree of PLAN as Graphviz DOT, or render it with `dot` for -o\n"
      "OUT.svg, .png or .pdf (the file appears whole or not at all). Exit status: 0\n"
      "drawn, 1 the plan does not compile, a file cannot be read or `dot` failed,\n"
      "2 a bad command line, 4 the output could not be written.");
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
