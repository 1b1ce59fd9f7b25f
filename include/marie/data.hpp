// Where MARIE's data files are: the standard macro library and the example
// maps (docs/embedding.md, "Data files"). Nothing of the source tree is
// compiled in; a program finds them relative to itself or is told.
#pragma once

#include <string>

namespace marie {

// The folder that holds `stdlib_macros/` and `examples/`: $MARIE_DATA_DIR
// when it is set, else `../share/marie` beside the running program (an
// installed program), else `share/marie` beside it (a program of the build
// tree). Empty when none of them exists. Looked up once per process; safe to
// call from any thread.
std::string dataDirectory();

}  // namespace marie
