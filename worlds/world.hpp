// The runtime's world interface (runtime/world.hpp) as the worlds layer
// names it: every world of this folder implements runtime::World.
#pragma once

#include "runtime/random.hpp"
#include "runtime/world.hpp"

namespace marie::worlds {

using runtime::drawIndex;
using runtime::drawUnit;
using runtime::FinishedOperation;
using runtime::OperationHandle;
using runtime::OperationStart;
using runtime::Random;
using runtime::SensorChange;
using runtime::StartOutcome;
using runtime::World;
using runtime::WorldError;

}  // namespace marie::worlds
