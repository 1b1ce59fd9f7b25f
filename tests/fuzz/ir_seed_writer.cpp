// Writes the IR of each plan named on the command line into a folder: the
// seed corpus of ir_reader_fuzzer, made with the fuzz build's own compiler
// (the `marie` command is not built with the fuzzer's instrumentation).
#include <cstdio>
#include <fstream>
#include <string>

#include "compiler/compile.hpp"
#include "ir/ir_json.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: ir_seed_writer OUT_DIR PLAN...\n");
    return 2;
  }
  int status = 0;
  for (int i = 2; i < argc; ++i) {
    marie::compiler::Compilation compilation = marie::compiler::compileFile(argv[i]);
    if (!compilation.program) {
      std::fprintf(stderr, "ir_seed_writer: `%s` does not compile\n", argv[i]);
      status = 1;
      continue;
    }
    std::ofstream out(std::string(argv[1]) + "/seed_" + std::to_string(i - 1) + ".json");
    out << marie::ir::writeProgramJson(*compilation.program) << "\n";
    if (!out) status = 1;
  }
  return status;
}
