// Whether a GPU is usable, and which.
#include <cuda_runtime_api.h>

#include <cstdio>
#include <string>

#include "detail/backends.h"
#include "kernels/cuda_util.h"

namespace vhx {
namespace detail {

Status cuda_runtime_status() {
  ErrorStateGuard guard;  // leaves the application's pending error, discards ours
  int n = 0;
  const cudaError_t e = cudaGetDeviceCount(&n);
  if (e != cudaSuccess) {
    return Status(Code::kNoDevice, std::string("no usable GPU: ") + cudaGetErrorString(e));
  }
  if (n == 0) return Status(Code::kNoDevice, "no GPU is present");
  return Status::Ok();
}

std::string cuda_runtime_description() {
  Status s = cuda_runtime_status();
  if (!s.ok()) return s.message();
  ErrorStateGuard guard;
  int dev = 0, rt = 0, drv = 0;
  cudaGetDevice(&dev);
  cudaDeviceProp p{};
  if (cudaGetDeviceProperties(&p, dev) != cudaSuccess) return "GPU present, properties unreadable";
  cudaRuntimeGetVersion(&rt);
  cudaDriverGetVersion(&drv);
  char buf[160];
  std::snprintf(buf, sizeof buf, ", sm_%d%d, %d SMs, %.1f GiB, CUDA runtime %d.%d, driver %d.%d",
                p.major, p.minor, p.multiProcessorCount,
                static_cast<double>(p.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0), rt / 1000,
                (rt % 1000) / 10, drv / 1000, (drv % 1000) / 10);
  return std::string(p.name) + buf;
}

Status cuda_host_register(void* data, std::size_t bytes) {
  ErrorStateGuard guard;
  VHX_TRY(cuda_runtime_status());
  const cudaError_t e = cudaHostRegister(data, bytes, cudaHostRegisterPortable);
  if (e == cudaErrorHostMemoryAlreadyRegistered) {
    return Status(Code::kInvalidArgument,
                  "pin: part of the " + std::to_string(bytes) + " bytes is pinned already");
  }
  if (e == cudaErrorMemoryAllocation) {
    return Status(Code::kOutOfMemory,
                  "pin: could not page-lock " + std::to_string(bytes) + " bytes of host memory");
  }
  if (e != cudaSuccess) {
    return cuda_error(e, ("cudaHostRegister(" + std::to_string(bytes) + " bytes)").c_str());
  }
  return Status::Ok();
}

void cuda_host_unregister(void* data) noexcept {
  ErrorStateGuard guard;
  (void)cudaHostUnregister(data);
}

}  // namespace detail
}  // namespace vhx
