// CUDA guided semi-global matcher, bit for bit equal to cpu/stereo.cpp: the
// arithmetic is core/detail/stereo_math.h, integers throughout.
//
//  1. census of both images, a thread per pixel;
//  2. costs and guidance, a warp per pixel, each lane K = ceil(D / 32)
//     consecutive disparities (one vector store when D % K == 0);
//  3. one launch for every path direction (the sums S zeroed first): a warp
//     per scanline walks the path, each lane holding its K disparities in
//     registers; neighbours come by shuffles, the minimum by a warp
//     reduction; the loads of the next 8 pixels are in flight while a pixel
//     is computed; each step adds its path costs to S with atomic adds of
//     packed 16-bit fields (integer sums below 2^14: no carry between fields,
//     and the order of the paths' adds does not change the sum);
//  4. a warp per pixel, 64 consecutive pixels a block: the winner (left,
//     with sub-pixel) and the right image's winner;
//  5. a thread per pixel: median, left-right check, output, statistics.
#include <algorithm>
#include <vector>

#include "detail/stereo_checks.h"
#include "detail/stereo_math.h"
#include "detail/thread_slot.h"
#include "detail/validate.h"
#include "kernels/cuda_util.h"
#include "kernels/scratch.h"
#include "vhx/cuda_stereo.h"

