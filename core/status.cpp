#include "vhx/status.h"

namespace vhx {

const char* code_name(Code code) {
  switch (code) {
    case Code::kOk:
      return "ok";
    case Code::kInvalidArgument:
      return "invalid argument";
    case Code::kCapacityExceeded:
      return "capacity exceeded";
    case Code::kNotBuilt:
      return "not built";
    case Code::kNoDevice:
      return "no device";
    case Code::kCudaError:
      return "CUDA error";
    case Code::kIoError:
      return "I/O error";
    case Code::kFormatError:
      return "format error";
    case Code::kOutOfMemory:
      return "out of memory";
    case Code::kInternal:
      return "internal error";
  }
  return "unknown error";
}

std::string Status::to_string() const {
  if (ok()) return "ok";
  return std::string(code_name(code_)) + ": " + message_;
}

}  // namespace vhx
