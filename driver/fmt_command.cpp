// `marie fmt`: prints, checks or rewrites sources in the canonical layout.
// A file with a syntax error is reported and never rewritten.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <sstream>

#include <sys/stat.h>
#include <unistd.h>

#include "diagnostics/file_read.hpp"
#include "diagnostics/output_file.hpp"
#include "driver/command.hpp"
#include "driver/setup.hpp"
#include "format/format.hpp"
#include "grammar/parse.hpp"

namespace marie::driver {
namespace {

constexpr const char* kStdinName = "<stdin>";

struct FmtOptions {
  std::vector<std::string> files;
  bool check = false;
  bool inPlace = false;
};

bool readFile(const std::string& path, std::string& text, std::string& error) {
  FileRead file = readBoundedFile(path, grammar::kMaxSourceBytes);
  if (!file.ok()) {
    error = file.why(grammar::kMaxSourceBytes);
    return false;
  }
  text = std::move(file.text);
  return true;
}

// Formats one input: Failed when it has an error or (with --check) would change.
ExitStatus formatOne(const std::string& name, const FmtOptions& options) {
  bool fromStdin = name == "-";
  std::string displayName = fromStdin ? kStdinName : name;
  SourceManager sources;
  Diagnostics diags;
  std::string text;
  if (fromStdin) {
    std::ostringstream buffer;
    buffer << std::cin.rdbuf();
    text = buffer.str();
  } else {
    std::string error;
    if (!readFile(name, text, error)) {
      diags.cannot_read_file(Span{}, name, error);
      reportDiagnostics(sources, diags);
      return ExitStatus::Failed;
    }
  }
  FileId file = sources.add(displayName, text);
  std::optional<std::string> formatted = format::formatSource(sources, file, diags);
  if (!formatted) {
    reportDiagnostics(sources, diags);
    return ExitStatus::Failed;
  }
  const std::string& original = sources.file(file).text;
  if (options.check) {
    if (*formatted == original) return ExitStatus::Ok;
    std::cout << displayName << '\n';
    return ExitStatus::Failed;
  }
  if (options.inPlace) {
    if (*formatted == original) return ExitStatus::Ok;
    std::string error;
    if (!writeWholeFile(name, *formatted, error)) {
      std::cerr << "marie fmt: cannot write `" << name << "`: " << error << "\n";
      return ExitStatus::OutputError;
    }
    return ExitStatus::Ok;
  }
  std::cout << *formatted;
  return ExitStatus::Ok;
}

ExitStatus runFmt(const FmtOptions& options) {
  std::vector<std::string> inputs = options.files;
  if (inputs.empty()) inputs.push_back("-");
  if (options.check && options.inPlace) {
    std::cerr << "marie fmt: --check and --in-place exclude each other\n";
    return ExitStatus::Usage;
  }
  if (options.inPlace) {
    for (const std::string& input : inputs) {
      if (input == "-") {
        std::cerr << "marie fmt: --in-place needs files; standard input is formatted to "
                     "standard output\n";
        return ExitStatus::Usage;
      }
    }
  }
  // A file that cannot be written outranks one that cannot be formatted.
  ExitStatus status = ExitStatus::Ok;
  for (const std::string& input : inputs) {
    ExitStatus one = formatOne(input, options);
    if (one == ExitStatus::OutputError || (one != ExitStatus::Ok && status == ExitStatus::Ok))
      status = one;
  }
  std::string error;
  if (!flushStandardOutput(error)) {
    std::cerr << "marie fmt: cannot write standard output: " << error << "\n";
    return ExitStatus::OutputError;
  }
  return status;
}

}  // namespace

CommandRun setupFmt(CLI::App& command) {
  auto options = std::make_shared<FmtOptions>();
  command.description(
      "Print each FILE in the canonical layout, or rewrite it (-i: atomically, through\n"
      "symbolic links, keeping its mode, owner and hard links). Exit status: 0 done,\n"
      "1 a file has a syntax error or (--check) is not formatted, 2 a bad command line,\n"
      "4 a file or standard output could not be written (a file that may not be\n"
      "written is left untouched).");
  command.add_option("FILE", options->files,
                     "Files to format; `-` or none reads standard input and writes standard "
                     "output");
  command.add_flag("--check", options->check,
                   "Print the files that are not formatted and exit 1 if there are any");
  command.add_flag("-i,--in-place", options->inPlace, "Rewrite the files in place");
  return [options] { return runFmt(*options); };
}

}  // namespace marie::driver
