cmake_minimum_required(VERSION 3.24)

project(vhx
  VERSION 0.1.0
  DESCRIPTION "Expansion of sparse stereo hints (WACV 2023), CPU and CUDA"
  LANGUAGES CXX)

include(CheckLanguage)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

set(VHX_WITH_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (when a CUDA compiler is found), ON or OFF")
set_property(CACHE VHX_WITH_CUDA PROPERTY STRINGS AUTO ON OFF)
set(VHX_WITH_OPENCV "AUTO" CACHE STRING "PNG/JPEG I/O, evaluation and the vhx tool through OpenCV: AUTO, ON or OFF")
set_property(CACHE VHX_WITH_OPENCV PROPERTY STRINGS AUTO ON OFF)
option(VHX_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VHX_BUILD_BENCH "Build the Google Benchmark programs (when Google Benchmark is found)" ON)
option(VHX_BUILD_APPS "Build the vhx command-line tool (needs OpenCV)" ON)
option(BUILD_SHARED_LIBS "Build shared libraries" OFF)
set(VHX_WITH_PYTHON "AUTO" CACHE STRING "Build the vhx Python module (pybind11): AUTO (when Python 3 development files and pybind11 are found), ON or OFF")
set_property(CACHE VHX_WITH_PYTHON PROPERTY STRINGS AUTO ON OFF)
set(VHX_CUDA_RUNTIME "Static" CACHE STRING
  "CUDA runtime that vhx's own programs link, and the default for consumers of the installed package: Static or Shared")
set_property(CACHE VHX_CUDA_RUNTIME PROPERTY STRINGS Static Shared)

option(VHX_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (host code)" OFF)
option(VHX_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang; implies the sanitizers)" OFF)
if(VHX_SANITIZE OR VHX_BUILD_FUZZERS)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=address,undefined>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-sanitize-recover=undefined>
                      $<$<COMPILE_LANGUAGE:CXX>:-fno-omit-frame-pointer>)
  add_link_options(-fsanitize=address,undefined)
endif()
if(VHX_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VHX_BUILD_FUZZERS needs clang (configure with CXX=clang++)")
  endif()
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-fsanitize=fuzzer-no-link>)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ---- CUDA ---------------------------------------------------------------------
set(VHX_CUDA_ENABLED 0)
if(NOT VHX_WITH_CUDA STREQUAL "OFF")
  if(DEFINED CMAKE_CUDA_ARCHITECTURES OR DEFINED ENV{CUDAARCHS})
    set(_vhx_user_archs TRUE)
  endif()
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS "/usr/local/cuda/bin/nvcc")
    set(CMAKE_CUDA_COMPILER "/usr/local/cuda/bin/nvcc" CACHE FILEPATH "CUDA compiler")
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    enable_language(CUDA)
    set(VHX_CUDA_ENABLED 1)
  elseif(VHX_WITH_CUDA STREQUAL "ON")
    message(FATAL_ERROR "VHX_WITH_CUDA=ON but no CUDA compiler was found (set CMAKE_CUDA_COMPILER)")
  else()
    message(STATUS "vhx: no CUDA compiler found; building the CPU backend only")
  endif()
endif()

if(VHX_CUDA_ENABLED)
  include(VhxCudaArchitectures)
  vhx_default_cuda_architectures(_vhx_user_archs)
  find_package(CUDAToolkit REQUIRED)
  set(CMAKE_CUDA_STANDARD 17)
  set(CMAKE_CUDA_STANDARD_REQUIRED ON)
  message(STATUS "vhx: CUDA ${CMAKE_CUDA_COMPILER_VERSION}, architectures ${CMAKE_CUDA_ARCHITECTURES}")
endif()

# ---- dependencies ---------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)

set(VHX_OPENCV_ENABLED 0)
if(NOT VHX_WITH_OPENCV STREQUAL "OFF")
  find_package(VhxOpenCV)
  if(VhxOpenCV_FOUND)
    set(VHX_OPENCV_ENABLED 1)
  elseif(VHX_WITH_OPENCV STREQUAL "ON")
    message(FATAL_ERROR "VHX_WITH_OPENCV=ON but OpenCV (core, imgproc, imgcodecs) was not found")
  else()
    message(STATUS "vhx: OpenCV not found; PNG/JPEG I/O, evaluation and the vhx tool are left out")
  endif()
endif()

