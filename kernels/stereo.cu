// CUDA guided semi-global matcher, bit for bit equal to cpu/stereo.cpp: the
// arithmetic is core/detail/stereo_math.h, integers throughout.
//
//  1. census of both images, a thread per pixel;
//  2. costs and guidance, a thread per (pixel, disparity), d fastest;
//  3. one launch per path direction: a warp per scanline walks the path, each
//     lane holding K = ceil(D / 32) disparities in registers; neighbours come
//     by shuffles, the minimum by a warp reduction; the path sums S are added
//     in place (each (pixel, d) is one lane's in a launch, launches are
//     ordered on the stream);
//  4. a warp per pixel: the winner (left, with sub-pixel) and the right
//     image's winner;
//  5. a thread per pixel: median, left-right check, output, statistics.
#include <algorithm>
#include <vector>

#include "detail/stereo_checks.h"
#include "detail/stereo_math.h"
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

__device__ __forceinline__ void split(const Dims& g, unsigned long long p, int* f, int* y, int* x) {
  *f = static_cast<int>(p / g.plane);
  const unsigned long long r = p - static_cast<unsigned long long>(*f) * g.plane;
  *y = static_cast<int>(r / static_cast<unsigned long long>(g.cols));
  *x = static_cast<int>(r - static_cast<unsigned long long>(*y) * g.cols);
}

__global__ void census_kernel(Dims g, Img img, std::uint64_t* out) {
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

__global__ void cost_kernel(Dims g, const std::uint64_t* cl, const std::uint64_t* cr, bool guided,
                            Hints hints, int mode, GsmTable table, int k, float delta,
                            std::uint8_t* cost) {
  const unsigned long long i =
      static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i >= g.P * static_cast<unsigned long long>(g.D)) return;
  const unsigned long long p = i / static_cast<unsigned long long>(g.D);
  const int d = static_cast<int>(i - p * static_cast<unsigned long long>(g.D));
  int f, y, x;
  split(g, p, &f, &y, &x);
  int c = x - d < 0 ? kCostMax : census_cost(cl[p], cr[p - d]);
  if (guided) {
    const float h = hints.at(f, y, x);
    if (is_hint(h)) {
      if (mode == 1) {
        c = gsm_cost(c, table.v[gsm_index(d, quarter_pixels(h))], k);
      } else if (outside_range(d, fsub(h, delta), fadd(h, delta))) {
        c = kGuidedMax;
      }
    }
  }
  cost[i] = static_cast<std::uint8_t>(c);
}

