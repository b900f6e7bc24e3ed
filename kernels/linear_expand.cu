// CUDA tile-wise linear expansion (spec section 2), bit for bit equal to
// cpu/linear_expand.cpp: one thread block per tile (grid-stride over the
// tiles, so no grid limit caps the map or the batch), the tile in shared
// memory, rows then columns, twice; one launch per tile size, every frame of
// a batch in the same launch. Each block writes its tile's counts to a slot
// of its own; a reduction per frame turns them into the call's outcome.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <vector>

#include "detail/expansion_math.h"
#include "detail/validate.h"
#include "kernels/cuda_util.h"
#include "kernels/linear_kernels.h"
#include "kernels/scratch.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

Status write_empty_outcome(cuda::Outcome* oc, int frames, int kind, std::uint64_t capacity,
                           std::uint64_t max_edges, cudaStream_t stream);

namespace {

// A pass's source and destination stacks: the source is the input for the
// first pass, the output (in place) for the later ones.
struct Maps {
  const char* src;
  std::size_t src_pitch, src_stride;
  char* dst;
  std::size_t dst_pitch, dst_stride;
  int rows, cols;
  __device__ const char* src_at(unsigned f, int y, int x) const {
    return src + f * src_stride + static_cast<std::size_t>(y) * src_pitch +
           static_cast<std::size_t>(x) * sizeof(float);
  }
  __device__ char* dst_at(unsigned f, int y, int x) const {
    return dst + f * dst_stride + static_cast<std::size_t>(y) * dst_pitch +
           static_cast<std::size_t>(x) * sizeof(float);
  }
};

Maps maps_of(ConstHintMapView hints, HintMapView out, bool from_input) {
  Maps m;
  m.src = reinterpret_cast<const char*>(from_input ? hints.data : out.data);
  m.src_pitch = from_input ? hints.pitch : out.pitch;
  m.src_stride = from_input ? hints.stride() : out.stride();
  m.dst = reinterpret_cast<char*>(out.data);
  m.dst_pitch = out.pitch;
  m.dst_stride = out.stride();
  m.rows = hints.rows;
  m.cols = hints.cols;
  return m;
}

// Tiles of size t along n pixels (the last one may be partial).
unsigned tiles_along(int n, int t) {
  return static_cast<unsigned>((static_cast<long long>(n) + t - 1) / t);
}

struct TilePass {
  Maps m;
  int tile;
  unsigned tiles_x, tiles_y;
  unsigned long long tiles;  // tiles_x * tiles_y * frames
  bool first;                // reads the input: sanitises it and counts its hints
  bool process;              // false: only copy (no tile sizes at all)
  bool extrapolate;
  bool border_tiles;
  bool in_shared;  // the tile lives in shared memory (else in place in dst)
  uint2* slots;    // this pass's per-tile counts: (hints before, pixels filled)
};

// interp() of the spec on one line, in place: walking left to right, every
// write goes behind the reading position, so each read sees the line as it
// was (the CPU reference keeps P and Q apart instead).
__device__ void interp_in_place(float* line, long long step, int n, bool extrapolate) {
  int hints = 0;
  for (int x = 0; x < n && hints < 2; ++x) hints += line[x * step] > 0.f;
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
  __shared__ unsigned counts[2];
  for (unsigned long long b = blockIdx.x; b < t.tiles; b += gridDim.x) {
    const unsigned bx = static_cast<unsigned>(b % t.tiles_x);
    const unsigned long long fy = b / t.tiles_x;
    const unsigned by = static_cast<unsigned>(fy % t.tiles_y);
    const unsigned f = static_cast<unsigned>(fy / t.tiles_y);
    const int y0 = static_cast<int>(by) * t.tile, x0 = static_cast<int>(bx) * t.tile;
    const int h = min(t.tile, t.m.rows - y0), w = min(t.tile, t.m.cols - x0);
    const bool whole = h == t.tile && w == t.tile;
    const bool process = t.process && (whole || t.border_tiles);
    uint2* slot = t.slots + b;
    if (!process && !t.first) {  // later passes leave partial tiles as they are
      if (threadIdx.x == 0) *slot = make_uint2(0u, 0u);
      continue;
    }

    char* dtile = t.m.dst_at(f, y0, x0);
    float* tile;
    long long tp;  // the tile's pitch, in floats
    if (t.in_shared) {
      tile = smem;
      tp = w + 1;  // odd: a warp walking rows touches 32 different banks
    } else {
      tile = reinterpret_cast<float*>(dtile);
      tp = static_cast<long long>(t.m.dst_pitch / sizeof(float));
    }
    if (threadIdx.x < 2) counts[threadIdx.x] = 0;
    __syncthreads();

    const char* stile = t.m.src_at(f, y0, x0);
    // Each thread issues all its loads of a batch before any store: the tile
    // may alias the source (in place, in global memory), so the compiler would
    // otherwise wait out a memory latency per element.
    constexpr int kBatch = 8;
    const long long n = static_cast<long long>(h) * w;
    const long long nt = static_cast<long long>(blockDim.x);
    unsigned before = 0;
    for (long long base = threadIdx.x; base < n; base += kBatch * nt) {
      float vals[kBatch];
#pragma unroll
      for (int k = 0; k < kBatch; ++k) {
        const long long i = base + k * nt;
        vals[k] = 0.f;
        if (i < n) {
          const long long u = i / w, v = i - u * w;
          vals[k] = reinterpret_cast<const float*>(stile +
                                                   static_cast<std::size_t>(u) * t.m.src_pitch)[v];
        }
      }
#pragma unroll
      for (int k = 0; k < kBatch; ++k) {
        const long long i = base + k * nt;
        if (i < n) {
          const long long u = i / w, v = i - u * w;
          const float val = t.first ? sanitize(vals[k]) : vals[k];
          tile[u * tp + v] = val;
          before += val > 0.f;
        }
      }
    }
    atomicAdd(&counts[0], before);
    __syncthreads();
    const unsigned hints_before = counts[0];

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

    unsigned after = 0;
    for (long long i = threadIdx.x; i < n; i += nt) {
      const long long u = i / w, v = i - u * w;
      const float val = tile[u * tp + v];
      after += val > 0.f;
      if (t.in_shared)
        reinterpret_cast<float*>(dtile + static_cast<std::size_t>(u) * t.m.dst_pitch)[v] = val;
    }
    atomicAdd(&counts[1], after);
    __syncthreads();
    // Every block writes its own slot: no atomics, no zeroing between calls.
    if (threadIdx.x == 0) *slot = make_uint2(hints_before, counts[1] - hints_before);
    __syncthreads();  // counts and the shared tile are reused by the next tile
  }
}

// Several passes in one launch, when each tile size divides the next
// (s_0 | s_1 | ... | s_{K-1}): one block per tile of the last (outermost)
// size, which holds its region in shared memory and runs every pass on the
// tiles of that pass inside it, innermost first. A tile of pass k lies in
// exactly one outer tile and reads only itself, so the result is the
// pass-by-pass result; each tile still writes its own slot.
constexpr int kMaxFused = 8;
constexpr int kMaxInner = 256;  // tiles of one pass inside one outer tile
struct FusedPasses {
  Maps m;
  int passes;
  int tile[kMaxFused];
  unsigned recip[kMaxFused];  // small_recip(tile[k]), for fused_small
  unsigned tiles_x[kMaxFused], tiles_y[kMaxFused];
  unsigned long long slot0[kMaxFused];  // the pass's first slot in `slots`
  unsigned long long tiles;             // outer tiles * frames
  bool extrapolate, border_tiles;
  int vec;  // fused_warp: src's and dst's rows (and frames) are aligned to vec floats (4, 2 or 1)
  uint2* slots;
  // fused_small on one frame: the kernel also totals the call into tally
  // (the scratch outcome, zeroed before it), its last block writing the
  // header, and copies the outcome to publish when that is not null; no
  // reduction launch, no copy.
  cuda::Outcome* tally;
  cuda::Outcome* publish;
};

// The hints of each tile of one pass in the shared region, a row per task.
__device__ void count_tiles(const float* region, long long tp, int H, int W, int s, int nx,
                            int ntiles, unsigned* cnt) {
  for (int i = threadIdx.x; i < ntiles; i += blockDim.x) cnt[i] = 0;
  __syncthreads();
  for (int i = threadIdx.x; i < ntiles * s; i += blockDim.x) {
    const int ti = i / s, u = i - ti * s;
    const int ty0 = (ti / nx) * s, tx0 = (ti % nx) * s;
    const int h = min(s, H - ty0), w = min(s, W - tx0);
    if (u >= h) continue;
    const float* row = region + (ty0 + u) * tp + tx0;
    unsigned c = 0;
    for (int v = 0; v < w; ++v) c += row[v] > 0.f;
    if (c > 0) atomicAdd(&cnt[ti], c);
  }
  __syncthreads();
}

// Outer tile b of `tiles` (otx x oty a frame, frame-major): its column bx,
// row by and frame f. In 32 bits where the call's tiles fit (a 64-bit
// division is a long software routine, and every thread runs it).
__device__ __forceinline__ void outer_tile_place(unsigned long long b, unsigned long long tiles,
                                                 unsigned otx, unsigned oty, unsigned* bx,
                                                 unsigned* by, unsigned* f) {
  if (tiles <= 0xffffffffull) {
    const unsigned bb = static_cast<unsigned>(b), fy = bb / otx;
    *bx = bb - fy * otx;
    *f = fy / oty;
    *by = fy - *f * oty;
  } else {
    const unsigned long long fy = b / otx;
    *bx = static_cast<unsigned>(b % otx);
    *by = static_cast<unsigned>(fy % oty);
    *f = static_cast<unsigned>(fy / oty);
  }
}

__global__ void fused_passes(FusedPasses t) {
  extern __shared__ float smem[];
  __shared__ unsigned cnt[kMaxInner], before[kMaxInner];
  const int K = t.passes;
  const int S = t.tile[K - 1];
  const unsigned otx = t.tiles_x[K - 1], oty = t.tiles_y[K - 1];
  for (unsigned long long b = blockIdx.x; b < t.tiles; b += gridDim.x) {
    unsigned bx, by, f;
    outer_tile_place(b, t.tiles, otx, oty, &bx, &by, &f);
    const int y0 = static_cast<int>(by) * S, x0 = static_cast<int>(bx) * S;
    const int H = min(S, t.m.rows - y0), W = min(S, t.m.cols - x0);
    const long long tp = W + 1;  // odd pitch: rows and columns spread over the banks
    const int n = H * W;
    const char* stile = t.m.src_at(f, y0, x0);
    for (int i = threadIdx.x; i < n; i += blockDim.x) {
      const int u = i / W, v = i - u * W;
      smem[u * tp + v] = sanitize(
          reinterpret_cast<const float*>(stile + static_cast<std::size_t>(u) * t.m.src_pitch)[v]);
    }
    __syncthreads();
    for (int k = 0; k < K; ++k) {
      const int s = t.tile[k];
      const int nx = (W - 1) / s + 1, ny = (H - 1) / s + 1, ntiles = nx * ny;
      count_tiles(smem, tp, H, W, s, nx, ntiles, cnt);
      for (int i = threadIdx.x; i < ntiles; i += blockDim.x) before[i] = cnt[i];
      __syncthreads();
      for (int rep = 0; rep < 2; ++rep) {
        for (int dir = 0; dir < 2; ++dir) {  // rows, then columns
          for (int i = threadIdx.x; i < ntiles * s; i += blockDim.x) {
            const int ti = i / s, u = i - ti * s;
            const int ty0 = (ti / nx) * s, tx0 = (ti % nx) * s;
            const int h = min(s, H - ty0), w = min(s, W - tx0);
            const bool process = (t.border_tiles || (h == s && w == s)) && before[ti] >= 3;
            if (!process) continue;
            if (dir == 0) {
              if (u < h) interp_in_place(smem + (ty0 + u) * tp + tx0, 1, w, t.extrapolate);
            } else {
              if (u < w) interp_in_place(smem + ty0 * tp + tx0 + u, tp, h, t.extrapolate);
            }
          }
          __syncthreads();
        }
      }
      count_tiles(smem, tp, H, W, s, nx, ntiles, cnt);
      for (int i = threadIdx.x; i < ntiles; i += blockDim.x) {
        const int ty0 = (i / nx) * s, tx0 = (i % nx) * s;
        const int h = min(s, H - ty0), w = min(s, W - tx0);
        const bool processed = t.border_tiles || (h == s && w == s);
        const unsigned gy = static_cast<unsigned>((y0 + ty0) / s);
        const unsigned gx = static_cast<unsigned>((x0 + tx0) / s);
        uint2* slot = t.slots + t.slot0[k] +
                      (static_cast<unsigned long long>(f) * t.tiles_y[k] + gy) * t.tiles_x[k] + gx;
        // As tile_pass writes them: pass 0 counts every tile's hints, later
        // passes leave the tiles they do not process at (0, 0).
        *slot =
            (k == 0 || processed) ? make_uint2(before[i], cnt[i] - before[i]) : make_uint2(0u, 0u);
      }
      __syncthreads();  // `before` and `cnt` are reused by the next pass
    }
    char* dtile = t.m.dst_at(f, y0, x0);
    for (int i = threadIdx.x; i < n; i += blockDim.x) {
      const int u = i / W, v = i - u * W;
      reinterpret_cast<float*>(dtile + static_cast<std::size_t>(u) * t.m.dst_pitch)[v] =
          smem[u * tp + v];
    }
    __syncthreads();  // the region is reused by the next outer tile
  }
}

// The fused passes when the outermost tile is at most 32 x 32 (the default
// tiling, {8, 16}, among them): a thread per pixel of the outer tile, its
// value in a register. A line of a tile is at most 32 pixels, so its hints
// are one 32-bit mask (built with shared-memory atomicOr); each pixel finds
// its line's previous and next hint from the mask and interpolates from
// them in one step, instead of a thread walking the line. The values are
// those of interp_in_place (the same lerp_hint of the same two hints; a
// write never lands on a hint, and every read sees the line before the
// step), so CPU = CUDA holds as for fused_passes. A pass whose inner tiles
// all have fewer than 3 hints skips its interpolation (it would change
// nothing), which is most passes of sparse hints.
constexpr int kSmallOuter = 32;
constexpr int kSmallPitch = kSmallOuter + 1;

// A segment's bits: the len bits from bit a of m (len <= 32).
__device__ __forceinline__ unsigned segment_bits(unsigned m, int a, int len) {
  const unsigned lo = m >> a;
  return len >= 32 ? lo : (lo & ((1u << len) - 1u));
}

// The new value of a non-hint pixel at position p of a line segment whose
// hints are seg (at least 2), read from `line` (stride step), or `v` when
// interp() leaves it.
__device__ __forceinline__ float interp_at(unsigned seg, int p, const float* line, int step,
                                           bool extrapolate, float v) {
  const unsigned below = seg & ((1u << p) - 1u);
  const unsigned above = p >= 31 ? 0u : seg & ~((2u << p) - 1u);
  if (below != 0u && above != 0u) {
    const int prev = 31 - __clz(below), next = __ffs(above) - 1;
    return lerp_hint(line[prev * step], line[next * step], p - prev, next - prev);
  }
  if (!extrapolate) return v;
  if (above != 0u) return line[(__ffs(seg) - 1) * step];  // before the first hint
  return line[(31 - __clz(seg)) * step];                  // after the last
}

// cnt[ti] += 1 for every thread of the block with hint set (ti: its inner
// tile), one shared atomic per tile a warp touches.
__device__ __forceinline__ void count_hints(bool hint, int ti, unsigned* cnt) {
  if (__ballot_sync(0xffffffffu, hint) == 0u) return;  // most warps of sparse hints
  const unsigned peers = __match_any_sync(0xffffffffu, hint ? ti : -1);
  const unsigned lane = threadIdx.x & 31u;
  if (hint && (__ffs(peers) - 1) == static_cast<int>(lane)) atomicAdd(&cnt[ti], __popc(peers));
}

// The end of a one-frame fused_small call, by every thread of each block
// (tally: t.tally's frame 0, zeroed before the launch): the block adds its
// tiles' hints and filled pixels to the frame's counts; the last block to
// finish (a ticket in the frame's reserved word) writes the header and the
// copy, as reduce_slots and publish_outcome would.
__device__ void tally_frame(const FusedPasses& t, unsigned long long nodes,
                            unsigned long long filled) {
  __shared__ bool last;
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(t.tally + 1);
  if (threadIdx.x == 0) {
    if (nodes != 0) atomicAdd(reinterpret_cast<unsigned long long*>(&fo->stats.nodes), nodes);
    if (filled != 0) atomicAdd(reinterpret_cast<unsigned long long*>(&fo->stats.filled), filled);
    __threadfence();  // the counts before the ticket
    last = atomicAdd(&fo->reserved, 1u) == gridDim.x - 1;
  }
  __syncthreads();
  if (!last) return;
  __threadfence();
  if (threadIdx.x == 0) {
    cuda::Outcome h{};
    h.frames = 1u;
    h.kind = 2;
    h.total.nodes = __ldcg(reinterpret_cast<const unsigned long long*>(&fo->stats.nodes));
    h.total.filled = __ldcg(reinterpret_cast<const unsigned long long*>(&fo->stats.filled));
    *t.tally = h;
    fo->reserved = 0u;
    __threadfence();
  }
  __syncthreads();
  if (t.publish != nullptr) copy_outcome(t.tally, t.publish, 1);
}

__global__ void __launch_bounds__(1024) fused_small(FusedPasses t) {
  __shared__ float tile[kSmallOuter * kSmallPitch];
  __shared__ unsigned mask[kSmallOuter];
  __shared__ unsigned cnt[kMaxInner];
  __shared__ unsigned long long sums[2];  // with t.tally: the block's hints and filled pixels
  if (threadIdx.x == 0) {
    sums[0] = 0;
    sums[1] = 0;
  }  // the first barrier of the tile loop orders these
  const int K = t.passes;
  const int S = t.tile[K - 1];
  const unsigned otx = t.tiles_x[K - 1], oty = t.tiles_y[K - 1];
  const int u = static_cast<int>(threadIdx.x) / S, v = static_cast<int>(threadIdx.x) % S;
  for (unsigned long long b = blockIdx.x; b < t.tiles; b += gridDim.x) {
    unsigned bx, by, f;
    outer_tile_place(b, t.tiles, otx, oty, &bx, &by, &f);
    const int y0 = static_cast<int>(by) * S, x0 = static_cast<int>(bx) * S;
    const int H = min(S, t.m.rows - y0), W = min(S, t.m.cols - x0);
    const bool active = u < H && v < W;  // threads past the tile only join the barriers
    float val = 0.f;
    if (active) {
      val = sanitize(reinterpret_cast<const float*>(t.m.src_at(f, y0 + u, x0))[v]);
      tile[u * kSmallPitch + v] = val;
    }
    for (int k = 0; k < K; ++k) {
      const int s = t.tile[k];
      // Offsets in the outer tile (below 64) over s <= 32: multiplications.
      const unsigned rc = t.recip[k];
      const int nx = small_quotient(W - 1, rc) + 1, ntiles = nx * (small_quotient(H - 1, rc) + 1);
      const int tu = small_quotient(u, rc), tv = small_quotient(v, rc);
      const int ty0 = tu * s, tx0 = tv * s;
      const int ti = active ? tu * nx + tv : 0;
      const int h = min(s, H - ty0), w = min(s, W - tx0);
      const bool processed = t.border_tiles || (h == s && w == s);
      for (int i = static_cast<int>(threadIdx.x); i < ntiles; i += static_cast<int>(blockDim.x))
        cnt[i] = 0;
      __syncthreads();
      count_hints(active && val > 0.f, ti, cnt);
      __syncthreads();
      const unsigned before = active ? cnt[ti] : 0u;
      const bool run = active && processed && before >= 3;
      // A pass that interpolates no inner tile of this block changes
      // nothing: its counts after are those before (no recount).
      const bool any_run = __syncthreads_or(run) != 0;
      if (any_run) {
        for (int step = 0; step < 4; ++step) {  // rows, columns, rows, columns
          const bool rows = (step & 1) == 0;
          if (threadIdx.x < static_cast<unsigned>(kSmallOuter)) mask[threadIdx.x] = 0u;
          __syncthreads();
          if (active && val > 0.f) atomicOr(&mask[rows ? u : v], 1u << (rows ? v : u));
          __syncthreads();
          float nv = val;
          if (run && !(val > 0.f)) {
            const unsigned seg =
                rows ? segment_bits(mask[u], tx0, w) : segment_bits(mask[v], ty0, h);
            if (__popc(seg) >= 2) {
              nv = rows ? interp_at(seg, v - tx0, tile + u * kSmallPitch + tx0, 1, t.extrapolate,
                                    val)
                        : interp_at(seg, u - ty0, tile + ty0 * kSmallPitch + v, kSmallPitch,
                                    t.extrapolate, val);
            }
          }
          __syncthreads();  // every read of this step is done
          if (active) {
            val = nv;
            tile[u * kSmallPitch + v] = val;
          }
        }
        for (int i = static_cast<int>(threadIdx.x); i < ntiles; i += static_cast<int>(blockDim.x))
          cnt[i] = 0;
        __syncthreads();
        count_hints(active && val > 0.f, ti, cnt);
        __syncthreads();
      }
      if (active && u == ty0 && v == tx0) {  // the inner tile's first pixel writes its slot
        // As fused_passes writes them.
        const uint2 sv =
            (k == 0 || processed) ? make_uint2(before, cnt[ti] - before) : make_uint2(0u, 0u);
        if (t.tally != nullptr) {  // one frame: the block's sums, no slots
          if (k == 0 && sv.x != 0u) atomicAdd(&sums[0], static_cast<unsigned long long>(sv.x));
          if (sv.y != 0u) atomicAdd(&sums[1], static_cast<unsigned long long>(sv.y));
        } else {
          const unsigned gy = static_cast<unsigned>((y0 + ty0) / s);
          const unsigned gx = static_cast<unsigned>((x0 + tx0) / s);
          t.slots[t.slot0[k] +
                  (static_cast<unsigned long long>(f) * t.tiles_y[k] + gy) * t.tiles_x[k] + gx] =
              sv;
        }
      }
      __syncthreads();  // cnt is reused by the next pass
    }
    if (active) reinterpret_cast<float*>(t.m.dst_at(f, y0 + u, x0))[v] = val;
  }
  if (t.tally != nullptr) tally_frame(t, sums[0], sums[1]);  // after the last pass's barrier
}

// The fused passes of a call of many tiles with a tiling of 8- and 16-pixel
// tiles that ends in 16 (the default {8, 16}; also {16, 16}, {8, 8, 16}, ...): a warp
// per 16 x 16 outer tile, no block barrier. Lane l holds the 8 pixels of row
// l / 2 from column 8 (l % 2) in registers, so an 8 x 8 inner tile is the 8
// lanes that agree in bits 0 and 4 of the lane number, and its hints are a
// sum over three shuffles. A pass in which no inner tile of the warp has 3
// hints (most passes of sparse hints: 552 KITTI hints over 1,872 outer
// tiles) is the counts alone; otherwise the tile goes to the warp's shared
// rows and each step (rows, columns, rows, columns) interpolates the lane's
// pixels with interp_at from the line's hint mask (a row's from two lanes, a
// column's from a ballot), as fused_small does: the same lerp_hint of the
// same two hints, so the values are fused_small's and the CPU's. Each inner
// tile's first lane writes its slot.
//
// It runs where fused_passes would (more than 32 outer tiles a
// multiprocessor). Measured on an H100 (bench/README.md, twenty-ninth
// session): 64 KITTI frames in 184 us against fused_passes' 445 (kp600),
// 347 against 735 (lidar5). Calls of fewer tiles stay with fused_small:
// there a dense tile's warp works its 256 pixels alone, and one KITTI
// frame took 20.4 us against 17.0 (kp600), 23.0 against 21.6 (lidar5);
// computing its 8 pixels without a branch made every case slower.
constexpr int kWarpTile = 16;
constexpr int kWarpPitch = kWarpTile + 1;
constexpr int kWarpTilesPerBlock = 4;

// The sum of v over the lanes of the lane's inner tile of side s (8 or 16).
__device__ __forceinline__ unsigned inner_tile_sum(unsigned v, int s) {
  v += __shfl_xor_sync(0xffffffffu, v, 2);
  v += __shfl_xor_sync(0xffffffffu, v, 4);
  v += __shfl_xor_sync(0xffffffffu, v, 8);
  if (s == kWarpTile) {
    v += __shfl_xor_sync(0xffffffffu, v, 1);
    v += __shfl_xor_sync(0xffffffffu, v, 16);
  }
  return v;
}

// The bits of b at lanes h, h + 2, h + 4, ... (h = 0 or 1), packed: bit u of
// the result is lane 2u + h's, a column's hints by row.
__device__ __forceinline__ unsigned lanes_of_parity(unsigned b, unsigned h) {
  unsigned x = (b >> h) & 0x55555555u;
  x = (x | (x >> 1)) & 0x33333333u;
  x = (x | (x >> 2)) & 0x0f0f0f0fu;
  x = (x | (x >> 4)) & 0x00ff00ffu;
  return (x | (x >> 8)) & 0x0000ffffu;
}

__global__ void __launch_bounds__(32 * kWarpTilesPerBlock) fused_warp(FusedPasses t) {
  __shared__ float tiles[kWarpTilesPerBlock][kWarpTile * kWarpPitch];
  const unsigned lane = threadIdx.x & 31u, wib = threadIdx.x >> 5;
  float* const tile = tiles[wib];
  const int K = t.passes;
  const unsigned otx = t.tiles_x[K - 1], oty = t.tiles_y[K - 1];
  const int r = static_cast<int>(lane >> 1), c0 = static_cast<int>(lane & 1u) * 8;
  for (unsigned long long b =
           static_cast<unsigned long long>(blockIdx.x) * kWarpTilesPerBlock + wib;
       b < t.tiles; b += static_cast<unsigned long long>(gridDim.x) * kWarpTilesPerBlock) {
    unsigned bx, by, f;
    outer_tile_place(b, t.tiles, otx, oty, &bx, &by, &f);
    const int y0 = static_cast<int>(by) * kWarpTile, x0 = static_cast<int>(bx) * kWarpTile;
    const int H = min(kWarpTile, t.m.rows - y0), W = min(kWarpTile, t.m.cols - x0);
    // The lane's pixels: columns c0 .. c0 + n - 1 of row r.
    const int n = r < H ? max(0, min(8, W - c0)) : 0;
    float v[8];
    const float* src = reinterpret_cast<const float*>(t.m.src_at(f, y0 + r, x0 + c0));
    if (n == 8 && t.vec == 4) {
      const float4 a = reinterpret_cast<const float4*>(src)[0];
      const float4 c = reinterpret_cast<const float4*>(src)[1];
      v[0] = a.x, v[1] = a.y, v[2] = a.z, v[3] = a.w, v[4] = c.x, v[5] = c.y, v[6] = c.z,
      v[7] = c.w;
    } else if (n == 8 && t.vec == 2) {
#pragma unroll
      for (int j = 0; j < 4; ++j) {
        const float2 a = reinterpret_cast<const float2*>(src)[j];
        v[2 * j] = a.x, v[2 * j + 1] = a.y;
      }
    } else {
#pragma unroll
      for (int j = 0; j < 8; ++j) v[j] = j < n ? src[j] : 0.f;
    }
    unsigned bits = 0;  // the lane's hints, bit j for column c0 + j
#pragma unroll
    for (int j = 0; j < 8; ++j) {
      v[j] = sanitize(v[j]);
      bits |= (v[j] > 0.f ? 1u : 0u) << j;
    }
    for (int k = 0; k < K; ++k) {
      const int s = t.tile[k];
      // The lane's inner tile: rows ty0 .. ty0 + th - 1, columns tx0 .. tx0 + tw - 1.
      const int ty0 = s == kWarpTile ? 0 : (r & ~7), tx0 = s == kWarpTile ? 0 : c0;
      const int th = min(s, H - ty0), tw = min(s, W - tx0);
      const bool processed = t.border_tiles || (th == s && tw == s);
      const unsigned before = inner_tile_sum(__popc(bits), s);
      const bool run = n > 0 && processed && before >= 3;
      unsigned after = before;
      if (__any_sync(0xffffffffu, run)) {
#pragma unroll
        for (int j = 0; j < 8; ++j) tile[r * kWarpPitch + c0 + j] = v[j];
        for (int step = 0; step < 4; ++step) {
          const bool rows = (step & 1) == 0;
          // The hint masks: the lane's row (both lanes' halves), or its columns.
          const unsigned row_mask =
              (bits << c0) | (__shfl_xor_sync(0xffffffffu, bits, 1) << (8 - c0));
          unsigned col_mask[8];
#pragma unroll
          for (int j = 0; j < 8; ++j)
            col_mask[j] =
                rows ? 0u
                     : lanes_of_parity(__ballot_sync(0xffffffffu, (bits >> j) & 1u), lane & 1u);
          __syncwarp();  // the tile's writes of the last step are seen
          float nv[8];
#pragma unroll
          for (int j = 0; j < 8; ++j) {
            nv[j] = v[j];
            if (!run || j >= n || v[j] > 0.f) continue;
            const int c = c0 + j;
            const unsigned seg =
                rows ? segment_bits(row_mask, tx0, tw) : segment_bits(col_mask[j], ty0, th);
            if (__popc(seg) < 2) continue;
            nv[j] =
                rows ? interp_at(seg, c - tx0, tile + r * kWarpPitch + tx0, 1, t.extrapolate, v[j])
                     : interp_at(seg, r - ty0, tile + ty0 * kWarpPitch + c, kWarpPitch,
                                 t.extrapolate, v[j]);
          }
          __syncwarp();  // every read of this step is done
          bits = 0;
#pragma unroll
          for (int j = 0; j < 8; ++j) {
            v[j] = nv[j];
            tile[r * kWarpPitch + c0 + j] = v[j];
            bits |= (v[j] > 0.f ? 1u : 0u) << j;
          }
        }
        __syncwarp();  // the tile is rewritten by the next pass
        after = inner_tile_sum(__popc(bits), s);
      }
      // The inner tile's first lane writes its slot, as fused_passes does.
      const bool first = s == kWarpTile ? lane == 0u : (lane & 14u) == 0u;
      if (first && ty0 < H && tx0 < W) {
        const uint2 sv =
            (k == 0 || processed) ? make_uint2(before, after - before) : make_uint2(0u, 0u);
        const unsigned gy = static_cast<unsigned>((y0 + ty0) / s);
        const unsigned gx = static_cast<unsigned>((x0 + tx0) / s);
        t.slots[t.slot0[k] +
                (static_cast<unsigned long long>(f) * t.tiles_y[k] + gy) * t.tiles_x[k] + gx] = sv;
      }
    }
    float* dst = reinterpret_cast<float*>(t.m.dst_at(f, y0 + r, x0 + c0));
    if (n == 8 && t.vec == 4) {
      reinterpret_cast<float4*>(dst)[0] = make_float4(v[0], v[1], v[2], v[3]);
      reinterpret_cast<float4*>(dst)[1] = make_float4(v[4], v[5], v[6], v[7]);
    } else if (n == 8 && t.vec == 2) {
#pragma unroll
      for (int j = 0; j < 4; ++j)
        reinterpret_cast<float2*>(dst)[j] = make_float2(v[2 * j], v[2 * j + 1]);
    } else {
#pragma unroll
      for (int j = 0; j < 8; ++j)
        if (j < n) dst[j] = v[j];
    }
  }
}

// Up to this many passes per reduction launch.
constexpr int kPassesPerReduce = 8;
struct PassTable {
  int passes;
  bool first_group;  // includes pass 0: counts the hints and starts the sums
  unsigned long long offset[kPassesPerReduce];  // first slot of the pass
  unsigned long long per_frame[kPassesPerReduce];
};

__device__ __forceinline__ unsigned long long block_sum(unsigned long long v,
                                                        unsigned long long* shared) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  const unsigned warp = threadIdx.x >> 5, lane = threadIdx.x & 31u;
  if (lane == 0) shared[warp] = v;
  __syncthreads();
  unsigned long long s = 0;
  if (threadIdx.x == 0) {
    for (unsigned k = 0; k < (blockDim.x + 31) / 32; ++k) s += shared[k];
  }
  __syncthreads();
  return s;
}

