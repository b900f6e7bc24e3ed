// CUDA graph expansion (spec section 1), bit for bit equal to cpu/graph_expand.cpp.
//
// The stages, all on the caller's stream, all frames of a batch together,
// every buffer carved from the caller's scratch (nothing kept between calls):
//  1. hint counts per row segment (256 pixels) -> their exclusive scan ->
//     node numbers in row-major order (pos). pos is also the radius query's
//     index: the nodes of row r between columns a and b are numbers
//     pos[r*cols + a] .. pos[r*cols + b + 1] - 1, a uniform grid over the
//     image plane with one cell per pixel, each cell's node found in O(1)
//     (a collision-free spatial hash of the nodes). The edge tail's counts
//     also write every pixel's sanitised input to the output and each
//     segment's hints as bit words.
//  2. scatter the nodes (pixel, disparity, colour) into compact arrays, and
//     (the per-pixel tail) set every pixel's owner to idle; the edge tail
//     reads only the hints' values, where the bit words say.
//  3. count, per node i, the pairs (i, j > i) within the radius window that
//     pass the spec's exact test; exclusive scan = edge positions in (i, j)
//     order; decide which frames fit the edge limit (a prefix of the
//     frames), write their edges.
//  4. rasterise: every edge walks its digital line and takes, per pixel, the
//     atomic minimum of its rank key (RankMode::kKey) or of its position in
//     the Thrust-sorted keys (RankMode::kSort). The edge tail first sets
//     idle the owners of the pixels the edges cross (of every pixel where
//     the edges take more steps than a quarter of the pixels).
//  5. the per-pixel tail: per pixel, input hint, else the winning edge's
//     value, else 0; a frame that did not fit gets its sanitised input. The
//     edge tail: every pixel an edge won gets that edge's value, found along
//     the edges again (or, as in 4, by pixels); the rest keeps the sanitised
//     input of 1. The outcome is written to the caller's memory last.
// The tails (kernels/graph_tail.h) give the same bits; calls of up to
// kEdgeTailPixels pixels take the per-pixel one (a launch fewer), larger
// ones the edge tail: about 12 bytes of pixel traffic a pixel on sparse
// frames against 36, which bounds a batch of VIO frames.
// The scans are vhx's own (one block for small inputs, three launches for
// large ones), not CUB's: CUB's error checks call cudaGetLastError, which
// would clear an error the application left pending. Only RankMode::kSort
// goes through Thrust/CUB.
#include <cooperative_groups.h>
#include <thrust/execution_policy.h>
#include <thrust/sort.h>
#include <cub/device/device_radix_sort.cuh>

#include <algorithm>
#include <atomic>
#include <new>

#include "detail/expansion_math.h"
#include "detail/validate.h"
#include "kernels/cuda_util.h"
#include "kernels/graph_tail.h"
#include "kernels/scratch.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

