# The default CUDA architectures of vhx: the GPUs its users run it on.
#   Jetson AGX Xavier  sm_72  (CUDA 12 and older only: CUDA 13 dropped Volta)
#   Jetson Orin        sm_87
#   A100               sm_80
#   H100 / H200        sm_90, plus PTX for newer GPUs
# A CMAKE_CUDA_ARCHITECTURES (or CUDAARCHS) set by the user is kept as it is.
function(vhx_default_cuda_architectures user_set_var)
  if(${user_set_var})
    return()
  endif()
  if(CMAKE_CUDA_COMPILER_VERSION VERSION_LESS 13.0)
    set(archs "72-real;80-real;87-real;90")
  else()
    set(archs "80-real;87-real;90")
  endif()
  set(CMAKE_CUDA_ARCHITECTURES "${archs}" CACHE STRING "CUDA architectures" FORCE)
endfunction()
