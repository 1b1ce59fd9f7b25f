// `marie lsp`: the language server, over standard input and output.
#include <csignal>

#include <unistd.h>

#include <marie/version.hpp>

#include "driver/command.hpp"
#include "lsp/server.hpp"

namespace marie::driver {

CommandRun setupLsp(CLI::App& command) {
  auto options = std::make_shared<lsp::ServerOptions>();
  options->version = MARIE_VERSION_STRING;
  command
      .add_option("-I,--include", options->includeDirs,
                  "Search this folder for imports (after the importing file's folder); "
                  "repeatable")
      ->type_name("DIR")
      ->allow_extra_args(false);  // one folder each, not every word after it
  // Clients such as vscode-languageclient pass --stdio; stdio is the only transport.
  auto stdio = std::make_shared<bool>(false);
  command.add_flag("--stdio", *stdio,
                   "Use standard input and output (the default and only transport)");
  // `stdio` is captured to outlive parsing: CLI11 writes the flag through a reference.
  return [options, stdio] {
    // A client that goes away must end the server through EOF, not a signal.
    std::signal(SIGPIPE, SIG_IGN);
    // The server's status follows the protocol: 0 after `shutdown`, 1 without it.
    return lsp::runServer(STDIN_FILENO, STDOUT_FILENO, *options) == 0 ? ExitStatus::Ok
                                                                      : ExitStatus::Failed;
  };
}

}  // namespace marie::driver