configure_file(cmake/config.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/vhx/config.h" @ONLY)

# Every target of ours: warnings, and no contraction of a + b*c into a fused
# multiply-add on the host (the spec fixes the rounding of each operation).
function(vhx_set_compile_flags target)
  target_compile_options(${target} PRIVATE
    $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -ffp-contract=off>
    $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false -Xcompiler=-ffp-contract=off,-Wall>)
endfunction()

# ---- the core library: expansions and guidance operators, CPU and CUDA ---------
add_library(vhx
  core/status.cpp
  core/validate.cpp
  core/dispatch.cpp
  cpu/graph_expand.cpp
  core/guidance_checks.cpp
  cpu/linear_expand.cpp
  cpu/guidance.cpp
  core/stereo.cpp
  cpu/stereo.cpp)
add_library(vhx::vhx ALIAS vhx)
target_include_directories(vhx
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}
    ${CMAKE_CURRENT_SOURCE_DIR}/core)
# Header-only, used only inside vhx's own sources: not part of its interface.
target_link_libraries(vhx PRIVATE $<BUILD_INTERFACE:Eigen3::Eigen> $<BUILD_INTERFACE:nanoflann::nanoflann>)
target_compile_definitions(vhx PRIVATE VHX_WITH_CUDA=${VHX_CUDA_ENABLED})
if(VHX_CUDA_ENABLED)
  target_sources(vhx PRIVATE
    kernels/device.cu
    kernels/plan.cu
    kernels/workspace.cu
    kernels/graph_expand.cu
    kernels/linear_expand.cu
    kernels/guidance.cu
    kernels/stereo.cu
    kernels/host_api.cu)
  # The CUDA runtime is the consumer's choice. A shared libvhx links the one
  # VHX_CUDA_RUNTIME names, privately. A static libvhx needs one at the
  # final link: in this build tree the one VHX_CUDA_RUNTIME names; from the
  # installed package, the one the consumer names (vhxConfig.cmake reads
  # VHX_CUDA_RUNTIME before find_package(vhx); default: this build's).
  # vhx/cuda.h includes cuda_runtime_api.h (the installed config adds the
  # toolkit's include directory it finds).
  target_include_directories(vhx PUBLIC $<BUILD_INTERFACE:${CUDAToolkit_INCLUDE_DIRS}>)
  if(VHX_CUDA_RUNTIME STREQUAL "Shared")
    set(_vhx_cudart CUDA::cudart)
  elseif(VHX_CUDA_RUNTIME STREQUAL "Static")
    set(_vhx_cudart CUDA::cudart_static)
  else()
    message(FATAL_ERROR "VHX_CUDA_RUNTIME must be Static or Shared (got ${VHX_CUDA_RUNTIME})")
  endif()
  if(BUILD_SHARED_LIBS)
    target_link_libraries(vhx PRIVATE ${_vhx_cudart})
  else()
    target_link_libraries(vhx INTERFACE $<BUILD_INTERFACE:${_vhx_cudart}>)
  endif()
  set_target_properties(vhx PROPERTIES CUDA_RUNTIME_LIBRARY None)
