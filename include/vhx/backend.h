// vhx: which backends this build has, and which can run here.
#pragma once

#include <string>
#include <vector>

#include "vhx/status.h"

namespace vhx {

enum class Backend { kCpu, kCuda };

const char* backend_name(Backend backend);  // "cpu", "cuda"

// True when this build of vhx contains the CUDA backend.
bool cuda_built();

// Ok when the CUDA backend is built and a GPU is usable; otherwise kNotBuilt
// or kNoDevice with the reason.
Status cuda_status();

// A one-line description of the GPU the CUDA backend uses ("NVIDIA H100 80GB
// HBM3, sm_90, CUDA runtime 13.0"), or the reason there is none.
std::string cuda_device_description();

// The backends that can run on this machine now: always kCpu, and kCuda when
// cuda_status() is ok.
std::vector<Backend> available_backends();

}  // namespace vhx