namespace {

namespace cg = cooperative_groups;

constexpr unsigned long long kIdle = ~0ull;
constexpr unsigned long long kLow32 = 0xffffffffull;
constexpr int kBlock = 256;
constexpr std::int32_t kOverflow = static_cast<std::int32_t>(Code::kCapacityExceeded);

struct Geometry {
  int rows, cols, frames;
  unsigned rc;  // rows * cols
  unsigned P;   // frames * rows * cols (< 2^32 - 1)
  // Null, or (after a block-a-frame call's frame_plan) its `dense` word:
  // then the staged kernels run only where it is set (staged_idle).
  const unsigned* run_if;
};

__device__ __forceinline__ bool staged_idle(const unsigned* run_if) {
  return run_if != nullptr && *run_if == 0;
}

struct PlaneDev {  // a pitched float plane stack in device memory
  const char* base;
  std::size_t pitch, stride;
  __device__ const float* at(unsigned f, unsigned r, unsigned c) const {
    return reinterpret_cast<const float*>(base + f * stride + r * pitch +
                                          static_cast<std::size_t>(c) * sizeof(float));
  }
};

struct ImageDev {
  const std::uint8_t* base;
  std::size_t pitch, stride;
  int channels;  // 1, 3 or 4
  bool gate;
  __device__ std::uint32_t colour(unsigned f, unsigned r, unsigned c) const {
    const std::uint8_t* px = base + f * stride + r * pitch +
                             static_cast<std::size_t>(c) * static_cast<unsigned>(channels);
    if (channels == 1) return px[0];
    return static_cast<std::uint32_t>(px[0]) | (static_cast<std::uint32_t>(px[1]) << 8) |
           (static_cast<std::uint32_t>(px[2]) << 16);
  }
};

// The pixel a thread of a one-thread-per-pixel launch takes, in 64 bits
// (grids are rounded up past P, which may be close to 2^32).
__device__ __forceinline__ std::uint64_t pixel_index() {
  return static_cast<std::uint64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
}

__device__ __forceinline__ void split(const Geometry& g, unsigned p, unsigned* f, unsigned* r,
                                      unsigned* c) {
  *f = p / g.rc;
  const unsigned rem = p - *f * g.rc;
  *r = rem / static_cast<unsigned>(g.cols);
  *c = rem - *r * static_cast<unsigned>(g.cols);
}

__device__ __forceinline__ unsigned warp_sum(unsigned v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  return __shfl_sync(0xffffffffu, v, 0);
}

// Node numbers by segment (a segment: up to kSegCols pixels of one row of one
// frame, in row-major order): the hints of every segment, then their
// exclusive scan, then each segment's pixels numbered from its offset. A
// warp takes a segment, every lane issuing all its kPerLane loads at once.
// Up to kDirectSegs segments the scatter kernel sums the counts before its
// segments itself (no scan launch); above, CUB scans them.
constexpr unsigned kPerLane = 8;
constexpr unsigned kSegCols = 32 * kPerLane;
constexpr unsigned kSegsPerBlock = kBlock / 32;  // a warp per segment
constexpr unsigned kDirectSegs = 4096;
// Up to this many pixels (so nodes) plan_frames scans the node edge counts.
constexpr unsigned kBlockScanPixels = 1u << 22;

struct Segments {
  unsigned per_row;          // segments per row: ceil(cols / kSegCols)
  unsigned long long count;  // frames * rows * per_row
};

// A pitched float plane stack in device memory, written.
struct OutDev {
  char* base;
  std::size_t pitch, stride;
  __device__ float* row(unsigned f, unsigned r) const {
    return reinterpret_cast<float*>(base + f * stride + r * pitch);
  }
};

// Where segment s lies: frame, row, first column.
__device__ __forceinline__ void segment_at(const Geometry& g, const Segments& sg,
                                           unsigned long long s, unsigned* f, unsigned* r,
                                           unsigned* c0) {
  const unsigned long long line = s / sg.per_row;
  const unsigned j = static_cast<unsigned>(s - line * sg.per_row);
  *f = static_cast<unsigned>(line / static_cast<unsigned>(g.rows));
  *r = static_cast<unsigned>(line - static_cast<unsigned long long>(*f) * g.rows);
  *c0 = j * kSegCols;
}

// The values of the segment of row r of frame f from column c0 on (0
// beyond the row), lane-strided.
__device__ __forceinline__ void load_row_segment(const Geometry& g, const PlaneDev& in, unsigned f,
                                                 unsigned r, unsigned c0, unsigned lane,
                                                 float (&v)[kPerLane]) {
  const float* row = in.at(f, r, 0);
#pragma unroll
  for (unsigned k = 0; k < kPerLane; ++k) {
    const unsigned c = c0 + k * 32 + lane;
    v[k] = c < static_cast<unsigned>(g.cols) ? row[c] : 0.f;
  }
}

// The values of segment s, lane-strided.
__device__ __forceinline__ void load_segment(const Geometry& g, const PlaneDev& in,
                                             const Segments& sg, unsigned long long s,
                                             unsigned lane, unsigned* f, unsigned* r, unsigned* c0,
                                             float (&v)[kPerLane]) {
  segment_at(g, sg, s, f, r, c0);
  load_row_segment(g, in, *f, *r, *c0, lane, v);
}

// cnt[s] = the hints of segment s; cnt[count] = 0 (the scan's total). The
// edge tail also passes out.base: every pixel's sanitised value into the
// output (in place, after its warp read it), and mask where it fits: the
// segment's hints as kPerLane words (word k: columns c0 + 32k .. + 31), so
// that scatter_nodes reads those words and the hints' values, not every
// value again.
__global__ void segment_counts(Geometry g, PlaneDev in, Segments sg, unsigned* cnt, OutDev out,
                               unsigned* mask) {
  if (staged_idle(g.run_if)) return;
  const unsigned lane = threadIdx.x & 31u;
  const unsigned long long warps = (static_cast<unsigned long long>(gridDim.x) * blockDim.x) >> 5;
  for (unsigned long long s =
           (static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x) >> 5;
       s < sg.count; s += warps) {
    unsigned f, r, c0;
    float v[kPerLane];
    load_segment(g, in, sg, s, lane, &f, &r, &c0, v);
    unsigned k = 0, word = 0;
#pragma unroll
    for (unsigned i = 0; i < kPerLane; ++i) {
      const bool h = is_hint(v[i]);
      k += h ? 1u : 0u;
      if (mask != nullptr) {  // launch-uniform
        const unsigned bits = __ballot_sync(0xffffffffu, h);
        if (lane == i) word = bits;
      }
    }
    if (out.base != nullptr) {
      float* const row = out.row(f, r);
#pragma unroll
      for (unsigned i = 0; i < kPerLane; ++i) {
        const unsigned c = c0 + i * 32 + lane;
        if (c < static_cast<unsigned>(g.cols)) row[c] = is_hint(v[i]) ? v[i] : 0.f;
      }
    }
    if (mask != nullptr && lane < kPerLane) mask[s * kPerLane + lane] = word;
    k = warp_sum(k);
    if (lane == 0) cnt[s] = k;
  }
  if (blockIdx.x == 0 && threadIdx.x == 0) cnt[sg.count] = 0;
}

// Segment s's values where segment_counts' mask has hints (0 elsewhere),
// lane-strided as load_segment: the same hints, the same values.
__device__ __forceinline__ void load_hints(const Geometry& g, const PlaneDev& in,
                                           const Segments& sg, const unsigned* mask,
                                           unsigned long long s, unsigned lane, unsigned* f,
                                           unsigned* r, unsigned* c0, float (&v)[kPerLane]) {
  segment_at(g, sg, s, f, r, c0);
  const unsigned word = lane < kPerLane ? mask[s * kPerLane + lane] : 0u;
  const float* row = in.at(*f, *r, 0);
#pragma unroll
  for (unsigned k = 0; k < kPerLane; ++k) {
    const unsigned bits = __shfl_sync(0xffffffffu, word, k);
    v[k] = (bits >> lane) & 1u ? row[*c0 + k * 32 + lane] : 0.f;
  }
}

// Segment (f, r, c0), values v, by its warp: every pixel's owner idle and
// its sanitised value in out_row (row r of the output). Neither needs the
// node numbers, so the fused kernel's stage A writes them while its loads
// are in flight, and stage B only numbers the nodes. In place (out is the
// input) a pixel is written after its warp read it, and its sanitised value
// is a hint exactly where the input's was.
__device__ __forceinline__ void clear_segment(const Geometry& g, unsigned f, unsigned r,
                                              unsigned c0, const float (&v)[kPerLane],
                                              unsigned lane, unsigned long long* owner,
                                              float* out_row) {
  const unsigned rowpix = f * g.rc + r * static_cast<unsigned>(g.cols);
#pragma unroll
  for (unsigned k = 0; k < kPerLane; ++k) {
    const unsigned c = c0 + k * 32 + lane;
    if (c < static_cast<unsigned>(g.cols)) {
      owner[rowpix + c] = kIdle;
      out_row[c] = is_hint(v[k]) ? v[k] : 0.f;
    }
  }
}

// Numbers the hints of segment (f, r, c0), values v, from `base` on, by its
// warp: pos and owner (idle) for its pixels, its nodes into the compact
// arrays and, with out_row (row r of the output), every pixel's sanitised
// value there. Returns base + the segment's hints.
__device__ __forceinline__ unsigned place_segment(const Geometry& g, const ImageDev& img,
                                                  unsigned f, unsigned r, unsigned c0,
                                                  const float (&v)[kPerLane], unsigned lane,
                                                  unsigned base, unsigned* pos, unsigned* node_pix,
                                                  float* node_d, unsigned* node_rgb,
                                                  unsigned long long* owner, float* out_row) {
  const unsigned lt = (1u << lane) - 1u;
  const unsigned rowpix = f * g.rc + r * static_cast<unsigned>(g.cols);
#pragma unroll
  for (unsigned k = 0; k < kPerLane; ++k) {
    const unsigned c = c0 + k * 32 + lane;
    const bool inside = c < static_cast<unsigned>(g.cols);
    const bool hint = inside && is_hint(v[k]);
    const unsigned mask = __ballot_sync(0xffffffffu, hint);
    const unsigned n = base + __popc(mask & lt);
    if (inside) {
      pos[rowpix + c] = n;
      if (owner != nullptr) owner[rowpix + c] = kIdle;
      if (out_row != nullptr) out_row[c] = hint ? v[k] : 0.f;
    }
    if (hint) {
      node_pix[n] = rowpix + c;
      node_d[n] = v[k];
      if (img.gate) node_rgb[n] = img.colour(f, r, c);
    }
    base += __popc(mask);
  }
  return base;
}

// A warp per segment: pos[p] for every pixel of the segment (and pos[P] =
// the total), the segment's nodes into the compact arrays and, with owner
// (the per-pixel tail), every pixel's owner set idle. With mask (the edge
// tail, segment_counts' hint words) it reads only the hints' values. `off`
// = the scanned segment counts, or null: the block sums cnt[0 .. its first
// segment) itself.
__global__ void scatter_nodes(Geometry g, PlaneDev in, ImageDev img, Segments sg,
                              const unsigned* cnt, const unsigned* off, unsigned* pos,
                              unsigned* node_pix, float* node_d, unsigned* node_rgb,
                              unsigned long long* owner, const unsigned* mask) {
  if (staged_idle(g.run_if)) return;
  __shared__ unsigned part[kSegsPerBlock];
  const unsigned warp = threadIdx.x >> 5, lane = threadIdx.x & 31u;
  for (unsigned long long b = blockIdx.x; b * kSegsPerBlock < sg.count; b += gridDim.x) {
    const unsigned long long s0 = b * kSegsPerBlock;
    const unsigned long long s = s0 + warp;
    // The segment's values first: their loads are in flight while the block
    // sums the counts before it.
    unsigned f = 0, r = 0, c0 = 0;
    float v[kPerLane];
    if (s < sg.count) {
      if (mask != nullptr) {
        load_hints(g, in, sg, mask, s, lane, &f, &r, &c0, v);
      } else {
        load_segment(g, in, sg, s, lane, &f, &r, &c0, v);
      }
    }
    unsigned base = 0;
    if (off != nullptr) {
      if (s < sg.count) base = off[s];
    } else {
      unsigned sum = 0;
      for (unsigned long long i = threadIdx.x; i < s0; i += blockDim.x) sum += cnt[i];
      sum = warp_sum(sum);
      if (lane == 0) part[warp] = sum;
      __syncthreads();
      for (unsigned k = 0; k < kSegsPerBlock; ++k) base += part[k];
      for (unsigned long long k = s0; k < s && k < sg.count; ++k) base += cnt[k];
      __syncthreads();  // part is reused by the next group of segments
    }
    if (s >= sg.count) continue;
    base = place_segment(g, img, f, r, c0, v, lane, base, pos, node_pix, node_d, node_rgb, owner,
                         nullptr);
    if (s == sg.count - 1 && lane == 0) pos[g.P] = base;
  }
}

struct EdgeGeom {
  int ra, ca, dr, dc, n;
  unsigned fbase;  // first pixel of the frame
  float da, dd;
};

__device__ __forceinline__ EdgeGeom edge_geometry(const Geometry& g, const uint2 ij,
                                                  const unsigned* node_pix, const float* node_d) {
  unsigned f, ra, ca, fb, rb, cb;
  split(g, node_pix[ij.x], &f, &ra, &ca);
  split(g, node_pix[ij.y], &fb, &rb, &cb);
  EdgeGeom e;
  e.ra = static_cast<int>(ra);
  e.ca = static_cast<int>(ca);
  e.dr = static_cast<int>(rb) - e.ra;
  e.dc = static_cast<int>(cb) - e.ca;
  e.n = max(abs(e.dr), abs(e.dc));
  e.fbase = f * g.rc;
  e.da = node_d[ij.x];
  e.dd = fsub(node_d[ij.y], e.da);
  return e;
}

// Whether the usable edges take more steps (at most kmax - 1 each) than a
// quarter of the pixels (LiDAR-like frames): then the owners are cleared
// and resolved by pixels, where walking every edge again would cost more
// than a pass over the frames; else along the edges. Grid-uniform, from
// the same total in every kernel that asks.
__device__ __forceinline__ bool owners_by_pixels(const Geometry& g, int kmax,
                                                 unsigned long long edges) {
  const unsigned long long steps = edges * static_cast<unsigned long long>(kmax > 1 ? kmax - 1 : 1);
  return steps > g.P / 4;
}

// One node's view of the radius query: where it is and what the exact test
// needs to know about it.
struct Query {
  NodeRef a;
  unsigned f;
};

// The radius window: qmax is the largest dr^2 + dc^2 the float32 test can
// accept (max_q_within), kmax = isqrt(qmax) the largest offset.
struct Window {
  unsigned long long qmax;
  int kmax;
};

__device__ __forceinline__ Query load_query(const Geometry& g, const EdgeParams& prm, unsigned t,
                                            const unsigned* node_pix, const float* node_d,
                                            const unsigned* node_rgb) {
  unsigned f, r, c;
  split(g, node_pix[t], &f, &r, &c);
  return Query{
      NodeRef{static_cast<int>(r), static_cast<int>(c), node_d[t], prm.gate ? node_rgb[t] : 0u}, f};
}

// The rows of node t's window: dr = 0 .. last_row(q).
__device__ __forceinline__ int last_row(const Geometry& g, const Window& w, const Query& q) {
  return min(w.kmax, g.rows - 1 - q.a.r);
}

// The pairs (t, j > t) on row r + dr of node t's radius window, in increasing
// j, that pass the spec's exact test, handed to `emit(j, test)`; returns
// their number. The window's columns are exact: every dc with
// dr^2 + dc^2 <= qmax, so no pair the test accepts is left out at any radius.
// Where row r + dr of node t's radius window lies among the nodes: the
// nodes jb .. je - 1 (none where jb == je). The window's columns are exact:
// every dc with dr^2 + dc^2 <= qmax, so no pair the test accepts is left
// out at any radius.
struct RowSpan {
  unsigned jb, je;
  unsigned rowbase;  // the row's first pixel
  int r2;            // the row
};

// The nodes before column c of row r (its first pixel rowbase; c <= cols),
// the window rows' lookup (`Look`): pos (every pixel's node number, one
// load), or a frame's sorted node pixels (a binary search; the
// block-a-frame batch pipeline, which writes no pos), within the row where
// the frame's row starts are kept.
__device__ __forceinline__ unsigned nodes_before(const unsigned* pos, unsigned rowbase, int,
                                                 unsigned c) {
  return pos[rowbase + c];
}

struct SortedNodes {
  const unsigned* pix;        // the frame's node pixels, increasing
  unsigned n;                 // their number
  const unsigned* row_start;  // the nodes before each row (rows + 1), or null
};

// The first of pix[lo .. hi) at or past key (hi where none is).
__device__ __forceinline__ unsigned lower_node(const unsigned* pix, unsigned lo, unsigned hi,
                                               unsigned key) {
  unsigned len = hi - lo;
  while (len > 0) {
    const unsigned half = len >> 1;
    if (pix[lo + half] < key) {
      lo += half + 1;
      len -= half + 1;
    } else {
      len = half;
    }
  }
  return lo;
}

__device__ __forceinline__ unsigned nodes_before(const SortedNodes& s, unsigned rowbase, int r,
                                                 unsigned c) {
  if (s.row_start == nullptr) return lower_node(s.pix, 0, s.n, rowbase + c);
  return lower_node(s.pix, s.row_start[r], s.row_start[r + 1], rowbase + c);
}

template <class Look>
__device__ __forceinline__ RowSpan row_span(const Geometry& g, const Window& w, const Look& pos,
                                            const Query& q, int dr) {
  RowSpan sp{0u, 0u, 0u, q.a.r + dr};
  const unsigned long long dr2 = static_cast<unsigned long long>(dr) * dr;
  const long long dcmax = static_cast<long long>(isqrt_u64(w.qmax - dr2));
  const long long c_lo = dr == 0 ? q.a.c + 1ll : max(0ll, q.a.c - dcmax);
  const long long c_hi = min(static_cast<long long>(g.cols) - 1, q.a.c + dcmax);
  if (c_lo > c_hi) return sp;
  sp.rowbase = (q.f * static_cast<unsigned>(g.rows) + static_cast<unsigned>(sp.r2)) *
               static_cast<unsigned>(g.cols);
  sp.jb = nodes_before(pos, sp.rowbase, sp.r2, static_cast<unsigned>(c_lo));
  sp.je = nodes_before(pos, sp.rowbase, sp.r2, static_cast<unsigned>(c_hi) + 1);
  return sp;
}

// The pairs (t, j > t) of a row span, in increasing j, that pass the spec's
// exact test, handed to `emit(j, test)`; returns their number.
template <class Emit>
__device__ __forceinline__ unsigned row_walk(const EdgeParams& prm, const unsigned* node_pix,
                                             const float* node_d, const unsigned* node_rgb,
                                             const Query& q, const RowSpan& sp, Emit emit) {
  unsigned k = 0;
  for (unsigned j = sp.jb; j < sp.je; ++j) {
    const NodeRef b{sp.r2, static_cast<int>(node_pix[j] - sp.rowbase), node_d[j],
                    prm.gate ? node_rgb[j] : 0u};
    const EdgeTest te = test_edge(q.a, b, prm);
    if (!te.pass) continue;
    emit(j, te);
    ++k;
  }
  return k;
}

// row_walk of row r + dr of node t's window.
template <class Look, class Emit>
__device__ __forceinline__ unsigned row_edges(const Geometry& g, const EdgeParams& prm,
                                              const Window& w, const Look& pos,
                                              const unsigned* node_pix, const float* node_d,
                                              const unsigned* node_rgb, const Query& q, int dr,
                                              Emit emit) {
  return row_walk(prm, node_pix, node_d, node_rgb, q, row_span(g, w, pos, q, dr), emit);
}

__device__ __forceinline__ unsigned warp_inclusive_scan(unsigned v, unsigned lane) {
  for (int o = 1; o < 32; o <<= 1) {
    const unsigned u = __shfl_up_sync(0xffffffffu, v, o);
    if (lane >= static_cast<unsigned>(o)) v += u;
  }
  return v;
}

// The edges (t, j > t) of node t, by its warp (every lane gets the count):
// lane l takes the window rows dr = l, l + 32, ...
template <class Look>
__device__ __forceinline__ unsigned node_edge_count(const Geometry& g, const EdgeParams& prm,
                                                    const Window& w, const Look& pos,
                                                    const unsigned* node_pix, const float* node_d,
                                                    const unsigned* node_rgb, unsigned t,
                                                    unsigned lane) {
  const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
  const int last = last_row(g, w, q);
  unsigned k = 0;
  for (int dr = static_cast<int>(lane); dr <= last; dr += 32) {
    k += row_edges(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr,
                   [](unsigned, const EdgeTest&) {});
  }
  return warp_sum(k);
}

// The edges (t, j > t) on window row dr of query q (0 past the last row).
template <class Look>
__device__ __forceinline__ unsigned row_count(const Geometry& g, const EdgeParams& prm,
                                              const Window& w, const Look& pos,
                                              const unsigned* node_pix, const float* node_d,
                                              const unsigned* node_rgb, const Query& q, int dr,
                                              int last) {
  return dr <= last ? row_edges(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr,
                                [](unsigned, const EdgeTest&) {})
                    : 0u;
}

// Edge (t, j) at position e (and its rank key, where keys is not null).
__device__ __forceinline__ void put_edge(uint2* edges, unsigned long long* keys,
                                         const EdgeParams& prm, unsigned long long e, unsigned t,
                                         unsigned j, const EdgeTest& te) {
  edges[e] = make_uint2(t, j);
  if (keys != nullptr) keys[e] = edge_key(te, static_cast<std::uint32_t>(e), prm.length2d);
}

// Node t's edges, by its warp, in (i, j) order from position e0 on (keys:
// null, or their rank keys too): a warp scan over the rows gives each lane
// where its row's edges start.
template <class Look>
__device__ __forceinline__ void write_node_edges(const Geometry& g, const EdgeParams& prm,
                                                 const Window& w, const Look& pos,
                                                 const unsigned* node_pix, const float* node_d,
                                                 const unsigned* node_rgb, unsigned t,
                                                 unsigned lane, unsigned long long e0, uint2* edges,
                                                 unsigned long long* keys) {
  const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
  const int last = last_row(g, w, q);
  for (int d0 = 0; d0 <= last; d0 += 32) {
    const int dr = d0 + static_cast<int>(lane);
    const unsigned k = row_count(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr, last);
    const unsigned incl = warp_inclusive_scan(k, lane);
    unsigned long long e = e0 + (incl - k);
    if (k > 0) {
      row_edges(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr,
                [&](unsigned j, const EdgeTest& te) { put_edge(edges, keys, prm, e++, t, j, te); });
    }
    e0 += __shfl_sync(0xffffffffu, incl, 31);
  }
}

// Where the window rows' edges of each node start (32 words a round of 32
// rows a node), kept past eoff's nodes + 1 words where they fit: then a
// node's edges are written in one walk of its window, not two.
__device__ __forceinline__ unsigned long long row_words(const Window& w) {
  return 32ull * static_cast<unsigned>((w.kmax + 32) / 32);
}
__device__ __forceinline__ bool rows_fit(const Geometry& g, const Window& w, unsigned nodes) {
  return static_cast<unsigned long long>(nodes) * row_words(w) <=
         2ull * (static_cast<unsigned long long>(g.P) - nodes);
}
// The staged pipeline keeps them only where the nodes are dense enough for
// most window rows to hold edges (nodes * 10 * kmax > pixels: LiDAR-like
// frames): on sparse ones (VIO), write_node_edges' second walk visits only
// the few rows with edges.
__device__ __forceinline__ bool keep_rows(const Geometry& g, const Window& w, unsigned nodes) {
  const unsigned long long k = static_cast<unsigned long long>(w.kmax > 1 ? w.kmax : 1);
  return rows_fit(g, w, nodes) && static_cast<unsigned long long>(nodes) * 10ull * k > g.P;
}

// Node t's edge count (every lane gets it), and where each of its window
// rows' edges start among them, into row_off[round * 32 + lane] (the rows
// dr = round * 32 + lane <= last).
template <class Look>
__device__ __forceinline__ unsigned count_node_rows(const Geometry& g, const EdgeParams& prm,
                                                    const Window& w, const Look& pos,
                                                    const unsigned* node_pix, const float* node_d,
                                                    const unsigned* node_rgb, unsigned t,
                                                    unsigned lane, unsigned* row_off) {
  const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
  const int last = last_row(g, w, q);
  unsigned run = 0;
  for (int d0 = 0; d0 <= last; d0 += 32) {
    const int dr = d0 + static_cast<int>(lane);
    const unsigned k = row_count(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr, last);
    const unsigned incl = warp_inclusive_scan(k, lane);
    if (dr <= last) row_off[dr] = run + incl - k;
    run += __shfl_sync(0xffffffffu, incl, 31);
  }
  return run;
}

// Small windows (kmax + 1 <= 16 rows: R < 16) leave most of a node's warp
// idle in the kept-rows count (9 rows at R = 8: 9 lanes of 32), so a warp
// takes several nodes at once there: node t0 + l / S and window row l % S
// for lane l, S = kmax + 1 lanes a node, 32 / S nodes a warp (3 at R = 8).
// (The write, write_kept_rows, needs no scan and fills every lane.)
__device__ __forceinline__ unsigned nodes_a_warp(const Window& w) {
  const unsigned s = static_cast<unsigned>(w.kmax) + 1u;
  return s <= 16u ? 32u / s : 1u;
}

// count_node_rows for the nodes t0 .. min(t0 + P, t_end) - 1 at once (P =
// nodes_a_warp(w) >= 2): each row's start among its node's edges into
// row_off (rows_base + t * row_words), by a warp scan segmented by node.
// Returns the node's count to the first lane of its segment (`leader`),
// 0 elsewhere; `t` gets the lane's node.
template <class Look>
__device__ __forceinline__ unsigned count_packed_rows(
    const Geometry& g, const EdgeParams& prm, const Window& w, const Look& pos,
    const unsigned* node_pix, const float* node_d, const unsigned* node_rgb, unsigned t0,
    unsigned t_end, unsigned lane, unsigned* rows_base, bool* leader, unsigned* t) {
  const unsigned S = static_cast<unsigned>(w.kmax) + 1u, P = 32u / S;
  const unsigned seg = lane / S;
  const int dr = static_cast<int>(lane - seg * S);
  *t = t0 + seg;
  const bool active = seg < P && *t < t_end;
  unsigned k = 0;
  int last = -1;
  if (active) {
    const Query q = load_query(g, prm, *t, node_pix, node_d, node_rgb);
    last = last_row(g, w, q);
    k = row_count(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr, last);
  }
  const unsigned incl = warp_inclusive_scan(k, lane);
  const unsigned first = min(seg * S, 31u), end = min(seg * S + S - 1u, 31u);
  const unsigned before = __shfl_sync(0xffffffffu, incl, first > 0 ? first - 1u : 0u);
  const unsigned at_end = __shfl_sync(0xffffffffu, incl, end);
  const unsigned base = first > 0 ? before : 0u;
  if (active && dr <= last) rows_base[*t * row_words(w) + dr] = incl - k - base;
  *leader = active && dr == 0;
  return *leader ? at_end - base : 0u;
}

// The edges of nodes t_begin .. t_end - 1, in one walk of each window row
// (the rows' starts from count_node_rows or count_packed_rows), a lane a
// (node, row) pair: pair k = (t_begin + k / S, k % S) with S = kmax + 1,
// this thread's pairs first, first + stride, ...; each node's edges from
// eoff[t] on, none where that is at or past `fit`; keys as
// write_node_edges. No lane waits on another (the starts are kept), so the
// pairs fill every lane: a node a warp left 11 of 32 lanes idle at R = 20,
// 5 at R = 8 with 3 nodes a warp.
template <class Look>
__device__ __forceinline__ void write_kept_rows(
    const Geometry& g, const EdgeParams& prm, const Window& w, const Look& pos,
    const unsigned* node_pix, const float* node_d, const unsigned* node_rgb, unsigned t_begin,
    unsigned t_end, unsigned long long first, unsigned long long stride,
    const unsigned long long* eoff, unsigned long long fit, const unsigned* rows_base, uint2* edges,
    unsigned long long* keys) {
  const unsigned S = static_cast<unsigned>(w.kmax) + 1u;
  const unsigned long long pairs = static_cast<unsigned long long>(t_end - t_begin) * S;
  const bool narrow = pairs <= 0xffffffffull;  // 32-bit divisions (call-uniform)
  for (unsigned long long k = first; k < pairs; k += stride) {
    const unsigned long long node =
        narrow ? static_cast<unsigned>(k) / S : k / static_cast<unsigned long long>(S);
    const unsigned t = t_begin + static_cast<unsigned>(node);
    const int dr = static_cast<int>(k - node * S);
    const unsigned long long base = eoff[t];
    if (base >= fit) continue;
    const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
    if (dr > last_row(g, w, q)) continue;
    unsigned long long e = base + __ldcg(rows_base + t * row_words(w) + dr);
    row_edges(g, prm, w, pos, node_pix, node_d, node_rgb, q, dr,
              [&](unsigned j, const EdgeTest& te) { put_edge(edges, keys, prm, e++, t, j, te); });
  }
}

// One warp per node: lane l takes the window rows dr = l, l + 32, ...; the
// node's count is the warp's sum. (One thread per node would walk up to
// 2R + 1 rows of dependent loads alone.)
__global__ void count_edges(Geometry g, EdgeParams prm, Window w, const unsigned* pos,
                            const unsigned* node_pix, const float* node_d, const unsigned* node_rgb,
                            unsigned* cnt, unsigned long long* eoff) {
  if (staged_idle(g.run_if)) return;
  const unsigned lane = threadIdx.x & 31u;
  const unsigned warps = (gridDim.x * blockDim.x) >> 5;
  const unsigned n = pos[g.P];
  const bool keep = keep_rows(g, w, n);  // grid-uniform
  unsigned* const rows_base = reinterpret_cast<unsigned*>(eoff + n + 1);
  const unsigned per = nodes_a_warp(w);
  if (keep && per > 1) {
    for (unsigned t0 = ((blockIdx.x * blockDim.x + threadIdx.x) >> 5) * per; t0 < n;
         t0 += warps * per) {
      bool leader = false;
      unsigned t = 0;
      const unsigned k = count_packed_rows(g, prm, w, pos, node_pix, node_d, node_rgb, t0, n, lane,
                                           rows_base, &leader, &t);
      if (leader) cnt[t] = k;
    }
    return;
  }
  for (unsigned t = (blockIdx.x * blockDim.x + threadIdx.x) >> 5; t < n; t += warps) {
    const unsigned k = keep ? count_node_rows(g, prm, w, pos, node_pix, node_d, node_rgb, t, lane,
                                              rows_base + t * row_words(w))
                            : node_edge_count(g, prm, w, pos, node_pix, node_d, node_rgb, t, lane);
    if (lane == 0) cnt[t] = k;
  }
}

// A graph call's outcome header (every pipeline's): its frames, how many
// failed, its nodes, edges and filled pixels, its limits.
__device__ __forceinline__ void write_call_outcome(cuda::Outcome* o, unsigned frames,
                                                   unsigned failed, unsigned long long nodes,
                                                   unsigned long long edges,
                                                   unsigned long long filled,
                                                   unsigned long long capacity,
                                                   unsigned long long max_edges) {
  o->code = failed > 0 ? kOverflow : 0;
  o->frames = frames;
  o->frames_failed = failed;
  o->kind = 1;
  o->edges_needed = edges;
  o->edge_capacity = capacity;
  o->max_edges = max_edges;
  o->total.nodes = nodes;
  o->total.edges = edges;
  o->total.filled = filled;
}

// Which frames fit the edge limit, and the call's outcome as far as it is
// known before rasterising. Frames fit as a prefix (edge positions grow with
// the frame); `usable` = the edges of the frames that fit. One block.
//
// cnt != null: the block first scans the node edge counts itself (eoff[t] =
// the edges of nodes before t, t = 0 .. nodes), which spares the three
// launches of count_scan when the pixels are few.
__device__ __forceinline__ unsigned long long warp_inclusive_scan64(unsigned long long v,
                                                                    unsigned lane) {
  for (int o = 1; o < 32; o <<= 1) {
    const unsigned long long u = __shfl_up_sync(0xffffffffu, v, o);
    if (lane >= static_cast<unsigned>(o)) v += u;
  }
  return v;
}

// Exclusive scan of in[0 .. n) into out[0 .. n] (out[n] = the total) by one
// block, kPer items a thread per round. A round's loads are issued together,
// before any store, so out may be in. Two layouts of a round's items, the
// same sums:
//  - one round (n <= kPer * blockDim, a VIO frame's few hundred nodes):
//    thread t the kPer consecutive items from t * kPer, one warp scan of
//    the threads' sums;
//  - more (a LiDAR frame's tens of thousands): warp-striped, warp w the
//    32 * kPer consecutive items from w * 32 * kPer and lane l every 32nd
//    of them from l, so each load and store instruction of a warp covers 32
//    consecutive items (the consecutive layout touches 32 lines an
//    instruction); a warp scan per column. Measured on the H200,
//    2026-12-17: KITTI lidar5 R = 8 209 -> 193 us (plan_frames 45 -> 28 us
//    in ncu), but the 16 warp scans made a teddy VIO frame 2-4 us slower,
//    hence the first layout for one round. This combined code still spills
//    72 bytes at 1,024 threads (ptxas), and a teddy frame measured 1-2 us
//    slower than the consecutive scan alone on a stream, about 5 us in a
//    CUDA graph (H200, 2026-12-17). Separating the layouts (59 registers,
//    no spill; the patch is in git history at 59bb5ba) measured 1-7% faster
//    on VIO frames and 1.5% slower on KITTI lidar5 (H100, 2026-12-17): not
//    taken.
template <unsigned kPer, class In, class Out>
__device__ void block_scan(const In* in, unsigned long long n, Out* out) {
  __shared__ unsigned long long warp_excl[32];
  __shared__ unsigned long long carry;
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned nwarps = (blockDim.x + 31) / 32;
  const bool striped = n > static_cast<unsigned long long>(kPer) * blockDim.x;  // block-uniform
  // Item k of this thread in a round: first + k * stride.
  const unsigned long long first = striped
                                       ? static_cast<unsigned long long>(warp) * 32u * kPer + lane
                                       : static_cast<unsigned long long>(threadIdx.x) * kPer;
  const unsigned stride = striped ? 32u : 1u;
  if (threadIdx.x == 0) carry = 0;
  __syncthreads();
  for (unsigned long long c0 = 0; c0 < n;
       c0 += static_cast<unsigned long long>(kPer) * blockDim.x) {
    const unsigned long long i0 = c0 + first;
    In v[kPer];
#pragma unroll
    for (unsigned k = 0; k < kPer; ++k) {
      const unsigned long long i = i0 + static_cast<unsigned long long>(k) * stride;
      v[k] = i < n ? in[i] : In{0};
    }
    // Each item's exclusive offset within its warp's items, and their total.
    unsigned long long excl[kPer];
    unsigned long long run = 0;
    if (striped) {
#pragma unroll
      for (unsigned k = 0; k < kPer; ++k) {
        const unsigned long long x = static_cast<unsigned long long>(v[k]);
        const unsigned long long incl = warp_inclusive_scan64(x, lane);
        excl[k] = run + incl - x;
        run += __shfl_sync(0xffffffffu, incl, 31);
      }
    } else {
      unsigned long long local = 0;
#pragma unroll
      for (unsigned k = 0; k < kPer; ++k) local += v[k];
      const unsigned long long incl = warp_inclusive_scan64(local, lane);
      unsigned long long e = incl - local;
#pragma unroll
      for (unsigned k = 0; k < kPer; ++k) {
        excl[k] = e;
        e += v[k];
      }
      run = __shfl_sync(0xffffffffu, incl, 31);
    }
    if (lane == 0) warp_excl[warp] = run;
    __syncthreads();
    if (warp == 0) {
      const unsigned long long t = lane < nwarps ? warp_excl[lane] : 0ull;
      const unsigned long long ti = warp_inclusive_scan64(t, lane);
      if (lane < nwarps) warp_excl[lane] = ti - t;
    }
    __syncthreads();
    const unsigned long long base = carry + warp_excl[warp];
#pragma unroll
    for (unsigned k = 0; k < kPer; ++k) {
      const unsigned long long i = i0 + static_cast<unsigned long long>(k) * stride;
      if (i < n) out[i] = static_cast<Out>(base + excl[k]);
    }
    __syncthreads();  // every thread has read carry
    if (threadIdx.x == blockDim.x - 1) carry = base + run;
    __syncthreads();
  }
  if (threadIdx.x == 0) out[n] = static_cast<Out>(carry);
  __syncthreads();
}

// ---- a multi-block exclusive scan of counts, without CUB ---------------------
// (CUB's error checks call cudaGetLastError, which would clear an error the
// application left pending.) Tile sums, a one-block scan of them, then every
// tile again from its offset.
constexpr unsigned kScanItems = 16;                  // per thread
constexpr unsigned kScanTile = kBlock * kScanItems;  // per block

// The items cnt[0 .. n): n = *count (a count on the device) when count is
// given, capped by max, else max. Scanning only the n items that exist (the
// nodes, not every pixel) keeps a batch's scan as small as its hints.
struct CountSource {
  const unsigned* cnt;
  const unsigned* count;
  unsigned long long max;
  const unsigned* run_if;  // as Geometry's
  __device__ unsigned long long n() const {
    return count == nullptr ? max : min(static_cast<unsigned long long>(*count), max);
  }
};

__global__ void scan_tile_sums(CountSource src, unsigned long long* sums) {
  if (staged_idle(src.run_if)) return;
  __shared__ unsigned long long part[kBlock / 32];
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned long long n = src.n();
  for (unsigned long long b = blockIdx.x; b * kScanTile < n; b += gridDim.x) {
    unsigned long long v = 0;
    for (unsigned k = threadIdx.x; k < kScanTile; k += blockDim.x) {
      const unsigned long long i = b * kScanTile + k;
      if (i < n) v += src.cnt[i];
    }
    for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
    if (lane == 0) part[warp] = v;
    __syncthreads();
    if (threadIdx.x == 0) {
      unsigned long long t = 0;
      for (unsigned w = 0; w < kBlock / 32; ++w) t += part[w];
      sums[b] = t;
    }
    __syncthreads();
  }
}

// The tile sums scanned in place; out[n] = the total.
template <class Out>
__global__ void scan_sums(CountSource src, unsigned long long* sums, Out* out) {
  if (staged_idle(src.run_if)) return;
  const unsigned long long n = src.n();
  const unsigned long long tiles = (n + kScanTile - 1) / kScanTile;
  block_scan<4>(sums, tiles, sums);
  if (threadIdx.x == 0) out[n] = static_cast<Out>(sums[tiles]);
}

template <class Out>
__global__ void scan_tiles(CountSource src, const unsigned long long* sums, Out* out) {
  if (staged_idle(src.run_if)) return;
  __shared__ unsigned long long warp_excl[kBlock / 32];
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned long long n = src.n();
  for (unsigned long long b = blockIdx.x; b * kScanTile < n; b += gridDim.x) {
    const unsigned long long i0 =
        b * kScanTile + static_cast<unsigned long long>(threadIdx.x) * kScanItems;
    unsigned v[kScanItems];
    unsigned long long local = 0;
#pragma unroll
    for (unsigned k = 0; k < kScanItems; ++k) {
      v[k] = i0 + k < n ? src.cnt[i0 + k] : 0u;
      local += v[k];
    }
    const unsigned long long incl = warp_inclusive_scan64(local, lane);
    if (lane == 31) warp_excl[warp] = incl;
    __syncthreads();
    if (warp == 0) {
      const unsigned long long t = lane < kBlock / 32 ? warp_excl[lane] : 0ull;
      const unsigned long long ti = warp_inclusive_scan64(t, lane);
      if (lane < kBlock / 32) warp_excl[lane] = ti - t;
    }
    __syncthreads();
    unsigned long long e = sums[b] + warp_excl[warp] + (incl - local);
#pragma unroll
    for (unsigned k = 0; k < kScanItems; ++k) {
      if (i0 + k < n) out[i0 + k] = static_cast<Out>(e);
      e += v[k];
    }
    __syncthreads();  // warp_excl is reused by the next tile
  }
}

unsigned long long scan_tile_count(unsigned long long n) { return (n + kScanTile - 1) / kScanTile; }

// Up to 1024 threads (its one-block scan: 16 counts a thread per round, so
// 23,000 LiDAR nodes take 2 rounds, not 6).
__global__ void __launch_bounds__(1024)
    plan_frames(Geometry g, const unsigned* pos, const unsigned* cnt, unsigned long long* eoff,
                unsigned long long limit, unsigned long long capacity, unsigned long long max_edges,
                cuda::Outcome* oc, unsigned long long* usable) {
  if (staged_idle(g.run_if)) return;
  __shared__ unsigned long long fit_end;
  __shared__ unsigned failed;
  const unsigned nodes = pos[g.P];
  if (cnt != nullptr) block_scan<16>(cnt, nodes, eoff);
  if (threadIdx.x == 0) {
    fit_end = 0;
    failed = 0;
  }
  __syncthreads();
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  unsigned long long my_end = 0;
  unsigned my_failed = 0;
  for (int f = threadIdx.x; f < g.frames; f += blockDim.x) {
    const unsigned n0 = pos[static_cast<unsigned>(f) * g.rc];
    const unsigned n1 = pos[static_cast<unsigned>(f + 1) * g.rc];
    const unsigned long long e0 = eoff[n0], e1 = eoff[n1];
    const bool fits = e1 <= limit;
    fo[f].code = fits ? 0 : kOverflow;
    fo[f].reserved = 0;
    fo[f].stats.nodes = n1 - n0;
    fo[f].stats.edges = e1 - e0;
    fo[f].stats.filled = 0;
    if (fits) {
      my_end = max(my_end, e1);
    } else {
      ++my_failed;
    }
  }
  atomicMax(&fit_end, my_end);
  atomicAdd(&failed, my_failed);
  __syncthreads();
  if (threadIdx.x == 0) {
    *usable = fit_end;
    write_call_outcome(oc, static_cast<unsigned>(g.frames), failed, nodes, eoff[nodes], 0, capacity,
                       max_edges);
  }
}

// The edges themselves, in (i, j) order, for the frames that fit: a warp
// scan over the rows gives each lane where its row's edges start.
__global__ void write_edges(Geometry g, EdgeParams prm, Window w, const unsigned* pos,
                            const unsigned* node_pix, const float* node_d, const unsigned* node_rgb,
                            const unsigned long long* eoff, const unsigned long long* usable,
                            uint2* edges, unsigned long long* keys) {
  if (staged_idle(g.run_if)) return;
  const unsigned long long fit = *usable;
  const unsigned lane = threadIdx.x & 31u;
  const unsigned warps = (gridDim.x * blockDim.x) >> 5;
  const unsigned n = pos[g.P];
  const bool keep = keep_rows(g, w, n);  // as count_edges decided
  const unsigned* const rows_base = reinterpret_cast<const unsigned*>(eoff + n + 1);
  if (keep) {
    write_kept_rows(g, prm, w, pos, node_pix, node_d, node_rgb, 0u, n,
                    static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x,
                    static_cast<unsigned long long>(gridDim.x) * blockDim.x, eoff, fit, rows_base,
                    edges, keys);
    return;
  }
  for (unsigned t = (blockIdx.x * blockDim.x + threadIdx.x) >> 5; t < n; t += warps) {
    const unsigned long long base = eoff[t];
    // Nodes are in frame order: from the first node whose edges start at or
    // past the limit on, no frame fits.
    if (base >= fit) break;
    write_node_edges(g, prm, w, pos, node_pix, node_d, node_rgb, t, lane, base, edges, keys);
  }
}

// The value edge eg writes at pixel (r, c) of its digital line: its step m
// is the distance along the major axis.
__device__ __forceinline__ float value_at(const EdgeGeom& eg, unsigned r, unsigned c) {
  const int m = abs(eg.dr) >= abs(eg.dc) ? abs(static_cast<int>(r) - eg.ra)
                                         : abs(static_cast<int>(c) - eg.ca);
  return line_value(eg.da, eg.dd, m, eg.n);
}

// The value at pixel (r, c) of the edge whose rank w owns it (w not idle):
// its key's edge index, or (sorted: RankMode::kSort) its sorted position.
__device__ __forceinline__ float owned_value(const Geometry& g, const uint2* edges,
                                             const unsigned* node_pix, const float* node_d,
                                             const unsigned long long* sorted, unsigned long long w,
                                             unsigned r, unsigned c) {
  const unsigned long long e = sorted != nullptr ? (sorted[w] & kLow32) : (w & kLow32);
  return value_at(edge_geometry(g, edges[e], node_pix, node_d), r, c);
}

// Edge e's rank key (RankMode::kKey), from its geometry.
__device__ __forceinline__ unsigned long long edge_rank(const EdgeGeom& eg, unsigned long long e,
                                                        bool length2d) {
  EdgeTest te;
  // |dr|, |dc| <= 65535: the square needs 64 bits before it is narrowed.
  te.q = static_cast<std::uint32_t>(static_cast<long long>(eg.dr) * eg.dr +
                                    static_cast<long long>(eg.dc) * eg.dc);
  te.s = edge_s(te.q, eg.dd);
  te.pass = true;
  return edge_key(te, static_cast<std::uint32_t>(e), length2d);
}

// Lanes per edge in the rasterisation: each lane takes every G-th step of
// the digital line, so a long edge is not one thread's chain of atomics.
// kGroup lanes, or 16 or 32 when an edge can have more than 8 steps
// (steps < kmax, the window's largest offset) and every edge still fits in
// one pass of the grid (a VIO frame's 1,500 edges at R = 20, up to 19 steps
// each: one step a lane instead of 3 in a row). The result is an atomic
// minimum: the same for any grouping.
constexpr unsigned kGroup = 8;

// Step m of edge eg's digital line: its row, column and pixel index (the
// spec's floor((2md + n) / 2n) on each axis).
struct LinePixel {
  int r, c;
  unsigned p;
};
// The major axis (|d| = n) moves a pixel a step: its offset
// floor((2mn + n) / 2n) is m (or -m for d = -n), so only the minor axis
// divides (the division is most of a step's arithmetic; tests/test_math.cpp
// checks the identity against the formula).
__device__ __forceinline__ LinePixel line_pixel(const Geometry& g, const EdgeGeom& eg, int m) {
  LinePixel q;
  const bool steep = abs(eg.dr) == eg.n;
  const int minor = line_offset_fast(steep ? eg.dc : eg.dr, eg.n, m);
  const int dr = steep ? (eg.dr > 0 ? m : -m) : minor;
  const int dc = steep ? minor : (eg.dc > 0 ? m : -m);
  q.r = eg.ra + dr;
  q.c = eg.ca + dc;
  q.p = eg.fbase + static_cast<unsigned>(q.r) * g.cols + static_cast<unsigned>(q.c);
  return q;
}

// raster_steps for G > 1 (below): lane `lane` takes steps 1 + lane, 1 + lane + G, ...
template <unsigned G>
__device__ __forceinline__ void raster_every(const Geometry& g, const EdgeGeom& eg,
                                             unsigned long long rank, unsigned lane,
                                             const unsigned* pos, unsigned long long* owner) {
  for (int m = 1 + static_cast<int>(lane); m < eg.n; m += static_cast<int>(G)) {
    const unsigned p = line_pixel(g, eg, m).p;
    // Owner values only decrease, so a read (even a stale one) at or below
    // our rank means the atomic cannot win: skip it. Exact, and it spares
    // most of the contended atomics when many edges cross a pixel. Stale
    // reads are fine, so it goes through L1 (ldca): the edges of nearby
    // nodes run on the same multiprocessor and read the same pixels. (L1 is
    // not coherent within a launch, but what it can hold is a value the
    // owner had since it was set idle: every kernel that reads owners here
    // set them idle in an earlier launch, or before a grid or block barrier
    // that no read of them precedes, and after that they only decrease.)
    if (__ldca(owner + p) <= rank) continue;
    // An input hint is never written (without pos, the block-a-frame
    // pipeline: its owner is 0, below every rank). Tested after the owner:
    // on a LiDAR-like frame at R = 20 a pixel is on about 85 lines, and all
    // but a few of its steps stop at the owner's read, so the two loads of
    // pos (scattered, as every step's are) run only where the atomic might
    // win (the step's memory requests bound this loop).
    if (pos != nullptr && pos[p + 1] != pos[p]) continue;
    atomicMin(owner + p, rank);
  }
}

// One edge's share of the rasterisation for lane `lane` of its G: every
// G-th step of its digital line takes the atomic minimum of `rank` there.
// With G = 1, kAhead steps' owners are read at a time.
template <unsigned G, int kAhead = 4>
__device__ __forceinline__ void raster_steps(const Geometry& g, const EdgeGeom& eg,
                                             unsigned long long rank, unsigned lane,
                                             const unsigned* pos, unsigned long long* owner) {
  if constexpr (G == 1) {
    // A lane walks the whole line (many edges: raster_lanes), the minor
    // axis without a division: its numerator 2md + n is q 2n + rem with
    // 0 <= rem < 2n, and each step adds 2d (|2d| <= 2n), which moves q by
    // at most one; the major axis moves a pixel a step. So q is
    // floor((2md + n) / 2n) exactly (tests: every CPU = CUDA case).
    const bool steep = abs(eg.dr) == eg.n;
    const int n2 = 2 * eg.n, inc = 2 * (steep ? eg.dc : eg.dr);
    const bool forward = (steep ? eg.dr : eg.dc) > 0;
    const unsigned major = steep ? (forward ? g.cols : 0u - g.cols) : (forward ? 1u : ~0u);
    const unsigned minor = steep ? 1u : g.cols;
    unsigned p = eg.fbase + static_cast<unsigned>(eg.ra) * g.cols + static_cast<unsigned>(eg.ca);
    int rem = eg.n;  // m = 0: n = 0 * 2n + n
    // kAhead steps at a time: their owners read together (a read before an
    // earlier step's atomic is only staler, which the test allows). The
    // staged raster_min reads 4 ahead, the fused kernel 8 (H100, session
    // 30: KITTI 5% LiDAR at R = 20 303 / 313 us staged with 4 / 8, 358 / 340
    // fused; 2 was no better anywhere).
    for (int m0 = 1; m0 < eg.n; m0 += kAhead) {
      unsigned at[kAhead];
      unsigned long long seen[kAhead];
#pragma unroll
      for (int k = 0; k < kAhead; ++k) {
        rem += inc;
        const int dq = rem >= n2 ? 1 : (rem < 0 ? -1 : 0);
        rem -= dq * n2;
        p += major + static_cast<unsigned>(dq) * minor;
        at[k] = p;
        seen[k] = m0 + k < eg.n ? __ldca(owner + p) : 0ull;  // 0: past the end
      }
#pragma unroll
      for (int k = 0; k < kAhead; ++k) {
        if (seen[k] <= rank) continue;  // as below
        if (pos != nullptr && pos[at[k] + 1] != pos[at[k]]) continue;
        atomicMin(owner + at[k], rank);
      }
    }
  } else {
    raster_every<G>(g, eg, rank, lane, pos, owner);
  }
}

// Pass 1 of the rasterisation: per pixel, the minimum rank (key or sorted
// position) of the edges covering it. G lanes an edge, a compile-time
// constant (a runtime stride measured 18-37% slower on the H200's LiDAR
// frames at R = 20, which are bound by this loop).
template <unsigned G, int kAhead = 4>
__device__ __forceinline__ void raster_edges(const Geometry& g, bool length2d,
                                             unsigned long long total, const uint2* edges,
                                             const unsigned* node_pix, const float* node_d,
                                             const unsigned* pos, const unsigned long long* sorted,
                                             unsigned long long* owner) {
  const unsigned long long gid =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  const unsigned lane = static_cast<unsigned>(gid % G);
  const unsigned long long groups = static_cast<unsigned long long>(gridDim.x) * blockDim.x / G;
  for (unsigned long long k = gid / G; k < total; k += groups) {
    unsigned long long e, rank;
    if (sorted != nullptr) {
      e = sorted[k] & kLow32;
      rank = k;
    } else {
      e = k;
    }
    const EdgeGeom eg = edge_geometry(g, edges[e], node_pix, node_d);
    if (sorted == nullptr) rank = edge_rank(eg, e, length2d);
    raster_steps<G, kAhead>(g, eg, rank, lane, pos, owner);
  }
}

// The lanes an edge gets (see kGroup), for the grid's threads.
__device__ __forceinline__ unsigned raster_group(int kmax, unsigned long long total) {
  const unsigned long long threads = static_cast<unsigned long long>(gridDim.x) * blockDim.x;
  const int steps = kmax - 1;  // the most steps an edge can have (n <= kmax)
  if (steps > 16 && (total << 5) <= threads) return 32;
  if (steps > 8 && (total << 4) <= threads) return 16;
  return kGroup;
}

// The rasterisation's lanes an edge: raster_group's, or one where the edges
// are at least the grid's threads (LiDAR-like frames), so that each edge's
// geometry is loaded and computed once instead of once a lane.
__device__ __forceinline__ unsigned raster_lanes(int kmax, unsigned long long total) {
  const unsigned long long threads = static_cast<unsigned long long>(gridDim.x) * blockDim.x;
  return total >= threads ? 1u : raster_group(kmax, total);
}

__global__ void raster_min(Geometry g, bool length2d, int kmax, const unsigned long long* usable,
                           const uint2* edges, const unsigned* node_pix, const float* node_d,
                           const unsigned* pos, const unsigned long long* sorted,
                           unsigned long long* owner) {
  if (staged_idle(g.run_if)) return;
  const unsigned long long total = *usable;
  const unsigned lanes = raster_lanes(kmax, total);
  if (lanes == 1) {
    raster_edges<1>(g, length2d, total, edges, node_pix, node_d, pos, sorted, owner);
  } else if (lanes == 32) {
    raster_edges<32>(g, length2d, total, edges, node_pix, node_d, pos, sorted, owner);
  } else if (lanes == 16) {
    raster_edges<16>(g, length2d, total, edges, node_pix, node_d, pos, sorted, owner);
  } else {
    raster_edges<kGroup>(g, length2d, total, edges, node_pix, node_d, pos, sorted, owner);
  }
}

// The per-pixel tail's pass 2 (calls of up to kEdgeTailPixels pixels):
// every pixel once. Input hints stay, owned pixels take their winning edge's
// value, the rest is 0; a frame that did not fit keeps its sanitised input.
__global__ void finalize(Geometry g, PlaneDev in, char* out_base, std::size_t out_pitch,
                         std::size_t out_stride, const uint2* edges, const unsigned* node_pix,
                         const float* node_d, const unsigned long long* sorted,
                         const unsigned long long* owner, cuda::Outcome* oc,
                         cuda::Outcome* publish) {
  if (staged_idle(g.run_if)) return;
  const std::uint64_t p64 = pixel_index();
  const bool inside = p64 < g.P;
  const unsigned p = inside ? static_cast<unsigned>(p64) : g.P - 1;
  unsigned f = 0, r = 0, c = 0;
  split(g, p, &f, &r, &c);
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  bool filled = false;
  if (inside) {
    // The three loads are independent: issued together, a pixel waits one
    // memory latency for them, not three in a row.
    const float v = *in.at(f, r, c);
    const std::int32_t code = fo[f].code;
    const unsigned long long w = owner[p];
    float o = 0.f;
    if (is_hint(v)) {
      o = v;
    } else if (code == 0) {
      if (w != kIdle) {
        o = owned_value(g, edges, node_pix, node_d, sorted, w, r, c);
        filled = true;
      }
    }
    *reinterpret_cast<float*>(out_base + f * out_stride + r * out_pitch +
                              static_cast<std::size_t>(c) * sizeof(float)) = o;
  }
  // One pair of atomics per block when the block's pixels lie in one frame
  // (a KITTI frame: 1,820 blocks, not 14,500 warps, adding to the same two
  // words), else one per warp when the warp's pixels do.
  auto* total = reinterpret_cast<unsigned long long*>(&oc->total.filled);
  const unsigned filled_mask = __ballot_sync(0xffffffffu, filled);
  const unsigned b0 = blockIdx.x * blockDim.x;  // < P: the grid is ceil(P / blockDim)
  const unsigned b1 = static_cast<unsigned>(
      min(static_cast<unsigned long long>(b0) + blockDim.x, static_cast<unsigned long long>(g.P)) -
      1);
  if (b0 / g.rc == b1 / g.rc) {  // block-uniform
    __shared__ unsigned block_filled;
    if (threadIdx.x == 0) block_filled = 0;
    __syncthreads();
    if ((threadIdx.x & 31u) == 0 && filled_mask != 0) atomicAdd(&block_filled, __popc(filled_mask));
    __syncthreads();
    if (threadIdx.x == 0 && block_filled != 0) {
      const unsigned long long k = block_filled;
      atomicAdd(reinterpret_cast<unsigned long long*>(&fo[b0 / g.rc].stats.filled), k);
      atomicAdd(total, k);
    }
  } else if (__all_sync(0xffffffffu, f == __shfl_sync(0xffffffffu, f, 0))) {
    if ((threadIdx.x & 31u) == 0 && filled_mask != 0) {
      const unsigned long long k = static_cast<unsigned long long>(__popc(filled_mask));
      atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled), k);
      atomicAdd(total, k);
    }
  } else if (filled) {
    atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled), 1ull);
    atomicAdd(total, 1ull);
  }
  // publish (the caller's outcome, where the stream can write it): the last
  // block to finish (a ticket in frame 0's reserved word, which plan_frames
  // zeroed) copies the outcome there, instead of a memcpy after the launch.
  if (publish == nullptr) return;  // launch-uniform
  __shared__ bool last;
  __threadfence();  // this thread's counts before the block's ticket
  __syncthreads();
  if (threadIdx.x == 0) last = atomicAdd(&fo[0].reserved, 1u) == gridDim.x - 1;
  __syncthreads();
  if (!last) return;
  __threadfence();
  copy_outcome(oc, publish, static_cast<int>(g.frames));
}

