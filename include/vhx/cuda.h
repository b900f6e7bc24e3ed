// vhx CUDA backend: both expansions on device memory, ordered on the caller's
// stream, bit for bit equal to the CPU reference.
//
//   vhx::cuda::Workspace ws;
//   ws.reserve(rows, cols, /*frames=*/1, /*edge_capacity=*/1 << 20);  // allocates, once
//   vhx::cuda::graph_expand(ws, d_hints, &d_image, d_out, options, stream);
//   ...                                   // more work on the stream
//   cudaStreamSynchronize(stream);        // or an event: the caller decides
//   if (!ws.result().ok()) ...            // e.g. more edges needed: ws.result().needed()
//   vhx::ExpandStats st = ws.stats();
//
// A call allocates nothing and never synchronises (RankMode::kSort excepted,
// see there), so it can be captured in a CUDA graph once the workspace is
// reserved. Pointers in the views are device pointers; pitches in bytes. A
// view with frames > 1 is a batch: every frame is expanded in the same
// launches.
#pragma once

#include <cuda_runtime_api.h>

#include <cstdint>
#include <memory>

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
  // from the workspace) and takes each pixel's atomic minimum of the sorted
  // position. The sort needs the edge count on the host, so this mode
  // synchronises the stream once per call. Same output as kKey.
  kSort,
};

// Device memory for the expansions, reused from call to call. One workspace
// per stream; not thread-safe. It belongs to the device that was current
// when it first allocated.
class Workspace {
 public:
  Workspace();
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  // Allocates for calls of up to frames x rows x cols pixels and up to
  // `edge_capacity` graph edges per call (all frames together), and for Lin 3D
  // tilings of up to pixels / 16 tiles in all (8,16 needs pixels / 51; a
  // finer tiling allocates on its first call). Synchronous.
  // A later call with a bigger frame grows the workspace itself (outside
  // stream capture; during capture it fails instead). Edges cannot grow
  // inside a call: a call that needs more fails, after the fact, through
  // result().
  Status reserve(int rows, int cols, int frames, std::uint64_t edge_capacity);
  std::uint64_t edge_capacity() const;
  std::size_t device_bytes() const;  // device memory held now

  // The outcome of the last call, once the stream has completed it: Ok, or
  // kCapacityExceeded with needed() = the edges the call needed (more than
  // the edge capacity, or than GraphOptions::max_edges); then the output was
  // not written.
  Status result() const;
  // Statistics of the last call, once the stream has completed it: one frame
  // (0-based) or, with frame = -1, the sum over all frames.
  ExpandStats stats(int frame = -1) const;

  struct Impl;
  Impl* impl() { return impl_.get(); }

 private:
  std::unique_ptr<Impl> impl_;
};

// Graph expansion of every frame of `hints` into `out` (device memory, same
// shape; may be the same buffer). `image`: nullptr, or device memory.
// Returns an error for bad arguments and launch failures; the data-dependent
// outcome (enough edges?) comes from ws.result() after the stream completes.
Status graph_expand(Workspace& ws, ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, cudaStream_t stream,
                    RankMode mode = RankMode::kKey);

// Tile-wise linear expansion: one thread block per tile, the tile in shared
// memory, one launch per tile size.
Status linear_expand(Workspace& ws, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, cudaStream_t stream);

// Host-pointer conveniences: copy to the GPU, expand, copy back, wait. The
// graph version grows the workspace's edge capacity and retries when a frame
// needs more edges (up to options.max_edges).
Status graph_expand_host(Workspace& ws, ConstHintMapView hints, const ImageView* image,
                         HintMapView out, const GraphOptions& options, ExpandStats* stats,
                         cudaStream_t stream = nullptr);
Status linear_expand_host(Workspace& ws, ConstHintMapView hints, HintMapView out,
                          const LinearOptions& options, ExpandStats* stats,
                          cudaStream_t stream = nullptr);

}  // namespace cuda
}  // namespace vhx
