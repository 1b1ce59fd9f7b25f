cmake_minimum_required(VERSION 3.25)
project(marie VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MARIE_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(MARIE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(MARIE_TESTS "Build the test suite" ON)

# Every dependency is a Debian package (tools/install-deps installs them).
find_package(pegtl 3.2 REQUIRED)
find_package(fmt REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra)

# The binary lands at the top of the build folder: build/<preset>/marie.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Sources are found by folder so that adding a file needs no CMake edit.
function(marie_library name)
  cmake_parse_arguments(ARG "" "" "DIRS;DEPS" ${ARGN})
  set(sources)
  foreach(dir ${ARG_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
    list(APPEND sources ${dir_sources})
  endforeach()
  if(sources)
    add_library(${name} STATIC ${sources})
    target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  else()  # a phase whose sources are not written yet
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${CMAKE_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${ARG_DEPS})
  endif()
endfunction()

marie_library(marie_diagnostics DIRS diagnostics DEPS fmt::fmt nlohmann_json::nlohmann_json)
marie_library(marie_grammar DIRS grammar DEPS marie_diagnostics taocpp::pegtl)
marie_library(marie_compiler DIRS compiler compiler/format DEPS marie_grammar)
target_compile_definitions(marie_compiler PRIVATE
  MARIE_SOURCE_STDLIB_DIR="${CMAKE_SOURCE_DIR}/stdlib_macros")
marie_library(marie_runtime DIRS runtime runtime/hallway DEPS marie_compiler Eigen3::Eigen Threads::Threads)
# Data files (maps, the standard macros) are found next to the installed binary
# (../share/marie) or, in a build tree, in the source tree.
target_compile_definitions(marie_runtime PRIVATE MARIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

marie_library(marie_lsp DIRS lsp DEPS marie_compiler)

file(GLOB driver_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/driver/*.cpp)
add_executable(marie ${driver_sources})
target_link_libraries(marie PRIVATE marie_runtime marie_lsp CLI11::CLI11)
target_compile_definitions(marie PRIVATE MARIE_VERSION="${PROJECT_VERSION}")

install(TARGETS marie RUNTIME DESTINATION bin)
install(DIRECTORY stdlib_macros/ DESTINATION share/marie/stdlib_macros)
install(DIRECTORY examples/ DESTINATION share/marie/examples)

if(MARIE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MARIE_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(MARIE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
