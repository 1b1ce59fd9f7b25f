// Everything of the public API (docs/embedding.md) in one include.
#pragma once

#include <marie/compiler.hpp>
#include <marie/data.hpp>
#include <marie/mission.hpp>
#include <marie/planner.hpp>
#include <marie/program.hpp>
#include <marie/trace.hpp>
#include <marie/version.hpp>
