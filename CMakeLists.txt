cmake_minimum_required(VERSION 3.25)
project(marie VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MARIE_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(MARIE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(MARIE_TESTS "Build the test suite" ON)

include(GNUInstallDirs)

# Every dependency is a Debian package (tools/install-deps installs them).
find_package(pegtl 3.2 REQUIRED)
find_package(fmt REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra)
# Source paths in assertions and debug information are relative, so that no
# path of this machine ends up in an installed library or program.
add_compile_options(-ffile-prefix-map=${CMAKE_SOURCE_DIR}/=)

# Programs land at the top of the build folder: build/<preset>/marie.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

# Data files are found relative to the running program (docs/embedding.md,
# "Data files"): an installed program looks in ../share/marie, a program of
# the build tree in share/marie beside it, which links back to the sources.
set(MARIE_BUILD_DATA_DIR ${CMAKE_BINARY_DIR}/share/marie)
file(MAKE_DIRECTORY ${MARIE_BUILD_DATA_DIR})
foreach(data stdlib_macros examples)
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${data} ${MARIE_BUILD_DATA_DIR}/${data} SYMBOLIC)
endforeach()

# The version header of the public API.
configure_file(include/marie/version.hpp.in ${CMAKE_BINARY_DIR}/include/marie/version.hpp @ONLY)

# One static library per layer; sources are found by folder so that adding a
# file needs no CMake edit. A layer sees the public headers (include/) and,
# inside the build only, the internal headers of the layers below it.
# Header-only dependencies are kept out of the installed link interface: a
# program that links an installed layer needs none of their headers.
set(MARIE_LAYERS)
function(marie_layer name)
  cmake_parse_arguments(ARG "" "" "DIRS;DEPS;PRIVATE_DEPS" ${ARGN})
  set(sources)
  foreach(dir ${ARG_DIRS})
    file(GLOB dir_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
    list(APPEND sources ${dir_sources})
  endforeach()
  add_library(marie_${name} STATIC ${sources})
  add_library(marie::${name} ALIAS marie_${name})
  set_target_properties(marie_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME marie_${name})
  target_include_directories(marie_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(marie_${name} PUBLIC ${ARG_DEPS})
  foreach(dep ${ARG_PRIVATE_DEPS})
    target_link_libraries(marie_${name} PRIVATE $<BUILD_INTERFACE:${dep}>)
  endforeach()
  set(MARIE_LAYERS ${MARIE_LAYERS} marie_${name} PARENT_SCOPE)
endfunction()

# The layers, each depending only on those above it (docs/embedding.md, "Layers").
marie_layer(diagnostics DIRS diagnostics DEPS fmt::fmt PRIVATE_DEPS nlohmann_json::nlohmann_json)
marie_layer(ir DIRS ir DEPS marie_diagnostics PRIVATE_DEPS nlohmann_json::nlohmann_json)
marie_layer(grammar DIRS grammar DEPS marie_diagnostics PRIVATE_DEPS taocpp::pegtl)
marie_layer(compiler DIRS compiler DEPS marie_ir marie_grammar Threads::Threads)
marie_layer(format DIRS format DEPS marie_grammar)
marie_layer(runtime DIRS runtime DEPS marie_ir Threads::Threads PRIVATE_DEPS nlohmann_json::nlohmann_json)
marie_layer(worlds DIRS worlds worlds/hallway DEPS marie_runtime marie_compiler Threads::Threads
            PRIVATE_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json)
marie_layer(net DIRS net DEPS marie_diagnostics)
marie_layer(remote DIRS remote DEPS marie_runtime marie_net PRIVATE_DEPS nlohmann_json::nlohmann_json)
marie_layer(study DIRS study DEPS marie_runtime PRIVATE_DEPS nlohmann_json::nlohmann_json)
include(monitor/monitor.cmake)
marie_layer(lsp DIRS lsp DEPS marie_compiler marie_format PRIVATE_DEPS nlohmann_json::nlohmann_json)
# The headers of these layers include Eigen and nlohmann/json; the layers
# that use them inside the build get them too.
target_link_libraries(marie_worlds INTERFACE $<BUILD_INTERFACE:Eigen3::Eigen>)
target_link_libraries(marie_lsp INTERFACE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)

file(GLOB driver_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/driver/*.cpp)
add_executable(marie ${driver_sources})
target_link_libraries(marie PRIVATE marie_study marie_worlds marie_remote marie_lsp marie_monitor CLI11::CLI11
                                    nlohmann_json::nlohmann_json)

include(cmake/install.cmake)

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