// Before raster_min: idle owners wherever an edge can write (every pixel,
// or the steps of every usable edge). The scratch holds nothing from an
// earlier call, and no other pixel's owner is read.
__global__ void clear_owners(Geometry g, int kmax, const unsigned long long* usable,
                             const uint2* edges, const unsigned* node_pix, const float* node_d,
                             unsigned long long* owner) {
  if (staged_idle(g.run_if)) return;
  const unsigned long long total = *usable;
  const unsigned long long gid =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  const unsigned long long threads = static_cast<unsigned long long>(gridDim.x) * blockDim.x;
  if (owners_by_pixels(g, kmax, total)) {
    for (unsigned long long p = gid; p < g.P; p += threads) owner[p] = kIdle;
    return;
  }
  const unsigned lane = static_cast<unsigned>(gid % kGroup);
  for (unsigned long long e = gid / kGroup; e < total; e += threads / kGroup) {
    const EdgeGeom eg = edge_geometry(g, edges[e], node_pix, node_d);
    for (int m = 1 + static_cast<int>(lane); m < eg.n; m += static_cast<int>(kGroup))
      owner[line_pixel(g, eg, m).p] = kIdle;
  }
}

// One edge's share of the winners' values for lane `lane` of its G (both
// pipelines): each pixel of every G-th step whose owner is `rank` (an input
// hint's owner stays idle, which is no edge's rank) gets the edge's value
// there, in row r of frame f of out; returns the pixels written. L2 reads:
// the fused kernel's other blocks wrote the owners before its barrier.
template <unsigned G>
__device__ __forceinline__ unsigned resolve_steps(const Geometry& g, const EdgeGeom& eg,
                                                  unsigned long long rank, unsigned lane,
                                                  const unsigned long long* owner,
                                                  const OutDev& out, unsigned f) {
  unsigned won = 0;
  for (int m = 1 + static_cast<int>(lane); m < eg.n; m += static_cast<int>(G)) {
    const LinePixel q = line_pixel(g, eg, m);
    if (__ldcg(owner + q.p) != rank) continue;
    out.row(f, static_cast<unsigned>(q.r))[q.c] = line_value(eg.da, eg.dd, m, eg.n);
    ++won;
  }
  return won;
}

