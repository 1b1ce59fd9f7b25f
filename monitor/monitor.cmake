# The live monitor's layer (docs/monitor.md): its own small HTTP server
# (monitor/http.cpp) on the shared socket code of net/, and the page of
# monitor/web/ built into it as string literals.
marie_layer(monitor DIRS monitor DEPS marie_runtime marie_net Threads::Threads
            PRIVATE_DEPS nlohmann_json::nlohmann_json)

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
