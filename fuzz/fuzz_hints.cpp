// libFuzzer target: one hint-map decoder (VHX_FUZZ_FORMAT: PFM, NPY, CSV or
// KITTI PNG16) on arbitrary bytes. Whatever it accepts is expanded.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/fuzz_common.h"
#include "vhx/io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  vhx::HintMap m;
  vhx::HintReadOptions o;
#if VHX_FUZZ_CSV_SIZE
  // Half the CSV runs give the size as --size would.
  if (size > 0 && (data[0] & 1)) {
    o.rows = 1 + data[0] % 61;
    o.cols = 1 + (size > 1 ? data[1] % 67 : 7);
  }
#endif
  const vhx::Status s = vhx::decode_hints(bytes, VHX_FUZZ_FORMAT, "fuzz", &m, o);
  if (s.ok()) {
    vhx_fuzz::require(static_cast<std::uint64_t>(m.rows()) * m.cols() <= vhx::kMaxMapPixels);
    vhx_fuzz::expand_and_check(m);
  } else {
    vhx_fuzz::require(!s.message().empty());
  }
  return 0;
}