namespace vhx {
namespace detail {

Status write_empty_outcome(cuda::Outcome* oc, int frames, int kind, std::uint64_t capacity,
                           std::uint64_t max_edges, cudaStream_t stream);

namespace {

constexpr int kBig = 1 << 20;

struct Dims {
  int rows, cols, frames, D;
  unsigned long long plane;  // rows * cols
  unsigned long long P;      // frames * plane
};

struct Img {
  const std::uint8_t* base;
  std::size_t pitch, stride;
  __device__ int at(int f, int y, int x) const {
    return base[static_cast<std::size_t>(f) * stride + static_cast<std::size_t>(y) * pitch + x];
  }
};

struct Hints {
  const char* base;
  std::size_t pitch, stride;
  __device__ float at(int f, int y, int x) const {
    return reinterpret_cast<const float*>(base + static_cast<std::size_t>(f) * stride +
                                          static_cast<std::size_t>(y) * pitch)[x];
  }
};

struct GsmTable {
  std::uint8_t v[kGsmTable];
};

// Pixel index -> (frame, row, column). A call has fewer than 2^32 - 1 pixels
// (check_pixel_count), so 32-bit division does.
__device__ __forceinline__ void split(const Dims& g, unsigned long long p, int* f, int* y, int* x) {
  const unsigned q = static_cast<unsigned>(p), plane = static_cast<unsigned>(g.plane);
  const unsigned cols = static_cast<unsigned>(g.cols);
  const unsigned ff = q / plane, r = q - ff * plane, yy = r / cols;
  *f = static_cast<int>(ff);
  *y = static_cast<int>(yy);
  *x = static_cast<int>(r - yy * cols);
}

// The census of one image; the first block also writes the GSM table to tab
// (when given), where the cost kernel reads it.
__global__ void census_kernel(Dims g, Img img, std::uint64_t* out, GsmTable table,
                              std::uint8_t* tab) {
  if (tab != nullptr && blockIdx.x == 0)
    for (int i = static_cast<int>(threadIdx.x); i < kGsmTable; i += static_cast<int>(blockDim.x))
      tab[i] = table.v[i];
  const unsigned long long p =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (p >= g.P) return;
  int f, y, x;
  split(g, p, &f, &y, &x);
  const int centre = img.at(f, y, x);
  std::uint64_t code = 0;
  for (int v = -kCensusH / 2; v <= kCensusH / 2; ++v) {
    for (int u = -kCensusW / 2; u <= kCensusW / 2; ++u) {
      if (u == 0 && v == 0) continue;
      const int yy = y + v, xx = x + u;
      const bool inside = yy >= 0 && yy < g.rows && xx >= 0 && xx < g.cols;
      const int n = inside ? img.at(f, yy, xx) : centre;
      code = (code << 1) | (n < centre ? 1u : 0u);
    }
  }
  out[p] = code;
}

// The K disparities of a lane (d = lane * K + k, k < K), the layout of the
// cost kernel and the aggregation. kVec: D % K == 0 and K a power of two, so
// that a lane's K costs (K bytes) and K sums (2K bytes) are one aligned
// vector each.
template <int K>
struct alignas((K & (K - 1)) == 0 ? K : 1) CostVec {
  std::uint8_t v[K];
};
template <int K>
struct alignas((K & (K - 1)) == 0 ? 2 * K : 2) SumVec {
  std::uint16_t v[K];
};

// A warp per pixel, each lane K disparities (its K costs stored as one
// vector when kVec): the integer index arithmetic runs once a pixel, not once
// a cost. The GSM table is read from global memory (the scratch copy the
// census kernel wrote), through L1, only at hinted pixels: a lane's K
// entries are 4 apart and a warp's span 4 * D bytes, a few sectors. (Copying
// it to shared memory in every block, measured on the H100 on 2026-12-15,
// made a guided KITTI frame 16% slower than an unguided one: 58,000 blocks
// each read the 1 KB table, most for no hinted pixel. Reading it from the
// kernel's parameters serialises a warp's 32 different indices.)
template <int K, bool kVec>
__global__ void __launch_bounds__(256)
    cost_kernel(Dims g, const std::uint64_t* __restrict__ cl, const std::uint64_t* __restrict__ cr,
                bool guided, Hints hints, int mode, const std::uint8_t* __restrict__ tab, int k,
                float delta, std::uint8_t* __restrict__ cost) {
  const unsigned long long p =
      (static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x) >> 5;
  const int d0 = static_cast<int>(threadIdx.x & 31u) * K;
  if (p >= g.P || d0 >= g.D) return;
  int f, y, x;
  split(g, p, &f, &y, &x);
  const std::uint64_t code = cl[p];
  bool hinted = false;
  int q = 0;
  float lo = 0.f, hi = 0.f;
  if (guided) {
    const float h = hints.at(f, y, x);
    hinted = is_hint(h);
    if (hinted) {
      if (mode == 1) {
        q = quarter_pixels(h);
      } else {
        lo = fsub(h, delta);
        hi = fadd(h, delta);
      }
    }
  }
  CostVec<K> out;
#pragma unroll
  for (int j = 0; j < K; ++j) {
    const int d = d0 + j;
    int c = 0;
    if (kVec || d < g.D) {
      c = x - d < 0 ? kCostMax : census_cost(code, cr[p - d]);
      if (hinted) {
        if (mode == 1) {
          c = gsm_cost(c, __ldg(tab + gsm_index(d, q)), k);
        } else if (outside_range(d, lo, hi)) {
          c = kGuidedMax;
        }
      }
    }
    out.v[j] = static_cast<std::uint8_t>(c);
  }
  std::uint8_t* dst = cost + static_cast<std::size_t>(p) * g.D + d0;
  if (kVec) {
    *reinterpret_cast<CostVec<K>*>(dst) = out;
  } else {
#pragma unroll
    for (int j = 0; j < K; ++j)
      if (d0 + j < g.D) dst[j] = out.v[j];
  }
}

// The minimum over the warp of non-negative values (path costs, winner
// keys): one redux instruction from sm_80 on, else five shuffles. On the
// aggregation's serial chain (each pixel's minimum feeds the next pixel).
__device__ __forceinline__ int warp_min(int v) {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ >= 800
  return static_cast<int>(__reduce_min_sync(0xffffffffu, static_cast<unsigned>(v)));
#else
  for (int o = 16; o > 0; o >>= 1) v = min(v, __shfl_xor_sync(0xffffffffu, v, o));
  return v;
#endif
}

// The scanlines of a direction start where the previous pixel falls outside:
// a row (dy != 0), a column (dx != 0), or both (diagonals, the corner once).
__device__ __forceinline__ void scan_start(const Dims& g, int dx, int dy, int s, int* x, int* y) {
  if (dy != 0) {
    if (s < g.cols) {
      *x = s;
      *y = dy > 0 ? 0 : g.rows - 1;
      return;
    }
    s -= g.cols;
    // The column, without the corner row.
    *x = dx > 0 ? 0 : g.cols - 1;
    *y = dy > 0 ? s + 1 : g.rows - 2 - s;
    return;
  }
  *x = dx > 0 ? 0 : g.cols - 1;
  *y = s;
}

// A lane's K costs of one pixel as 32-bit words, 4 costs a word (cost k in
// bits 8 (k % 4) .. of word k / 4): one load when kVec, and each cost one
// byte extraction where it is used.
template <int K>
struct Costs {
  unsigned w[(K + 3) / 4];
  __device__ __forceinline__ int at(int k) const { return (w[k / 4] >> (8 * (k % 4))) & 0xffu; }
};

// The aggregation keeps its addresses as integers; its loads say they are
// global and read-only (__ldg: ld.global.nc), and its sums' adds are global
// reductions (red.global), so that the compiler need not emit generic
// accesses with a shared-memory fallback (SASS of 2026-12-17: a generic
// ATOM with a QSPC/ATOMS.CAST path at every step).
__device__ __forceinline__ int load_grey(std::uintptr_t a) {
  return __ldg(reinterpret_cast<const unsigned char*>(a));
}

template <int K, bool kVec>
__device__ __forceinline__ Costs<K> load_costs(std::uintptr_t a, int d0, int D) {
  Costs<K> r;
  if (kVec && K == 1) {
    r.w[0] = __ldg(reinterpret_cast<const unsigned char*>(a));
  } else if (kVec && K == 2) {
    r.w[0] = __ldg(reinterpret_cast<const unsigned short*>(a));
  } else if (kVec && K == 4) {
    r.w[0] = __ldg(reinterpret_cast<const unsigned*>(a));
  } else if (kVec && K == 8) {
    const uint2 v = __ldg(reinterpret_cast<const uint2*>(a));
    r.w[0] = v.x;
    r.w[(K + 3) / 4 - 1] = v.y;
  } else {
#pragma unroll
    for (int i = 0; i < (K + 3) / 4; ++i) r.w[i] = 0u;
#pragma unroll
    for (int j = 0; j < K; ++j)
      if (d0 + j < D)
        r.w[j / 4] |= static_cast<unsigned>(__ldg(reinterpret_cast<const unsigned char*>(a) + j))
                      << (8 * (j % 4));
  }
  return r;
}

// The steps loaded ahead of the one being computed: the loads of a path do
// not depend on its recurrence, so PF pixels' loads are in flight while a
// pixel is computed. Measured on the H200, 2026-12-17: with the 116
// instructions a step of then, 4 steps (70 registers, 7 blocks an SM) beat
// 8 (94 registers, 5 blocks) on KITTI D = 128 with 8 paths, 1.20 against
// 1.41 ms; with the step of now (64 registers at 8 steps, 8 blocks an SM),
// 8 steps beat 4, 1.016 against 1.044 ms (4 paths: 0.879 against 0.881).
constexpr int kPrefetch = 8;

// Adds a lane's K path costs to the sums at dst (the lane's first
// disparity, d0) with atomic adds on the words that hold them. The sums are
// below 2^14 (8 paths of at most 255 + 1024), so adding a 16-bit field
// inside a wider word never carries into the next field, and the integer
// sum does not depend on the order in which the paths add.
__device__ __forceinline__ void red_add64(std::uintptr_t a, unsigned long long v) {
  asm volatile("red.global.add.u64 [%0], %1;" ::"l"(a), "l"(v) : "memory");
}
__device__ __forceinline__ void red_add32(std::uintptr_t a, unsigned v) {
  asm volatile("red.global.add.u32 [%0], %1;" ::"l"(a), "r"(v) : "memory");
}

template <int K, bool kVec>
__device__ __forceinline__ void add_sums(std::uintptr_t dst, const int* v, int d0, int D) {
  if (kVec && K % 4 == 0) {
#pragma unroll
    for (int j = 0; j < K; j += 4) {
      // v < 2^16: two fields a 32-bit half, one byte permutation each.
      const unsigned lo =
          __byte_perm(static_cast<unsigned>(v[j]), static_cast<unsigned>(v[j + 1]), 0x5410);
      const unsigned hi =
          __byte_perm(static_cast<unsigned>(v[j + 2]), static_cast<unsigned>(v[j + 3]), 0x5410);
      red_add64(dst + 2 * j, static_cast<unsigned long long>(hi) << 32 | lo);
    }
  } else if (kVec && K == 2) {
    red_add32(dst, __byte_perm(static_cast<unsigned>(v[0]), static_cast<unsigned>(v[1]), 0x5410));
  } else {
    // A field at a time, in the 32-bit word that holds it (d0 + j is the
    // field's index from the 4-byte-aligned start of the pixel's sums when
    // D is even; the pixel's base parity decides otherwise).
#pragma unroll
    for (int j = 0; j < K; ++j) {
      if (d0 + j < D) {
        const std::uintptr_t a = dst + 2 * j;
        const unsigned shift = (a & 2u) ? 16u : 0u;
        red_add32(a & ~static_cast<std::uintptr_t>(3), static_cast<unsigned>(v[j]) << shift);
      }
    }
  }
}

// The path directions of one launch, the longest paths first (so that they
// start first): direction i covers the warps [first[i], first[i + 1]).
struct Directions {
  int n;
  int dx[8], dy[8], starts[8];
  long long first[9];
};

// A warp per scanline of every direction of the launch; lane l holds
// disparities l * K .. l * K + K - 1 (lanes past D hold none). All
// directions run at once and add their costs to the sums S (zero before)
// atomically, so a horizontal path's 1,242 serial steps overlap the others
// instead of following them. The path's length is known at its start, so the
// loop is counted and its loads run kPrefetch steps ahead.
//
// The step is written for few instructions (it is issue-bound: 116 SASS
// instructions a step for K = 4 before, 84 after, in the H200 builds of
// 2026-12-17): no branch on the lane's
// disparities (a select), addresses as running integers, no first-step
// case. The first step is the recurrence from L = 0 and m = 0:
// min(0, 0 + P1, 0 + P1, 0 + P2) = 0 because 0 <= P1 < P2 (validated) and
// every path P2 is at least P1 + 1, so it gives c + 0 - 0 = c, the path's
// start, whatever the previous grey level. kFull: D = 32 K, every lane holds
// K disparities (D = 32, 64, 128, 256), known when compiling.
template <int K, bool kVec, bool kFull>
__global__ void __launch_bounds__(128)
    aggregate_kernel(Dims g, const std::uint8_t* __restrict__ cost, std::uint16_t* __restrict__ S,
                     Img img, Directions dirs, int p1, int p2, bool adaptive) {
  constexpr int PF = kPrefetch;
  // P2 of every grey-level difference |I(p) - I(q)| (path_p2 of levels g
  // and 0 is path_p2 of any two levels g apart): a shared load on the
  // serial chain instead of an integer division at every step.
  __shared__ int p2_of[256];
  for (int i = static_cast<int>(threadIdx.x); i < 256; i += static_cast<int>(blockDim.x))
    p2_of[i] = path_p2(p1, p2, adaptive, i, 0);
  __syncthreads();
  const unsigned lane = threadIdx.x & 31u;
  long long warp = (static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x) >> 5;
  if (warp >= dirs.first[dirs.n]) return;
  int di = 0;
  while (di + 1 < dirs.n && warp >= dirs.first[di + 1]) ++di;  // warp-uniform
  warp -= dirs.first[di];
  const int dx = dirs.dx[di], dy = dirs.dy[di], starts = dirs.starts[di];
  const int f = static_cast<int>(warp / starts);
  int x, y;
  scan_start(g, dx, dy, static_cast<int>(warp % starts), &x, &y);
  int n = 0x7fffffff;
  if (dx > 0) n = min(n, g.cols - x);
  if (dx < 0) n = min(n, x + 1);
  if (dy > 0) n = min(n, g.rows - y);
  if (dy < 0) n = min(n, y + 1);
  const int d0 = static_cast<int>(lane) * K;
  const bool holds = kFull || d0 < g.D;  // this lane has disparities
  bool valid[K];                         // ... and this one
#pragma unroll
  for (int k = 0; k < K; ++k) valid[k] = holds && (kVec || d0 + k < g.D);
  // Byte addresses as integers (signed steps wrap correctly): the cost and
  // grey level PF steps ahead, and the sums of the step computed.
  const unsigned long long p0 = static_cast<unsigned long long>(f) * g.plane +
                                static_cast<unsigned long long>(y) * g.cols + x;
  const long long vstep = (static_cast<long long>(dy) * g.cols + dx) * g.D;
  const long long istep = static_cast<long long>(dy) * static_cast<long long>(img.pitch) + dx;
  const std::uintptr_t c0 =
      reinterpret_cast<std::uintptr_t>(cost) + static_cast<std::uintptr_t>(p0) * g.D + d0;
  const std::uintptr_t i0 = reinterpret_cast<std::uintptr_t>(img.base) +
                            static_cast<std::uintptr_t>(f) * img.stride +
                            static_cast<std::uintptr_t>(y) * img.pitch + x;
  std::uintptr_t sa =
      reinterpret_cast<std::uintptr_t>(S) + (static_cast<std::uintptr_t>(p0) * g.D + d0) * 2;
  const std::uintptr_t cst = static_cast<std::uintptr_t>(vstep),
                       ist = static_cast<std::uintptr_t>(istep), sst = cst * 2;
  Costs<K> rc[PF];
  int ri[PF];
#pragma unroll
  for (int j = 0; j < PF; ++j) {
#pragma unroll
    for (int w = 0; w < (K + 3) / 4; ++w) rc[j].w[w] = 0u;  // lanes past D compute on zeros
    ri[j] = 0;
    if (j < n) {
      if (holds) {
        rc[j] = load_costs<K, kVec>(c0 + j * cst, d0, g.D);
      }
      ri[j] = load_grey(i0 + j * ist);
    }
  }
  std::uintptr_t ca = c0 + PF * cst, ia = i0 + PF * ist;
  int L[K];
#pragma unroll
  for (int k = 0; k < K; ++k) L[k] = 0;
  int m = 0, iq = 0;
  for (int i0n = 0; i0n < n; i0n += PF) {
#pragma unroll
    for (int j = 0; j < PF; ++j) {
      const int i = i0n + j;
      if (i >= n) break;  // warp-uniform
      const Costs<K> cur = rc[j];
      const int ip = ri[j];
      if (i + PF < n) {
        if (holds) rc[j] = load_costs<K, kVec>(ca, d0, g.D);
        ri[j] = load_grey(ia);
      }
      ca += cst;
      ia += ist;
      const int pp2 = p2_of[abs(ip - iq)];
      int lo_in = __shfl_up_sync(0xffffffffu, L[K - 1], 1);
      int hi_in = __shfl_down_sync(0xffffffffu, L[0], 1);
      if (lane == 0) lo_in = kBig;
      if (lane == 31) hi_in = kBig;
      int nl[K];
      int mn = kBig;
#pragma unroll
      for (int k = 0; k < K; ++k) {
        const int lo = k == 0 ? lo_in : L[k - 1];
        const int hi = k == K - 1 ? hi_in : L[k + 1];
        const int v = valid[k] ? sgm_step(cur.at(k), L[k], lo, hi, m, p1, pp2) : kBig;
        mn = min(mn, v);
        nl[k] = v;
      }
      if (holds) add_sums<K, kVec>(sa, nl, d0, g.D);
      sa += sst;
#pragma unroll
      for (int k = 0; k < K; ++k) L[k] = nl[k];
      m = warp_min(mn);
      iq = ip;
    }
  }
}

// The left winner with its sub-pixel refinement, and the right image's
// winner at the same position, a warp per pixel. A block takes kWinPixels
// consecutive pixels (its 8 warps interleaved): the right winner of
// pixel p reads S(p + d, d) for every d, a sector each, and the pixels of a
// block share those sectors (p + 1 reads the same sector of row q at d - 1),
// which then come from L1.
constexpr int kWinPixels = 64;

__global__ void __launch_bounds__(256) winner_kernel(Dims g, const std::uint16_t* __restrict__ S,
                                                     bool subpixel, int* d16, int* dright) {
  const unsigned lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
  for (unsigned i = warp; i < kWinPixels; i += blockDim.x >> 5) {
    const unsigned long long p = static_cast<unsigned long long>(blockIdx.x) * kWinPixels + i;
    if (p >= g.P) return;
    int f, y, x;
    split(g, p, &f, &y, &x);
    const std::size_t base = static_cast<std::size_t>(p) * g.D;
    int kl = 0x7fffffff, kr = 0x7fffffff;
    for (int d = static_cast<int>(lane); d < g.D; d += 32) {
      kl = min(kl, winner_key(S[base + d], d));
      if (x + d < g.cols)
        kr = min(kr, winner_key(S[(static_cast<std::size_t>(p) + d) * g.D + d], d));
    }
    kl = warp_min(kl);
    kr = warp_min(kr);
    if (lane == 0) {
      const int best = key_disparity(kl);
      d16[p] = winner16(S + base, best, g.D, subpixel);
      dright[p] = key_disparity(kr);
    }
  }
}

// The same winners, a block per image row when the row's keys fit in shared
// memory (cols <= kRowWinnerCols): the block reads every S(x, d) of its row
// once, coalesced (a warp per pixel, lane d mod 32). The left winner of x is
// the warp minimum of the keys S(x, d) * 256 + d, as in winner_kernel; the
// right winner of x - d is the minimum of the same keys over the d with
// x - d >= 0, a shared atomic minimum at every (x, d). A minimum does not
// depend on the order of its operands, so this equals winner_kernel's gather
// of S(x + d, d) over x + d < cols bit for bit, without its 32 sectors a
// load instruction. The sub-pixel step and the stores then run a thread a
// pixel, after the keys.
constexpr int kRowWinnerCols = 6 * 1024;  // 2 x 24 KB of keys: no opt-in needed
constexpr int kRowWinnerPixels = 4;       // pixels a warp loads together

__global__ void __launch_bounds__(256)
    winner_row_kernel(Dims g, const std::uint16_t* __restrict__ S, bool subpixel, int* d16,
                      int* dright) {
  extern __shared__ int keys[];
  int* const lkey = keys;           // [cols] the left winner's key
  int* const rkey = keys + g.cols;  // [cols] the right image's winner key
  const int lane = static_cast<int>(threadIdx.x & 31u), warp = static_cast<int>(threadIdx.x >> 5);
  const int warps = static_cast<int>(blockDim.x >> 5);
  const unsigned long long rows = static_cast<unsigned long long>(g.rows) * g.frames;
  for (unsigned long long r = blockIdx.x; r < rows; r += gridDim.x) {
    const unsigned long long row0 = r * g.cols;
    for (int i = static_cast<int>(threadIdx.x); i < g.cols; i += static_cast<int>(blockDim.x))
      rkey[i] = 0x7fffffff;
    __syncthreads();
    constexpr int PX = kRowWinnerPixels, KD = 256 / 32;  // D <= 256: at most 8 loads a pixel
    for (int x0 = warp * PX; x0 < g.cols; x0 += warps * PX) {
      int s[PX][KD];
#pragma unroll
      for (int j = 0; j < PX; ++j) {
        const int x = x0 + j;
        const std::size_t base = static_cast<std::size_t>(row0 + x) * g.D;
#pragma unroll
        for (int t = 0; t < KD; ++t) {
          const int d = lane + 32 * t;
          s[j][t] = x < g.cols && d < g.D ? S[base + d] : 0;
        }
      }
#pragma unroll
      for (int j = 0; j < PX; ++j) {
        const int x = x0 + j;
        if (x >= g.cols) break;  // warp-uniform
        int kl = 0x7fffffff;
#pragma unroll
        for (int t = 0; t < KD; ++t) {
          const int d = lane + 32 * t;
          if (d < g.D) {
            const int key = winner_key(s[j][t], d);
            kl = min(kl, key);
            if (x - d >= 0) atomicMin(&rkey[x - d], key);
          }
        }
        kl = warp_min(kl);
        if (lane == 0) lkey[x] = kl;
      }
    }
    __syncthreads();
    for (int x = static_cast<int>(threadIdx.x); x < g.cols; x += static_cast<int>(blockDim.x)) {
      const std::size_t base = static_cast<std::size_t>(row0 + x) * g.D;
      const int best = key_disparity(lkey[x]);
      d16[row0 + x] = winner16(S + base, best, g.D, subpixel);
      dright[row0 + x] = key_disparity(rkey[x]);
    }
    __syncthreads();  // the keys are reset for the next row
  }
}

__global__ void finish_kernel(Dims g, const int* d16, const int* dright, bool median, int lr,
                              bool guided, Hints hints, char* out, std::size_t out_pitch,
                              std::size_t out_stride, cuda::Outcome* oc) {
  const unsigned long long p =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  const bool inside = p < g.P;
  int f = 0, y = 0, x = 0;
  split(g, inside ? p : g.P - 1, &f, &y, &x);
  bool ok = false, hinted = false;
  if (inside) {
    const unsigned long long fb = static_cast<unsigned long long>(f) * g.plane;
    int dv;
    if (median) {
      int v[9], n = 0;
      for (int yy = max(0, y - 1); yy <= min(g.rows - 1, y + 1); ++yy)
        for (int xx = max(0, x - 1); xx <= min(g.cols - 1, x + 1); ++xx)
          v[n++] = d16[fb + static_cast<unsigned long long>(yy) * g.cols + xx];
      dv = median_of(v, n);
    } else {
      dv = d16[p];
    }
    const int di = round16(dv);
    ok = true;
    if (lr >= 0) {
      ok = x - di >= 0;
      if (ok) {
        const int dr = dright[fb + static_cast<unsigned long long>(y) * g.cols + (x - di)];
        ok = abs(di - dr) <= lr;
      }
    }
    reinterpret_cast<float*>(out + static_cast<std::size_t>(f) * out_stride +
                             static_cast<std::size_t>(y) * out_pitch)[x] =
        ok ? static_cast<float>(dv) * 0.0625f : 0.f;
    hinted = guided && is_hint(hints.at(f, y, x));
  }
  auto* fo = reinterpret_cast<cuda::FrameOutcome*>(oc + 1);
  const unsigned okm = __ballot_sync(0xffffffffu, ok), hm = __ballot_sync(0xffffffffu, hinted);
  // One pair of atomics per block when the block's pixels lie in one frame,
  // else one per warp when the warp's pixels do: fewer adds to the same
  // words.
  // (32-bit: a call has fewer than 2^32 - 1 pixels, check_pixel_count.)
  const unsigned plane = static_cast<unsigned>(g.plane);
  const unsigned b0 = blockIdx.x * blockDim.x;
  const unsigned b1 =
      static_cast<unsigned>(min(static_cast<unsigned long long>(b0) + blockDim.x, g.P) - 1);
  if (b0 / plane == b1 / plane) {  // block-uniform
    __shared__ unsigned counts[2];
    if (threadIdx.x < 2) counts[threadIdx.x] = 0;
    __syncthreads();
    if ((threadIdx.x & 31u) == 0) {
      if (okm) atomicAdd(&counts[0], __popc(okm));
      if (hm) atomicAdd(&counts[1], __popc(hm));
    }
    __syncthreads();
    const int bf = static_cast<int>(b0 / plane);
    if (threadIdx.x == 0 && counts[0] != 0)
      atomicAdd(reinterpret_cast<unsigned long long*>(&fo[bf].stats.filled),
                static_cast<unsigned long long>(counts[0]));
    if (threadIdx.x == 1 && counts[1] != 0)
      atomicAdd(reinterpret_cast<unsigned long long*>(&fo[bf].stats.nodes),
                static_cast<unsigned long long>(counts[1]));
  } else if (__all_sync(0xffffffffu, f == __shfl_sync(0xffffffffu, f, 0))) {
    if ((threadIdx.x & 31u) == 0) {
      if (okm)
        atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled),
                  static_cast<unsigned long long>(__popc(okm)));
      if (hm)
        atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.nodes),
                  static_cast<unsigned long long>(__popc(hm)));
    }
  } else {
    if (ok) atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.filled), 1ull);
    if (hinted) atomicAdd(reinterpret_cast<unsigned long long*>(&fo[f].stats.nodes), 1ull);
  }
}

