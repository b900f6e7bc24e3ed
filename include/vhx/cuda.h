// vhx CUDA backend: both expansions on device memory, ordered on the caller's
// stream, bit for bit equal to the CPU reference.
//
// Two ways in:
//
// 1. Plan + caller scratch (CUB style; for TensorRT plugins, PyTorch
//    extensions, anything with its own allocator). The caller asks how many
//    device bytes a shape needs, hands over a pointer and its size, and gets
//    the call's outcome written by the stream into memory it provides:
//
//      vhx::cuda::PlanShape shape{rows, cols, frames};
//      shape.edge_capacity = 1 << 20;
//      vhx::cuda::Plan plan;
//      vhx::Status s = vhx::cuda::Plan::create(shape, &plan);   // no allocation
//      void* scratch = my_alloc(plan.scratch_bytes());           // any device memory
//      vhx::cuda::Outcome* oc = ...;  // vhx::cuda::outcome_bytes(frames) bytes,
//                                     // device or pinned (mapped) host memory
//      s = vhx::cuda::graph_expand(plan, {scratch, bytes}, d_in, &d_img, d_out, opts, oc, stream);
//      ... record an event, and once it has completed:
//      vhx::Status r = vhx::cuda::outcome_status(*oc);           // e.g. more edges needed
//
//    A call allocates nothing, never synchronises (RankMode::kSort excepted)
//    and keeps no state in the scratch between calls, so the scratch may be
//    memory that others use between calls (a TensorRT workspace) and the
//    call can be captured in a CUDA graph and replayed.
//
// 2. Workspace: the easy path, built on the plan. It owns its scratch, grows
//    it for bigger frames (outside graph capture) and keeps each call's
//    outcome in mapped pinned memory; result() and stats() read it without
//    synchronising, once the caller's stream has completed the call.
//
// Pointers in the views are device pointers; pitches in bytes. A view with
// frames > 1 is a batch: every frame is expanded in the same launches.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "vhx/graph.h"
#include "vhx/linear.h"
#include "vhx/stats.h"
#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {
namespace cuda {

// How graph_expand ranks edges ("first writer by shortest edge").
enum class RankMode {
  // Each pixel takes the atomic minimum of the 64-bit rank key of the edges
  // covering it: (s or q) in the high 32 bits, the edge's position in (i, j)
  // order in the low 32. The key orders exactly as the spec's total key, so
  // the minimum key is the minimum rank; no sort is needed. Default.
  kKey,
  // Sorts the keys with Thrust (thrust::sort on the stream, temporary memory
  // from the scratch) and takes each pixel's atomic minimum of the sorted
  // position. The sort needs the edge count on the host, so this mode
  // synchronises the stream once per call (and cannot be captured). Same
  // output as kKey. Thrust's and CUB's error checks read (and so clear) an
  // error the application left pending; kKey calls vhx's own kernels only.
  kSort,
};

// How graph_expand runs a call.
enum class GraphPipeline {
  // Seven ordinary launches (eight above 2^20 pixels a call, more for
  // large calls), every frame of a batch in the same launches, whatever the
  // batch's size. Above 2^20
  // pixels the owners are cleared and resolved along the edges, not over
  // every pixel: a 256-frame batch of VIO-like KITTI frames took 1.36 ms
  // on an H100 against 2.34 before (bench/README.md).
  kStaged,
  // A call of one frame with RankMode::kKey runs in one cooperative launch
  // (cudaLaunchCooperativeKernel: all its blocks resident at once, up to
  // two a multiprocessor, with grid-wide barriers between the stages), which
  // spares a VIO frame the fixed cost of six launches. A batch of at least
  // as many frames as the device has multiprocessors (and at least 32) runs
  // a block a frame in three ordinary launches: each pixel read and written
  // once, each frame's graph drawn by its own block (a batch with a frame of
  // more than 2,048 hints then runs the staged kernels instead, decided on
  // the device). H100: 256 VIO-like KITTI frames 1.02 ms against the staged
  // pipeline's 1.38 (252,000 frames/s); H200: 0.89 against 1.23 ms. Smaller
  // batches, kSort, devices without cooperative launches and a launch
  // refused as too large (MPS limits) take the staged pipeline. Same
  // output, same outcome (bench/README.md, twenty-eighth session). A
  // cooperative kernel starts only when all its blocks fit on the device at
  // once, which an application running other kernels beside vhx's may not
  // want (it can ask for kStaged). Default. Measured on an H100: VIO-like
  // frames about 30 us against kStaged's 41-49 us, a 5% LiDAR-like KITTI
  // frame 141 against 178 us at R = 8 and 519 against 576 us at R = 20
  // (bench/README.md).
  kFused,
  // kFused with one block a multiprocessor instead of up to two, so that
  // half as many blocks meet at each of its grid barriers: for sparse,
  // VIO-like frames (hundreds to a few thousand hints), slower on dense
  // ones. Same output, same outcome. Measured on an H100 (bench/README.md,
  // twenty-sixth session): teddy's 560 corners 23.1 us against kFused's
  // 24.7, KITTI's 552 at R = 20 27.6 against 28.3 (20.8 against 22.3 and
  // 25.2 against 25.8 replayed in a CUDA graph); a 5% LiDAR-like KITTI
  // frame 184 against 141 us at R = 8.
  kFusedSparse,
};

// ---- outcomes, written by the stream -------------------------------------------

// One frame of a call.
struct FrameOutcome {
  std::int32_t code = 0;  // static_cast<int32_t>(Code::kOk), or Code::kCapacityExceeded
  std::uint32_t reserved = 0;
  // nodes: input hints; edges: graph edges the frame has (also when they did
  // not fit); filled: pixels newly written (0 for a frame that did not fit).
  ExpandStats stats;
};

// What one call did. It lives in memory the caller provides
// (outcome_bytes(frames) bytes: this header, then one FrameOutcome per
// frame), device memory or pinned host memory (cudaHostAlloc; mapped, so the
// host reads it after its own event without a copy). The stream writes it at
// the end of the call, so it holds the outcome of the call the stream ran
// last, also when a captured graph is replayed.
//
// Graph expansion: frames are expanded in order while their edges fit the
// limit (the plan's edge capacity, or GraphOptions::max_edges if smaller).
// From the first frame whose edges do not fit on, every frame's output is
// its sanitised input hints (hints as they were, everything else 0),
// unexpanded, and its code is kCapacityExceeded: never stale memory.
struct Outcome {
  std::int32_t code = 0;  // kOk, or kCapacityExceeded when any frame did not fit
  std::uint32_t frames = 0;
  std::uint32_t frames_failed = 0;
  std::uint32_t kind = 0;           // 1: graph expansion, 2: linear expansion
  std::uint64_t edges_needed = 0;   // graph: edges of all frames together
  std::uint64_t edge_capacity = 0;  // graph: the plan's (or workspace's) edge capacity
  std::uint64_t max_edges = 0;      // graph: the call's GraphOptions::max_edges
  ExpandStats total;                // summed over the frames

