# libFuzzer targets, built with -DMARIE_FUZZ=ON and clang (the `fuzz` preset):
#   cmake --preset fuzz && cmake --build build/fuzz --target parse_check_fuzzer
#   build/fuzz/parse_check_fuzzer -dict=tests/fuzz/marie.dict -max_total_time=600 -jobs=1 \
#       build/fuzz/fuzz_corpus
#   cmake --build build/fuzz --target ir_reader_fuzzer
#   build/fuzz/ir_reader_fuzzer -max_total_time=600 build/fuzz/ir_corpus
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with the `fuzz` preset")
endif()

set(MARIE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                          -fno-omit-frame-pointer)

# The libraries the target reaches get coverage instrumentation too, so that
# the fuzzer is guided through the parser and the checks.
foreach(library marie_diagnostics marie_ir marie_grammar marie_compiler marie_runtime)
  get_target_property(kind ${library} TYPE)
  if(NOT kind STREQUAL "INTERFACE_LIBRARY")
    target_compile_options(${library} PRIVATE -fsanitize=fuzzer-no-link ${MARIE_FUZZ_SANITIZERS})
  endif()
endforeach()

add_executable(parse_check_fuzzer parse_check_fuzzer.cpp)
target_link_libraries(parse_check_fuzzer PRIVATE marie_compiler)
target_compile_options(parse_check_fuzzer PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})
target_link_options(parse_check_fuzzer PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})

# The seed corpus: the example plans, the standard macros, the conformance
# cases and the broken inputs, gathered in one folder of the build tree.
add_custom_target(parse_check_fuzzer_corpus
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/fuzz_corpus
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DCORPUS_DIR=${CMAKE_BINARY_DIR}/fuzz_corpus
          -P ${CMAKE_CURRENT_SOURCE_DIR}/gather_corpus.cmake
  COMMENT "Gathering the seed corpus of parse_check_fuzzer")
add_dependencies(parse_check_fuzzer parse_check_fuzzer_corpus)

# The IR reader, seeded with the IR of the examples and the standard macros.
add_executable(ir_reader_fuzzer ir_reader_fuzzer.cpp)
target_link_libraries(ir_reader_fuzzer PRIVATE marie_worlds)
target_compile_options(ir_reader_fuzzer PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})
target_link_options(ir_reader_fuzzer PRIVATE -fsanitize=fuzzer ${MARIE_FUZZ_SANITIZERS})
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
