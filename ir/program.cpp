// The public Program (marie/program.hpp) over the IR, and IR files read back.
#include <marie/program.hpp>

#include "diagnostics/file_read.hpp"
#include "ir/ir.hpp"
#include "ir/ir_json.hpp"

namespace marie {

Program::Program(std::shared_ptr<const ir::Program> program) : program_(std::move(program)) {}

std::string_view Program::missionName() const {
  return hasMission() ? program_->str(program_->nodes[program_->mission].name) : std::string_view();
}

bool Program::hasMission() const {
  return program_->mission != ir::kNone;
}

std::size_t Program::flagCount() const {
  return program_->flags.size();
}

std::string_view Program::flagName(FlagIndex flag) const {
  return program_->str(program_->flags.at(flag).name);
}

bool Program::isSensor(FlagIndex flag) const {
  return program_->flags.at(flag).sensor;
}

bool Program::initialValue(FlagIndex flag) const {
  return program_->flags.at(flag).initial;
}

std::optional<FlagIndex> Program::findFlag(std::string_view name) const {
  for (FlagIndex f = 0; f < program_->flags.size(); ++f) {
    if (program_->str(program_->flags[f].name) == name) return f;
  }
  return std::nullopt;
}

std::size_t Program::operationCount() const {
  return program_->operations.size();
}

std::string_view Program::operationName(OperationIndex operation) const {
  return program_->str(program_->operations.at(operation).name);
}

std::optional<OperationIndex> Program::findOperation(std::string_view name) const {
  for (OperationIndex o = 0; o < program_->operations.size(); ++o) {
    if (program_->str(program_->operations[o].name) == name) return o;
  }
  return std::nullopt;
}

std::size_t Program::macroCount() const {
  return program_->macros.size();
}

std::string_view Program::macroName(std::size_t macro) const {
  return program_->str(program_->macros.at(macro).name);
}

std::size_t Program::nodeCount() const {
  return program_->nodes.size();
}

std::string Program::irJson() const {
  return ir::writeProgramJson(*program_);
}

ProgramLoad readProgramIr(std::string_view json) {
  ProgramLoad load;
  std::optional<ir::Program> program = ir::readProgramJson(json, load.error);
  if (program) load.program = Program(std::make_shared<const ir::Program>(std::move(*program)));
  return load;
}

ProgramLoad loadProgramIr(const std::string& path) {
  // The IR of the largest source (64 MB) stays well below this.
  constexpr std::size_t kMaxIrBytes = std::size_t{256} << 20;
  FileRead file = readBoundedFile(path, kMaxIrBytes);
  if (file.status == FileRead::Status::CannotOpen)
    return {std::nullopt, "cannot read `" + path + "`"};
  if (!file.ok()) return {std::nullopt, "cannot read `" + path + "`: " + file.why(kMaxIrBytes)};
  ProgramLoad load = readProgramIr(file.text);
  if (!load.program) load.error = path + ": " + load.error;
  return load;
}

}  // namespace marie