  const FrameOutcome& frame(int f) const {
    return reinterpret_cast<const FrameOutcome*>(this + 1)[f];
  }
};
static_assert(sizeof(Outcome) % alignof(FrameOutcome) == 0, "Outcome layout");

constexpr std::size_t outcome_bytes(int frames) {
  return sizeof(Outcome) + static_cast<std::size_t>(frames < 0 ? 0 : frames) * sizeof(FrameOutcome);
}

// Ok, or the failure an outcome records (kCapacityExceeded with needed() = the
// edges the call needed and a message naming the limit that was hit).
Status outcome_status(const Outcome& outcome);

// ---- plan + caller scratch ---------------------------------------------------

// The largest call a plan (or a workspace) is made for.
struct PlanShape {
  int rows = 0;
  int cols = 0;
  int frames = 1;
  // 0: no colour image; 1, 3 or 4: the host conveniences stage images of that
  // many channels (device calls read the image where it is).
  int image_channels = 0;
  bool graph = true;   // scratch for graph_expand
  bool linear = true;  // scratch for linear_expand
  // Graph edges per call, all frames together (at most 2^32 - 1). A call whose
  // frames need more reports it in its outcome (see Outcome).
  std::uint64_t edge_capacity = std::uint64_t{1} << 20;
  RankMode rank_mode = RankMode::kKey;
  GraphPipeline graph_pipeline = GraphPipeline::kFused;
  // The Lin 3D tiling to plan for. A call may use any tiling that needs no
  // more per-tile slots (sum over sizes of tiles x frames) than this one.
  std::vector<int> tiles{8, 16};
};

class Plan {
 public:
  Plan() = default;
  // Validates the shape and sizes its scratch. Allocates nothing. Shapes
  // vhx cannot hold (2^32 - 1 pixels or more in a call, more than 2^32 - 1
  // edges, a scratch size that overflows) are refused here, with the number
  // that is too large. With RankMode::kSort it needs the CUDA runtime (the
  // sort's temporary size is asked of the current device).
  static Status create(const PlanShape& shape, Plan* plan);

  const PlanShape& shape() const { return shape_; }
  std::size_t scratch_bytes() const { return scratch_bytes_; }
  std::uint64_t pixels() const { return pixels_; }          // frames * rows * cols
  std::uint64_t tile_slots() const { return tile_slots_; }  // Lin 3D slots planned

  // For vhx's kernels.
  struct Sizes {
    std::size_t scan_temp = 0;
    std::size_t sort_temp = 0;
  };
  const Sizes& sizes() const { return sizes_; }

