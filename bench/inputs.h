// Benchmark inputs: hint lists and left images written from ../shared/data by
// scripts/prepare-bench-inputs.sh (VHX_BENCH_INPUTS, or the build's
// bench-inputs folder).
#pragma once

#include <cstdlib>
#include <map>
#include <string>

#include "vhx/io.h"
#include "vhx/views.h"

namespace vhx_bench {

struct Input {
  std::string name;
  vhx::HintMap hints;
  vhx::Image image;
  std::size_t count = 0;  // hints
};

inline std::string inputs_dir() {
  if (const char* e = std::getenv("VHX_BENCH_INPUTS")) return e;
  return VHX_BENCH_INPUTS_DEFAULT;
}

// set: kp560, kp600, lidar1, lidar2, lidar5, lidar10; scene as in scenes.tsv.
// Returns nullptr (and the reason) when the input is missing.
inline const Input* input(const std::string& set, const std::string& scene, std::string* why) {
  static std::map<std::string, Input> cache;
  const std::string key = set + "/" + scene;
  auto it = cache.find(key);
  if (it != cache.end()) return &it->second;
  Input in;
  in.name = key;
  const std::string dir = inputs_dir();
  vhx::Status s = vhx::read_image(dir + "/kp560/" + scene + ".left.ppm", &in.image);
  if (s.ok()) {
    vhx::HintReadOptions o;
    o.rows = in.image.rows();
    o.cols = in.image.cols();
    s = vhx::read_hints(dir + "/" + key + ".csv", &in.hints, o);
  }
  if (!s.ok()) {
    *why = s.message() + " (run scripts/prepare-bench-inputs.sh, or set VHX_BENCH_INPUTS)";
    return nullptr;
  }
  for (float v : in.hints.values()) in.count += v > 0.f;
  return &cache.emplace(key, std::move(in)).first->second;
}

}  // namespace vhx_bench
