// Checking without lowering: the diagnostics of a program, for callers that
// do not run it (`marie check` of plans alone, the language server on a plan
// or a macro library). They save the time and memory of the IR.
#pragma once

#include <string>

#include "compiler/compile.hpp"

namespace marie::compiler {

// compileFile with every check but no IR: Compilation::program stays empty.
Compilation checkFile(const std::string& path, const CompileOptions& options = {});

}  // namespace marie::compiler