__device__ __forceinline__ int warp_min(int v) {
  for (int o = 16; o > 0; o >>= 1) v = min(v, __shfl_xor_sync(0xffffffffu, v, o));
  return v;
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

template <int K>
__global__ void aggregate_kernel(Dims g, const std::uint8_t* cost, std::uint16_t* S, Img img,
                                 int dx, int dy, int p1, int p2, bool adaptive, bool first_path,
                                 int starts) {
  const unsigned lane = threadIdx.x & 31u;
  const long long warp = (static_cast<long long>(blockIdx.x) * blockDim.x + threadIdx.x) >> 5;
  if (warp >= static_cast<long long>(starts) * g.frames) return;
  const int f = static_cast<int>(warp / starts);
  int x, y;
  scan_start(g, dx, dy, static_cast<int>(warp % starts), &x, &y);
  int L[K];
  int m = 0;
  bool first = true;
  int iq = 0;
  const int d0 = static_cast<int>(lane) * K;
  while (x >= 0 && x < g.cols && y >= 0 && y < g.rows) {
    const unsigned long long p = static_cast<unsigned long long>(f) * g.plane +
                                 static_cast<unsigned long long>(y) * g.cols + x;
    const std::size_t base = static_cast<std::size_t>(p) * g.D;
    const int ip = img.at(f, y, x);
    const int pp2 = first ? p2 : path_p2(p1, p2, adaptive, ip, iq);
    int lo_in = __shfl_up_sync(0xffffffffu, L[K - 1], 1);
    int hi_in = __shfl_down_sync(0xffffffffu, L[0], 1);
    if (lane == 0) lo_in = kBig;
    if (lane == 31) hi_in = kBig;
    int nl[K];
    int mn = kBig;
#pragma unroll
    for (int k = 0; k < K; ++k) {
      const int d = d0 + k;
      if (d < g.D) {
        const int c = cost[base + d];
        int v;
        if (first) {
          v = c;
        } else {
          const int lo = k == 0 ? lo_in : L[k - 1];
          const int hi = k == K - 1 ? hi_in : L[k + 1];
          v = sgm_step(c, L[k], lo, hi, m, p1, pp2);
        }
        nl[k] = v;
        mn = min(mn, v);
        S[base + d] = static_cast<std::uint16_t>(first_path ? v : S[base + d] + v);
      } else {
        nl[k] = kBig;
      }
    }
#pragma unroll
    for (int k = 0; k < K; ++k) L[k] = nl[k];
    m = warp_min(mn);
    first = false;
    iq = ip;
    x += dx;
    y += dy;
  }
}

// A warp per pixel: the left winner with its sub-pixel refinement, and the
// right image's winner at the same position.
__global__ void winner_kernel(Dims g, const std::uint16_t* S, bool subpixel, int* d16,
                              int* dright) {
  const unsigned lane = threadIdx.x & 31u;
  const unsigned long long p =
      (static_cast<unsigned long long>(blockIdx.x) * blockDim.x + threadIdx.x) >> 5;
  if (p >= g.P) return;
  int f, y, x;
  split(g, p, &f, &y, &x);
  const std::size_t base = static_cast<std::size_t>(p) * g.D;
  int kl = 0x7fffffff, kr = 0x7fffffff;
  for (int d = static_cast<int>(lane); d < g.D; d += 32) {
    kl = min(kl, winner_key(S[base + d], d));
    if (x + d < g.cols) kr = min(kr, winner_key(S[(static_cast<std::size_t>(p) + d) * g.D + d], d));
  }
  kl = warp_min(kl);
  kr = warp_min(kr);
  if (lane == 0) {
    const int best = key_disparity(kl);
    d16[p] = (best > 0 && best < g.D - 1) ? subpixel16(best, S[base + best - 1], S[base + best],
                                                       S[base + best + 1], subpixel)
                                          : 16 * best;
    dright[p] = key_disparity(kr);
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
  if (__all_sync(0xffffffffu, f == __shfl_sync(0xffffffffu, f, 0))) {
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

__global__ void stereo_header(int frames, cuda::Outcome* oc) {
  const auto* fo = reinterpret_cast<const cuda::FrameOutcome*>(oc + 1);
  if (threadIdx.x != 0) return;
  unsigned long long nodes = 0, filled = 0;
  for (int f = 0; f < frames; ++f) {
    nodes += fo[f].stats.nodes;
    filled += fo[f].stats.filled;
  }
  oc->kind = 3;
  oc->total.nodes = nodes;
  oc->total.filled = filled;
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
  if (c != nullptr) *c = k;
  return static_cast<std::size_t>(((at + 255) & ~static_cast<std::uintptr_t>(255)) - base);
}

template <int K>
Status launch_aggregate(const Dims& g, const StereoCarve& c, const Img& img, int dx, int dy,
                        const StereoOptions& o, bool first_path, cudaStream_t stream) {
  const int starts = (dy != 0 ? g.cols : 0) + (dx != 0 ? g.rows : 0) - (dx != 0 && dy != 0 ? 1 : 0);
  const unsigned long long warps = static_cast<unsigned long long>(starts) * g.frames;
  return launch("sgm_aggregate", aggregate_kernel<K>, dim3(blocks(warps * 32, 128)), dim3(128), 0,
                stream, g, static_cast<const std::uint8_t*>(c.cost), c.S, img, dx, dy, o.p1, o.p2,
                o.adaptive_p2, first_path, starts);
}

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
    VHX_TRY(
        launch("census", census_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g, li, c.cl));
    VHX_TRY(
        launch("census", census_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g, ri, c.cr));
    const bool guided = hints != nullptr && o.guidance != StereoGuidance::kNone;
    const Hints hv = hints != nullptr ? Hints{reinterpret_cast<const char*>(hints->data),
                                              hints->pitch, hints->stride()}
                                      : Hints{nullptr, 0, 0};
    GsmTable table{};
    if (guided && o.guidance == StereoGuidance::kGsm) {
      const std::vector<int> t = gsm_table(o.gsm_c);
      for (int i = 0; i < kGsmTable; ++i) table.v[i] = static_cast<std::uint8_t>(t[i]);
    }
    const int mode = o.guidance == StereoGuidance::kGsm ? 1 : 2;
    VHX_TRY(launch("cost", cost_kernel, dim3(blocks(g.P * g.D, 256)), dim3(256), 0, stream, g,
                   static_cast<const std::uint64_t*>(c.cl), static_cast<const std::uint64_t*>(c.cr),
                   guided, hv, mode, table, o.gsm_k, o.range_delta, c.cost));
    const int K = (g.D + 31) / 32;
    for (int k = 0; k < o.paths; ++k) {
      int dx, dy;
      path_direction(k, &dx, &dy);
      Status s;
      switch (K) {
        case 1:
          s = launch_aggregate<1>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 2:
          s = launch_aggregate<2>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 3:
          s = launch_aggregate<3>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 4:
          s = launch_aggregate<4>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 5:
          s = launch_aggregate<5>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 6:
          s = launch_aggregate<6>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        case 7:
          s = launch_aggregate<7>(g, c, li, dx, dy, o, k == 0, stream);
          break;
        default:
          s = launch_aggregate<8>(g, c, li, dx, dy, o, k == 0, stream);
          break;
      }
      VHX_TRY(s);
    }
    VHX_TRY(launch("winner", winner_kernel, dim3(blocks(g.P * 32, 256)), dim3(256), 0, stream, g,
                   static_cast<const std::uint16_t*>(c.S), o.subpixel, c.d16, c.dright));
    VHX_TRY(launch("finish", finish_kernel, dim3(blocks(g.P, 256)), dim3(256), 0, stream, g,
                   static_cast<const int*>(c.d16), static_cast<const int*>(c.dright), o.median,
                   o.lr_tolerance, guided, hv, reinterpret_cast<char*>(disparity.data),
                   disparity.pitch, disparity.stride(), c.outcome));
  }
  VHX_TRY(
      launch("stereo_header", stereo_header, dim3(1), dim3(32), 0, stream, left.frames, c.outcome));
  if (outcome != nullptr) {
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
  thread_local Cache cache;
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
