# Benchmarks: Google Benchmark, inputs from scripts/prepare-bench-inputs.sh.
add_executable(vhx_bench bench_expand.cpp bench_guidance.cpp bench_stereo.cpp)
if(VHX_CUDA_ENABLED)
  target_sources(vhx_bench PRIVATE bench_cuda.cpp)
endif()
target_link_libraries(vhx_bench PRIVATE vhx_io benchmark::benchmark)
target_include_directories(vhx_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(vhx_bench PRIVATE
  VHX_BENCH_INPUTS_DEFAULT="${PROJECT_BINARY_DIR}/bench-inputs"
  VHX_WITH_CUDA=${VHX_CUDA_ENABLED})
vhx_set_compile_flags(vhx_bench)
if(TARGET VhxOpenCV::calib3d)
  target_link_libraries(vhx_bench PRIVATE VhxOpenCV::calib3d)
  target_compile_definitions(vhx_bench PRIVATE VHX_BENCH_WITH_SGBM=1)
endif()
