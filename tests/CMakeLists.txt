find_package(doctest REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(marie_tests ${unit_sources})
# The live view's reason lines (`marie run --explain`) are checked line by line.
target_sources(marie_tests PRIVATE ${CMAKE_SOURCE_DIR}/driver/live_view.cpp)
target_link_libraries(marie_tests PRIVATE marie_study marie_worlds marie_remote marie_lsp marie_monitor doctest::doctest
                                          nlohmann_json::nlohmann_json)
target_compile_definitions(marie_tests PRIVATE
  MARIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MARIE_BINARY="$<TARGET_FILE:marie>")
add_dependencies(marie_tests marie)
add_test(NAME unit COMMAND marie_tests)

# Data-driven suites: each script takes the marie binary and exits non-zero on a failure.
file(GLOB suite_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/suites/*.py)
foreach(script ${suite_scripts})
  get_filename_component(suite ${script} NAME_WE)
  add_test(NAME ${suite} COMMAND Python3::Interpreter ${script} $<TARGET_FILE:marie>
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endforeach()

# Each public header compiles on its own, seeing only the public include
# folders: a header that needs another first, or that reaches an internal
# header, breaks the build.
file(GLOB public_headers CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/include/marie/*.hpp)
list(APPEND public_headers ${CMAKE_BINARY_DIR}/include/marie/version.hpp)
set(header_checks)
foreach(header ${public_headers})
  get_filename_component(name ${header} NAME_WE)
  set(check ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp)
  file(CONFIGURE OUTPUT ${check} CONTENT "#include <marie/${name}.hpp>  // and nothing before it\n")
  list(APPEND header_checks ${check})
endforeach()
add_library(marie_header_check OBJECT ${header_checks})
target_include_directories(marie_header_check PRIVATE ${CMAKE_SOURCE_DIR}/include
                                                      ${CMAKE_BINARY_DIR}/include)
add_dependencies(marie_tests marie_header_check)
