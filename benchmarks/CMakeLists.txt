# Google Benchmark programs, one per file; built in the release preset only.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE marie_study marie_worlds marie_remote marie_lsp
                        benchmark::benchmark_main)
  target_compile_definitions(${name} PRIVATE MARIE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
