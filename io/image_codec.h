// vhx internal: raw 8/16-bit image codecs behind the I/O layer. OpenCV does
// PNG/JPEG/PNM when the build has it; binary PNM (P5/P6) works without it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vhx/status.h"

namespace vhx {
namespace detail {

struct RawImage {
  int rows = 0;
  int cols = 0;
  int channels = 0;                // 1, 2, 3 or 4, in the file's order (OpenCV's BGR for colour)
  int depth = 1;                   // bytes per sample: 1 or 2
  std::vector<std::uint8_t> data;  // rows * cols * channels * depth, native endian

  unsigned at(int r, int c, int ch) const {
    const std::size_t i = (static_cast<std::size_t>(r) * cols + c) * channels + ch;
    if (depth == 1) return data[i];
    std::uint16_t v;
    __builtin_memcpy(&v, &data[2 * i], 2);
    return v;
  }
  void set(int r, int c, int ch, unsigned v) {
    const std::size_t i = (static_cast<std::size_t>(r) * cols + c) * channels + ch;
    if (depth == 1) {
      data[i] = static_cast<std::uint8_t>(v);
    } else {
      const std::uint16_t w = static_cast<std::uint16_t>(v);
      __builtin_memcpy(&data[2 * i], &w, 2);
    }
  }
};

Status decode_raw_image(const std::string& bytes, const std::string& name, RawImage* out);
// `extension`: ".png", ".ppm", ".pgm", ".jpg"
Status encode_raw_image(const RawImage& image, const std::string& extension, std::string* bytes);

// Binary PNM (P5 grey, P6 colour as RGB in the file; returned as BGR like
// OpenCV), 8 or 16 bits.
Status decode_pnm(const std::string& bytes, const std::string& name, RawImage* out);
Status encode_pnm(const RawImage& image, std::string* bytes);

}  // namespace detail
}  // namespace vhx