// Adds each lane's `won` pixels to its frame's count: one atomic a warp
// where the warp's lanes are in one frame, else one a lane. Every lane of
// the warp calls it.
__device__ __forceinline__ void add_filled(cuda::FrameOutcome* fo, unsigned f, unsigned won) {
  if (__all_sync(0xffffffffu, f == __shfl_sync(0xffffffffu, f, 0))) {
    const unsigned t = warp_sum(won);
    if ((threadIdx.x & 31u) == 0 && t != 0) {
      atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled),
                static_cast<unsigned long long>(t));
    }
  } else if (won != 0) {
    atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled),
              static_cast<unsigned long long>(won));
  }
}

// The pixels an edge won, along the edges, G lanes an edge: each step whose
// owner is the edge's rank (an input hint's owner stays idle, no edge's
// rank) gets the edge's value there. The warp's lanes loop together (for
// add_filled).
template <unsigned G>
__device__ __forceinline__ void resolve_along(const Geometry& g, bool length2d,
                                              unsigned long long total, const uint2* edges,
                                              const unsigned* node_pix, const float* node_d,
                                              const unsigned long long* sorted,
                                              const unsigned long long* owner, const OutDev& out,
                                              cuda::FrameOutcome* fo) {
  const unsigned long long gid =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  const unsigned lane = static_cast<unsigned>(gid % G);
  const unsigned long long groups = static_cast<unsigned long long>(gridDim.x) * blockDim.x / G;
  const unsigned long long warp0 = (gid / 32) * (32 / G);  // the warp's first group
  for (unsigned long long kb = warp0; kb < total; kb += groups) {
    const unsigned long long k = kb + (gid % 32) / G;
    unsigned won = 0, f = 0;
    if (k < total) {
      const unsigned long long e = sorted != nullptr ? (sorted[k] & kLow32) : k;
      const EdgeGeom eg = edge_geometry(g, edges[e], node_pix, node_d);
      const unsigned long long rank = sorted != nullptr ? k : edge_rank(eg, e, length2d);
      f = eg.fbase / g.rc;
      won = resolve_steps<G>(g, eg, rank, lane, owner, out, f);
    }
    // Lanes past the end take lane 0's frame (lane 0 is always inside).
    const unsigned f0 = __shfl_sync(0xffffffffu, f, 0);
    add_filled(fo, k < total ? f : f0, won);
  }
}