// Per frame (grid-stride over frames, one block each): the hints of pass 0
// and the pixels every pass filled.
// header: one frame, one group; the same block writes the call's totals
// (no linear_header launch).
__global__ void reduce_slots(PassTable pt, int frames, bool header, const uint2* slots,
                             cuda::Outcome* oc) {
  __shared__ unsigned long long part[32];
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  for (int f = blockIdx.x; f < frames; f += gridDim.x) {
    unsigned long long nodes = 0, filled = 0;
    for (int k = 0; k < pt.passes; ++k) {
      const uint2* s = slots + pt.offset[k] + static_cast<unsigned long long>(f) * pt.per_frame[k];
      // 8 slots a thread a round, loaded together (a frame of KITTI at
      // tiles {8, 16} has 9,360 slots: 2 rounds of load latency, not 9).
      constexpr unsigned kRound = 8;
      const unsigned long long n = pt.per_frame[k];
      for (unsigned long long i0 = threadIdx.x; i0 < n; i0 += kRound * blockDim.x) {
        uint2 v[kRound];
#pragma unroll
        for (unsigned j = 0; j < kRound; ++j) {
          const unsigned long long i = i0 + static_cast<unsigned long long>(j) * blockDim.x;
          v[j] = i < n ? s[i] : make_uint2(0u, 0u);
        }
#pragma unroll
        for (unsigned j = 0; j < kRound; ++j) {
          if (k == 0 && pt.first_group) nodes += v[j].x;
          filled += v[j].y;
        }
      }
    }
    nodes = block_sum(nodes, part);
    filled = block_sum(filled, part);
    if (threadIdx.x == 0) {
      if (pt.first_group) {
        fo[f] = cuda::FrameOutcome{};
        fo[f].stats.nodes = nodes;
      }
      fo[f].stats.filled += filled;
      if (header) {
        const cuda::FrameOutcome one = fo[f];
        *oc = cuda::Outcome{};
        oc->frames = 1u;
        oc->kind = 2;
        oc->total.nodes = one.stats.nodes;
        oc->total.filled = one.stats.filled;
      }
    }
  }
}

