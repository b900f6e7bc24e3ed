// CUDA tile-wise linear expansion (spec section 2), bit for bit equal to
// cpu/linear_expand.cpp: one thread block per tile, the tile in shared memory,
// rows then columns, twice; one launch per tile size, every frame of a batch
// in the same launch (grid.z).
#include <algorithm>
#include <vector>

#include "detail/expansion_math.h"
#include "detail/validate.h"
#include "kernels/workspace_impl.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

namespace {

struct TilePass {
  const char* src;
  std::size_t src_pitch, src_stride;
  char* dst;
  std::size_t dst_pitch, dst_stride;
  int rows, cols, tile;
  bool first;    // reads the input: sanitises it and counts its hints
  bool process;  // false: only copy (no tile sizes at all)
  bool extrapolate;
  bool border_tiles;
  bool in_shared;  // the tile lives in shared memory (else in place in dst)
  uint2* slots;    // this pass's per-tile counts: (hints before, pixels filled)
};

// interp() of the spec on one line, in place: walking left to right, every
// write goes behind the reading position, so each read sees the line as it
// was (the CPU reference keeps P and Q apart instead).
__device__ void interp_in_place(float* line, int step, int n, bool extrapolate) {
  int hints = 0;
  for (int x = 0; x < n; ++x) hints += line[x * step] > 0.f;
  if (hints < 2) return;
  int first = -1, prev = -1;
  float fprev = 0.f;
  for (int x = 0; x < n; ++x) {
    const float fx = line[x * step];
    if (!(fx > 0.f)) continue;
    if (first < 0) {
      first = x;
    } else {
      for (int y = prev + 1; y < x; ++y) line[y * step] = lerp_hint(fprev, fx, y - prev, x - prev);
    }
    prev = x;
    fprev = fx;
  }
  if (extrapolate) {
    const float f0 = line[first * step];
    for (int y = 0; y < first; ++y) line[y * step] = f0;
    for (int y = prev + 1; y < n; ++y) line[y * step] = fprev;
  }
}

__global__ void tile_pass(TilePass t) {
  extern __shared__ float smem[];
  __shared__ int counts[2];
  const int f = blockIdx.z;
  const int y0 = blockIdx.y * t.tile, x0 = blockIdx.x * t.tile;
  const int h = min(t.tile, t.rows - y0), w = min(t.tile, t.cols - x0);
  const bool whole = h == t.tile && w == t.tile;
  const bool process = t.process && (whole || t.border_tiles);
  uint2* slot =
      t.slots + (static_cast<std::size_t>(f) * gridDim.y + blockIdx.y) * gridDim.x + blockIdx.x;
  if (!process && !t.first) {  // later passes leave partial tiles as they are
    if (threadIdx.x == 0) *slot = make_uint2(0u, 0u);
    return;
  }

  char* dtile =
      t.dst + f * t.dst_stride + static_cast<std::size_t>(y0) * t.dst_pitch + x0 * sizeof(float);
  float* tile;
  int tp;  // the tile's pitch, in floats
  if (t.in_shared) {
    tile = smem;
    tp = w + 1;  // odd: a warp walking rows touches 32 different banks
  } else {
    tile = reinterpret_cast<float*>(dtile);
    tp = static_cast<int>(t.dst_pitch / sizeof(float));
  }
  if (threadIdx.x < 2) counts[threadIdx.x] = 0;
  __syncthreads();

  const char* stile =
      t.src + f * t.src_stride + static_cast<std::size_t>(y0) * t.src_pitch + x0 * sizeof(float);
  // Each thread issues all its loads of a batch before any store: the tile
  // may alias the source (in place, in global memory), so the compiler would
  // otherwise wait out a memory latency per element.
  constexpr int kBatch = 8;
  const int n = h * w;
  int before = 0;
  for (int base = threadIdx.x; base < n; base += kBatch * static_cast<int>(blockDim.x)) {
    float vals[kBatch];
#pragma unroll
    for (int k = 0; k < kBatch; ++k) {
      const int i = base + k * static_cast<int>(blockDim.x);
      vals[k] = 0.f;
      if (i < n) {
        const int u = i / w, v = i - u * w;
        vals[k] =
            reinterpret_cast<const float*>(stile + static_cast<std::size_t>(u) * t.src_pitch)[v];
      }
    }
#pragma unroll
    for (int k = 0; k < kBatch; ++k) {
      const int i = base + k * static_cast<int>(blockDim.x);
      if (i < n) {
        const int u = i / w, v = i - u * w;
        const float val = t.first ? sanitize(vals[k]) : vals[k];
        tile[u * tp + v] = val;
        before += val > 0.f;
      }
    }
  }
  atomicAdd(&counts[0], before);
  __syncthreads();
  const int hints_before = counts[0];

  if (process && hints_before >= 3) {
    // dense(dense(P)): the second dense() sees at least as many hints.
    for (int rep = 0; rep < 2; ++rep) {
      for (int u = threadIdx.x; u < h; u += blockDim.x)
        interp_in_place(tile + u * tp, 1, w, t.extrapolate);
      __syncthreads();
      for (int v = threadIdx.x; v < w; v += blockDim.x)
        interp_in_place(tile + v, tp, h, t.extrapolate);
      __syncthreads();
    }
  }

  int after = 0;
  for (int i = threadIdx.x; i < h * w; i += blockDim.x) {
    const int u = i / w, v = i - (i / w) * w;
    const float val = tile[u * tp + v];
    after += val > 0.f;
    if (t.in_shared)
      reinterpret_cast<float*>(dtile + static_cast<std::size_t>(u) * t.dst_pitch)[v] = val;
  }
  atomicAdd(&counts[1], after);
  __syncthreads();
  // Every block writes its own slot: no atomics, no zeroing between calls.
  if (threadIdx.x == 0) {
    *slot = make_uint2(static_cast<unsigned>(hints_before),
                       static_cast<unsigned>(counts[1] - hints_before));
  }
}

}  // namespace
}  // namespace detail

