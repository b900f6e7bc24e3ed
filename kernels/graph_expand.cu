// CUDA graph expansion (spec section 1), bit for bit equal to cpu/graph_expand.cpp.
//
// The stages, all on the caller's stream, all frames of a batch together:
//  1. hint flags -> exclusive scan (CUB) = node numbers in row-major order.
//     The scan is also the radius query's index: the nodes of row r between
//     columns a and b are numbers pos[r*cols + a] .. pos[r*cols + b + 1] - 1,
//     a uniform grid over the image plane with one cell per pixel, each
//     cell's node found in O(1) (a collision-free spatial hash of the nodes).
//  2. scatter the nodes (pixel, disparity, colour) into compact arrays.
//  3. count, per node i, the pairs (i, j > i) within the radius window that
//     pass the spec's exact test; exclusive scan (CUB) = edge positions in
//     (i, j) order; write the edges. More than the capacity: nothing written,
//     the count reported.
//  4. rasterise: every edge walks its digital line and takes, per pixel, the
//     atomic minimum of its rank key (RankMode::kKey) or of its position in
//     the Thrust-sorted keys (RankMode::kSort).
//  5. per pixel: input hint, else the winning edge's value, else 0; the
//     owner map is reset to all ones where it was used.
#include <thrust/execution_policy.h>
#include <thrust/iterator/counting_iterator.h>
#include <thrust/iterator/transform_iterator.h>
#include <thrust/sort.h>
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_scan.cuh>

#include <algorithm>
#include <new>

#include "detail/expansion_math.h"
#include "detail/validate.h"
#include "kernels/workspace_impl.h"
#include "vhx/cuda.h"

