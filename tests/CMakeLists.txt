find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(vhx_tests
  test_graph_rules.cpp
  test_graph_properties.cpp
  test_linear_rules.cpp
  test_validation.cpp
  test_math.cpp)
target_link_libraries(vhx_tests PRIVATE vhx GTest::gtest GTest::gtest_main Eigen3::Eigen nanoflann::nanoflann)
target_include_directories(vhx_tests PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/core)
vhx_set_compile_flags(vhx_tests)
gtest_discover_tests(vhx_tests DISCOVERY_TIMEOUT 60)
