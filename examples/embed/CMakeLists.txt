# A robot program that embeds MARIE: it finds the installed package, links
# the compiler and the runtime, and owns the mission's loop.
#
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=/where/marie/is/installed
#   cmake --build build
#   build/delivery_robot /where/marie/is/installed/share/marie/examples/quickstart/delivery.plan
cmake_minimum_required(VERSION 3.25)
project(marie_embed_example LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(marie 0.2 REQUIRED)

add_executable(delivery_robot delivery_robot.cpp)
target_compile_options(delivery_robot PRIVATE -Wall -Wextra)
# marie::runtime alone runs IR files; marie::compiler also compiles plans;
# marie::monitor serves the live page (docs/monitor.md).
target_link_libraries(delivery_robot PRIVATE marie::compiler marie::runtime marie::monitor)
