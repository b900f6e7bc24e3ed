# libFuzzer targets (clang; configure with -DVHX_BUILD_FUZZERS=ON). Every
# target is built with AddressSanitizer and UndefinedBehaviorSanitizer; the
# seed corpora are in fuzz/corpus/<target>, crashes once found are kept in
# fuzz/regressions/<target> and replayed by scripts/fuzz.sh.
function(vhx_fuzzer name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

foreach(fmt pfm npy csv png16)
  vhx_fuzzer(fuzz_${fmt} fuzz_hints.cpp)
  target_link_libraries(fuzz_${fmt} PRIVATE vhx_io)
endforeach()
target_compile_definitions(fuzz_pfm PRIVATE VHX_FUZZ_FORMAT=vhx::HintFormat::kPfm)
target_compile_definitions(fuzz_npy PRIVATE VHX_FUZZ_FORMAT=vhx::HintFormat::kNpy)
target_compile_definitions(fuzz_csv PRIVATE VHX_FUZZ_FORMAT=vhx::HintFormat::kCsv VHX_FUZZ_CSV_SIZE=1)
target_compile_definitions(fuzz_png16 PRIVATE VHX_FUZZ_FORMAT=vhx::HintFormat::kPng16)

vhx_fuzzer(fuzz_image fuzz_image.cpp)
target_link_libraries(fuzz_image PRIVATE vhx_io)

if(TARGET vhx_eval)
  vhx_fuzzer(fuzz_scenes fuzz_scenes.cpp)
  target_link_libraries(fuzz_scenes PRIVATE vhx_eval)
endif()

vhx_fuzzer(fuzz_args fuzz_args.cpp ${PROJECT_SOURCE_DIR}/apps/vhx/args.cpp)
target_link_libraries(fuzz_args PRIVATE vhx)

# The expansions' CPU API with arbitrary arguments, against the tests' graph
# oracle and a linear reference (fuzz_expand.cpp).
vhx_fuzzer(fuzz_expand fuzz_expand.cpp)
target_include_directories(fuzz_expand PRIVATE ${PROJECT_SOURCE_DIR}/core ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(fuzz_expand PRIVATE vhx)
vhx_set_compile_flags(fuzz_expand)
