# libFuzzer targets, built with -DMARIE_FUZZ=ON and clang (the `fuzz` preset):
#   cmake --preset fuzz && cmake --build build/fuzz --target parse_check_fuzzer
#   build/fuzz/parse_check_fuzzer -dict=tests/fuzz/marie.dict -max_total_time=600 -jobs=1 \
#       build/fuzz/fuzz_corpus
#   cmake --build build/fuzz --target ir_reader_fuzzer
#   build/fuzz/ir_reader_fuzzer -max_total_time=600 build/fuzz/ir_corpus
# Each fuzzer below runs the same way, on the corpus folder its target makes:
#   build/fuzz/lsp_framing_fuzzer -max_total_time=600 build/fuzz/lsp_corpus
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with the `fuzz` preset")
endif()

set(MARIE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                          -fno-omit-frame-pointer)

# The libraries the targets reach get coverage instrumentation too, so that
# each fuzzer is guided through the code behind its entry point.
foreach(library marie_diagnostics marie_ir marie_grammar marie_compiler marie_format marie_runtime
                marie_worlds marie_net marie_remote marie_lsp marie_monitor)
  get_target_property(kind ${library} TYPE)
  if(NOT kind STREQUAL "INTERFACE_LIBRARY")
    target_compile_options(${library} PRIVATE -fsanitize=fuzzer-no-link ${MARIE_FUZZ_SANITIZERS})
  endif()
endforeach()

# The other programs of the build link those libraries too, so they need the
# sanitizers' run-time libraries.
foreach(program marie compile_bench runtime_bench hallway_bench lsp_bench)
  if(TARGET ${program})
    target_link_options(${program} PRIVATE ${MARIE_FUZZ_SANITIZERS})
  endif()
endforeach()

# marie_fuzzer(NAME LIBRARY...): NAME.cpp, linked with libFuzzer and LIBRARY.
function(marie_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})
  target_compile_definitions(${name} PRIVATE MARIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endfunction()

marie_fuzzer(parse_check_fuzzer marie_compiler)

# The seed corpus: the example plans, the standard macros, the conformance
# cases and the broken inputs, gathered in one folder of the build tree.
add_custom_target(parse_check_fuzzer_corpus
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/fuzz_corpus
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DCORPUS_DIR=${CMAKE_BINARY_DIR}/fuzz_corpus
          -P ${CMAKE_CURRENT_SOURCE_DIR}/gather_corpus.cmake
  COMMENT "Gathering the seed corpus of parse_check_fuzzer")
add_dependencies(parse_check_fuzzer parse_check_fuzzer_corpus)

# The IR reader, seeded with the IR of the examples and the standard macros.
marie_fuzzer(ir_reader_fuzzer marie_worlds)
add_executable(ir_seed_writer ir_seed_writer.cpp)
target_link_libraries(ir_seed_writer PRIVATE marie_compiler)
target_compile_options(ir_seed_writer PRIVATE ${MARIE_FUZZ_SANITIZERS})
target_link_options(ir_seed_writer PRIVATE -fsanitize=fuzzer-no-link ${MARIE_FUZZ_SANITIZERS})
add_custom_target(ir_reader_fuzzer_corpus
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/ir_corpus
  COMMAND ir_seed_writer ${CMAKE_BINARY_DIR}/ir_corpus
          ${CMAKE_SOURCE_DIR}/examples/quickstart/delivery.plan
          ${CMAKE_SOURCE_DIR}/examples/hallway/hallway.plan
          ${CMAKE_SOURCE_DIR}/stdlib_macros/hallway.macro
  DEPENDS ir_seed_writer
  COMMENT "Writing the IR seed corpus of ir_reader_fuzzer")
add_dependencies(ir_reader_fuzzer ir_reader_fuzzer_corpus)

# marie_fuzzer_corpus(NAME DIR FILE...): NAME's seed corpus, DIR in the build
# tree, starts with copies of FILE.
function(marie_fuzzer_corpus name dir)
  add_custom_target(${name}_corpus
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/${dir}
    COMMAND ${CMAKE_COMMAND} -E copy ${ARGN} ${CMAKE_BINARY_DIR}/${dir}
    COMMENT "Copying the seed corpus of ${name}")
  add_dependencies(${name} ${name}_corpus)
endfunction()

# The language server's framing and message handling, from bytes on its
# input; seeded with a short editing session (tests/fuzz/seeds/lsp).
marie_fuzzer(lsp_framing_fuzzer marie_lsp nlohmann_json::nlohmann_json)
file(GLOB lsp_seeds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds/lsp/*)
marie_fuzzer_corpus(lsp_framing_fuzzer lsp_corpus ${lsp_seeds})

# The .world parser and checker, against examples/quickstart/delivery.plan,
# seeded with every world of the examples.
marie_fuzzer(world_parse_fuzzer marie_worlds)
file(GLOB_RECURSE world_seeds CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/examples/*.world)
marie_fuzzer_corpus(world_parse_fuzzer world_corpus ${world_seeds})

# The exec world's answer lines and the escaping of a world's text
# (tests/fuzz/seeds/exec_world).
marie_fuzzer(exec_world_line_fuzzer marie_worlds)
file(GLOB exec_world_seeds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds/exec_world/*)
marie_fuzzer_corpus(exec_world_line_fuzzer exec_world_corpus ${exec_world_seeds})

# The planner service's request lines, answered as `marie planner serve`
# answers them, seeded with requests of the quick start's delivery plan.
marie_fuzzer(planner_request_fuzzer marie_remote marie_compiler nlohmann_json::nlohmann_json)
file(GLOB planner_request_seeds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds/planner_request/*)
marie_fuzzer_corpus(planner_request_fuzzer planner_request_corpus ${planner_request_seeds})

# The live monitor's HTTP request parser, fed a connection's bytes, seeded
# with requests of the page and of the tests (tests/fuzz/seeds/http_request).
marie_fuzzer(http_request_fuzzer marie_monitor)
file(GLOB http_request_seeds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/seeds/http_request/*)
marie_fuzzer_corpus(http_request_fuzzer http_request_corpus ${http_request_seeds})