// After raster_min: every pixel an edge won gets that edge's value (by
// pixels or along the edges, as clear_owners chose), and is counted in its
// frame; the last block to finish totals the frames and writes the caller's
// outcome (publish), where the stream can write it.
__global__ void resolve_owners(Geometry g, bool length2d, int kmax,
                               const unsigned long long* usable, const uint2* edges,
                               const unsigned* node_pix, const float* node_d,
                               const unsigned long long* sorted, const unsigned long long* owner,
                               OutDev out, cuda::Outcome* oc, cuda::Outcome* publish) {
  if (staged_idle(g.run_if)) return;
  const unsigned long long total = *usable;
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  if (owners_by_pixels(g, kmax, total)) {
    const unsigned long long threads = static_cast<unsigned long long>(gridDim.x) * blockDim.x;
    // Rounds of whole warps, so that add_filled sees every lane.
    for (unsigned long long p0 =
             static_cast<unsigned long long>(blockIdx.x) * blockDim.x + (threadIdx.x & ~31u);
         p0 < g.P; p0 += threads) {
      const unsigned long long p = p0 + (threadIdx.x & 31u);
      unsigned f = 0, won = 0;
      if (p < g.P) {
        unsigned r = 0, c = 0;
        split(g, static_cast<unsigned>(p), &f, &r, &c);
        const unsigned long long w = owner[p];
        if (w != kIdle) {
          out.row(f, r)[c] = owned_value(g, edges, node_pix, node_d, sorted, w, r, c);
          won = 1;
        }
      }
      const unsigned f0 = __shfl_sync(0xffffffffu, f, 0);  // lane 0 is always inside
      add_filled(fo, p < g.P ? f : f0, won);
    }
  } else {
    const unsigned lanes = raster_group(kmax, total);
    if (lanes == 32) {
      resolve_along<32>(g, length2d, total, edges, node_pix, node_d, sorted, owner, out, fo);
    } else if (lanes == 16) {
      resolve_along<16>(g, length2d, total, edges, node_pix, node_d, sorted, owner, out, fo);
    } else {
      resolve_along<kGroup>(g, length2d, total, edges, node_pix, node_d, sorted, owner, out, fo);
    }
  }
  // The last block: the frames' total (their counts are final once every
  // block has taken its ticket, in frame 0's reserved word, which
  // plan_frames zeroed), then the caller's copy.
  __shared__ bool last;
  __shared__ unsigned long long sum;
  __threadfence();  // this thread's counts before the block's ticket
  __syncthreads();
  if (threadIdx.x == 0) {
    last = atomicAdd(&fo[0].reserved, 1u) == gridDim.x - 1;
    sum = 0;
  }
  __syncthreads();
  if (!last) return;
  __threadfence();
  unsigned long long t = 0;
  for (int f = static_cast<int>(threadIdx.x); f < g.frames; f += static_cast<int>(blockDim.x))
    t += __ldcg(reinterpret_cast<const unsigned long long*>(&fo[f].stats.filled));
  atomicAdd(&sum, t);
  __syncthreads();
  if (threadIdx.x == 0) {
    oc->total.filled = sum;
    fo[0].reserved = 0;
  }
  __syncthreads();
  if (publish != nullptr) copy_outcome(oc, publish, static_cast<int>(g.frames));
}

// ---- one frame in one launch --------------------------------------------------
// The staged pipeline above is 7 launches of a few microseconds each, which
// is what a VIO frame costs (its work is microseconds in all). A one-frame
// call with RankMode::kKey runs the same stages in one cooperative launch
// (every block resident at once), with grid-wide barriers between them:
//  A. every warp counts the hints of its run of consecutive segments (its
//     first segment's values stay in registers over the barrier), sets
//     their pixels' owners idle and writes their sanitised output
//     (clear_segment), and each block totals its warps;
//  B. node numbers from the blocks' totals: pos and the nodes, as
//     scatter_nodes (place_segment);
//  C. block b counts the edges of the b-th run of nodes, a warp a node, as
//     count_edges, and totals them;
//  D. edge offsets (the blocks before, then the block's own scan of its
//     nodes) and, when the frame fits the limit, its edges, as write_edges;
//  E. the rasterisation's atomic minimum, as raster_min;
//  F. every edge again: each pixel it won (its own key is the minimum) gets
//     its value (the output holds the sanitised input from B; a pixel no
//     edge won keeps its 0) and is counted; the last block to finish writes
//     the outcome.
// Every stage calls the staged kernels' functions for its arithmetic, so
// both pipelines give the same bits.
constexpr unsigned kFusedThreads = 512;
constexpr unsigned kFusedWarps = kFusedThreads / 32;

struct FusedArgs {
  Geometry g;  // one frame
  PlaneDev in;
  ImageDev img;
  EdgeParams prm;
  Window w;
  Segments sg;
  char* out;
  std::size_t out_pitch;
  unsigned* pos;
  unsigned* node_pix;
  float* node_d;
  unsigned* node_rgb;
  unsigned* cnt;
  unsigned long long* eoff;
  unsigned long long* owner;
  uint2* edges;
  FusedCarve f;
  unsigned long long limit, capacity, max_edges;
  cuda::Outcome* oc;
  cuda::Outcome* publish;  // the caller's outcome where the kernel can write it, else null
};

// The fused kernel's output (one frame) as an OutDev.
__device__ __forceinline__ OutDev frame_out(const FusedArgs& a) {
  return OutDev{a.out, a.out_pitch, 0};
}

// The block's sum of v, in every thread (red: one word a warp, shared).
__device__ __forceinline__ unsigned long long block_sum(unsigned long long v,
                                                        unsigned long long* red) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  __syncthreads();  // red's last use is over
  if ((threadIdx.x & 31u) == 0) red[threadIdx.x >> 5] = v;
  __syncthreads();
  unsigned long long t = 0;
  for (unsigned k = 0; k < blockDim.x / 32; ++k) t += red[k];
  return t;
}

// The block's inclusive scan of x in thread order; *total = the block's sum.
__device__ __forceinline__ unsigned long long block_inclusive_scan(unsigned long long x,
                                                                   unsigned long long* red,
                                                                   unsigned long long* total) {
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned long long incl = warp_inclusive_scan64(x, lane);
  __syncthreads();
  if (lane == 31) red[warp] = incl;
  __syncthreads();
  unsigned long long before = 0, t = 0;
  for (unsigned k = 0; k < blockDim.x / 32; ++k) {
    const unsigned long long y = red[k];
    if (k < warp) before += y;
    t += y;
  }
  *total = t;
  return before + incl;
}

// Of the per-block totals written before the last barrier: those of the
// blocks before this one, and all of them (every thread gets both).
template <class T>
__device__ __forceinline__ void blocks_before(const T* per_block, unsigned long long* red,
                                              unsigned long long* before, unsigned long long* all) {
  unsigned long long b = 0, t = 0;
  for (unsigned k = threadIdx.x; k < gridDim.x; k += blockDim.x) {
    const unsigned long long x = __ldcg(per_block + k);
    t += x;
    if (k < blockIdx.x) b += x;
  }
  *before = block_sum(b, red);
  *all = block_sum(t, red);
}

// Stage F for G lanes an edge: each pixel whose owner is this edge's key
// gets the edge's value; returns the pixels this thread wrote.
template <unsigned G>
__device__ __forceinline__ unsigned resolve_edges(const FusedArgs& a, unsigned long long total) {
  const unsigned long long gid =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  const unsigned lane = static_cast<unsigned>(gid % G);
  const unsigned long long groups = static_cast<unsigned long long>(gridDim.x) * blockDim.x / G;
  unsigned won = 0;
  for (unsigned long long e = gid / G; e < total; e += groups) {
    const EdgeGeom eg = edge_geometry(a.g, a.edges[e], a.node_pix, a.node_d);
    won += resolve_steps<G>(a.g, eg, edge_rank(eg, e, a.prm.length2d), lane, a.owner, frame_out(a),
                            0u);
  }
  return won;
}

// Stage F by pixels: each pixel an edge won (its owner is not idle; an
// input hint's never leaves idle) gets that edge's value at its step, as
// resolve_owners computes it; returns the pixels this thread wrote. For frames
// whose edges take more steps than a quarter of the pixels (LiDAR-like),
// where walking every edge again costs more than one pass over the frame.
__device__ __forceinline__ unsigned resolve_pixels(const FusedArgs& a) {
  const unsigned long long stride = static_cast<unsigned long long>(gridDim.x) * blockDim.x;
  unsigned won = 0;
  for (unsigned long long p =
           static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
       p < a.g.P; p += stride) {
    const unsigned long long w = __ldcg(a.owner + p);
    if (w == kIdle) continue;
    unsigned f = 0, r = 0, c = 0;
    split(a.g, static_cast<unsigned>(p), &f, &r, &c);
    frame_out(a).row(0, r)[c] = owned_value(a.g, a.edges, a.node_pix, a.node_d, nullptr, w, r, c);
    ++won;
  }
  return won;
}

__device__ __forceinline__ void write_frame_outcome(cuda::Outcome* o, unsigned long long nodes,
                                                    unsigned long long edges,
                                                    unsigned long long filled, bool fits,
                                                    unsigned long long capacity,
                                                    unsigned long long max_edges) {
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(o + 1);
  fo->code = fits ? 0 : kOverflow;
  fo->reserved = 0;
  fo->stats.nodes = nodes;
  fo->stats.edges = edges;
  fo->stats.filled = filled;
  write_call_outcome(o, 1, fits ? 0 : 1, nodes, edges, filled, capacity, max_edges);
}

// ---- VIO frames: each block draws its own edges ---------------------------
// Where every block has a node a warp at most and the windows at most 32
// rows (grid-uniform: kmax <= 31 and nodes <= 16 a block; a VIO frame's few
// hundred nodes over the grid's thousands of warps), a block finds its
// nodes' edges (a warp a node, a lane a window row), keeps them in shared
// memory and rasterises them itself, with no barrier between. Its rank
// keys' low word is t * nodes + j, not the edge's position in the list:
// both order the edges as (t, j) does, so every pixel's winner is the same,
// and a block needs no other block's edge count to rank its own (nodes <=
// 16 * kMaxFusedBlocks, so t * nodes + j fits 32 bits). Stages C, D and E
// are one, the edge list is not written, and stage F reads the block's own
// edges and their geometry from shared memory. A block with more edges than
// it holds writes them to the scratch's edge list instead, at a place
// claimed by an atomic add (claims add up to at most the frame's edges, so
// when the frame fits every claim does).
constexpr unsigned kOwnEdges = 512;

__device__ __forceinline__ bool own_edges(const Window& w, unsigned nodes) {
  static_assert(16ull * kMaxFusedBlocks * 16ull * kMaxFusedBlocks < (1ull << 32),
                "t * nodes + j must fit the key's low word");
  return w.kmax <= 31 && nodes <= kFusedWarps * gridDim.x;
}

struct OwnEdges {
  uint2 ij[kOwnEdges];
  EdgeGeom geo[kOwnEdges];  // stage E's geometry for stage F
  unsigned count;
  unsigned long long at;
};

struct OwnList {
  const uint2* ij;  // the block's edges (t, j); null where the frame cannot fit
  EdgeGeom* geo;    // their geometry, or null (kept only in shared memory)
  unsigned count;   // the block's edges
};

// The block's edges, in any order (the keys do not depend on it).
__device__ __forceinline__ OwnList own_find(const FusedArgs& a, OwnEdges& oe, unsigned n0,
                                            unsigned n1, unsigned lane, unsigned warp) {
  if (threadIdx.x == 0) oe.count = 0;
  __syncthreads();
  const unsigned t = n0 + warp;
  bool walks = false;
  Query q{};
  RowSpan sp{};
  if (t < n1) {  // warp-uniform
    q = load_query(a.g, a.prm, t, a.node_pix, a.node_d, a.node_rgb);
    if (static_cast<int>(lane) <= last_row(a.g, a.w, q)) {
      sp = row_span(a.g, a.w, a.pos, q, static_cast<int>(lane));
      walks = true;
    }
  }
  if (walks) {
    row_walk(a.prm, a.node_pix, a.node_d, a.node_rgb, q, sp, [&](unsigned j, const EdgeTest&) {
      const unsigned i = atomicAdd(&oe.count, 1u);
      if (i < kOwnEdges) oe.ij[i] = make_uint2(t, j);
    });
  }
  __syncthreads();
  OwnList list{oe.ij, oe.geo, oe.count};
  if (list.count <= kOwnEdges) return list;  // block-uniform
  __syncthreads();                           // every thread has read the count
  if (threadIdx.x == 0) {
    oe.at = atomicAdd(a.f.claim, static_cast<unsigned long long>(list.count));
    oe.count = 0;
  }
  __syncthreads();
  list.geo = nullptr;
  if (oe.at + list.count > a.limit) {
    list.ij = nullptr;  // the frame does not fit: nothing to draw
    return list;
  }
  uint2* const at = a.edges + oe.at;
  if (walks) {
    row_walk(a.prm, a.node_pix, a.node_d, a.node_rgb, q, sp,
             [&](unsigned j, const EdgeTest&) { at[atomicAdd(&oe.count, 1u)] = make_uint2(t, j); });
  }
  __syncthreads();  // the list, for the block's threads
  list.ij = at;
  return list;
}

// The lanes an edge gets among the block's threads (as raster_group).
__device__ __forceinline__ unsigned own_group(int kmax, unsigned count) {
  const int steps = kmax - 1;
  const unsigned long long k = count;
  if (steps > 16 && (k << 5) <= kFusedThreads) return 32;
  if (steps > 8 && (k << 4) <= kFusedThreads) return 16;
  return kGroup;
}

__device__ __forceinline__ unsigned long long own_rank(const EdgeGeom& eg, uint2 ij, unsigned nodes,
                                                       bool length2d) {
  return edge_rank(eg, static_cast<unsigned long long>(ij.x) * nodes + ij.y, length2d);
}

// Stage E on the block's own edges, G lanes an edge.
template <unsigned G>
__device__ __forceinline__ void own_raster(const FusedArgs& a, const OwnList& list,
                                           unsigned nodes) {
  const unsigned lane = threadIdx.x % G;
  for (unsigned k = threadIdx.x / G; k < list.count; k += kFusedThreads / G) {
    const uint2 ij = list.ij[k];
    const EdgeGeom eg = edge_geometry(a.g, ij, a.node_pix, a.node_d);
    if (list.geo != nullptr && lane == 0) list.geo[k] = eg;
    raster_steps<G>(a.g, eg, own_rank(eg, ij, nodes, a.prm.length2d), lane, a.pos, a.owner);
  }
}

// Stage F on the block's own edges (the same lanes as own_raster); returns
// the pixels this thread wrote.
template <unsigned G>
__device__ __forceinline__ unsigned own_resolve(const FusedArgs& a, const OwnList& list,
                                                unsigned nodes) {
  const unsigned lane = threadIdx.x % G;
  unsigned won = 0;
  for (unsigned k = threadIdx.x / G; k < list.count; k += kFusedThreads / G) {
    const uint2 ij = list.ij[k];
    const EdgeGeom eg =
        list.geo != nullptr ? list.geo[k] : edge_geometry(a.g, ij, a.node_pix, a.node_d);
    won += resolve_steps<G>(a.g, eg, own_rank(eg, ij, nodes, a.prm.length2d), lane, a.owner,
                            frame_out(a), 0u);
  }
  return won;
}