endif()
set_target_properties(vhx PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
vhx_set_compile_flags(vhx)

# ---- I/O layer: file formats (PFM, NPY, CSV, PNM built in; PNG/JPEG via OpenCV),
#      colourised pictures, cv::Mat conveniences ----------------------------------
add_library(vhx_io
  io/formats.cpp
  io/files.cpp
  io/image_io.cpp
  io/colorize.cpp)
add_library(vhx::io ALIAS vhx_io)
set_target_properties(vhx_io PROPERTIES EXPORT_NAME io VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(vhx_io PUBLIC vhx)
target_include_directories(vhx_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(vhx_io PRIVATE VHX_IO_WITH_OPENCV=${VHX_OPENCV_ENABLED})
if(VHX_OPENCV_ENABLED)
  target_link_libraries(vhx_io PUBLIC VhxOpenCV::core VhxOpenCV::imgproc VhxOpenCV::imgcodecs)
endif()
vhx_set_compile_flags(vhx_io)

set(VHX_EXPORTED_TARGETS vhx vhx_io)

# ---- evaluation layer: scenes, hint simulation, metrics, synthetic scenes ---------
if(VHX_OPENCV_ENABLED)
  add_library(vhx_eval
    eval/metrics.cpp
    eval/scenes.cpp
    eval/hints.cpp
    eval/synthetic.cpp
    eval/evaluate.cpp
    eval/figure.cpp
    eval/stereo_eval.cpp)
  add_library(vhx::eval ALIAS vhx_eval)
  set_target_properties(vhx_eval PROPERTIES EXPORT_NAME eval VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  target_link_libraries(vhx_eval PUBLIC vhx_io)
  if(TARGET VhxOpenCV::calib3d)
    target_link_libraries(vhx_eval PRIVATE VhxOpenCV::calib3d)
    target_compile_definitions(vhx_eval PRIVATE VHX_EVAL_WITH_SGBM=1)
    message(STATUS "vhx: OpenCV calib3d found; vhx eval --stereo compares with StereoSGBM")
  else()
    target_compile_definitions(vhx_eval PRIVATE VHX_EVAL_WITH_SGBM=0)
    message(STATUS "vhx: OpenCV calib3d not found; vhx eval --stereo has no StereoSGBM row")
  endif()
  target_include_directories(vhx_eval PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  vhx_set_compile_flags(vhx_eval)
  list(APPEND VHX_EXPORTED_TARGETS vhx_eval)
endif()

# ---- the vhx tool: expand, stereo, colorize and info need only the I/O layer
#      (PFM, NPY, CSV, PPM/PGM without OpenCV); demo, eval, metrics and hints need
#      the evaluation layer, so OpenCV ----------------------------------------------
if(VHX_BUILD_APPS)
  add_executable(vhx_cli
    apps/vhx/main.cpp
    apps/vhx/args.cpp
    apps/vhx/cmd_expand.cpp
    apps/vhx/cmd_stereo.cpp
    apps/vhx/cmd_expand_dir.cpp
    apps/vhx/cmd_info.cpp)
  set_target_properties(vhx_cli PROPERTIES OUTPUT_NAME vhx)
  if(VHX_OPENCV_ENABLED)
    target_sources(vhx_cli PRIVATE
      apps/vhx/cmd_demo.cpp
      apps/vhx/cmd_metrics.cpp
      apps/vhx/cmd_eval.cpp
      apps/vhx/cmd_hints.cpp)
    target_link_libraries(vhx_cli PRIVATE vhx_eval)
  else()
    target_link_libraries(vhx_cli PRIVATE vhx_io)
  endif()
  target_compile_definitions(vhx_cli PRIVATE VHX_CLI_WITH_EVAL=${VHX_OPENCV_ENABLED})
  target_include_directories(vhx_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  vhx_set_compile_flags(vhx_cli)
  install(TARGETS vhx_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

# ---- install and export ----------------------------------------------------------
install(TARGETS ${VHX_EXPORTED_TARGETS} EXPORT vhxTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/vhx DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h"
  PATTERN "cuda.h" EXCLUDE
  PATTERN "cuda_guidance.h" EXCLUDE
  PATTERN "cuda_stereo.h" EXCLUDE
  PATTERN "eval.h" EXCLUDE
  PATTERN "opencv.h" EXCLUDE)
if(VHX_CUDA_ENABLED)
  install(FILES include/vhx/cuda.h include/vhx/cuda_guidance.h include/vhx/cuda_stereo.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vhx)
endif()
if(VHX_OPENCV_ENABLED)
  install(FILES include/vhx/eval.h include/vhx/opencv.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vhx)
endif()
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/generated/vhx/config.h" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vhx)

set(VHX_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/vhx)
install(EXPORT vhxTargets NAMESPACE vhx:: DESTINATION ${VHX_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/vhxConfig.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/vhxConfig.cmake"
  INSTALL_DESTINATION ${VHX_INSTALL_CMAKEDIR})
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/vhxConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES
  "${CMAKE_CURRENT_BINARY_DIR}/vhxConfig.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/vhxConfigVersion.cmake"
  cmake/FindVhxOpenCV.cmake
  DESTINATION ${VHX_INSTALL_CMAKEDIR})

if(VHX_BUILD_TESTS)
  enable_testing()  # before any subdirectory adds a test
  # Where the real-data tests look for ../shared/data (VHX_DATA overrides it
  # at run time). Tests that need it skip, with a message, when it is absent.
  get_filename_component(VHX_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
endif()

# ---- the Python module (python/) -------------------------------------------------------
set(VHX_PYTHON_ENABLED 0)
if(NOT VHX_WITH_PYTHON STREQUAL "OFF")
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
  if(Python_FOUND)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    set(VHX_PYTHON_ENABLED 1)
    message(STATUS "vhx: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")
    add_subdirectory(python)
  elseif(VHX_WITH_PYTHON STREQUAL "ON")
    message(FATAL_ERROR "VHX_WITH_PYTHON=ON but Python 3 development files or pybind11 were not found")
  else()
    message(STATUS "vhx: Python development files or pybind11 not found; the Python module is left out")
  endif()
endif()

# ---- the GPU soak (tools/vhx_soak.cpp): CPU vs CUDA on random cases -------------------
if(VHX_CUDA_ENABLED)
  add_executable(vhx_soak tools/vhx_soak.cpp)
  target_link_libraries(vhx_soak PRIVATE vhx)
  target_include_directories(vhx_soak PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # kernels/graph_tail.h
  vhx_set_compile_flags(vhx_soak)
endif()

# ---- fuzzing, tests and benchmarks -------------------------------------------------
if(VHX_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(VHX_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(VHX_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  else()
    message(STATUS "vhx: Google Benchmark not found; benchmarks are left out")
  endif()
endif()