// The call's totals from its frames; with publish (the caller's outcome,
// where the stream can write it) also the copy, instead of a memcpy.
__global__ void stereo_header(int frames, cuda::Outcome* oc, cuda::Outcome* publish) {
  const auto* fo = reinterpret_cast<const cuda::FrameOutcome*>(oc + 1);
  if (threadIdx.x == 0) {
    unsigned long long nodes = 0, filled = 0;
    for (int f = 0; f < frames; ++f) {
      nodes += fo[f].stats.nodes;
      filled += fo[f].stats.filled;
    }
    oc->kind = 3;
    oc->total.nodes = nodes;
    oc->total.filled = filled;
  }
  if (publish == nullptr) return;
  __syncthreads();
  copy_outcome(oc, publish, frames);
}

unsigned blocks(unsigned long long items, unsigned threads) {
  return static_cast<unsigned>((items + threads - 1) / threads);
}

struct StereoCarve {
  cuda::Outcome* outcome;
  std::uint64_t *cl, *cr;
  std::uint8_t* cost;
  std::uint16_t* S;
  int *d16, *dright;
  std::uint8_t* gsm;  // the GSM table (kGsmTable entries)
};

std::size_t carve(const cuda::StereoShape& s, std::uintptr_t base, StereoCarve* c) {
  const std::uint64_t P = static_cast<std::uint64_t>(s.frames) * s.rows * s.cols;
  const std::uint64_t V = P * static_cast<std::uint64_t>(s.max_disparity);
  std::uintptr_t at = base;
  auto take = [&](std::uint64_t bytes) {
    at = (at + 255) & ~static_cast<std::uintptr_t>(255);
    const std::uintptr_t p = at;
    at += bytes;
    return p;
  };
  StereoCarve k;
  k.outcome = reinterpret_cast<cuda::Outcome*>(take(cuda::outcome_bytes(s.frames)));
  k.cl = reinterpret_cast<std::uint64_t*>(take(8 * P));
  k.cr = reinterpret_cast<std::uint64_t*>(take(8 * P));
  k.cost = reinterpret_cast<std::uint8_t*>(take(V));
  k.S = reinterpret_cast<std::uint16_t*>(take(2 * V));
  k.d16 = reinterpret_cast<int*>(take(4 * P));
  k.dright = reinterpret_cast<int*>(take(4 * P));
  k.gsm = reinterpret_cast<std::uint8_t*>(take(kGsmTable));
  if (c != nullptr) *c = k;
  return static_cast<std::size_t>(((at + 255) & ~static_cast<std::uintptr_t>(255)) - base);
}

