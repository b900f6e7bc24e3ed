// vhx internal: CUDA errors as Status values, launches that leave the
// application's error state alone, and RAII device/pinned buffers.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include "vhx/status.h"

namespace vhx {
namespace detail {

inline std::string byte_count(std::size_t bytes) { return std::to_string(bytes) + " bytes"; }

inline Status cuda_error(cudaError_t e, const char* what) {
  if (e == cudaSuccess) return Status::Ok();
  if (e == cudaErrorMemoryAllocation) {
    return Status(Code::kOutOfMemory, std::string(what) + ": out of GPU memory");
  }
  if (e == cudaErrorNoDevice || e == cudaErrorInsufficientDriver) {
    return Status(Code::kNoDevice, std::string(what) + ": " + cudaGetErrorString(e));
  }
  return Status(Code::kCudaError, std::string(what) + ": " + cudaGetErrorName(e) + " (" +
                                      cudaGetErrorString(e) + ")");
}

// Returns from the enclosing function when a CUDA call fails.
#define VHX_CUDA_TRY(call)                                                 \
  do {                                                                     \
    const ::vhx::Status vhx_s_ = ::vhx::detail::cuda_error((call), #call); \
    if (!vhx_s_.ok()) return vhx_s_;                                       \
  } while (0)

#define VHX_TRY(expr)                    \
  do {                                   \
    const ::vhx::Status vhx_s_ = (expr); \
    if (!vhx_s_.ok()) return vhx_s_;     \
  } while (0)

// The CUDA runtime keeps one "last error" per host thread, and the
// application may have one pending when it calls vhx. vhx reports its own
// failures as Status values and must neither clear the application's error
// nor leave one of its own behind. Every public entry point holds one of
// these: it peeks at entry and, when nothing was pending then, discards
// whatever vhx's own calls left there (they were returned as Status).
class ErrorStateGuard {
 public:
  ErrorStateGuard() : pending_(cudaPeekAtLastError()) {}
  ~ErrorStateGuard() {
    if (pending_ == cudaSuccess) (void)cudaGetLastError();
  }
  ErrorStateGuard(const ErrorStateGuard&) = delete;
  ErrorStateGuard& operator=(const ErrorStateGuard&) = delete;

 private:
  cudaError_t pending_;
};

// Launches `kernel` through cudaLaunchKernel (or, cooperative,
// cudaLaunchCooperativeKernel) and returns that launch's own error: no
// cudaGetLastError, so an error the application left pending is neither
// read as ours nor cleared.
template <class... Params, class... Args>
cudaError_t launch_kernel(bool cooperative, void (*kernel)(Params...), dim3 grid, dim3 block,
                          std::size_t smem, cudaStream_t stream, Args&&... args) {
  static_assert(sizeof...(Params) == sizeof...(Args), "kernel argument count");
  std::tuple<typename std::decay<Params>::type...> held(std::forward<Args>(args)...);
  void* ptrs[sizeof...(Params) == 0 ? 1 : sizeof...(Params)] = {};
  std::apply(
      [&](auto&... a) {
        std::size_t k = 0;
        ((ptrs[k++] = static_cast<void*>(&a)), ...);
      },
      held);
  const void* f = reinterpret_cast<const void*>(kernel);
  return cooperative ? cudaLaunchCooperativeKernel(f, grid, block, ptrs, smem, stream)
                     : cudaLaunchKernel(f, grid, block, ptrs, smem, stream);
}

template <class... Params, class... Args>
Status launch(const char* name, void (*kernel)(Params...), dim3 grid, dim3 block, std::size_t smem,
              cudaStream_t stream, Args&&... args) {
  return cuda_error(
      launch_kernel(false, kernel, grid, block, smem, stream, std::forward<Args>(args)...), name);
}

// Whether `stream` is being captured into a CUDA graph (errors read as "no").
inline bool stream_capturing(cudaStream_t stream) {
  cudaStreamCaptureStatus st = cudaStreamCaptureStatusNone;
  if (cudaStreamIsCapturing(stream, &st) != cudaSuccess) return false;
  return st != cudaStreamCaptureStatusNone;
}

class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  ~DeviceBuffer() { release(); }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  // Makes the buffer at least `bytes` long (contents are lost when it grows).
  // Out of memory names the buffer and the bytes asked for.
  Status ensure(std::size_t bytes, const char* what) {
    if (bytes <= bytes_ && ptr_ != nullptr) return Status::Ok();
    release();
    void* p = nullptr;
    const cudaError_t e = cudaMalloc(&p, bytes == 0 ? 1 : bytes);
    if (e != cudaSuccess) {
      Status s = cuda_error(e, "cudaMalloc");
      return Status(s.code(), std::string("cannot allocate ") + what + " (" + byte_count(bytes) +
                                  " of GPU memory): " + s.message());
    }
    ptr_ = p;
    bytes_ = bytes;
    return Status::Ok();
  }
  void release() {
    if (ptr_ != nullptr) cudaFree(ptr_);
    ptr_ = nullptr;
    bytes_ = 0;
  }
  template <class T>
  T* as() const {
    return static_cast<T*>(ptr_);
  }
  std::size_t bytes() const { return bytes_; }

 private:
  void* ptr_ = nullptr;
  std::size_t bytes_ = 0;
};

// Page-locked host memory; `mapped` also maps it into the device's address
// space (kernels and copies on any stream can write it).
class PinnedBuffer {
 public:
  PinnedBuffer() = default;
  ~PinnedBuffer() { release(); }
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;
  Status ensure(std::size_t bytes, const char* what, bool mapped = false) {
    if (bytes <= bytes_ && ptr_ != nullptr) return Status::Ok();
    release();
    void* p = nullptr;
    const unsigned flags = cudaHostAllocPortable | (mapped ? cudaHostAllocMapped : 0u);
    const cudaError_t e = cudaHostAlloc(&p, bytes == 0 ? 1 : bytes, flags);
    if (e != cudaSuccess) {
      Status s = cuda_error(e, "cudaHostAlloc");
      return Status(Code::kOutOfMemory, std::string("cannot allocate ") + what + " (" +
                                            byte_count(bytes) +
                                            " of pinned host memory): " + s.message());
    }
    ptr_ = p;
    bytes_ = bytes;
    return Status::Ok();
  }
  void release() {
    if (ptr_ != nullptr) cudaFreeHost(ptr_);
    ptr_ = nullptr;
    bytes_ = 0;
  }
  template <class T>
  T* as() const {
    return static_cast<T*>(ptr_);
  }
  std::size_t bytes() const { return bytes_; }

 private:
  void* ptr_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace detail
}  // namespace vhx
