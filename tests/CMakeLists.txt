find_package(GTest REQUIRED)
include(GoogleTest)

# VHX_TEST_DATA_DIR: set in the top-level CMakeLists.txt.

function(vhx_add_test_binary name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core
                                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE VHX_TEST_DATA_DIR="${VHX_TEST_DATA_DIR}"
                                             VHX_WITH_CUDA=${VHX_CUDA_ENABLED})
  vhx_set_compile_flags(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120)
endfunction()

# The core: expansions on every backend, no OpenCV needed (runs on the GPU machine too).
vhx_add_test_binary(vhx_tests
  test_graph_rules.cpp
  test_graph_properties.cpp
  test_linear_rules.cpp
  test_validation.cpp
  test_math.cpp
  test_guidance.cpp
  test_stereo.cpp)
target_link_libraries(vhx_tests PRIVATE vhx GTest::gtest GTest::gtest_main Eigen3::Eigen nanoflann::nanoflann)

# The I/O layer (PNG/JPEG cases skip without OpenCV).
vhx_add_test_binary(vhx_io_tests test_io.cpp)
target_link_libraries(vhx_io_tests PRIVATE vhx_io GTest::gtest GTest::gtest_main)
if(VHX_OPENCV_ENABLED)
  target_sources(vhx_io_tests PRIVATE test_opencv.cpp)
endif()

# The command-line tool, run as a user runs it.
if(TARGET vhx_cli AND NOT VHX_OPENCV_ENABLED)
  # The tool without OpenCV: the built-in formats only (tests/cli_without_opencv.sh).
  add_test(NAME vhx_cli_without_opencv
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_without_opencv.sh $<TARGET_FILE:vhx_cli>)
endif()
if(TARGET vhx_cli AND VHX_OPENCV_ENABLED)
  vhx_add_test_binary(vhx_cli_tests test_cli.cpp)
  target_link_libraries(vhx_cli_tests PRIVATE vhx_io GTest::gtest GTest::gtest_main)
  target_compile_definitions(vhx_cli_tests PRIVATE VHX_CLI_PATH="$<TARGET_FILE:vhx_cli>")
  add_dependencies(vhx_cli_tests vhx_cli)
endif()

# The CUDA backend's device-pointer API (skips without a GPU).
if(VHX_CUDA_ENABLED)
  vhx_add_test_binary(vhx_cuda_tests test_cuda.cpp)
  target_link_libraries(vhx_cuda_tests PRIVATE vhx vhx_io GTest::gtest GTest::gtest_main Eigen3::Eigen nanoflann::nanoflann)
  # Real stereo pairs: scripts/prepare-bench-inputs.sh's output (or $VHX_BENCH_INPUTS).
  target_compile_definitions(vhx_cuda_tests PRIVATE VHX_TEST_BENCH_INPUTS="${PROJECT_BINARY_DIR}/bench-inputs")
endif()

# The evaluation layer and `vhx eval` (real-data cases skip without ../shared/data).
if(TARGET vhx_eval AND TARGET vhx_cli)
  vhx_add_test_binary(vhx_eval_tests test_eval.cpp)
  target_link_libraries(vhx_eval_tests PRIVATE vhx_eval GTest::gtest GTest::gtest_main)
  target_compile_definitions(vhx_eval_tests PRIVATE VHX_CLI_PATH="$<TARGET_FILE:vhx_cli>")
  add_dependencies(vhx_eval_tests vhx_cli)
endif()