__global__ void __launch_bounds__(kFusedThreads, 2) graph_fused(FusedArgs a) {
  cg::grid_group grid = cg::this_grid();
  __shared__ unsigned long long red[kFusedWarps];
  __shared__ unsigned warp_nodes[kFusedWarps];
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;

  // A. hints a warp (a run of consecutive segments) and a block
  const unsigned long long warps = static_cast<unsigned long long>(gridDim.x) * kFusedWarps;
  const unsigned long long gw = static_cast<unsigned long long>(blockIdx.x) * kFusedWarps + warp;
  // Warp gw's run: segments [gw * S / warps, (gw + 1) * S / warps), so a
  // frame with fewer segments than warps spreads them over every block.
  const unsigned long long s0 = a.sg.count * gw / warps;
  const unsigned long long s1 = a.sg.count * (gw + 1) / warps;
  unsigned f0 = 0, r0 = 0, c00 = 0;
  float v0[kPerLane] = {};
  unsigned k = 0;
  auto out_row = [&](unsigned r) {
    return reinterpret_cast<float*>(a.out + static_cast<std::size_t>(r) * a.out_pitch);
  };
  if (s0 < s1) {
    load_segment(a.g, a.in, a.sg, s0, lane, &f0, &r0, &c00, v0);
    clear_segment(a.g, f0, r0, c00, v0, lane, a.owner, out_row(r0));
  }
#pragma unroll
  for (unsigned i = 0; i < kPerLane; ++i) k += is_hint(v0[i]) ? 1u : 0u;
  for (unsigned long long s = s0 + 1; s < s1; ++s) {
    unsigned f, r, c0;
    float v[kPerLane];
    load_segment(a.g, a.in, a.sg, s, lane, &f, &r, &c0, v);
    clear_segment(a.g, f, r, c0, v, lane, a.owner, out_row(r));
#pragma unroll
    for (unsigned i = 0; i < kPerLane; ++i) k += is_hint(v[i]) ? 1u : 0u;
  }
  k = warp_sum(k);
  if (lane == 0) warp_nodes[warp] = k;
  if (blockIdx.x == 0 && threadIdx.x == 0) {
    *a.f.filled = 0;
    *a.f.ticket = 0;
    *a.f.claim = 0;
  }
  __syncthreads();
  if (threadIdx.x == 0) {
    unsigned t = 0;
    for (unsigned w = 0; w < kFusedWarps; ++w) t += warp_nodes[w];
    a.f.blk_nodes[blockIdx.x] = t;
  }
  grid.sync();

  // B. node numbers, nodes, pos
  unsigned long long before = 0, all = 0;
  blocks_before(a.f.blk_nodes, red, &before, &all);
  const unsigned nodes = static_cast<unsigned>(all);
  unsigned base = static_cast<unsigned>(before);
  for (unsigned w = 0; w < warp; ++w) base += warp_nodes[w];
  if (s0 < s1) {
    base = place_segment(a.g, a.img, f0, r0, c00, v0, lane, base, a.pos, a.node_pix, a.node_d,
                         a.node_rgb, nullptr, nullptr);
  }
  for (unsigned long long s = s0 + 1; s < s1; ++s) {
    unsigned f, r, c0;
    float v[kPerLane];
    // (Sanitised in place, where out is the input: the same hints.)
    load_segment(a.g, a.in, a.sg, s, lane, &f, &r, &c0, v);
    base = place_segment(a.g, a.img, f, r, c0, v, lane, base, a.pos, a.node_pix, a.node_d,
                         a.node_rgb, nullptr, nullptr);
  }
  if (blockIdx.x == 0 && threadIdx.x == 0) a.pos[a.g.P] = nodes;
  grid.sync();

  // C. edges a node (block b: the b-th run of nodes), and a block
  const unsigned n0 =
      static_cast<unsigned>(static_cast<unsigned long long>(nodes) * blockIdx.x / gridDim.x);
  const unsigned n1 =
      static_cast<unsigned>(static_cast<unsigned long long>(nodes) * (blockIdx.x + 1) / gridDim.x);
  unsigned long long edges = 0;
  bool fits = false;
  unsigned won = 0;
  if (own_edges(a.w, nodes)) {  // grid-uniform
    // C, D and E at once: each block draws its own edges.
    __shared__ OwnEdges oe;
    const OwnList list = own_find(a, oe, n0, n1, lane, warp);
    if (list.ij != nullptr) {
      const unsigned lanes = own_group(a.w.kmax, list.count);
      if (lanes == 32) {
        own_raster<32>(a, list, nodes);
      } else if (lanes == 16) {
        own_raster<16>(a, list, nodes);
      } else {
        own_raster<kGroup>(a, list, nodes);
      }
    }
    if (threadIdx.x == 0) a.f.blk_edges[blockIdx.x] = list.count;
    grid.sync();

    // F. the winners' values, from each block's own edges
    unsigned long long before = 0;
    blocks_before(a.f.blk_edges, red, &before, &edges);
    fits = edges <= a.limit;  // grid-uniform; then every block's list is there
    if (fits) {
      const unsigned lanes = own_group(a.w.kmax, list.count);
      if (lanes == 32) {
        won = own_resolve<32>(a, list, nodes);
      } else if (lanes == 16) {
        won = own_resolve<16>(a, list, nodes);
      } else {
        won = own_resolve<kGroup>(a, list, nodes);
      }
    }
  } else {
    // Where the window rows' edges start, kept for stage D where they fit
    // (rows_fit, grid-uniform): then stage D walks each window once, not
    // twice.
    const unsigned long long rw = row_words(a.w);
    const bool keep_rows = rows_fit(a.g, a.w, nodes);
    unsigned* const rows_base = reinterpret_cast<unsigned*>(a.eoff + nodes + 1);
    unsigned long long mine = 0;
    const unsigned per = keep_rows ? nodes_a_warp(a.w) : 1u;
    for (unsigned t0 = n0 + warp * per; per > 1 && t0 < n1; t0 += kFusedWarps * per) {
      bool leader = false;
      unsigned t = 0;
      const unsigned kc = count_packed_rows(a.g, a.prm, a.w, a.pos, a.node_pix, a.node_d,
                                            a.node_rgb, t0, n1, lane, rows_base, &leader, &t);
      if (leader) {
        a.cnt[t] = kc;
        mine += kc;
      }
    }
    for (unsigned t = n0 + warp; per == 1 && t < n1; t += kFusedWarps) {
      const unsigned kc = keep_rows ? count_node_rows(a.g, a.prm, a.w, a.pos, a.node_pix, a.node_d,
                                                      a.node_rgb, t, lane, rows_base + t * rw)
                                    : node_edge_count(a.g, a.prm, a.w, a.pos, a.node_pix, a.node_d,
                                                      a.node_rgb, t, lane);
      if (lane == 0) {
        a.cnt[t] = kc;
        mine += kc;
      }
    }
    mine = block_sum(mine, red);
    if (threadIdx.x == 0) a.f.blk_edges[blockIdx.x] = mine;
    grid.sync();

    // D. edge offsets and, when the frame fits, the edges
    unsigned long long ebefore = 0;
    blocks_before(a.f.blk_edges, red, &ebefore, &edges);
    fits = edges <= a.limit;  // grid-uniform
    if (fits) {
      unsigned long long carry = ebefore;
      for (unsigned c = n0; c < n1; c += kFusedThreads) {
        const unsigned t = c + threadIdx.x;
        const unsigned long long x = t < n1 ? a.cnt[t] : 0ull;
        unsigned long long chunk = 0;
        const unsigned long long incl = block_inclusive_scan(x, red, &chunk);
        if (t < n1) a.eoff[t] = carry + incl - x;
        carry += chunk;
      }
      __syncthreads();  // the block's offsets, for its warps
      if (keep_rows) {
        write_kept_rows(a.g, a.prm, a.w, a.pos, a.node_pix, a.node_d, a.node_rgb, n0, n1,
                        threadIdx.x, kFusedThreads, a.eoff, ~0ull, rows_base, a.edges, nullptr);
      } else {
        for (unsigned t = n0 + warp; t < n1; t += kFusedWarps) {
          write_node_edges(a.g, a.prm, a.w, a.pos, a.node_pix, a.node_d, a.node_rgb, t, lane,
                           a.eoff[t], a.edges, nullptr);
        }
      }
      grid.sync();

      // E. every pixel's minimum key
      const unsigned lanes = raster_group(a.w.kmax, edges);
      if (raster_lanes(a.w.kmax, edges) == 1) {
        raster_edges<1, 8>(a.g, a.prm.length2d, edges, a.edges, a.node_pix, a.node_d, a.pos,
                           nullptr, a.owner);
      } else if (lanes == 32) {
        raster_edges<32>(a.g, a.prm.length2d, edges, a.edges, a.node_pix, a.node_d, a.pos, nullptr,
                         a.owner);
      } else if (lanes == 16) {
        raster_edges<16>(a.g, a.prm.length2d, edges, a.edges, a.node_pix, a.node_d, a.pos, nullptr,
                         a.owner);
      } else {
        raster_edges<kGroup>(a.g, a.prm.length2d, edges, a.edges, a.node_pix, a.node_d, a.pos,
                             nullptr, a.owner);
      }
      grid.sync();

      // F. the winners' values: by edges, or by pixels when the edges' steps
      // (at most kmax - 1 each) outnumber a quarter of the pixels (grid-uniform)
      if (owners_by_pixels(a.g, a.w.kmax, edges)) {
        won = resolve_pixels(a);
      } else if (lanes == 32) {
        won = resolve_edges<32>(a, edges);
      } else if (lanes == 16) {
        won = resolve_edges<16>(a, edges);
      } else {
        won = resolve_edges<kGroup>(a, edges);
      }
    }
  }
  const unsigned long long block_won = block_sum(won, red);
  if (threadIdx.x == 0 && block_won != 0) atomicAdd(a.f.filled, block_won);

  // The outcome, by the last block to finish.
  __shared__ bool last_block;
  __threadfence();
  __syncthreads();
  if (threadIdx.x == 0) last_block = atomicAdd(a.f.ticket, 1u) == gridDim.x - 1;
  __syncthreads();
  if (!last_block || threadIdx.x != 0) return;
  __threadfence();
  const unsigned long long filled = __ldcg(a.f.filled);
  write_frame_outcome(a.oc, nodes, edges, filled, fits, a.capacity, a.max_edges);
  if (a.publish != nullptr) {
    write_frame_outcome(a.publish, nodes, edges, filled, fits, a.capacity, a.max_edges);
  }
}

// ---- batches: a block a frame -------------------------------------------------
// A batch of many sparse frames (as many as the device has multiprocessors,
// at least kFrameBlocksMin; RankMode::kKey, not kStaged) runs three
// launches, the first and last a block a frame, so that no stage waits for
// the whole batch and no pixel is touched twice:
//  1. frame_nodes: the block streams its frame's segments in order (16 a
//     round, a warp each, the next round's values loaded before this
//     round's nodes are numbered, one barrier a round), writes the
//     sanitised output and numbers the hints itself (no scan of the batch,
//     no pos: the window rows find their nodes by a binary search of the
//     frame's sorted node pixels, within the row, whose starts it keeps).
//     Its nodes go to the node arrays from the frame's first pixel on and
//     to shared memory; then it counts each node's edges, a warp a node,
//     into cnt, and the frame's into its outcome.
//  2. frame_plan (one block): the frames' edge offsets, which frames fit (a
//     prefix, as the staged pipeline decides), the call's totals.
//  3. frame_draw: a frame that fits finds its edges again; where they fit
//     shared memory they stay there (any order: the key's low word is
//     t * nodes + j, which orders them as (t, j) does), else they are
//     written to the edge list at the frame's offset in (t, j) order (the
//     key's low word their position). Then, with barriers of the block
//     only: the owners of the edges' steps are set idle, then the hints'
//     owners 0, which no rank beats (so the rasterisation needs no hint
//     test), the atomic minimum, and each pixel an edge won gets its value. The last
//     block totals the frames' filled pixels and publishes the outcome.
// A frame with more nodes than shared memory holds (LiDAR-like) would keep
// one block busy for milliseconds (H200: 16 frames of 5% KITTI LiDAR took
// 26.6 ms against the staged pipeline's 1.9): then frame_plan sets the
// call's `dense` word, frame_draw does nothing and the staged pipeline's
// kernels, launched after it and idle unless that word is set, expand the
// batch. Same arithmetic as both other pipelines (the same test, lines and
// keys).
constexpr unsigned kFrameThreads = 512;
constexpr unsigned kFrameWarps = kFrameThreads / 32;
constexpr unsigned kFrameNodes = 2048;  // a frame's nodes in shared memory
constexpr unsigned kFrameEdges = 4096;  // and its edges, (t, j) 16 bits each
constexpr unsigned kFrameRows = 1024;   // row starts kept for frames of fewer rows

struct FrameArgs {
  Geometry g;  // the batch
  PlaneDev in;
  ImageDev img;
  EdgeParams prm;
  Window w;
  Segments sg;
  OutDev out;
  unsigned* node_pix;  // frame f's nodes from f * rc on
  float* node_d;
  unsigned* node_rgb;
  unsigned* cnt;             // frame f's node t's edges at f * rc + t
  unsigned* loff;            // frame f's nodes' edge offsets from f * (rc + 1) (eoff's words)
  unsigned long long* foff;  // [frames + 1] the frames' edges, then their offsets (pos's words)
  unsigned* dense;           // set by frame_plan: a frame has more than kFrameNodes nodes
  unsigned long long* owner;
  uint2* edges;
  unsigned long long limit, capacity, max_edges;
  cuda::Outcome* oc;
  cuda::Outcome* publish;  // the caller's outcome where the kernel can write it, else null
};

// A frame's nodes in shared memory, and where its rows start among them.
struct FrameNodes {
  unsigned pix[kFrameNodes];
  float d[kFrameNodes];
  unsigned rgb[kFrameNodes];
  unsigned row_start[kFrameRows];
};

__device__ __forceinline__ SortedNodes frame_look(const Geometry& g, const FrameNodes& s,
                                                  unsigned n) {
  return SortedNodes{s.pix, n, g.rows < static_cast<int>(kFrameRows) ? s.row_start : nullptr};
}

__device__ __forceinline__ cuda::FrameOutcome* frame_outcomes(cuda::Outcome* oc) {
  return reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
}

