# The `vhx` Python module: <build>/python/vhx (PYTHONPATH=<build>/python), and
# installed under VHX_PYTHON_INSTALL_DIR by cmake --install.
pybind11_add_module(vhx_python MODULE vhx_module.cpp)
set_target_properties(vhx_python PROPERTIES
  OUTPUT_NAME _vhx
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/python/vhx")
target_link_libraries(vhx_python PRIVATE vhx_io)
# The library's internal headers (core/detail/thread_slot.h).
target_include_directories(vhx_python PRIVATE "${PROJECT_SOURCE_DIR}")
target_compile_definitions(vhx_python PRIVATE
  VHX_PY_WITH_CUDA=${VHX_CUDA_ENABLED} VHX_PY_VERSION="${PROJECT_VERSION}")
vhx_set_compile_flags(vhx_python)
add_custom_command(TARGET vhx_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different "${CMAKE_CURRENT_SOURCE_DIR}/vhx/__init__.py"
          "${PROJECT_BINARY_DIR}/python/vhx/__init__.py")

if(NOT VHX_PYTHON_INSTALL_DIR)
  set(VHX_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages")
endif()
install(TARGETS vhx_python LIBRARY DESTINATION "${VHX_PYTHON_INSTALL_DIR}/vhx")
install(FILES vhx/__init__.py DESTINATION "${VHX_PYTHON_INSTALL_DIR}/vhx")

if(VHX_BUILD_TESTS)
  execute_process(COMMAND "${Python_EXECUTABLE}" -c "import numpy, pytest"
                  RESULT_VARIABLE _vhx_py_test_deps OUTPUT_QUIET ERROR_QUIET)
  if(_vhx_py_test_deps EQUAL 0)
    add_test(NAME python_module
             COMMAND "${Python_EXECUTABLE}" -m pytest -q -p no:cacheprovider "${CMAKE_CURRENT_SOURCE_DIR}/tests")
    set_tests_properties(python_module PROPERTIES
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;VHX_TEST_DATA=${VHX_TEST_DATA_DIR}")
  else()
    message(STATUS "vhx: numpy or pytest missing for ${Python_EXECUTABLE}; the Python tests are left out")
  endif()
endif()
