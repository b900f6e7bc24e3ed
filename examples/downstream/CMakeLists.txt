# A project that uses an installed vhx: cmake -DCMAKE_PREFIX_PATH=<prefix> ...
cmake_minimum_required(VERSION 3.24)
project(vhx_downstream LANGUAGES CXX)
find_package(vhx 0.1 REQUIRED)
add_executable(vhx_downstream main.cpp)
target_link_libraries(vhx_downstream PRIVATE vhx::vhx vhx::io)
