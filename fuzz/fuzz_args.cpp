// libFuzzer target: the vhx tool's argument parser with `vhx expand`'s
// options, and the typed getters every command uses. The input is split at
// newlines into argv.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "apps/vhx/args.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> words{"vhx", "expand"};
  std::string cur;
  for (std::size_t k = 0; k < size; ++k) {
    if (data[k] == '\n') {
      words.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(static_cast<char>(data[k]));
    }
  }
  words.push_back(cur);
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(&w[0]);
  argv.push_back(nullptr);
  vhx_cli::Args a("expand", "fuzz");
  a.option("hints", "FILE", "");
  a.option("out", "FILE", "");
  a.option("radius", "R", "");
  a.option("tiles", "LIST", "");
  a.option("density", "P", "");
  a.option("count", "N", "");
  a.option("in", "FILE", "", true);
  a.flag("json", "");
  const vhx::Status s = a.parse(static_cast<int>(words.size()), argv.data(), 2);
  if (!s.ok()) return 0;
  float r = 0.f;
  long long n = 0;
  double d = 0;
  std::vector<int> tiles;
  vhx::Backend b;
  (void)a.get_float("radius", 8.f, &r);
  (void)a.get_int("count", 10, 1, 1000000, &n);
  (void)a.get_fraction("density", 0.05, &d);
  (void)a.get_int_list("tiles", {8, 16}, &tiles);
  (void)a.get_backend(&b);
  (void)a.all("in");
  (void)a.usage();
  return 0;
}