__global__ void __launch_bounds__(kFrameThreads, 2) frame_nodes(FrameArgs a) {
  __shared__ FrameNodes sn;
  __shared__ unsigned warp_cnt[2][kFrameWarps];
  __shared__ unsigned long long red[kFrameWarps];
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned lt = (1u << lane) - 1u;
  const unsigned f = blockIdx.x;
  const unsigned o = f * a.g.rc;  // the frame's first pixel, and its nodes' first slot
  const bool rows_kept = a.g.rows < static_cast<int>(kFrameRows);
  const unsigned per_row = a.sg.per_row;
  const unsigned long long segs = static_cast<unsigned long long>(a.g.rows) * per_row;
  // The warp's segment s, at row r, column c0 = j * kSegCols, moved on
  // kFrameWarps segments a round (no 64-bit division a segment).
  unsigned long long s = warp;
  unsigned r = warp / per_row, j = warp - r * per_row, c0 = j * kSegCols;
  float v[kPerLane] = {};
  if (s < segs) load_row_segment(a.g, a.in, f, r, c0, lane, v);
  unsigned base = 0;
  for (unsigned round = 0; static_cast<unsigned long long>(round) * kFrameWarps < segs; ++round) {
    const bool mine = s < segs;  // warp-uniform
    unsigned masks[kPerLane];
    unsigned k = 0;
#pragma unroll
    for (unsigned i = 0; i < kPerLane; ++i) {
      const unsigned c = c0 + i * 32 + lane;
      const bool inside = mine && c < static_cast<unsigned>(a.g.cols);
      const bool hint = inside && is_hint(v[i]);
      masks[i] = __ballot_sync(0xffffffffu, hint);
      k += __popc(masks[i]);
      if (inside) a.out.row(f, r)[c] = hint ? v[i] : 0.f;  // in place: after the warp read it
    }
    if (lane == 0) warp_cnt[round & 1u][warp] = k;
    // The next round's values, in flight over the barrier.
    const unsigned long long s_next = s + kFrameWarps;
    const unsigned j_run = j + kFrameWarps;
    const unsigned r_next = r + j_run / per_row, j_next = j_run % per_row;
    const unsigned c0_next = j_next * kSegCols;
    float v_next[kPerLane] = {};
    if (s_next < segs) load_row_segment(a.g, a.in, f, r_next, c0_next, lane, v_next);
    // One barrier a round: a warp writes this round's counts into the other
    // half of warp_cnt from the last round's, which every warp read before
    // it reached this barrier.
    __syncthreads();
    unsigned n = base, total = 0;
    for (unsigned w = 0; w < kFrameWarps; ++w) {
      const unsigned x = warp_cnt[round & 1u][w];
      if (w < warp) n += x;
      total += x;
    }
    if (mine) {
      if (rows_kept && c0 == 0 && lane == 0) sn.row_start[r] = n;
#pragma unroll
      for (unsigned i = 0; i < kPerLane; ++i) {
        const unsigned c = c0 + i * 32 + lane;
        if ((masks[i] >> lane) & 1u) {
          const unsigned t = n + __popc(masks[i] & lt);
          const unsigned p = o + r * static_cast<unsigned>(a.g.cols) + c;
          const unsigned rgb = a.img.gate ? a.img.colour(f, r, c) : 0u;
          a.node_pix[o + t] = p;
          a.node_d[o + t] = v[i];
          a.node_rgb[o + t] = rgb;
          if (t < kFrameNodes) {
            sn.pix[t] = p;
            sn.d[t] = v[i];
            sn.rgb[t] = rgb;
          }
        }
        n += __popc(masks[i]);
      }
    }
    base += total;
    s = s_next;
    r = r_next;
    j = j_next;
    c0 = c0_next;
#pragma unroll
    for (unsigned i = 0; i < kPerLane; ++i) v[i] = v_next[i];
  }
  const unsigned nodes = base;
  if (rows_kept && threadIdx.x == 0) sn.row_start[a.g.rows] = nodes;
  __syncthreads();  // the frame's nodes and row starts, for every warp
  unsigned long long counted = 0;
  if (nodes <= kFrameNodes) {  // block-uniform; else the staged pipeline counts
    const SortedNodes look = frame_look(a.g, sn, nodes);
    for (unsigned t = warp; t < nodes; t += kFrameWarps) {
      const unsigned kc = node_edge_count(a.g, a.prm, a.w, look, sn.pix, sn.d, sn.rgb, t, lane);
      if (lane == 0) {
        a.cnt[o + t] = kc;
        counted += kc;
      }
    }
  }
  const unsigned long long edges = block_sum(counted, red);
  if (threadIdx.x == 0) {
    cuda::FrameOutcome* const fo = frame_outcomes(a.oc) + f;
    fo->code = 0;
    fo->reserved = 0;  // frame 0's: frame_draw's ticket
    fo->stats.nodes = nodes;
    fo->stats.edges = edges;
    fo->stats.filled = 0;
    a.foff[f] = edges;
  }
}

// The frames' edge offsets (foff in place, foff[frames] = all), which fit
// (foff[f + 1] <= limit: a prefix, as plan_frames decides), the call's
// totals, and whether a frame has too many nodes for a block (then only
// `dense`: the staged pipeline writes the outcome). One block.
__global__ void __launch_bounds__(1024)
    frame_plan(Geometry g, unsigned long long* foff, unsigned long long limit,
               unsigned long long capacity, unsigned long long max_edges, cuda::Outcome* oc,
               unsigned* dense) {
  __shared__ unsigned long long red[32];
  cuda::FrameOutcome* const fo = frame_outcomes(oc);
  unsigned long long big = 0;
  for (int f = static_cast<int>(threadIdx.x); f < g.frames; f += static_cast<int>(blockDim.x))
    big += fo[f].stats.nodes > kFrameNodes ? 1u : 0u;
  big = block_sum(big, red);
  if (threadIdx.x == 0) *dense = big > 0 ? 1u : 0u;
  if (big > 0) return;  // block-uniform
  block_scan<4>(foff, static_cast<unsigned long long>(g.frames), foff);
  unsigned long long nodes = 0, failed = 0;
  for (int f = static_cast<int>(threadIdx.x); f < g.frames; f += static_cast<int>(blockDim.x)) {
    if (foff[f + 1] > limit) {
      fo[f].code = kOverflow;
      ++failed;
    }
    nodes += fo[f].stats.nodes;
  }
  nodes = block_sum(nodes, red);
  failed = block_sum(failed, red);
  if (threadIdx.x == 0) {
    write_call_outcome(oc, static_cast<unsigned>(g.frames), static_cast<unsigned>(failed), nodes,
                       foff[g.frames], 0, capacity, max_edges);
  }
}

// An edge of frame_draw's list: (t, j) in shared memory (16 bits each) or
// in the edge list from the frame's offset on.
__device__ __forceinline__ uint2 frame_edge(bool own, const unsigned* sedge, const uint2* gedge,
                                            unsigned long long k) {
  if (!own) return gedge[k];
  const unsigned x = sedge[k];
  return make_uint2(x >> 16, x & 0xffffu);
}

__global__ void __launch_bounds__(kFrameThreads, 2) frame_draw(FrameArgs a) {
  if (*a.dense != 0) return;  // grid-uniform: the staged pipeline runs instead
  __shared__ FrameNodes sn;
  __shared__ unsigned sedge[kFrameEdges];
  __shared__ unsigned long long red[kFrameWarps];
  __shared__ unsigned claimed;
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  const unsigned f = blockIdx.x;
  const unsigned o = f * a.g.rc;
  cuda::FrameOutcome* const fo = frame_outcomes(a.oc);
  const unsigned nodes = static_cast<unsigned>(fo[f].stats.nodes);  // <= kFrameNodes
  const unsigned long long edges = fo[f].stats.edges;
  unsigned won = 0;
  if (fo[f].code == 0 && edges > 0) {  // block-uniform
    for (unsigned t = threadIdx.x; t < nodes; t += kFrameThreads) {
      sn.pix[t] = a.node_pix[o + t];
      sn.d[t] = a.node_d[o + t];
      sn.rgb[t] = a.node_rgb[o + t];
    }
    if (threadIdx.x == 0) claimed = 0;
    __syncthreads();
    const bool rows_kept = a.g.rows < static_cast<int>(kFrameRows);
    if (rows_kept) {
      for (int r = static_cast<int>(threadIdx.x); r <= a.g.rows; r += kFrameThreads)
        sn.row_start[r] = lower_node(sn.pix, 0, nodes, o + static_cast<unsigned>(r) * a.g.cols);
    }
    __syncthreads();
    const SortedNodes look = frame_look(a.g, sn, nodes);
    // Own: every edge in shared memory, keyed by t * nodes + j (< 2^22).
    const bool own = edges <= kFrameEdges;
    uint2* const gedge = a.edges + a.foff[f];
    if (own) {
      for (unsigned t = warp; t < nodes; t += kFrameWarps) {
        const Query q = load_query(a.g, a.prm, t, sn.pix, sn.d, sn.rgb);
        const int last = last_row(a.g, a.w, q);
        for (int dr = static_cast<int>(lane); dr <= last; dr += 32) {
          row_edges(
              a.g, a.prm, a.w, look, sn.pix, sn.d, sn.rgb, q, dr,
              [&](unsigned j, const EdgeTest&) { sedge[atomicAdd(&claimed, 1u)] = t << 16 | j; });
        }
      }
    } else {
      unsigned* const loff = a.loff + static_cast<std::size_t>(f) * (a.g.rc + 1ull);
      block_scan<4>(a.cnt + o, nodes, loff);
      for (unsigned t = warp; t < nodes; t += kFrameWarps) {
        write_node_edges(a.g, a.prm, a.w, look, sn.pix, sn.d, sn.rgb, t, lane, loff[t], gedge,
                         nullptr);
      }
    }
    __syncthreads();  // the frame's edges
    // Owners: along the edges, or over the frame's pixels where the edges'
    // steps outnumber a quarter of them (only edges beyond shared memory).
    const unsigned long long steps =
        edges * static_cast<unsigned long long>(a.w.kmax > 1 ? a.w.kmax - 1 : 1);
    const bool by_pixels = !own && steps > a.g.rc / 4;
    const unsigned group_lane = threadIdx.x % kGroup;
    constexpr unsigned kGroups = kFrameThreads / kGroup;
    if (by_pixels) {
      for (unsigned q = threadIdx.x; q < a.g.rc; q += kFrameThreads) a.owner[o + q] = kIdle;
    } else {
      for (unsigned long long k = threadIdx.x / kGroup; k < edges; k += kGroups) {
        const EdgeGeom eg = edge_geometry(a.g, frame_edge(own, sedge, gedge, k), sn.pix, sn.d);
        for (int m = 1 + static_cast<int>(group_lane); m < eg.n; m += static_cast<int>(kGroup))
          a.owner[line_pixel(a.g, eg, m).p] = kIdle;
      }
    }
    __syncthreads();  // then the hints' owners 0, wherever an edge crosses them
    for (unsigned t = threadIdx.x; t < nodes; t += kFrameThreads) a.owner[sn.pix[t]] = 0;
    __syncthreads();  // idle owners before the minimum
    for (unsigned long long k = threadIdx.x / kGroup; k < edges; k += kGroups) {
      const uint2 ij = frame_edge(own, sedge, gedge, k);
      const EdgeGeom eg = edge_geometry(a.g, ij, sn.pix, sn.d);
      const unsigned long long e = own ? ij.x * nodes + ij.y : k;
      raster_steps<kGroup>(a.g, eg, edge_rank(eg, e, a.prm.length2d), group_lane, nullptr, a.owner);
    }
    __syncthreads();  // every minimum before the winners
    if (by_pixels) {
      for (unsigned q = threadIdx.x; q < a.g.rc; q += kFrameThreads) {
        const unsigned long long w = __ldcg(a.owner + o + q);
        if (w == kIdle || w == 0) continue;
        const unsigned r = q / static_cast<unsigned>(a.g.cols);
        const unsigned c = q - r * static_cast<unsigned>(a.g.cols);
        a.out.row(f, r)[c] = owned_value(a.g, gedge, sn.pix, sn.d, nullptr, w, r, c);
        ++won;
      }
    } else {
      for (unsigned long long k = threadIdx.x / kGroup; k < edges; k += kGroups) {
        const uint2 ij = frame_edge(own, sedge, gedge, k);
        const EdgeGeom eg = edge_geometry(a.g, ij, sn.pix, sn.d);
        const unsigned long long e = own ? ij.x * nodes + ij.y : k;
        won += resolve_steps<kGroup>(a.g, eg, edge_rank(eg, e, a.prm.length2d), group_lane, a.owner,
                                     a.out, f);
      }
    }
  }
  const unsigned long long frame_won = block_sum(won, red);
  __shared__ bool last;
  if (threadIdx.x == 0) fo[f].stats.filled = frame_won;
  // The last block: the frames' total, then the caller's copy.
  __threadfence();
  __syncthreads();
  if (threadIdx.x == 0) last = atomicAdd(&fo[0].reserved, 1u) == gridDim.x - 1;
  __syncthreads();
  if (!last) return;
  __threadfence();
  unsigned long long t = 0;
  for (int k = static_cast<int>(threadIdx.x); k < a.g.frames; k += static_cast<int>(blockDim.x))
    t += __ldcg(reinterpret_cast<const unsigned long long*>(&fo[k].stats.filled));
  t = block_sum(t, red);
  if (threadIdx.x == 0) {
    a.oc->total.filled = t;
    fo[0].reserved = 0;
  }
  __syncthreads();
  if (a.publish != nullptr) copy_outcome(a.oc, a.publish, a.g.frames);
}

// The outcome of a call with no pixels.
__global__ void empty_outcome(int frames, std::int32_t kind, unsigned long long capacity,
                              unsigned long long max_edges, cuda::Outcome* oc) {
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  for (int f = threadIdx.x; f < frames; f += blockDim.x) fo[f] = cuda::FrameOutcome{};
  if (threadIdx.x == 0) {
    *oc = cuda::Outcome{};
    oc->frames = static_cast<unsigned>(frames);
    oc->kind = static_cast<unsigned>(kind);
    oc->edge_capacity = capacity;
    oc->max_edges = max_edges;
  }
}

// Thrust's temporary memory, handed out from the scratch: no allocation.
struct ArenaAllocator {
  using value_type = char;
  char* base;
  std::size_t size;
  std::size_t used = 0;
  char* allocate(std::ptrdiff_t n) {
    const std::size_t at = (used + 255) & ~std::size_t{255};
    if (at + static_cast<std::size_t>(n) > size) throw std::bad_alloc();
    used = at + static_cast<std::size_t>(n);
    return base + at;
  }
  void deallocate(char*, std::size_t) {}
};

// The blocks of a graph_fused launch: the most the device holds at once,
// up to per_sm_cap a multiprocessor (2 for kFused, 1 for kFusedSparse); 0
// where it has no cooperative launches. The resident blocks a
// multiprocessor are asked once a device.
Status fused_blocks(int device, int sms, int per_sm_cap, unsigned* blocks) {
  constexpr int kDevices = 64;
  static std::atomic<int> known[kDevices];  // per_sm + 1; 0: not asked yet
  int per_sm = -1;
  if (device >= 0 && device < kDevices) per_sm = known[device].load(std::memory_order_relaxed) - 1;
  if (per_sm < 0) {
    int coop = 0;
    per_sm = 0;
    VHX_CUDA_TRY(cudaDeviceGetAttribute(&coop, cudaDevAttrCooperativeLaunch, device));
    if (coop != 0) {
      VHX_CUDA_TRY(cudaOccupancyMaxActiveBlocksPerMultiprocessor(
          &per_sm, reinterpret_cast<const void*>(graph_fused), static_cast<int>(kFusedThreads), 0));
    }
    if (device >= 0 && device < kDevices) {
      known[device].store(per_sm + 1, std::memory_order_relaxed);
    }
  }
  const long long b = static_cast<long long>(std::min(per_sm, per_sm_cap)) * sms;
  *blocks = static_cast<unsigned>(std::min<long long>(b, kMaxFusedBlocks));
  return Status::Ok();
}

// Up to this many finalize blocks (2 million pixels) the kernel writes the
// caller's outcome itself.
constexpr unsigned kPublishBlocks = 8192;

std::atomic<std::uint64_t> edge_tail_pixels{kEdgeTailPixels};
std::atomic<std::uint64_t> frame_blocks_min{kFrameBlocksAuto};

unsigned grid_for(unsigned long long items, int sms) {
  const unsigned long long want = (items + kBlock - 1) / kBlock;
  return static_cast<unsigned>(
      std::max<unsigned long long>(1, std::min<unsigned long long>(want, 8ull * sms)));
}

// Exclusive scan of src's items into out[0 .. n] (out[n] = the total), n as
// the device says (at most src.max); sums: scan_tile_count(src.max) + 1 tile
// sums. The grids are sized for src.max; blocks past n have nothing to do.
template <class Out>
Status count_scan(CountSource src, unsigned long long* sums, Out* out, int sms,
                  cudaStream_t stream) {
  const unsigned long long tiles = scan_tile_count(src.max);
  const unsigned grid = static_cast<unsigned>(
      std::max<unsigned long long>(1, std::min<unsigned long long>(tiles, 8ull * sms)));
  VHX_TRY(launch("scan_tile_sums", scan_tile_sums, dim3(grid), dim3(kBlock), 0, stream, src, sums));
  VHX_TRY(launch("scan_sums", scan_sums<Out>, dim3(1), dim3(1024), 0, stream, src, sums, out));
  return launch("scan_tiles", scan_tiles<Out>, dim3(grid), dim3(kBlock), 0, stream, src,
                static_cast<const unsigned long long*>(sums), out);
}

}  // namespace

