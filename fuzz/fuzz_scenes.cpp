// libFuzzer target: the scene-list parser (vhx eval --scenes).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz/fuzz_common.h"
#include "vhx/eval.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<vhx::eval::Scene> scenes;
  const vhx::Status s = vhx::eval::parse_scene_list(text, "/data", "fuzz.tsv", &scenes);
  if (s.ok()) vhx_fuzz::require(!scenes.empty());
  return 0;
}
