// vhx: graph expansion ("3D G exp") of sparse disparity hints.
//
// Semantics: ../shared/spec/EXPANSION.md section 1 (docs/EXPANSION.md in this
// repository summarises it). Nodes are the hint pixels in row-major order; an
// edge joins two non-adjacent nodes within `radius` in (row, col, disparity)
// space whose colours pass the cosine gate; edges are drawn as digital lines,
// shortest first, into pixels that are still empty.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "vhx/backend.h"
#include "vhx/stats.h"
#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {

enum class EdgeOrder {
  kLength3d,  // rank by (s, i, j): s = dr^2 + dc^2 + dd^2 (the paper's text; default)
  kLength2d,  // rank by (q, i, j): q = dr^2 + dc^2 (the paper's listed code)
};

struct GraphOptions {
  float radius = 8.f;  // R: finite, > 0 and <= 65535
  float tau = 0.9f;    // colour gate cos(a, b) >= tau; <= 0 disables it; > 1 is an error
  EdgeOrder order = EdgeOrder::kLength3d;
  // The most edges a call may hold. A frame that needs more fails with
  // kCapacityExceeded and Status::needed() = the number it needs; nothing is
  // truncated. At most 2^32 - 1.
  std::uint64_t max_edges = std::uint64_t{1} << 26;
};

// Expands `hints` into `out` (same rows, cols and frames). `image` is the left
// image for the colour gate, or nullptr for none. `out` may be the same
// buffer as `hints` (in place) but must not partly overlap it. On error
// nothing is written. `stats`, when given, receives totals over all frames.
//
// Backend::kCuda takes host pointers here and copies them to the GPU and back;
// vhx/cuda.h has the device-pointer, stream-ordered API.
Status graph_expand(ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, ExpandStats* stats = nullptr,
                    Backend backend = Backend::kCpu);

namespace detail {
struct CpuGraphScratch;
}

// The host buffers of the CPU graph expansion (nodes, edges, sort and
// drawing arrays), kept from call to call. A pipeline that expands frame
// after frame on the CPU passes one workspace to every call: once its
// buffers have grown to the largest frame, a call allocates almost nothing
// (the k-d tree's own small arrays) and touches no fresh pages. Results
// are identical to the plain call's. Used by one call at a time; movable;
// default construction allocates nothing and cannot fail.
class CpuWorkspace {
 public:
  CpuWorkspace() noexcept;
  ~CpuWorkspace();
  CpuWorkspace(CpuWorkspace&&) noexcept;
  CpuWorkspace& operator=(CpuWorkspace&&) noexcept;
  CpuWorkspace(const CpuWorkspace&) = delete;
  CpuWorkspace& operator=(const CpuWorkspace&) = delete;

  std::size_t bytes() const noexcept;  // host memory held
  void release() noexcept;             // frees it all (the next call grows it again)

 private:
  friend Status graph_expand(CpuWorkspace& ws, ConstHintMapView hints, const ImageView* image,
                             HintMapView out, const GraphOptions& options, ExpandStats* stats);
  std::unique_ptr<detail::CpuGraphScratch> scratch_;
};

// The workspace that graph_expand(..., Backend::kCpu) uses: one per host
// thread, empty until the thread's first plain call and freed when the
// thread exits (the main thread's with the process). After each plain
// call it keeps its buffers only while they hold at most
// kThreadCpuWorkspaceKeep bytes (larger frames free theirs at the call's
// end, as before), so a loop over frames of one size allocates nothing
// after its first call. Without it, glibc handed the buffers back and the
// next call faulted them in again: KITTI 1% LiDAR at R = 20 took 10.8 ms a
// plain call against 6.0 ms with a workspace on the build VM
// (bench/README.md, twenty-sixth session). release() frees it sooner;
// passing it to graph_expand(ws, ...) is allowed (the same thread only).
// nullptr where it cannot be made (no memory): the plain call then uses a
// workspace of its own, as before. (It hangs on a POSIX thread key, not a
// thread_local, whose first use can abort the process when memory runs out.)
CpuWorkspace* thread_cpu_workspace() noexcept;
inline constexpr std::size_t kThreadCpuWorkspaceKeep = std::size_t{64} << 20;  // 64 MiB

// graph_expand on the CPU with the buffers of `ws`. Same arguments, errors
// and results as graph_expand(..., Backend::kCpu); on error nothing is
// written to `out` (the workspace keeps what it held).
Status graph_expand(CpuWorkspace& ws, ConstHintMapView hints, const ImageView* image,
                    HintMapView out, const GraphOptions& options, ExpandStats* stats = nullptr);

// One edge of the radius graph.
struct GraphEdge {
  std::uint32_t i = 0;  // first node (row-major number), i < j
  std::uint32_t j = 0;
  std::uint32_t q = 0;  // dr*dr + dc*dc
  float s = 0.f;        // float(q) + dd*dd, rounded as the spec says
};

// The edges of frame 0 of `hints`, in rank order (the order in which
// graph_expand draws them). CPU only; for inspection, tests and tools.
Status graph_edges(ConstHintMapView hints, const ImageView* image, const GraphOptions& options,
                   std::vector<GraphEdge>* edges);

}  // namespace vhx