Status write_empty_outcome(cuda::Outcome* oc, int frames, int kind, std::uint64_t capacity,
                           std::uint64_t max_edges, cudaStream_t stream) {
  return launch("empty_outcome", empty_outcome, dim3(1), dim3(256), 0, stream, frames,
                static_cast<std::int32_t>(kind), capacity, max_edges, oc);
}

void set_edge_tail_pixels(std::uint64_t pixels) noexcept {
  edge_tail_pixels.store(pixels, std::memory_order_relaxed);
}

void set_frame_blocks_min(std::uint64_t frames) noexcept {
  frame_blocks_min.store(frames, std::memory_order_relaxed);
}

Status graph_scan_temp_bytes(std::uint64_t items, std::size_t* bytes) {
  // The tile sums of count_scan over at most `items` items, and their total.
  *bytes = static_cast<std::size_t>(8 * (scan_tile_count(items) + 1));
  return Status::Ok();
}

Status graph_sort_temp_bytes(std::uint64_t edges, std::size_t* bytes) {
  // What thrust::sort's radix sort asks its allocator for: the alternate key
  // buffer (rounded to 128 bytes) and CUB's temporary storage.
  // thrust::sort on raw pointers passes its count as std::ptrdiff_t, and CUB
  // sizes its temporary storage by the count's type: query with the same.
  cub::DoubleBuffer<unsigned long long> keys(nullptr, nullptr);
  std::size_t cub_bytes = 0;
  VHX_CUDA_TRY(cub::DeviceRadixSort::SortKeys(nullptr, cub_bytes, keys,
                                              static_cast<std::ptrdiff_t>(edges), 0, 64));
  *bytes = ((edges * 8 + 127) / 128) * 128 + cub_bytes + 4096;
  return Status::Ok();
}

// The device-pointer graph expansion on a carved scratch (arguments checked).
Status graph_expand_carved(const cuda::Plan& plan, const ScratchCarve& w, ConstHintMapView hints,
                           const ImageView* image, HintMapView out, const GraphOptions& options,
                           cuda::Outcome* outcome, cudaStream_t stream, cuda::RankMode mode,
                           cuda::GraphPipeline pipeline) {
  if (pipeline != cuda::GraphPipeline::kFused && pipeline != cuda::GraphPipeline::kStaged &&
      pipeline != cuda::GraphPipeline::kFusedSparse) {
    return invalid("graph pipeline must be kFused, kFusedSparse or kStaged");
  }
  const std::uint64_t pixels = static_cast<std::uint64_t>(hints.frames) * hints.rows * hints.cols;
  const std::uint64_t capacity = plan.shape().edge_capacity;
  if (pixels == 0) {
    VHX_TRY(write_empty_outcome(w.outcome, hints.frames, 1, capacity, options.max_edges, stream));
    return publish_outcome(w, outcome, hints.frames, stream);
  }
  int device = 0, sms = 0;
  VHX_CUDA_TRY(cudaGetDevice(&device));
  VHX_CUDA_TRY(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, device));

  Geometry g;
  g.rows = hints.rows;
  g.cols = hints.cols;
  g.frames = hints.frames;
  g.rc = static_cast<unsigned>(hints.rows) * static_cast<unsigned>(hints.cols);
  g.P = static_cast<unsigned>(pixels);
  g.run_if = nullptr;
  const PlaneDev in{reinterpret_cast<const char*>(hints.data), hints.pitch, hints.stride()};
  EdgeParams prm = edge_params(options, image);
  ImageDev img{nullptr, 0, 0, 3, false};
  if (prm.gate) img = ImageDev{image->data, image->pitch, image->stride(), image->channels, true};
  Window win;
  win.qmax = max_q_within(prm.r2);
  win.kmax = static_cast<int>(isqrt_u64(win.qmax));
  const unsigned long long limit = std::min<std::uint64_t>(capacity, options.max_edges);
  const bool sort = mode == cuda::RankMode::kSort;
  if (sort && plan.shape().rank_mode != cuda::RankMode::kSort) {
    return invalid("RankMode::kSort needs a plan made with rank_mode = kSort");
  }
  unsigned long long* keys = sort ? w.keys : nullptr;
  Segments sg;
  sg.per_row = (static_cast<unsigned>(hints.cols) + kSegCols - 1) / kSegCols;
  sg.count = static_cast<unsigned long long>(hints.frames) * hints.rows * sg.per_row;

  // The arguments the one-launch and the block-a-frame kernels share.
  auto fill_args = [&](auto* a) {
    a->g = g;
    a->in = in;
    a->img = img;
    a->prm = prm;
    a->w = win;
    a->sg = sg;
    a->node_pix = w.node_pix;
    a->node_d = w.node_d;
    a->node_rgb = w.node_rgb;
    a->cnt = w.cnt;
    a->owner = w.owner;
    a->edges = w.edges;
    a->limit = limit;
    a->capacity = capacity;
    a->max_edges = options.max_edges;
    a->oc = w.outcome;
    a->publish = outcome_alias(outcome);
  };

  // One frame: the one-launch pipeline, where the device can run it.
  if (hints.frames == 1 && !sort && pipeline != cuda::GraphPipeline::kStaged) {
    unsigned blocks = 0;
    VHX_TRY(
        fused_blocks(device, sms, pipeline == cuda::GraphPipeline::kFusedSparse ? 1 : 2, &blocks));
    if (blocks > 0) {
      FusedArgs a;
      fill_args(&a);
      a.out = reinterpret_cast<char*>(out.data);
      a.out_pitch = out.pitch;
      a.pos = w.pos;
      a.eoff = w.eoff;
      a.f = w.fused;
      const cudaError_t e =
          launch_kernel(true, graph_fused, dim3(blocks), dim3(kFusedThreads), 0, stream, a);
      if (e == cudaSuccess) {
        return a.publish != nullptr ? Status::Ok()
                                    : publish_outcome(w, outcome, hints.frames, stream);
      }
      // Fewer multiprocessors than the device has (MPS, a green context):
      // the staged pipeline below.
      if (e != cudaErrorCooperativeLaunchTooLarge) return cuda_error(e, "graph_fused");
    }
  }

  // A batch of many frames: a block a frame (the frames' pixel counts keep
  // pos' words enough for the frame offsets). Where a frame has too many
  // nodes for a block, frame_plan sets `dense` (the fused pipeline's
  // ticket word, which batches do not use) and the staged kernels below,
  // idle unless it is set, expand the batch instead.
  std::uint64_t blocks_from = frame_blocks_min.load(std::memory_order_relaxed);
  if (blocks_from == kFrameBlocksAuto) {
    blocks_from = std::max<std::uint64_t>(kFrameBlocksMin, static_cast<std::uint64_t>(sms));
  }
  if (static_cast<std::uint64_t>(hints.frames) >= blocks_from && hints.frames > 1 && !sort &&
      pipeline != cuda::GraphPipeline::kStaged && g.rc >= 64) {
    FrameArgs a;
    fill_args(&a);
    a.out = OutDev{reinterpret_cast<char*>(out.data), out.pitch, out.stride()};
    a.loff = reinterpret_cast<unsigned*>(w.eoff);
    a.foff = reinterpret_cast<unsigned long long*>(w.pos);
    a.dense = w.fused.ticket;
    const dim3 grid(static_cast<unsigned>(hints.frames));
    VHX_TRY(launch("frame_nodes", frame_nodes, grid, dim3(kFrameThreads), 0, stream, a));
    VHX_TRY(launch("frame_plan", frame_plan, dim3(1), dim3(1024), 0, stream, g, a.foff, limit,
                   static_cast<unsigned long long>(capacity),
                   static_cast<unsigned long long>(options.max_edges), w.outcome, a.dense));
    VHX_TRY(launch("frame_draw", frame_draw, grid, dim3(kFrameThreads), 0, stream, a));
    g.run_if = a.dense;
  }

  // 1-2. node numbers by segment, then the nodes
  // The segment counts and their scan live in eoff, which is free until step
  // 3: 2 * (count + 1) <= 2 * (P + 1) unsigned.
  unsigned* seg_cnt = reinterpret_cast<unsigned*>(w.eoff);
  unsigned* seg_off = seg_cnt + sg.count + 1;
  // The tail (kernels/graph_tail.h): along the edges for large calls. Its
  // segment_counts writes the sanitised output and, in the owners (unused
  // until clear_owners) where they hold them, the hint words.
  const bool edge_tail = g.P > edge_tail_pixels.load(std::memory_order_relaxed);
  const OutDev out_dev{edge_tail ? reinterpret_cast<char*>(out.data) : nullptr, out.pitch,
                       out.stride()};
  unsigned* const seg_mask = edge_tail && kPerLane * sg.count <= 2ull * g.P
                                 ? reinterpret_cast<unsigned*>(w.owner)
                                 : nullptr;
  VHX_TRY(launch("segment_counts", segment_counts, dim3(grid_for(32ull * sg.count, sms)),
                 dim3(kBlock), 0, stream, g, in, sg, seg_cnt, out_dev, seg_mask));
  const bool direct = sg.count <= kDirectSegs;
  unsigned long long* tile_sums = static_cast<unsigned long long*>(w.scan_temp);
  if (!direct) {
    VHX_TRY(count_scan(CountSource{seg_cnt, nullptr, sg.count, g.run_if}, tile_sums, seg_off, sms,
                       stream));
  }
  // (Gated, a grid of at most 16 blocks a multiprocessor: its blocks loop,
  // and an idle launch of a whole batch's blocks would cost microseconds.)
  const unsigned scatter_grid = static_cast<unsigned>(
      std::min<unsigned long long>((sg.count + kSegsPerBlock - 1) / kSegsPerBlock,
                                   g.run_if != nullptr ? 16ull * sms : 0x7fffffffull));
  VHX_TRY(
      launch("scatter_nodes", scatter_nodes, dim3(scatter_grid), dim3(kBlock), 0, stream, g, in,
             img, sg, static_cast<const unsigned*>(seg_cnt),
             direct ? static_cast<const unsigned*>(nullptr) : static_cast<const unsigned*>(seg_off),
             w.pos, w.node_pix, w.node_d, w.node_rgb, edge_tail ? nullptr : w.owner,
             static_cast<const unsigned*>(seg_mask)));
  // 3. edges: count, scan, which frames fit, write
  const unsigned node_blocks = grid_for(32ull * g.P, sms);  // a warp per node
  VHX_TRY(launch("count_edges", count_edges, dim3(node_blocks), dim3(kBlock), 0, stream, g, prm,
                 win, w.pos, w.node_pix, w.node_d, w.node_rgb, w.cnt, w.eoff));
  // Few pixels: plan_frames scans the node counts in its one block; many:
  // count_scan scans them, over the nodes only (their number, pos[P], is
  // known only on the device; the grids are sized for every pixel a node).
  const bool one_block = g.P <= kBlockScanPixels;
  if (!one_block) {
    VHX_TRY(
        count_scan(CountSource{w.cnt, w.pos + g.P, g.P, g.run_if}, tile_sums, w.eoff, sms, stream));
  }
  VHX_TRY(launch("plan_frames", plan_frames, dim3(1), dim3(one_block ? 1024 : 256), 0, stream, g,
                 static_cast<const unsigned*>(w.pos),
                 one_block ? static_cast<const unsigned*>(w.cnt) : nullptr, w.eoff, limit,
                 static_cast<unsigned long long>(capacity),
                 static_cast<unsigned long long>(options.max_edges), w.outcome, w.usable));
  VHX_TRY(launch("write_edges", write_edges, dim3(node_blocks), dim3(kBlock), 0, stream, g, prm,
                 win, w.pos, w.node_pix, w.node_d, w.node_rgb, w.eoff, w.usable, w.edges, keys));

  // 4. ranks
  const unsigned edge_blocks = grid_for(kGroup * std::max<unsigned long long>(limit, 1), sms);
  if (sort) {
    unsigned long long total = 0;
    VHX_CUDA_TRY(cudaMemcpyAsync(&total, w.usable, sizeof total, cudaMemcpyDeviceToHost, stream));
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));  // the one synchronisation of this mode
    if (total > 1) {
      ArenaAllocator arena{static_cast<char*>(w.sort_temp), w.sort_bytes};
      try {
        thrust::sort(thrust::cuda::par_nosync(arena).on(stream), keys, keys + total);
      } catch (const std::bad_alloc&) {
        return Status(Code::kInternal, "thrust::sort asked for more temporary memory than planned");
      } catch (const std::exception& e) {
        return Status(Code::kCudaError, std::string("thrust::sort: ") + e.what());
      }
    }
  }
  // The owners' grids take either every edge or every pixel (clear_owners).
  const unsigned owner_blocks = grid_for(
      std::max<unsigned long long>(g.P, kGroup * std::max<unsigned long long>(limit, 1)), sms);
  if (edge_tail) {
    VHX_TRY(launch("clear_owners", clear_owners, dim3(owner_blocks), dim3(kBlock), 0, stream, g,
                   win.kmax, static_cast<const unsigned long long*>(w.usable),
                   static_cast<const uint2*>(w.edges), static_cast<const unsigned*>(w.node_pix),
                   static_cast<const float*>(w.node_d), w.owner));
  }
  VHX_TRY(launch("raster_min", raster_min, dim3(edge_blocks), dim3(kBlock), 0, stream, g,
                 prm.length2d, win.kmax, static_cast<const unsigned long long*>(w.usable),
                 static_cast<const uint2*>(w.edges), static_cast<const unsigned*>(w.node_pix),
                 static_cast<const float*>(w.node_d), static_cast<const unsigned*>(w.pos),
                 static_cast<const unsigned long long*>(keys), w.owner));
  // 5. the output and the outcome: resolve_owners' or finalize's last block
  // writes the caller's outcome where the stream can write it and finalize's
  // grid is small (a frame: each block takes a ticket on one word, which on
  // a 256-frame batch's 466,000 blocks made the call 12% slower, H200,
  // 2026-12-17); else it is copied.
  if (edge_tail) {
    cuda::Outcome* const publish = outcome_alias(outcome);
    VHX_TRY(launch("resolve_owners", resolve_owners, dim3(owner_blocks), dim3(kBlock), 0, stream, g,
                   prm.length2d, win.kmax, static_cast<const unsigned long long*>(w.usable),
                   static_cast<const uint2*>(w.edges), static_cast<const unsigned*>(w.node_pix),
                   static_cast<const float*>(w.node_d),
                   static_cast<const unsigned long long*>(keys),
                   static_cast<const unsigned long long*>(w.owner), out_dev, w.outcome, publish));
    return publish != nullptr ? Status::Ok() : publish_outcome(w, outcome, hints.frames, stream);
  }
  const unsigned pixel_blocks =
      static_cast<unsigned>((static_cast<std::uint64_t>(g.P) + kBlock - 1) / kBlock);
  cuda::Outcome* const publish = pixel_blocks <= kPublishBlocks ? outcome_alias(outcome) : nullptr;
  VHX_TRY(launch("finalize", finalize, dim3(pixel_blocks), dim3(kBlock), 0, stream, g, in,
                 reinterpret_cast<char*>(out.data), out.pitch, out.stride(),
                 static_cast<const uint2*>(w.edges), static_cast<const unsigned*>(w.node_pix),
                 static_cast<const float*>(w.node_d), static_cast<const unsigned long long*>(keys),
                 static_cast<const unsigned long long*>(w.owner), w.outcome, publish));
  return publish != nullptr ? Status::Ok() : publish_outcome(w, outcome, hints.frames, stream);
}

}  // namespace detail

namespace cuda {

Status graph_expand(const Plan& plan, Scratch scratch, ConstHintMapView hints,
                    const ImageView* image, HintMapView out, const GraphOptions& options,
                    Outcome* outcome, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_graph_call(hints, image, out, options);
  if (s.ok()) s = detail::check_call_fits_plan(plan, hints, true);
  if (s.ok()) s = detail::check_outcome_pointer(outcome);
  if (!s.ok()) return s;
  detail::ScratchCarve w;
  s = detail::carve_scratch(plan, scratch, &w);
  if (!s.ok()) return s;
  return detail::graph_expand_carved(plan, w, hints, image, out, options, outcome, stream,
                                     plan.shape().rank_mode, plan.shape().graph_pipeline);
}

}  // namespace cuda
}  // namespace vhx