namespace vhx {
namespace detail {

namespace {

constexpr unsigned long long kIdle = ~0ull;
constexpr unsigned long long kLow32 = 0xffffffffull;
constexpr int kBlock = 256;

struct Geometry {
  int rows, cols, frames;
  unsigned rc;  // rows * cols
  unsigned P;   // frames * rows * cols
};

struct PlaneDev {  // a pitched float plane stack in device memory
  const char* base;
  std::size_t pitch, stride;
  __device__ const float* at(unsigned f, unsigned r, unsigned c) const {
    return reinterpret_cast<const float*>(base + f * stride + r * pitch + c * sizeof(float));
  }
};

struct ImageDev {
  const std::uint8_t* base;
  std::size_t pitch, stride;
  int channels;  // 1, 3 or 4
  bool gate;
  __device__ std::uint32_t colour(unsigned f, unsigned r, unsigned c) const {
    const std::uint8_t* px = base + f * stride + r * pitch + c * static_cast<unsigned>(channels);
    if (channels == 1) return px[0];
    return static_cast<std::uint32_t>(px[0]) | (static_cast<std::uint32_t>(px[1]) << 8) |
           (static_cast<std::uint32_t>(px[2]) << 16);
  }
};

__device__ __forceinline__ void split(const Geometry& g, unsigned p, unsigned* f, unsigned* r,
                                      unsigned* c) {
  *f = p / g.rc;
  const unsigned rem = p - *f * g.rc;
  *r = rem / static_cast<unsigned>(g.cols);
  *c = rem - *r * static_cast<unsigned>(g.cols);
}

// p -> 1 when pixel p holds a hint (p == P: 0, the scan's total).
struct HintFlag {
  Geometry g;
  PlaneDev in;
  __host__ __device__ unsigned operator()(unsigned p) const {
#if defined(__CUDA_ARCH__)
    if (p >= g.P) return 0u;
    unsigned f, r, c;
    split(g, p, &f, &r, &c);
    return is_hint(*in.at(f, r, c)) ? 1u : 0u;
#else
    (void)p;
    return 0u;
#endif
  }
};

// t -> the edge count of node t as 64 bits (0 beyond the last node).
struct EdgeCount {
  const unsigned* cnt;
  const unsigned* n_nodes;  // pos + P
  __host__ __device__ unsigned long long operator()(unsigned t) const {
#if defined(__CUDA_ARCH__)
    return t < *n_nodes ? static_cast<unsigned long long>(cnt[t]) : 0ull;
#else
    (void)t;
    return 0ull;
#endif
  }
};

using FlagIter = thrust::transform_iterator<HintFlag, thrust::counting_iterator<unsigned>>;
using CountIter = thrust::transform_iterator<EdgeCount, thrust::counting_iterator<unsigned>>;

__global__ void scatter_nodes(Geometry g, PlaneDev in, ImageDev img, const unsigned* pos,
                              unsigned* node_pix, float* node_d, unsigned* node_rgb) {
  const unsigned p = blockIdx.x * blockDim.x + threadIdx.x;
  if (p >= g.P) return;
  unsigned f, r, c;
  split(g, p, &f, &r, &c);
  const float v = *in.at(f, r, c);
  if (!is_hint(v)) return;
  const unsigned n = pos[p];
  node_pix[n] = p;
  node_d[n] = v;
  if (img.gate) node_rgb[n] = img.colour(f, r, c);
}

// One node's view of the radius query: where it is and what the exact test
// needs to know about it.
struct Query {
  NodeRef a;
  unsigned f;
};

__device__ __forceinline__ Query load_query(const Geometry& g, const EdgeParams& prm, unsigned t,
                                            const unsigned* node_pix, const float* node_d,
                                            const unsigned* node_rgb) {
  unsigned f, r, c;
  split(g, node_pix[t], &f, &r, &c);
  return Query{
      NodeRef{static_cast<int>(r), static_cast<int>(c), node_d[t], prm.gate ? node_rgb[t] : 0u}, f};
}

// The pairs (t, j > t) on row r + dr of node t's radius window, in increasing
// j, that pass the spec's exact test, handed to `emit(j, test)`; returns
// their number.
template <class Emit>
__device__ __forceinline__ unsigned row_edges(const Geometry& g, const EdgeParams& prm, int kmax,
                                              const unsigned* pos, const unsigned* node_pix,
                                              const float* node_d, const unsigned* node_rgb,
                                              const Query& q, int dr, Emit emit) {
  const int r2 = q.a.r + dr;
  if (r2 >= g.rows) return 0;
  // The columns of the disc dr^2 + dc^2 <= R^2, with a margin; the test decides.
  const float rem = fmaxf(0.f, prm.r2 - static_cast<float>(dr * dr));
  const int dcmax = min(kmax, static_cast<int>(sqrtf(rem)) + 1);
  const int c_lo = dr == 0 ? q.a.c + 1 : max(0, q.a.c - dcmax);
  const int c_hi = min(g.cols - 1, q.a.c + dcmax);
  if (c_lo > c_hi) return 0;
  const unsigned rowbase = (q.f * static_cast<unsigned>(g.rows) + static_cast<unsigned>(r2)) *
                           static_cast<unsigned>(g.cols);
  const unsigned jb = pos[rowbase + c_lo], je = pos[rowbase + c_hi + 1];
  unsigned k = 0;
  for (unsigned j = jb; j < je; ++j) {
    const NodeRef b{r2, static_cast<int>(node_pix[j] - rowbase), node_d[j],
                    prm.gate ? node_rgb[j] : 0u};
    const EdgeTest te = test_edge(q.a, b, prm);
    if (!te.pass) continue;
    emit(j, te);
    ++k;
  }
  return k;
}

__device__ __forceinline__ unsigned warp_sum(unsigned v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_down_sync(0xffffffffu, v, o);
  return __shfl_sync(0xffffffffu, v, 0);
}

__device__ __forceinline__ unsigned warp_inclusive_scan(unsigned v, unsigned lane) {
  for (int o = 1; o < 32; o <<= 1) {
    const unsigned u = __shfl_up_sync(0xffffffffu, v, o);
    if (lane >= static_cast<unsigned>(o)) v += u;
  }
  return v;
}

// One warp per node: lane l takes the window rows dr = l, l + 32, ...; the
// node's count is the warp's sum. (One thread per node would walk up to
// 2R + 1 rows of dependent loads alone.)
__global__ void count_edges(Geometry g, EdgeParams prm, int kmax, const unsigned* pos,
                            const unsigned* node_pix, const float* node_d, const unsigned* node_rgb,
                            unsigned* cnt) {
  const unsigned lane = threadIdx.x & 31u;
  const unsigned warps = (gridDim.x * blockDim.x) >> 5;
  const unsigned n = pos[g.P];
  for (unsigned t = (blockIdx.x * blockDim.x + threadIdx.x) >> 5; t < n; t += warps) {
    const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
    unsigned k = 0;
    for (int dr = static_cast<int>(lane); dr <= kmax; dr += 32) {
      k += row_edges(g, prm, kmax, pos, node_pix, node_d, node_rgb, q, dr,
                     [](unsigned, const EdgeTest&) {});
    }
    k = warp_sum(k);
    if (lane == 0) cnt[t] = k;
  }
}

// The edges themselves, in (i, j) order: a warp scan over the rows gives each
// lane where its row's edges start. Block 0 also writes the statistics
// (nodes, edges, the overflow flag) and zeroes the filled counters that
// finalize adds to.
__global__ void write_edges(Geometry g, EdgeParams prm, int kmax, const unsigned* pos,
                            const unsigned* node_pix, const float* node_d, const unsigned* node_rgb,
                            const unsigned long long* eoff, unsigned long long cap, uint2* edges,
                            unsigned long long* keys, DeviceStatsHeader* hdr,
                            DeviceFrameStats* fs) {
  if (blockIdx.x == 0) {
    for (int f = threadIdx.x; f < g.frames; f += blockDim.x) {
      const unsigned n0 = pos[static_cast<unsigned>(f) * g.rc];
      const unsigned n1 = pos[static_cast<unsigned>(f + 1) * g.rc];
      fs[f].nodes = n1 - n0;
      fs[f].edges = eoff[n1] - eoff[n0];
      fs[f].filled = 0;
    }
    if (threadIdx.x == 0) {
      hdr->needed_edges = eoff[g.P];
      hdr->overflow = eoff[g.P] > cap ? 1u : 0u;
      hdr->frames = static_cast<unsigned>(g.frames);
    }
  }
  if (eoff[g.P] > cap) return;  // too many edges: write nothing
  const unsigned lane = threadIdx.x & 31u;
  const unsigned warps = (gridDim.x * blockDim.x) >> 5;
  const unsigned n = pos[g.P];
  for (unsigned t = (blockIdx.x * blockDim.x + threadIdx.x) >> 5; t < n; t += warps) {
    const Query q = load_query(g, prm, t, node_pix, node_d, node_rgb);
    unsigned long long base = eoff[t];
    for (int d0 = 0; d0 <= kmax; d0 += 32) {
      const int dr = d0 + static_cast<int>(lane);
      const unsigned k = dr <= kmax ? row_edges(g, prm, kmax, pos, node_pix, node_d, node_rgb, q,
                                                dr, [](unsigned, const EdgeTest&) {})
                                    : 0u;
      const unsigned incl = warp_inclusive_scan(k, lane);
      unsigned long long e = base + (incl - k);
      if (k > 0) {
        row_edges(g, prm, kmax, pos, node_pix, node_d, node_rgb, q, dr,
                  [&](unsigned j, const EdgeTest& te) {
                    edges[e] = make_uint2(t, j);
                    if (keys != nullptr)
                      keys[e] = edge_key(te, static_cast<std::uint32_t>(e), prm.length2d);
                    ++e;
                  });
      }
      base += __shfl_sync(0xffffffffu, incl, 31);
    }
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

// Lanes per edge in the rasterisation: each lane takes every kGroup-th step
// of the digital line, so a long edge is not one thread's chain of atomics.
constexpr unsigned kGroup = 8;

// Pass 1 of the rasterisation: per pixel, the minimum rank (key or sorted
// position) of the edges covering it.
__global__ void raster_min(Geometry g, bool length2d, const unsigned long long* eoff,
                           unsigned long long cap, const uint2* edges, const unsigned* node_pix,
                           const float* node_d, const unsigned* pos,
                           const unsigned long long* sorted, unsigned long long* owner) {
  const unsigned long long total = eoff[g.P];
  if (total > cap) return;
  const unsigned gid = blockIdx.x * blockDim.x + threadIdx.x;
  const unsigned lane = gid % kGroup;
  const unsigned long long groups =
      static_cast<unsigned long long>(gridDim.x) * blockDim.x / kGroup;
  for (unsigned long long k = gid / kGroup; k < total; k += groups) {
    unsigned long long e, rank;
    if (sorted != nullptr) {
      e = sorted[k] & kLow32;
      rank = k;
    } else {
      e = k;
    }
    const EdgeGeom eg = edge_geometry(g, edges[e], node_pix, node_d);
    if (sorted == nullptr) {
      EdgeTest te;
      te.q = static_cast<std::uint32_t>(eg.dr * eg.dr + eg.dc * eg.dc);
      te.s = edge_s(te.q, eg.dd);
      te.pass = true;
      rank = edge_key(te, static_cast<std::uint32_t>(e), length2d);
    }
    for (int m = 1 + static_cast<int>(lane); m < eg.n; m += static_cast<int>(kGroup)) {
      const int r = eg.ra + line_offset_fast(eg.dr, eg.n, m);
      const int c = eg.ca + line_offset_fast(eg.dc, eg.n, m);
      const unsigned p = eg.fbase + static_cast<unsigned>(r) * g.cols + static_cast<unsigned>(c);
      if (pos[p + 1] != pos[p]) continue;  // an input hint is never written
      // Owner values only decrease, so a read (even a stale one) at or below
      // our rank means the atomic cannot win: skip it. Exact, and it spares
      // most of the contended atomics when many edges cross a pixel.
      if (__ldcg(owner + p) <= rank) continue;
      atomicMin(owner + p, rank);
    }
  }
}

// Pass 2: every pixel once. Input hints stay, owned pixels take their
// winning edge's value, the rest is 0. Resets the owner map behind it.
__global__ void finalize(Geometry g, PlaneDev in, char* out_base, std::size_t out_pitch,
                         std::size_t out_stride, const unsigned long long* eoff,
                         unsigned long long cap, const uint2* edges, const unsigned* node_pix,
                         const float* node_d, const unsigned long long* sorted,
                         unsigned long long* owner, DeviceFrameStats* fstats) {
  if (eoff[g.P] > cap) return;
  const unsigned p = blockIdx.x * blockDim.x + threadIdx.x;
  const bool inside = p < g.P;
  unsigned f = 0, r = 0, c = 0;
  split(g, inside ? p : g.P - 1, &f, &r, &c);
  bool filled = false;
  if (inside) {
    const float v = *in.at(f, r, c);
    float o = 0.f;
    if (is_hint(v)) {
      o = v;
    } else {
      const unsigned long long w = owner[p];
      if (w != kIdle) {
        const unsigned long long e = sorted != nullptr ? (sorted[w] & kLow32) : (w & kLow32);
        const EdgeGeom eg = edge_geometry(g, edges[e], node_pix, node_d);
        const int m = abs(eg.dr) >= abs(eg.dc) ? abs(static_cast<int>(r) - eg.ra)
                                               : abs(static_cast<int>(c) - eg.ca);
        o = line_value(eg.da, eg.dd, m, eg.n);
        owner[p] = kIdle;
        filled = true;
      }
    }
    *reinterpret_cast<float*>(out_base + f * out_stride + r * out_pitch + c * sizeof(float)) = o;
  }
  // One atomic per warp when the warp's pixels lie in one frame.
  const unsigned filled_mask = __ballot_sync(0xffffffffu, filled);
  if (__all_sync(0xffffffffu, f == __shfl_sync(0xffffffffu, f, 0))) {
    if ((threadIdx.x & 31u) == 0 && filled_mask != 0) {
      atomicAdd(&fstats[f].filled, static_cast<unsigned long long>(__popc(filled_mask)));
    }
  } else if (filled) {
    atomicAdd(&fstats[f].filled, 1ull);
  }
}

// Thrust's temporary memory, handed out from the workspace: no allocation.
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

unsigned grid_for(unsigned long long items, int sms) {
  const unsigned long long want = (items + kBlock - 1) / kBlock;
  return static_cast<unsigned>(
      std::max<unsigned long long>(1, std::min<unsigned long long>(want, 16ull * sms)));
}

}  // namespace

Status graph_scan_temp_bytes(std::uint64_t pixels, std::size_t* bytes) {
  const unsigned n = static_cast<unsigned>(pixels + 1);
  std::size_t a = 0, b = 0;
  FlagIter fi(thrust::counting_iterator<unsigned>(0), HintFlag{});
  CountIter ci(thrust::counting_iterator<unsigned>(0), EdgeCount{});
  VHX_CUDA_TRY(cub::DeviceScan::ExclusiveSum(nullptr, a, fi, static_cast<unsigned*>(nullptr), n));
  VHX_CUDA_TRY(
      cub::DeviceScan::ExclusiveSum(nullptr, b, ci, static_cast<unsigned long long*>(nullptr), n));
  *bytes = std::max(a, b);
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

}  // namespace detail

namespace cuda {

using detail::DeviceFrameStats;
using detail::DeviceStatsHeader;

Status graph_expand(Workspace& ws, ConstHintMapView hints, const ImageView* image, HintMapView out,
                    const GraphOptions& options, cudaStream_t stream, RankMode mode) {
  Status s = detail::check_graph_call(hints, image, out, options);
  if (!s.ok()) return s;
  Workspace::Impl& w = *ws.impl();
  s = w.bind_device();
  if (!s.ok()) return s;
  const std::uint64_t pixels = static_cast<std::uint64_t>(hints.frames) * hints.rows * hints.cols;
  s = w.ensure_pixels(pixels, hints.frames, stream);
  if (!s.ok()) return s;
  if (mode == RankMode::kSort) {
    s = w.ensure_sort(w.edge_cap);
    if (!s.ok()) return s;
  }
  if (!w.owner_clean) {
    VHX_CUDA_TRY(cudaMemsetAsync(w.owner.as<void>(), 0xff, w.owner.bytes(), stream));
    w.owner_clean = true;
  }
  w.graph_call = true;
  w.last_frames = hints.frames;
  w.last_budget = options.max_edges;
  // The statistics stay on the device (write_edges and finalize write them);
  // result() and stats() fetch them when asked.
  const std::size_t sbytes = detail::stats_bytes(hints.frames);
  auto* hdr = w.dstats.as<DeviceStatsHeader>();
  auto* fst = reinterpret_cast<DeviceFrameStats*>(w.dstats.as<char>() + sizeof(DeviceStatsHeader));
  if (pixels == 0) {
    VHX_CUDA_TRY(cudaMemsetAsync(hdr, 0, sbytes, stream));
    return Status::Ok();
  }
  // From here on a failure leaves the owner map in an unknown state.
  w.owner_clean = false;

  detail::Geometry g;
  g.rows = hints.rows;
  g.cols = hints.cols;
  g.frames = hints.frames;
  g.rc = static_cast<unsigned>(hints.rows) * static_cast<unsigned>(hints.cols);
  g.P = static_cast<unsigned>(pixels);
  const detail::PlaneDev in{reinterpret_cast<const char*>(hints.data), hints.pitch, hints.stride()};
  detail::EdgeParams prm = detail::edge_params(options, image);
  detail::ImageDev img{nullptr, 0, 0, 3, false};
  if (prm.gate)
    img = detail::ImageDev{image->data, image->pitch, image->stride(), image->channels, true};
  const int kmax = detail::max_offset_within(prm.r2);
  const unsigned long long cap = std::min<std::uint64_t>(w.edge_cap, options.max_edges);

  auto* pos = w.pos.as<unsigned>();
  auto* node_pix = w.node_pix.as<unsigned>();
  auto* node_d = w.node_d.as<float>();
  auto* node_rgb = w.node_rgb.as<unsigned>();
  auto* cnt = w.cnt.as<unsigned>();
  auto* eoff = w.eoff.as<unsigned long long>();
  auto* owner = w.owner.as<unsigned long long>();
  auto* edges = w.edges.as<uint2>();
  unsigned long long* keys = mode == RankMode::kSort ? w.keys.as<unsigned long long>() : nullptr;
  std::size_t temp = w.scan_temp.bytes();

  // 1. node numbers
  detail::FlagIter flags(thrust::counting_iterator<unsigned>(0), detail::HintFlag{g, in});
  VHX_CUDA_TRY(
      cub::DeviceScan::ExclusiveSum(w.scan_temp.as<void>(), temp, flags, pos, g.P + 1, stream));
  // 2. nodes
  const unsigned pixel_blocks = (g.P + detail::kBlock - 1) / detail::kBlock;
  detail::scatter_nodes<<<pixel_blocks, detail::kBlock, 0, stream>>>(g, in, img, pos, node_pix,
                                                                     node_d, node_rgb);
  VHX_CUDA_LAUNCHED("scatter_nodes");
  // 3. edges: count, scan, write
  const unsigned node_blocks = detail::grid_for(32ull * g.P, w.sms);  // a warp per node
  detail::count_edges<<<node_blocks, detail::kBlock, 0, stream>>>(g, prm, kmax, pos, node_pix,
                                                                  node_d, node_rgb, cnt);
  VHX_CUDA_LAUNCHED("count_edges");
  detail::CountIter counts(thrust::counting_iterator<unsigned>(0),
                           detail::EdgeCount{cnt, pos + g.P});
  temp = w.scan_temp.bytes();
  VHX_CUDA_TRY(
      cub::DeviceScan::ExclusiveSum(w.scan_temp.as<void>(), temp, counts, eoff, g.P + 1, stream));
  detail::write_edges<<<node_blocks, detail::kBlock, 0, stream>>>(
      g, prm, kmax, pos, node_pix, node_d, node_rgb, eoff, cap, edges, keys, hdr, fst);
  VHX_CUDA_LAUNCHED("write_edges");

  // 4. ranks
  const unsigned edge_blocks =
      detail::grid_for(detail::kGroup * std::max<unsigned long long>(cap, 1), w.sms);
  if (mode == RankMode::kSort) {
    auto* count = w.hcount.as<unsigned long long>();
    VHX_CUDA_TRY(cudaMemcpyAsync(count, eoff + g.P, sizeof(unsigned long long),
                                 cudaMemcpyDeviceToHost, stream));
    VHX_CUDA_TRY(cudaStreamSynchronize(stream));  // the one synchronisation of this mode
    const unsigned long long total = *count;
    if (total <= cap && total > 1) {
      detail::ArenaAllocator arena{w.sort_temp.as<char>(), w.sort_temp.bytes()};
      try {
        thrust::sort(thrust::cuda::par_nosync(arena).on(stream), keys, keys + total);
      } catch (const std::bad_alloc&) {
        return Status(Code::kInternal,
                      "thrust::sort asked for more temporary memory than reserved");
      } catch (const std::exception& e) {
        return Status(Code::kCudaError, std::string("thrust::sort: ") + e.what());
      }
      VHX_CUDA_LAUNCHED("thrust::sort");
    }
  }
  detail::raster_min<<<edge_blocks, detail::kBlock, 0, stream>>>(
      g, prm.length2d, eoff, cap, edges, node_pix, node_d, pos, keys, owner);
  VHX_CUDA_LAUNCHED("raster_min");
  // 5. output
  detail::finalize<<<pixel_blocks, detail::kBlock, 0, stream>>>(
      g, in, reinterpret_cast<char*>(out.data), out.pitch, out.stride(), eoff, cap, edges, node_pix,
      node_d, keys, owner, fst);
  VHX_CUDA_LAUNCHED("finalize");
  // Every pixel an edge claimed was reset by finalize (or, on overflow, none
  // was claimed): the owner map is clean again.
  w.owner_clean = true;
  return Status::Ok();
}

}  // namespace cuda
}  // namespace vhx
