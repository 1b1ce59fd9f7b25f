// The hallway model's parameters by name, for `--set NAME=V1,V2,...` of
// `marie experiment` and `marie run` (docs/hallway.md, "Parameters"): each
// with its unit, default and range, read from and written to
// HallwayParameters.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "worlds/hallway/hallway_world.hpp"

namespace marie::worlds::hallway {

struct NamedParameter {
  std::string_view name;
  std::string_view unit;  // as on the command line: `m`, `s`, `deg`, `m/s`, `share`, `cycles`
  std::string_view meaning;
  double low, high;  // the values it accepts, in `unit`
  bool whole;        // a count: whole numbers only
  double (*get)(const HallwayParameters&);
  void (*set)(HallwayParameters&, double);
};

// Every parameter, in the order docs/hallway.md lists them.
const std::vector<NamedParameter>& namedParameters();

// Sets `parameters` from `NAME=VALUE` pairs; throws WorldError for a name the
// model does not have or a value it does not take, saying which.
void applyParameters(HallwayParameters& parameters,
                     const std::vector<std::pair<std::string, std::string>>& values);

}  // namespace marie::worlds::hallway