// The cost volume and the path sums of one frame stack, for K disparities a
// lane (vector loads and stores when kVec).
template <int K, bool kVec, bool kFull>
Status costs_and_paths(const Dims& g, const StereoCarve& c, const Img& li, bool guided,
                       const Hints& hv, int mode, const StereoOptions& o, cudaStream_t stream) {
  VHX_TRY(launch("cost", cost_kernel<K, kVec>, dim3(blocks(g.P * 32, 256)), dim3(256), 0, stream, g,
                 static_cast<const std::uint64_t*>(c.cl), static_cast<const std::uint64_t*>(c.cr),
                 guided, hv, mode, static_cast<const std::uint8_t*>(c.gsm), o.gsm_k, o.range_delta,
                 c.cost));
  // Every direction in one launch, adding to S from zero. The horizontal
  // paths (direction 0 and 1: the longest on images wider than tall) first.
  VHX_CUDA_TRY(cudaMemsetAsync(c.S, 0, static_cast<std::size_t>(g.P) * g.D * 2, stream));
  Directions dirs{};
  dirs.n = o.paths;
  long long warps = 0;
  for (int k = 0; k < o.paths; ++k) {
    int dx, dy;
    path_direction(k, &dx, &dy);
    dirs.dx[k] = dx;
    dirs.dy[k] = dy;
    dirs.starts[k] = (dy != 0 ? g.cols : 0) + (dx != 0 ? g.rows : 0) - (dx != 0 && dy != 0 ? 1 : 0);
    dirs.first[k] = warps;
    warps += static_cast<long long>(dirs.starts[k]) * g.frames;
  }
  dirs.first[o.paths] = warps;
  return launch("sgm_aggregate", aggregate_kernel<K, kVec, kFull>,
                dim3(blocks(static_cast<unsigned long long>(warps) * 32, 128)), dim3(128), 0,
                stream, g, static_cast<const std::uint8_t*>(c.cost), c.S, li, dirs, o.p1, o.p2,
                o.adaptive_p2);
}

