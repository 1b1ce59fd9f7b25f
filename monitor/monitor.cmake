# The live monitor's layer (docs/monitor.md): an HTTP server from Debian's
# cpp-httplib, which ships a compiled library with a pkg-config file, and
# the page of monitor/web/ built into it as string literals.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

marie_layer(monitor DIRS monitor DEPS marie_runtime Threads::Threads
            PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
# An installed program that links marie::monitor links the same library.
target_link_libraries(marie_monitor INTERFACE $<INSTALL_INTERFACE:cpp-httplib>)

set(MARIE_WEB_FILES index.html monitor.js monitor.css)
list(TRANSFORM MARIE_WEB_FILES PREPEND ${CMAKE_SOURCE_DIR}/monitor/web/ OUTPUT_VARIABLE web_paths)
string(REPLACE ";" "|" web_names "${MARIE_WEB_FILES}")
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/monitor/web_files.cpp
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_BINARY_DIR}/monitor/web_files.cpp
          -DWEB_DIR=${CMAKE_SOURCE_DIR}/monitor/web -DFILES=${web_names}
          -P ${CMAKE_SOURCE_DIR}/cmake/embed_web.cmake
  DEPENDS ${web_paths} ${CMAKE_SOURCE_DIR}/cmake/embed_web.cmake
  COMMENT "Building the monitor's page into the program"
  VERBATIM)
target_sources(marie_monitor PRIVATE ${CMAKE_BINARY_DIR}/monitor/web_files.cpp)