// The call's totals from its frames. One block.
__global__ void linear_header(int frames, cuda::Outcome* oc) {
  __shared__ unsigned long long part[32];
  const auto* fo = reinterpret_cast<const cuda::FrameOutcome*>(oc + 1);
  unsigned long long nodes = 0, filled = 0;
  for (int f = threadIdx.x; f < frames; f += blockDim.x) {
    nodes += fo[f].stats.nodes;
    filled += fo[f].stats.filled;
  }
  nodes = block_sum(nodes, part);
  filled = block_sum(filled, part);
  if (threadIdx.x == 0) {
    *oc = cuda::Outcome{};
    oc->frames = static_cast<unsigned>(frames);
    oc->kind = 2;
    oc->total.nodes = nodes;
    oc->total.filled = filled;
  }
}

std::atomic<bool> g_linear_warp_tiles{true};
bool linear_warp_tiles_enabled() { return g_linear_warp_tiles.load(std::memory_order_relaxed); }

}  // namespace

void set_linear_warp_tiles(bool on) noexcept {
  g_linear_warp_tiles.store(on, std::memory_order_relaxed);
}

Status linear_expand_carved(const cuda::Plan& plan, const ScratchCarve& w, ConstHintMapView hints,
                            HintMapView out, const LinearOptions& options, cuda::Outcome* outcome,
                            cudaStream_t stream) {
  (void)plan;
  if (hints.rows == 0 || hints.cols == 0) {
    VHX_TRY(write_empty_outcome(w.outcome, hints.frames, 2, 0, 0, stream));
    return publish_outcome(w, outcome, hints.frames, stream);
  }
  int device = 0, optin = 0;
  VHX_CUDA_TRY(cudaGetDevice(&device));
  VHX_CUDA_TRY(cudaDeviceGetAttribute(&optin, cudaDevAttrMaxSharedMemoryPerBlockOptin, device));
  std::vector<int> tiles = options.tiles;
  const bool copy_only = tiles.empty();
  if (copy_only) tiles.push_back(32);

  std::vector<unsigned long long> offsets, per_frame;
  unsigned long long slot = 0;
  // One launch for the whole tiling when each tile size divides the next and
  // the outermost tile fits in shared memory.
  bool fuse = !copy_only && tiles.size() >= 2 && tiles.size() <= kMaxFused;
  for (std::size_t k = 1; fuse && k < tiles.size(); ++k) fuse = tiles[k] % tiles[k - 1] == 0;
  const int outer = tiles.back();
  const int oh = std::min(outer, hints.rows), ow = std::min(outer, hints.cols);
  const std::size_t fused_smem =
      static_cast<std::size_t>(oh) * (static_cast<std::size_t>(ow) + 1) * sizeof(float);
  if (fuse) {
    const long long inner = ((static_cast<long long>(ow) + tiles[0] - 1) / tiles[0]) *
                            ((static_cast<long long>(oh) + tiles[0] - 1) / tiles[0]);
    fuse = inner <= kMaxInner && fused_smem <= static_cast<std::size_t>(optin);
  }
  if (fuse) {
    FusedPasses t;
    t.m = maps_of(hints, out, true);
    t.passes = static_cast<int>(tiles.size());
    t.extrapolate = options.extrapolate;
    t.border_tiles = options.border_tiles;
    t.slots = w.slots;
    t.tally = nullptr;
    t.publish = nullptr;
    t.vec = 1;
    for (std::size_t k = 0; k < tiles.size(); ++k) {
      t.tile[k] = tiles[k];
      t.recip[k] = small_recip(tiles[k]);
      t.tiles_x[k] = tiles_along(hints.cols, tiles[k]);
      t.tiles_y[k] = tiles_along(hints.rows, tiles[k]);
      t.slot0[k] = slot;
      offsets.push_back(slot);
      per_frame.push_back(static_cast<unsigned long long>(t.tiles_x[k]) * t.tiles_y[k]);
      slot += per_frame.back() * static_cast<unsigned long long>(hints.frames);
    }
    t.tiles = per_frame.back() * static_cast<unsigned long long>(hints.frames);
    if (fused_smem > 48 * 1024) {
      VHX_CUDA_TRY(cudaFuncSetAttribute(fused_passes, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                        static_cast<int>(fused_smem)));
    }
    // A thread per row of the innermost tiles (the most row tasks of any pass).
    const long long tasks = ((static_cast<long long>(oh) + tiles[0] - 1) / tiles[0]) *
                            ((static_cast<long long>(ow) + tiles[0] - 1) / tiles[0]) * tiles[0];
    const unsigned threads = static_cast<unsigned>(
        std::min<long long>(256, std::max<long long>(32, (tasks + 31) / 32 * 32)));
    const unsigned grid =
        static_cast<unsigned>(std::min<unsigned long long>(t.tiles, 0x7fffffffull));
    // fused_small when its blocks are few (a frame; measured on the H200:
    // KITTI {8, 16} 39.3 -> 31.5 us); many (a batch), fused_passes' one-warp
    // blocks keep more tiles in flight (64 KITTI frames: 450 us against
    // fused_small's 637 us).
    int sms = 0;
    VHX_CUDA_TRY(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));
    // fused_small where the call's outer tiles are few (up to 32 a
    // multiprocessor: one or two KITTI frames); above that fused_warp, in
    // place of fused_passes, for tilings of 8s and 16s that end in 16.
    const bool small =
        outer <= kSmallOuter && t.tiles <= 32ull * static_cast<unsigned long long>(sms);
    bool warp = !small && outer == kWarpTile && linear_warp_tiles_enabled();
    for (int s : tiles) warp = warp && (s == 8 || s == kWarpTile);
    if (warp) {
      // Rows of 8 pixels at a multiple of 8 columns load as two float4s
      // where the maps' rows and frames are 16-byte aligned, as four float2s
      // where they are 8-byte aligned (tight KITTI rows, 4,968 bytes), else a
      // float at a time.
      auto aligned = [&](std::size_t a) {
        return reinterpret_cast<std::uintptr_t>(hints.data) % a == 0 && hints.pitch % a == 0 &&
               hints.stride() % a == 0 && reinterpret_cast<std::uintptr_t>(out.data) % a == 0 &&
               out.pitch % a == 0 && out.stride() % a == 0;
      };
      t.vec = aligned(16) ? 4 : aligned(8) ? 2 : 1;
      const unsigned long long blocks = (t.tiles + kWarpTilesPerBlock - 1) / kWarpTilesPerBlock;
      VHX_TRY(
          launch("fused_warp", fused_warp,
                 dim3(static_cast<unsigned>(std::min<unsigned long long>(blocks, 0x7fffffffull))),
                 dim3(32 * kWarpTilesPerBlock), 0, stream, t));
    } else if (small) {
      // One frame: the kernel totals the call and writes the caller's
      // outcome where it can, so neither the reduction launch nor the copy
      // runs (a zeroing memset of the outcome instead).
      if (hints.frames == 1) {
        VHX_CUDA_TRY(cudaMemsetAsync(w.outcome, 0, cuda::outcome_bytes(1), stream));
        t.tally = w.outcome;
        t.publish = outcome_alias(outcome);
      }
      // A thread per pixel of the outer tile (rows of `outer` threads).
      const unsigned small_threads = static_cast<unsigned>((oh * outer + 31) / 32 * 32);
      VHX_TRY(launch("fused_small", fused_small, dim3(grid), dim3(small_threads), 0, stream, t));
      if (t.tally != nullptr) {
        return t.publish != nullptr || outcome == nullptr
                   ? Status::Ok()
                   : publish_outcome(w, outcome, hints.frames, stream);
      }
    } else {
      VHX_TRY(
          launch("fused_passes", fused_passes, dim3(grid), dim3(threads), fused_smem, stream, t));
    }
  }
  for (std::size_t k = 0; !fuse && k < tiles.size(); ++k) {
    TilePass t;
    t.first = k == 0;
    t.m = maps_of(hints, out, t.first);
    t.tile = tiles[k];  // as given: a tile larger than the map is a partial tile
    t.tiles_x = tiles_along(hints.cols, t.tile);
    t.tiles_y = tiles_along(hints.rows, t.tile);
    t.tiles = static_cast<unsigned long long>(t.tiles_x) * t.tiles_y * hints.frames;
    t.process = !copy_only;
    t.extrapolate = options.extrapolate;
    t.border_tiles = options.border_tiles;
    t.slots = w.slots + slot;
    // The largest tile that actually occurs, with the padded pitch.
    const int th = std::min(t.tile, hints.rows), tw = std::min(t.tile, hints.cols);
    const int span = std::max(th, tw);
    const std::size_t smem =
        static_cast<std::size_t>(th) * (static_cast<std::size_t>(tw) + 1) * sizeof(float);
    t.in_shared = smem <= static_cast<std::size_t>(optin);
    if (t.in_shared && smem > 48 * 1024) {
      VHX_CUDA_TRY(cudaFuncSetAttribute(tile_pass, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                        static_cast<int>(smem)));
    }
    const unsigned threads =
        static_cast<unsigned>(std::min(256, std::max(32, ((span + 31) / 32) * 32)));
    const unsigned grid =
        static_cast<unsigned>(std::min<unsigned long long>(t.tiles, 0x7fffffffull));
    VHX_TRY(launch("tile_pass", tile_pass, dim3(grid), dim3(threads), t.in_shared ? smem : 0,
                   stream, t));
    offsets.push_back(slot);
    per_frame.push_back(static_cast<unsigned long long>(t.tiles_x) * t.tiles_y);
    slot += t.tiles;
  }
  // Per-frame statistics, then the totals.
  const unsigned fgrid = static_cast<unsigned>(std::min(hints.frames, 65535));
  for (std::size_t k0 = 0; k0 < tiles.size(); k0 += kPassesPerReduce) {
    PassTable pt{};
    pt.first_group = k0 == 0;
    pt.passes = static_cast<int>(std::min<std::size_t>(kPassesPerReduce, tiles.size() - k0));
    for (int k = 0; k < pt.passes; ++k) {
      pt.offset[k] = offsets[k0 + k];
      pt.per_frame[k] = per_frame[k0 + k];
    }
    const bool header = hints.frames == 1 && tiles.size() <= kPassesPerReduce;
    VHX_TRY(launch("reduce_slots", reduce_slots, dim3(fgrid), dim3(header ? 1024 : 256), 0, stream,
                   pt, hints.frames, header, static_cast<const uint2*>(w.slots), w.outcome));
  }
  if (hints.frames != 1 || tiles.size() > kPassesPerReduce) {
    VHX_TRY(launch("linear_header", linear_header, dim3(1), dim3(256), 0, stream, hints.frames,
                   w.outcome));
  }
  return publish_outcome(w, outcome, hints.frames, stream);
}

}  // namespace detail

namespace cuda {

Status linear_expand(const Plan& plan, Scratch scratch, ConstHintMapView hints, HintMapView out,
                     const LinearOptions& options, Outcome* outcome, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_linear_call(hints, out, options);
  if (s.ok()) s = detail::check_call_fits_plan(plan, hints, false, &options);
  if (s.ok()) s = detail::check_outcome_pointer(outcome);
  if (!s.ok()) return s;
  detail::ScratchCarve w;
  s = detail::carve_scratch(plan, scratch, &w);
  if (!s.ok()) return s;
  return detail::linear_expand_carved(plan, w, hints, out, options, outcome, stream);
}

}  // namespace cuda
}  // namespace vhx
