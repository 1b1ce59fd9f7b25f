find_package(doctest REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

file(GLOB unit_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(marie_tests ${unit_sources})
target_link_libraries(marie_tests PRIVATE marie_study marie_remote marie_lsp doctest::doctest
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
