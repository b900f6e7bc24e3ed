# A project that uses an installed vhx: cmake -DCMAKE_PREFIX_PATH=<prefix> ...
# Links the core alone (vhx/vhx.h needs nothing else). With a CUDA build of
# vhx it also runs the plan + caller-scratch API; -DVHX_CUDA_RUNTIME=Shared
# (or Static, the default) picks the CUDA runtime it links.
cmake_minimum_required(VERSION 3.24)
project(vhx_downstream LANGUAGES CXX)
find_package(vhx 0.1 REQUIRED)
add_executable(vhx_downstream main.cpp)
target_link_libraries(vhx_downstream PRIVATE vhx::vhx)
if(vhx_WITH_CUDA)
  target_compile_definitions(vhx_downstream PRIVATE DOWNSTREAM_WITH_CUDA=1)
endif()
