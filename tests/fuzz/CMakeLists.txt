# libFuzzer targets, built with -DMARIE_FUZZ=ON and clang (the `fuzz` preset):
#   cmake --preset fuzz && cmake --build build/fuzz --target parse_check_fuzzer
#   build/fuzz/parse_check_fuzzer -dict=tests/fuzz/marie.dict -max_total_time=600 -jobs=1 \
#       build/fuzz/fuzz_corpus
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with the `fuzz` preset")
endif()

set(MARIE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=undefined
                          -fno-omit-frame-pointer)

# The libraries the target reaches get coverage instrumentation too, so that
# the fuzzer is guided through the parser and the checks.
foreach(library marie_diagnostics marie_grammar marie_compiler)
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