template <int K>
Status costs_and_paths_k(const Dims& g, const StereoCarve& c, const Img& li, bool guided,
                         const Hints& hv, int mode, const StereoOptions& o, cudaStream_t stream) {
  constexpr bool kPow2 = (K & (K - 1)) == 0;
  const bool vec = kPow2 && g.D % K == 0;
  if (!vec) return costs_and_paths<K, false, false>(g, c, li, guided, hv, mode, o, stream);
  return g.D == 32 * K ? costs_and_paths<K, kPow2, kPow2>(g, c, li, guided, hv, mode, o, stream)
                       : costs_and_paths<K, kPow2, false>(g, c, li, guided, hv, mode, o, stream);
}

using CostsAndPaths = Status (*)(const Dims&, const StereoCarve&, const Img&, bool, const Hints&,
                                 int, const StereoOptions&, cudaStream_t);
// One instantiation per K, indexed by K - 1.
constexpr CostsAndPaths kCostsAndPaths[] = {
    costs_and_paths_k<1>, costs_and_paths_k<2>, costs_and_paths_k<3>, costs_and_paths_k<4>,
    costs_and_paths_k<5>, costs_and_paths_k<6>, costs_and_paths_k<7>, costs_and_paths_k<8>};

}  // namespace

Status stereo_match_carved(const cuda::StereoShape& shape, void* scratch, const ImageView& left,
                           const ImageView& right, const ConstHintMapView* hints,
                           HintMapView disparity, const StereoOptions& o, cuda::Outcome* outcome,
                           cudaStream_t stream) {
  (void)shape;
  StereoCarve c;
  cuda::StereoShape call{left.rows, left.cols, left.frames, o.max_disparity};
  carve(call, (reinterpret_cast<std::uintptr_t>(scratch) + 255) & ~static_cast<std::uintptr_t>(255),
        &c);
  VHX_TRY(write_empty_outcome(c.outcome, left.frames, 3, 0, 0, stream));
  Dims g;
  g.rows = left.rows;
  g.cols = left.cols;
  g.frames = left.frames;
  g.D = o.max_disparity;
  g.plane = static_cast<unsigned long long>(left.rows) * left.cols;
  g.P = g.plane * left.frames;
  if (g.P > 0) {
    const Img li{left.data, left.pitch, left.stride()}, ri{right.data, right.pitch, right.stride()};
    const bool guided = hints != nullptr && o.guidance != StereoGuidance::kNone;
    const Hints hv = hints != nullptr ? Hints{reinterpret_cast<const char*>(hints->data),
                                              hints->pitch, hints->stride()}
                                      : Hints{nullptr, 0, 0};
    const bool gsm = guided && o.guidance == StereoGuidance::kGsm;
    GsmTable table{};
    if (gsm) {
      const std::vector<int> t = gsm_table(o.gsm_c);
      for (int i = 0; i < kGsmTable; ++i) table.v[i] = static_cast<std::uint8_t>(t[i]);
    }
    VHX_TRY(launch("census", census_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g, li,
                   c.cl, table, gsm ? c.gsm : nullptr));
    VHX_TRY(launch("census", census_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g, ri,
                   c.cr, table, static_cast<std::uint8_t*>(nullptr)));
    const int mode = o.guidance == StereoGuidance::kGsm ? 1 : 2;
    // K = ceil(D / 32) costs a lane; D is 1 to 256 (validated), so K is 1 to 8.
    const int K = std::min(std::max((g.D + 31) / 32, 1), 8);
    VHX_TRY(kCostsAndPaths[K - 1](g, c, li, guided, hv, mode, o, stream));
    if (g.cols <= kRowWinnerCols) {
      VHX_TRY(launch("winner", winner_row_kernel,
                     dim3(static_cast<unsigned>(std::min<long long>(
                         static_cast<long long>(g.rows) * g.frames, 0x7fffffffll))),
                     dim3(256), 2 * static_cast<std::size_t>(g.cols) * sizeof(int), stream, g,
                     static_cast<const std::uint16_t*>(c.S), o.subpixel, c.d16, c.dright));
    } else {
      VHX_TRY(launch("winner", winner_kernel, dim3(blocks(g.P, kWinPixels)), dim3(256), 0, stream,
                     g, static_cast<const std::uint16_t*>(c.S), o.subpixel, c.d16, c.dright));
    }
    VHX_TRY(launch("finish", finish_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g,
                   static_cast<const int*>(c.d16), static_cast<const int*>(c.dright), o.median,
                   o.lr_tolerance, guided, hv, reinterpret_cast<char*>(disparity.data),
                   disparity.pitch, disparity.stride(), c.outcome));
  }
  cuda::Outcome* const publish = outcome_alias(outcome);
  VHX_TRY(launch("stereo_header", stereo_header, dim3(1), dim3(publish != nullptr ? 256 : 32), 0,
                 stream, left.frames, c.outcome, publish));
  if (outcome != nullptr && publish == nullptr) {
    VHX_CUDA_TRY(cudaMemcpyAsync(outcome, c.outcome, cuda::outcome_bytes(left.frames),
                                 cudaMemcpyDefault, stream));
  }
  return Status::Ok();
}