namespace cuda {

Status linear_expand(Workspace& ws, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, cudaStream_t stream) {
  Status s = detail::check_linear_call(hints, out, options);
  if (!s.ok()) return s;
  Workspace::Impl& w = *ws.impl();
  s = w.bind_device();
  if (!s.ok()) return s;
  std::vector<int> tiles = options.tiles;
  const bool copy_only = tiles.empty();
  if (copy_only) tiles.push_back(32);
  // One (hints before, pixels filled) slot per tile and pass.
  std::size_t nslots = 0;
  for (int tile : tiles) {
    nslots += static_cast<std::size_t>((hints.rows + tile - 1) / tile) *
              ((hints.cols + tile - 1) / tile) * hints.frames;
  }
  if (w.slots.bytes() < nslots * sizeof(uint2)) {
    cudaStreamCaptureStatus cs = cudaStreamCaptureStatusNone;
    VHX_CUDA_TRY(cudaStreamIsCapturing(stream, &cs));
    if (cs != cudaStreamCaptureStatusNone) {
      return Status(Code::kCapacityExceeded,
                    "the workspace's Lin 3D statistics are smaller than this call needs; run the "
                    "same call once before capturing a graph");
    }
    s = w.slots.ensure(nslots * sizeof(uint2), "slots");
    if (!s.ok()) return s;
  }
  w.graph_call = false;
  w.last_frames = hints.frames;
  w.last_linear.rows = hints.rows;
  w.last_linear.cols = hints.cols;
  w.last_linear.frames = hints.frames;
  w.last_linear.tiles = (hints.rows > 0 && hints.cols > 0) ? tiles : std::vector<int>{};
  uint2* slot = w.slots.as<uint2>();
  if (hints.rows > 0 && hints.cols > 0) {
    for (std::size_t k = 0; k < tiles.size(); ++k) {
      detail::TilePass t;
      t.first = k == 0;
      t.src = reinterpret_cast<const char*>(t.first ? hints.data : out.data);
      t.src_pitch = t.first ? hints.pitch : out.pitch;
      t.src_stride = t.first ? hints.stride() : out.stride();
      t.dst = reinterpret_cast<char*>(out.data);
      t.dst_pitch = out.pitch;
      t.dst_stride = out.stride();
      t.rows = hints.rows;
      t.cols = hints.cols;
      t.tile = tiles[k];  // as given: a tile larger than the map is a partial tile
      t.process = !copy_only;
      t.extrapolate = options.extrapolate;
      t.border_tiles = options.border_tiles;
      t.slots = slot;
      // The largest tile that actually occurs, with the padded pitch.
      const int th = std::min(t.tile, hints.rows), tw = std::min(t.tile, hints.cols);
      const int span = std::max(th, tw);
      const std::size_t smem = static_cast<std::size_t>(th) * (tw + 1) * sizeof(float);
      t.in_shared = smem <= w.smem_optin;
      if (t.in_shared && smem > 48 * 1024) {
        VHX_CUDA_TRY(cudaFuncSetAttribute(detail::tile_pass,
                                          cudaFuncAttributeMaxDynamicSharedMemorySize,
                                          static_cast<int>(smem)));
      }
      const dim3 grid((hints.cols + t.tile - 1) / t.tile, (hints.rows + t.tile - 1) / t.tile,
                      hints.frames);
      if (grid.y > 65535u || grid.z > 65535u) {
        return Status(Code::kInvalidArgument,
                      "linear_expand: too many tiles or frames for one launch (tile " +
                          std::to_string(t.tile) + ")");
      }
      const int threads = std::min(256, std::max(32, ((span + 31) / 32) * 32));
      detail::tile_pass<<<grid, threads, t.in_shared ? smem : 0, stream>>>(t);
      VHX_CUDA_LAUNCHED("tile_pass");
      slot += static_cast<std::size_t>(grid.x) * grid.y * grid.z;
    }
  }
  return Status::Ok();
}

}  // namespace cuda
}  // namespace vhx
