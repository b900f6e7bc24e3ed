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

}  // namespace detail
}  // namespace vhx
