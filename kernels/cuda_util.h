// vhx internal: CUDA errors as Status values, and RAII device/pinned buffers.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <string>

#include "vhx/status.h"

namespace vhx {
namespace detail {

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

// After a kernel launch: the launch error, if any.
#define VHX_CUDA_LAUNCHED(name)                                                       \
  do {                                                                                \
    const ::vhx::Status vhx_s_ = ::vhx::detail::cuda_error(cudaGetLastError(), name); \
    if (!vhx_s_.ok()) return vhx_s_;                                                  \
  } while (0)

class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  ~DeviceBuffer() { release(); }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  // Makes the buffer at least `bytes` long (contents are lost when it grows).
  Status ensure(std::size_t bytes, const char* what) {
    if (bytes <= bytes_) return Status::Ok();
    release();
    void* p = nullptr;
    VHX_CUDA_TRY(cudaMalloc(&p, bytes == 0 ? 1 : bytes));
    ptr_ = p;
    bytes_ = bytes;
    (void)what;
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

class PinnedBuffer {
 public:
  PinnedBuffer() = default;
  ~PinnedBuffer() {
    if (ptr_ != nullptr) cudaFreeHost(ptr_);
  }
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;
  Status ensure(std::size_t bytes) {
    if (bytes <= bytes_) return Status::Ok();
    if (ptr_ != nullptr) cudaFreeHost(ptr_);
    ptr_ = nullptr;
    bytes_ = 0;
    void* p = nullptr;
    VHX_CUDA_TRY(cudaMallocHost(&p, bytes));
    ptr_ = p;
    bytes_ = bytes;
    return Status::Ok();
  }
  template <class T>
  T* as() const {
    return static_cast<T*>(ptr_);
  }

 private:
  void* ptr_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace detail
}  // namespace vhx
