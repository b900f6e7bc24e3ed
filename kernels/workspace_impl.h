// vhx internal: what a CUDA workspace holds.
#pragma once

#include <cstdint>
#include <vector>

#include "kernels/cuda_util.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

// Written by the kernels, copied to pinned memory at the end of every call.
struct DeviceStatsHeader {
  unsigned long long needed_edges;  // edges the call needed
  unsigned int overflow;            // 1: more than the capacity; nothing was written
  unsigned int frames;
};
struct DeviceFrameStats {
  unsigned long long nodes, edges, filled;
};

inline std::size_t stats_bytes(int frames) {
  return sizeof(DeviceStatsHeader) + static_cast<std::size_t>(frames) * sizeof(DeviceFrameStats);
}

}  // namespace detail

namespace cuda {

struct Workspace::Impl {
  int device = -1;
  int sms = 0;
  std::size_t smem_optin = 0;  // largest dynamic shared memory a block may use

  std::uint64_t pixel_cap = 0;  // frames * rows * cols this workspace holds
  int frame_cap = 0;
  std::uint64_t edge_cap = 0;

  // per pixel (capacity pixel_cap, +1 where noted)
  detail::DeviceBuffer pos;       // uint32 [P + 1]: exclusive scan of the hint flags
  detail::DeviceBuffer node_pix;  // uint32 [P]: pixel index of node n
  detail::DeviceBuffer node_d;    // float  [P]
  detail::DeviceBuffer node_rgb;  // uint32 [P]: packed colour
  detail::DeviceBuffer cnt;       // uint32 [P]: edges (i, j > i) of node i
  detail::DeviceBuffer eoff;      // uint64 [P + 1]: exclusive scan of cnt
  detail::DeviceBuffer owner;     // uint64 [P]: per-pixel minimum key; all ones when idle
  detail::DeviceBuffer scan_temp;
  // per edge (capacity edge_cap)
  detail::DeviceBuffer edges;  // uint2 (i, j)
  detail::DeviceBuffer keys;   // uint64, RankMode::kSort only
  detail::DeviceBuffer sort_temp;
  // host-pointer conveniences: staging copies of the map and the image
  detail::DeviceBuffer stage_map;
  detail::DeviceBuffer stage_img;
  // statistics
  detail::DeviceBuffer dstats;
  detail::PinnedBuffer hstats;
  detail::PinnedBuffer hcount;  // RankMode::kSort: the edge count read back

  // Lin 3D: per tile and pass, the tile's hints before it and the pixels it
  // filled (uint2), written by every block of every pass; stats() sums them.
  detail::DeviceBuffer slots;
  detail::PinnedBuffer hslots;
  struct LinearLayout {
    int rows = 0, cols = 0, frames = 0;
    std::vector<int> tiles;  // the tile size of each pass
  } last_linear;

  cudaStream_t aux = nullptr;  // result() and stats() copy the statistics on it

  bool owner_clean = false;  // false after an error: owner is reset before the next use
  bool graph_call = false;   // the last call was a graph expansion
  std::uint64_t last_budget = 0;
  int last_frames = 0;
  bool sort_ready = false;

  ~Impl();
  Status bind_device();
  // Copies `bytes` of device memory into pinned `dst` and waits (on aux only).
  Status fetch(void* dst, const void* src, std::size_t bytes);
  Status ensure_pixels(std::uint64_t pixels, int frames, cudaStream_t stream);
  Status ensure_edges(std::uint64_t edges);
  Status ensure_sort(std::uint64_t edges);
  std::size_t bytes() const;
};

}  // namespace cuda
}  // namespace vhx
