// vhx: errors are values. Every library call returns a Status; nothing prints,
// exits or aborts.
#pragma once

#include <cstdint>
#include <string>
#include <utility>

namespace vhx {

enum class Code : int {
  kOk = 0,
  kInvalidArgument,   // a size, pitch, pointer or option is wrong; nothing was written
  kCapacityExceeded,  // the edge budget or workspace is too small; needed() says how much
  kNotBuilt,          // the backend was not compiled into this build of vhx
  kNoDevice,          // built with CUDA, but no usable GPU is present
  kCudaError,         // the CUDA runtime reported an error
  kIoError,           // a file could not be opened, read or written
  kFormatError,       // a file's contents are not what its format requires
  kOutOfMemory,       // host memory allocation failed
  kInternal,          // a bug in vhx; please report it
};

const char* code_name(Code code);

// nvcc's front end warns about assignments of [[nodiscard]] class values, so
// the attribute is kept for host compilers only.
#if defined(__CUDACC__)
#define VHX_NODISCARD
#else
#define VHX_NODISCARD [[nodiscard]]
#endif

class VHX_NODISCARD Status {
 public:
  Status() = default;  // success
  Status(Code code, std::string message, std::uint64_t needed = 0)
      : code_(code), message_(std::move(message)), needed_(needed) {}

  static Status Ok() { return Status(); }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // For kCapacityExceeded: how many edges (or bytes, as the message says) the
  // call needed. Zero otherwise.
  std::uint64_t needed() const { return needed_; }

  // "invalid argument: radius must be finite and > 0 (got -1)"
  std::string to_string() const;

 private:
  Code code_ = Code::kOk;
  std::string message_;
  std::uint64_t needed_ = 0;
};

}  // namespace vhx
