// vhx info: what this build contains and which GPU it would use.
#include <cstdio>

#include "apps/vhx/commands.h"
#include "vhx/config.h"
#include "vhx/io.h"

namespace vhx_cli {

int cmd_info(int argc, char** argv) {
  Args a("info", "");
  vhx::Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("info", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  std::printf("vhx %s\n", VHX_VERSION_STRING);
  std::printf("  CUDA backend: %s\n", vhx::cuda_built() ? "built" : "not built");
  std::printf("  GPU:          %s\n", vhx::cuda_device_description().c_str());
  std::printf("  OpenCV I/O:   %s\n", vhx::io_has_opencv() ? "yes (PNG, JPEG, PPM/PGM)" : "no");
  return 0;
}

}  // namespace vhx_cli
