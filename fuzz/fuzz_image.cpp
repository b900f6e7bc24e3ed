// libFuzzer target: the image decoder (PNG, JPEG, PPM/PGM through OpenCV, or
// vhx's own PPM/PGM reader) on arbitrary bytes.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_common.h"
#include "io/image_codec.h"
#include "vhx/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  vhx::detail::RawImage img;
  const vhx::Status s = vhx::detail::decode_raw_image(bytes, "fuzz", &img);
  if (s.ok()) {
    vhx_fuzz::require(static_cast<std::uint64_t>(img.rows) * img.cols <= vhx::kMaxMapPixels);
    vhx_fuzz::require(img.data.size() ==
                      static_cast<std::size_t>(img.rows) * img.cols * img.channels * img.depth);
  }
  return 0;
}
