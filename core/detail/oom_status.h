// The Status of a catch block for std::bad_alloc, made without throwing
// again: building its message (a path, sizes) needs memory that may be
// gone, and an exception thrown in the handler would leave the library.
#pragma once

#include <utility>

#include "vhx/status.h"

namespace vhx {
namespace detail {

// make()'s Status, or Status(code, "out of memory") where there is no memory
// to build make()'s message. The fallback's message is short enough for the
// string's own storage (no allocation).
template <class F>
Status status_without_memory(Code code, F&& make) noexcept {
  try {
    return std::forward<F>(make)();
  } catch (...) {
    return Status(code, "out of memory");
  }
}

}  // namespace detail
}  // namespace vhx