std::size_t stereo_scratch_bytes(const cuda::StereoShape& s) { return carve(s, 0, nullptr) + 256; }

}  // namespace detail

namespace cuda {

Status StereoPlan::create(const StereoShape& shape, StereoPlan* plan) {
  if (plan == nullptr) return detail::invalid("StereoPlan::create: null plan pointer");
  *plan = StereoPlan();
  if (shape.rows < 0 || shape.cols < 0 || shape.frames < 1) {
    return detail::invalid("stereo plan: rows and cols must be >= 0 and frames >= 1");
  }
  if (shape.max_disparity < 1 || shape.max_disparity > 256) {
    return detail::invalid("stereo plan: max_disparity must be 1 .. 256 (got " +
                           std::to_string(shape.max_disparity) + ")");
  }
  std::uint64_t pixels = 0;
  VHX_TRY(detail::check_pixel_count("stereo plan", shape.rows, shape.cols, shape.frames, &pixels));
  if (pixels * static_cast<std::uint64_t>(shape.max_disparity) > (std::uint64_t{1} << 36)) {
    return detail::invalid("stereo plan: the cost volume would exceed 2^36 cells");
  }
  plan->shape_ = shape;
  plan->bytes_ = detail::stereo_scratch_bytes(shape);
  return Status::Ok();
}

Status stereo_match(const StereoPlan& plan, Scratch scratch, const ImageView& left,
                    const ImageView& right, const ConstHintMapView* hints, HintMapView disparity,
                    const StereoOptions& options, Outcome* outcome, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  VHX_TRY(detail::check_stereo_call(left, right, hints, disparity, options));
  if (plan.scratch_bytes() == 0)
    return detail::invalid("the stereo plan is empty: make it with StereoPlan::create()");
  const std::uint64_t pixels = static_cast<std::uint64_t>(left.frames) * left.rows * left.cols;
  const StereoShape& ps = plan.shape();
  if (left.frames > ps.frames ||
      pixels > static_cast<std::uint64_t>(ps.frames) * ps.rows * ps.cols ||
      options.max_disparity > ps.max_disparity ||
      pixels * options.max_disparity >
          static_cast<std::uint64_t>(ps.frames) * ps.rows * ps.cols * ps.max_disparity) {
    return Status(Code::kCapacityExceeded,
                  "the call (" + std::to_string(left.frames) + " frame(s) of " +
                      std::to_string(left.cols) + "x" + std::to_string(left.rows) + ", D = " +
                      std::to_string(options.max_disparity) + ") is larger than the stereo plan");
  }
  if (scratch.data == nullptr || scratch.bytes < plan.scratch_bytes()) {
    return detail::invalid("scratch: " + std::to_string(scratch.bytes) +
                           " bytes given but the stereo plan needs " +
                           std::to_string(plan.scratch_bytes()));
  }
  VHX_TRY(detail::check_outcome_pointer(outcome));
  return detail::stereo_match_carved(plan.shape(), scratch.data, left, right, hints, disparity,
                                     options, outcome, stream);
}

}  // namespace cuda