 private:
  PlanShape shape_;
  std::uint64_t pixels_ = 0;
  std::uint64_t tile_slots_ = 0;
  Sizes sizes_;
  std::size_t scratch_bytes_ = 0;
};

// Caller-owned device memory for one call: at least plan.scratch_bytes()
// bytes, any alignment. Nothing is kept in it between calls.
struct Scratch {
  void* data = nullptr;
  std::size_t bytes = 0;
};

// Graph expansion of every frame of `hints` into `out` (device memory, same
// shape; may be the same buffer; at most the plan's shape). `image`: nullptr
// or device memory. `outcome`: nullptr, or outcome_bytes(hints.frames) bytes
// of device or pinned host memory. Returns an error for bad arguments and
// launch failures, before or while queueing the work; what the data decide
// (enough edges?) is in the outcome once the stream has run the call.
Status graph_expand(const Plan& plan, Scratch scratch, ConstHintMapView hints,
                    const ImageView* image, HintMapView out, const GraphOptions& options,
                    Outcome* outcome, cudaStream_t stream);

// Tile-wise linear expansion: one thread block per tile (grid-stride over
// the tiles), the tile in shared memory, one launch per tile size.
Status linear_expand(const Plan& plan, Scratch scratch, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, Outcome* outcome, cudaStream_t stream);

// ---- the workspace: the easy path --------------------------------------------

// Device memory for the expansions, reused from call to call, with the
// outcome of its last graph call and of its last linear call in mapped
// pinned memory. One workspace per stream at a time; not thread-safe. It
// belongs to the device that was current when it first allocated.
class Workspace {
 public:
  Workspace();
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  // Allocates for calls of up to frames x rows x cols pixels, up to
  // `edge_capacity` graph edges per call (0: 2 x pixels, at least 65536) and
  // Lin 3D tilings of up to pixels / 16 tiles in all (8,16 needs pixels /
  // 51). Synchronous. A later call with a bigger frame grows the workspace
  // itself (outside stream capture; during capture it fails instead).
  Status reserve(int rows, int cols, int frames, std::uint64_t edge_capacity);
  std::uint64_t edge_capacity() const;
  std::size_t device_bytes() const;  // device memory held now
  // Pinned host memory held now for the host-pointer calls' staging (none
  // while their views are packed in pinned memory: PinnedHostMemory).
  std::size_t host_bytes() const;
  const Plan& plan() const;
  // The graph pipeline of this workspace's calls (GraphPipeline::kFused
  // unless set).
  void set_graph_pipeline(GraphPipeline pipeline);
  GraphPipeline graph_pipeline() const;

  // Ok, or the first failure recorded by the workspace's last graph call and
  // its last linear call (in that order), once the stream has completed
  // them: so in the chain graph_expand -> linear_expand, a graph overflow is
  // still reported after the linear call. Reads mapped memory: no
  // synchronisation, no copy.
  Status result() const;
  // Statistics of the last call, once the stream has completed it: one frame
  // (0-based) or, with frame = -1, the sum over all frames.
  ExpandStats stats(int frame = -1) const;
  // The outcomes themselves (in mapped pinned memory; empty before a call).
  const Outcome& graph_outcome() const;
  const Outcome& linear_outcome() const;

  struct Impl;
  Impl* impl() { return impl_.get(); }

 private:
  std::unique_ptr<Impl> impl_;
};

Status graph_expand(Workspace& ws, ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, cudaStream_t stream,
                    RankMode mode = RankMode::kKey);
Status linear_expand(Workspace& ws, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, cudaStream_t stream);

// ---- host-pointer conveniences -----------------------------------------------

// Copy to the GPU, expand, copy back, and wait for `stream` (nullptr: the
// workspace's own non-blocking stream, never the legacy default stream). A
// view packed in pinned memory (cudaHostAlloc, cudaHostRegister,
// vhx::PinnedHostMemory) is copied straight to or from the GPU; any other
// goes through the workspace's pinned staging buffers (one host copy more).
// The graph version grows the edge capacity and retries when the frames need
// more edges (up to options.max_edges). On error `out` is not written.
Status graph_expand_host(Workspace& ws, ConstHintMapView hints, const ImageView* image,
                         HintMapView out, const GraphOptions& options, ExpandStats* stats,
                         cudaStream_t stream = nullptr);
Status linear_expand_host(Workspace& ws, ConstHintMapView hints, HintMapView out,
                          const LinearOptions& options, ExpandStats* stats,
                          cudaStream_t stream = nullptr);

// The workspace that vhx::graph_expand / linear_expand(..., Backend::kCuda)
// use: one per host thread and device (the device current at the call),
// made at the first call and freed when the thread exits. nullptr where it
// cannot be made (no host memory). It hangs on a POSIX thread key, not a
// thread_local, whose first use can abort the process when memory runs out.
Workspace* thread_workspace() noexcept;

}  // namespace cuda
}  // namespace vhx
