// vhx: which backends this build has, and which can run here.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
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

// Page-locks a range of host memory for the CUDA backend while it is held
// (cudaHostRegister, portable to every device). The host-memory calls with
// Backend::kCuda (graph_expand, linear_expand on host views) then copy a
// packed view that lies wholly in pinned memory straight between it and the
// GPU, without staging it through the backend's own pinned buffer: one host
// copy fewer each way. Results are the same either way.
//
// An optimisation only: where pin() fails (a build without CUDA, no GPU, a
// range already pinned) it returns the reason, holds nothing, and the memory
// works as before. Unpins on reset() and destruction; move-only. The memory
// must outlive the pin, and must not be freed while pinned.
class PinnedHostMemory {
 public:
  PinnedHostMemory() = default;
  ~PinnedHostMemory() { reset(); }
  PinnedHostMemory(const PinnedHostMemory&) = delete;
  PinnedHostMemory& operator=(const PinnedHostMemory&) = delete;
  PinnedHostMemory(PinnedHostMemory&& other) noexcept
      : data_(std::exchange(other.data_, nullptr)), bytes_(std::exchange(other.bytes_, 0)) {}
  PinnedHostMemory& operator=(PinnedHostMemory&& other) noexcept {
    if (this != &other) {
      reset();
      data_ = std::exchange(other.data_, nullptr);
      bytes_ = std::exchange(other.bytes_, 0);
    }
    return *this;
  }

  // Unpins what this held, then pins [data, data + bytes). bytes == 0 pins
  // nothing and is Ok.
  Status pin(const void* data, std::size_t bytes);
  void reset() noexcept;
  bool pinned() const { return data_ != nullptr; }
  const void* data() const { return data_; }
  std::size_t bytes() const { return bytes_; }

 private:
  void* data_ = nullptr;
  std::size_t bytes_ = 0;
};

}  // namespace vhx
