// vhx internal: an atomic write of a file given as pieces of memory (a
// header and rows, say), without first copying them into one buffer.
#pragma once

#include <cstddef>
#include <string>

#include "vhx/io.h"

namespace vhx {
namespace detail {

struct FilePiece {
  const void* data;
  std::size_t size;
};

// As write_file_atomic, for the bytes of pieces[0], pieces[1], ... in order.
Status write_pieces_atomic(const std::string& path, const FilePiece* pieces, std::size_t count,
                           const WriteOptions& options);

}  // namespace detail
}  // namespace vhx
