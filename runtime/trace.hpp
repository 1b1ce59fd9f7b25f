// The trace types of the runtime are the public ones (marie/trace.hpp): a
// host receives exactly what the executor emits.
#pragma once

#include <marie/trace.hpp>