namespace detail {

// Host memory in and out, through device buffers cached per host thread.
Status cuda_stereo_match_host(const ImageView& left, const ImageView& right,
                              const ConstHintMapView* hints, HintMapView disparity,
                              const StereoOptions& options, StereoStats* stats) {
  ErrorStateGuard guard;
  struct Cache {
    DeviceBuffer scratch, l, r, h, d;
    PinnedBuffer oc;
    cudaStream_t stream = nullptr;
    ~Cache() {
      if (stream != nullptr) cudaStreamDestroy(stream);
    }
  };
  // On a thread key, not a thread_local (ThreadSlot says why).
  static ThreadSlot<Cache> slot;
  Cache* mine = slot.get();
  if (mine == nullptr)
    return Status(Code::kOutOfMemory, "stereo_match: out of host memory for the thread's buffers");
  Cache& cache = *mine;
  if (cache.stream == nullptr)
    VHX_CUDA_TRY(cudaStreamCreateWithFlags(&cache.stream, cudaStreamNonBlocking));
  cuda::StereoPlan plan;
  VHX_TRY(
      cuda::StereoPlan::create({left.rows, left.cols, left.frames, options.max_disparity}, &plan));
  const std::size_t img_bytes = static_cast<std::size_t>(left.rows) * left.cols * left.frames;
  VHX_TRY(cache.scratch.ensure(plan.scratch_bytes(), "the stereo scratch"));
  VHX_TRY(cache.l.ensure(img_bytes, "the device left image"));
  VHX_TRY(cache.r.ensure(img_bytes, "the device right image"));
  VHX_TRY(cache.d.ensure(img_bytes * 4, "the device disparity"));
  VHX_TRY(cache.oc.ensure(cuda::outcome_bytes(left.frames), "the stereo outcome"));
  cudaStream_t st = cache.stream;
  auto up_img = [&](const ImageView& v, DeviceBuffer& b) -> Status {
    for (int f = 0; f < v.frames; ++f) {
      VHX_CUDA_TRY(cudaMemcpy2DAsync(
          b.as<std::uint8_t>() + static_cast<std::size_t>(f) * v.rows * v.cols, v.cols, v.row(f, 0),
          v.pitch, v.cols, v.rows, cudaMemcpyHostToDevice, st));
    }
    return Status::Ok();
  };
  VHX_TRY(up_img(left, cache.l));
  VHX_TRY(up_img(right, cache.r));
  const ImageView dl{cache.l.as<std::uint8_t>(),          left.rows,   left.cols, 1,
                     static_cast<std::size_t>(left.cols), left.frames, 0};
  const ImageView dr{cache.r.as<std::uint8_t>(),          left.rows,   left.cols, 1,
                     static_cast<std::size_t>(left.cols), left.frames, 0};
  ConstHintMapView dh;
  if (hints != nullptr) {
    VHX_TRY(cache.h.ensure(img_bytes * 4, "the device hints"));
    for (int f = 0; f < hints->frames; ++f) {
      VHX_CUDA_TRY(cudaMemcpy2DAsync(
          cache.h.as<float>() + static_cast<std::size_t>(f) * left.rows * left.cols, left.cols * 4,
          hints->row(f, 0), hints->pitch, left.cols * 4, left.rows, cudaMemcpyHostToDevice, st));
    }
    dh = ConstHintMapView{cache.h.as<float>(), left.rows,
                          left.cols,           static_cast<std::size_t>(left.cols) * 4,
                          left.frames,         0};
  }
  const HintMapView dd{cache.d.as<float>(), left.rows,
                       left.cols,           static_cast<std::size_t>(left.cols) * 4,
                       left.frames,         0};
  VHX_TRY(cuda::stereo_match(plan, {cache.scratch.as<void>(), cache.scratch.bytes()}, dl, dr,
                             hints != nullptr ? &dh : nullptr, dd, options,
                             cache.oc.as<cuda::Outcome>(), st));
  for (int f = 0; f < disparity.frames; ++f) {
    VHX_CUDA_TRY(
        cudaMemcpy2DAsync(disparity.row(f, 0), disparity.pitch,
                          cache.d.as<float>() + static_cast<std::size_t>(f) * left.rows * left.cols,
                          left.cols * 4, left.cols * 4, left.rows, cudaMemcpyDeviceToHost, st));
  }
  VHX_CUDA_TRY(cudaStreamSynchronize(st));
  if (stats != nullptr) {
    const cuda::Outcome& o = *cache.oc.as<cuda::Outcome>();
    stats->pixels = static_cast<std::uint64_t>(left.frames) * left.rows * left.cols;
    stats->valid = o.total.filled;
    stats->guided = o.total.nodes;
  }
  return Status::Ok();
}

}  // namespace detail
}  // namespace vhx
