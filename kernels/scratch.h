// vhx internal: how a plan's scratch is cut into the buffers the kernels use.
// One function lays it out, for sizing (Plan::create) and for carving (every
// call), so the two cannot disagree.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "vhx/cuda.h"

namespace vhx {
namespace detail {

// The one-launch graph pipeline's per-block totals and counters.
constexpr unsigned kMaxFusedBlocks = 1024;
struct FusedCarve {
  unsigned* blk_nodes = nullptr;            // [kMaxFusedBlocks] hints a block
  unsigned long long* blk_edges = nullptr;  // [kMaxFusedBlocks] edges a block
  unsigned long long* filled = nullptr;     // pixels written
  unsigned* ticket = nullptr;               // blocks finished
  unsigned long long* claim = nullptr;      // edge-list words claimed (own_find)
};

struct ScratchCarve {
  // Both expansions: the call's outcome as the kernels build it (device
  // memory), copied to the caller's outcome at the end of the call.
  cuda::Outcome* outcome = nullptr;
  unsigned long long* usable = nullptr;  // graph: edges of the frames that fit
  // Graph expansion, per pixel (P = frames * rows * cols; +1 where noted).
  unsigned* pos = nullptr;              // [P + 1] exclusive scan of the hint flags
  unsigned* node_pix = nullptr;         // [P] pixel of node n
  float* node_d = nullptr;              // [P]
  unsigned* node_rgb = nullptr;         // [P] packed colour
  unsigned* cnt = nullptr;              // [P] edges (i, j > i) of node i
  unsigned long long* eoff = nullptr;   // [P + 1] exclusive scan of cnt
  unsigned long long* owner = nullptr;  // [P] per-pixel minimum rank
  void* scan_temp = nullptr;
  std::size_t scan_bytes = 0;
  // Graph expansion, per edge (E = edge capacity).
  uint2* edges = nullptr;              // [E] (i, j)
  unsigned long long* keys = nullptr;  // [E], RankMode::kSort only
  void* sort_temp = nullptr;
  std::size_t sort_bytes = 0;
  FusedCarve fused;  // graph expansion, one frame in one launch
  // Lin 3D: per tile and pass (hints before, pixels filled).
  uint2* slots = nullptr;
};

constexpr std::size_t kScratchAlign = 256;

// Lays the plan's buffers out from `base` (0 to size them) and returns the
// end offset from base. `out` may be null.
std::size_t layout_scratch(const cuda::Plan& plan, std::uintptr_t base, ScratchCarve* out);

// Checks the scratch a caller passes and carves it.
Status carve_scratch(const cuda::Plan& plan, cuda::Scratch scratch, ScratchCarve* out);

// The slots a Lin 3D tiling needs on a shape (an empty tiling: one copy pass
// with 32 x 32 tiles).
std::uint64_t linear_slots(int rows, int cols, int frames, const std::vector<int>& tiles);

// The scans' temporary bytes (tile sums) for up to `items` items; the sort's
// (Thrust/CUB, RankMode::kSort) for `edges` keys on the current device.
Status graph_scan_temp_bytes(std::uint64_t items, std::size_t* bytes);
Status graph_sort_temp_bytes(std::uint64_t edges, std::size_t* bytes);

// Copies the call's outcome (built in scratch) to the caller's memory.
Status publish_outcome(const ScratchCarve& c, cuda::Outcome* outcome, int frames,
                       cudaStream_t stream);
// Where the call's last kernel can write the caller's outcome itself, which
// spares the copy (a few microseconds a call): the pointer when it is memory
// of the current device, the device alias of mapped pinned host memory;
// nullptr (copy it) for anything else, a null outcome included.
cuda::Outcome* outcome_alias(cuda::Outcome* outcome);

#ifdef __CUDACC__
// The call's outcome (header and frames) from the scratch src to the
// caller's dst, by the threads of one block, read from L2 (__ldcg: other
// blocks' atomics built it, and this block's L1 may hold older lines). The
// first frame's `reserved` word, which a kernel may have used as its
// finished-blocks ticket, is written as 0.
__device__ inline void copy_outcome(const cuda::Outcome* src, cuda::Outcome* dst, int frames) {
  const auto* s = reinterpret_cast<const unsigned long long*>(src);
  auto* d = reinterpret_cast<unsigned long long*>(dst);
  const unsigned long long words =
      (sizeof(cuda::Outcome) +
       static_cast<unsigned long long>(frames) * sizeof(cuda::FrameOutcome)) /
      8;
  constexpr unsigned long long kTicket = sizeof(cuda::Outcome) / 8;  // frame 0's code, reserved
  static_assert(sizeof(cuda::Outcome) % 8 == 0 && sizeof(cuda::FrameOutcome) % 8 == 0, "words");
  for (unsigned long long i = threadIdx.x; i < words; i += blockDim.x) {
    const unsigned long long v = __ldcg(s + i);
    d[i] = i == kTicket ? (v & 0xffffffffull) : v;
  }
}
#endif
// Refuses an outcome pointer the stream cannot write without synchronising.
Status check_outcome_pointer(const void* outcome);

}  // namespace detail
}  // namespace vhx

namespace vhx {
namespace detail {

// The call must fit the plan: its pixels and frames, the scratch kind and,
// for Lin 3D, the tiling's slots. kCapacityExceeded (needed() = what the call
// needs) when it is larger.
Status check_call_fits_plan(const cuda::Plan& plan, ConstHintMapView hints, bool graph,
                            const LinearOptions* linear = nullptr);

// The device-pointer expansions on a carved scratch (arguments checked).
Status graph_expand_carved(const cuda::Plan& plan, const ScratchCarve& w, ConstHintMapView hints,
                           const ImageView* image, HintMapView out, const GraphOptions& options,
                           cuda::Outcome* outcome, cudaStream_t stream, cuda::RankMode mode,
                           cuda::GraphPipeline pipeline);
Status linear_expand_carved(const cuda::Plan& plan, const ScratchCarve& w, ConstHintMapView hints,
                            HintMapView out, const LinearOptions& options, cuda::Outcome* outcome,
                            cudaStream_t stream);

}  // namespace detail
}  // namespace vhx
