// CUDA guidance operators (vhx/cuda_guidance.h): the arithmetic of
// core/detail/guidance_math.h, one thread per output pixel (or per volume
// column for the modulation), coalesced along x, nothing allocated.
#include "detail/guidance_checks.h"
#include "detail/guidance_math.h"
#include "kernels/cuda_util.h"
#include "vhx/cuda_guidance.h"

namespace vhx {
namespace detail {

namespace {

constexpr int kThreads = 256;

struct Plane {
  char* base;
  std::size_t pitch, stride;
  __device__ float* at(int f, int r, int c) const {
    return reinterpret_cast<float*>(base + static_cast<std::size_t>(f) * stride +
                                    static_cast<std::size_t>(r) * pitch) +
           c;
  }
};

Plane plane_of(ConstHintMapView v) {
  return Plane{const_cast<char*>(reinterpret_cast<const char*>(v.data)), v.pitch, v.stride()};
}

__global__ void downsample_kernel(Plane in, int in_rows, int in_cols, Plane out, int rows, int cols,
                                  int frames, int scale, bool mean) {
  const std::uint64_t idx = blockIdx.x * static_cast<std::uint64_t>(blockDim.x) + threadIdx.x;
  if (idx >= static_cast<std::uint64_t>(frames) * rows * cols) return;
  const int j = static_cast<int>(idx % cols);
  const int i = static_cast<int>((idx / cols) % rows);
  const int f = static_cast<int>(idx / (static_cast<std::uint64_t>(cols) * rows));
  const float fs = static_cast<float>(scale);
  float o = 0.f;
  if (!mean) {
    const float v = *in.at(f, i * scale, j * scale);
    o = is_hint(v) ? fdiv(v, fs) : 0.f;
  } else {
    float sum = 0.f;
    int n = 0;
    for (int u = i * scale; u < min(in_rows, (i + 1) * scale); ++u) {
      for (int v = j * scale; v < min(in_cols, (j + 1) * scale); ++v) {
        const float x = *in.at(f, u, v);
        if (!is_hint(x)) continue;
        sum = fadd(sum, x);
        ++n;
      }
    }
    o = n > 0 ? fdiv(fdiv(sum, static_cast<float>(n)), fs) : 0.f;
  }
  *out.at(f, i, j) = o;
}

__global__ void gsm_kernel(const float* in, float* out, guidance::VolumeShape sh, Plane hints,
                           float k, float two_c2) {
  // One thread per (n, d, y, x); the factor is computed once and applied to
  // every channel.
  const std::uint64_t plane = static_cast<std::uint64_t>(sh.height) * sh.width;
  const std::uint64_t idx = blockIdx.x * static_cast<std::uint64_t>(blockDim.x) + threadIdx.x;
  if (idx >= static_cast<std::uint64_t>(sh.batch) * sh.disparities * plane) return;
  const std::uint64_t p = idx % plane;
  const int d = static_cast<int>((idx / plane) % sh.disparities);
  const int n = static_cast<int>(idx / (plane * sh.disparities));
  const int y = static_cast<int>(p / sh.width), x = static_cast<int>(p % sh.width);
  const float factor = gsm_factor(static_cast<float>(d), *hints.at(n, y, x), k, two_c2);
  const std::uint64_t cstride = static_cast<std::uint64_t>(sh.disparities) * plane;
  std::uint64_t at = (static_cast<std::uint64_t>(n) * sh.channels * sh.disparities + d) * plane + p;
  for (int c = 0; c < sh.channels; ++c, at += cstride) out[at] = fmul(factor, in[at]);
}

__global__ void range_kernel(Plane hints, int rows, int cols, int frames, float* out, int count,
                             float below, float above, float dmin, float dmax) {
  const std::uint64_t plane = static_cast<std::uint64_t>(rows) * cols;
  const std::uint64_t idx = blockIdx.x * static_cast<std::uint64_t>(blockDim.x) + threadIdx.x;
  if (idx >= plane * frames) return;
  const std::uint64_t p = idx % plane;
  const int n = static_cast<int>(idx / plane);
  const float h = *hints.at(n, static_cast<int>(p / cols), static_cast<int>(p % cols));
  const bool v = is_hint(h);
  const float lo = v ? fmul(h, below) : dmin;
  const float hi = v ? fmul(h, above) : dmax;
  float* o = out + static_cast<std::uint64_t>(n) * count * plane + p;
  for (int k = 0; k < count; ++k) o[k * plane] = range_candidate(lo, hi, k, count);
}

__global__ void confidence_kernel(const float* fl, const float* fr, guidance::FeatureShape sh,
                                  Plane hints, Plane filtered, Plane confidence, float tau) {
  const std::uint64_t plane = static_cast<std::uint64_t>(sh.height) * sh.width;
  const std::uint64_t idx = blockIdx.x * static_cast<std::uint64_t>(blockDim.x) + threadIdx.x;
  if (idx >= plane * sh.batch) return;
  const int n = static_cast<int>(idx / plane);
  const int y = static_cast<int>((idx % plane) / sh.width), x = static_cast<int>(idx % sh.width);
  const float hv = *hints.at(n, y, x);
  Sample smp;
  float conf = 0.f;
  if (is_hint(hv) && sample_at(static_cast<float>(x), hv, sh.width, &smp)) {
    float sum = 0.f;
    std::uint64_t row = (static_cast<std::uint64_t>(n) * sh.channels * sh.height + y) * sh.width;
    for (int c = 0; c < sh.channels; ++c, row += plane) {
      const float r = lerp2(fr[row + smp.x0], fr[row + smp.x1], smp.a);
      const float e = fsub(fl[row + x], r);
      sum = fadd(sum, fmul(e, e));
    }
    conf = fsub(1.f, tanh_f(sum));
  }
  *confidence.at(n, y, x) = conf;
  *filtered.at(n, y, x) = conf > tau ? hv : 0.f;
}

unsigned blocks_for(std::uint64_t n) {
  return static_cast<unsigned>((n + kThreads - 1) / kThreads);
}

Status check_grid(std::uint64_t n, const char* what) {
  if ((n + kThreads - 1) / kThreads > 0x7fffffffull) {
    return Status(Code::kInvalidArgument, std::string(what) + ": too many elements for one launch");
  }
  return Status::Ok();
}

}  // namespace
}  // namespace detail

namespace cuda {

Status downsample_hints(ConstHintMapView in, HintMapView out, int scale, guidance::Downsample mode,
                        cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_downsample(in, out, scale);
  if (!s.ok()) return s;
  const std::uint64_t n = static_cast<std::uint64_t>(out.frames) * out.rows * out.cols;
  if (n == 0) return Status::Ok();
  s = detail::check_grid(n, "downsample_hints");
  if (!s.ok()) return s;
  VHX_TRY(detail::launch("downsample_hints", detail::downsample_kernel, dim3(detail::blocks_for(n)),
                         dim3(detail::kThreads), 0, stream, detail::plane_of(in), in.rows, in.cols,
                         detail::plane_of(out), out.rows, out.cols, out.frames, scale,
                         mode == guidance::Downsample::kValidMean));
  return Status::Ok();
}

Status gsm_modulate(const float* in, float* out, const guidance::VolumeShape& shape,
                    ConstHintMapView hints, const guidance::GsmOptions& o, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_gsm(in, out, shape, hints, o);
  if (!s.ok()) return s;
  const std::uint64_t n =
      static_cast<std::uint64_t>(shape.batch) * shape.disparities * shape.height * shape.width;
  if (shape.elements() == 0) return Status::Ok();
  s = detail::check_grid(n, "gsm_modulate");
  if (!s.ok()) return s;
  const float two_c2 = detail::fmul(2.f, detail::fmul(o.c, o.c));
  VHX_TRY(detail::launch("gsm_modulate", detail::gsm_kernel, dim3(detail::blocks_for(n)),
                         dim3(detail::kThreads), 0, stream, in, out, shape, detail::plane_of(hints),
                         o.k, two_c2));
  return Status::Ok();
}

Status hint_search_range(ConstHintMapView hints, float* out, const guidance::SearchRangeOptions& o,
                         cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_search_range(hints, out, o);
  if (!s.ok()) return s;
  const std::uint64_t n = static_cast<std::uint64_t>(hints.frames) * hints.rows * hints.cols;
  if (n == 0) return Status::Ok();
  s = detail::check_grid(n, "hint_search_range");
  if (!s.ok()) return s;
  VHX_TRY(detail::launch("hint_search_range", detail::range_kernel, dim3(detail::blocks_for(n)),
                         dim3(detail::kThreads), 0, stream, detail::plane_of(hints), hints.rows,
                         hints.cols, hints.frames, out, o.candidates, detail::fsub(1.f, o.alpha),
                         detail::fadd(1.f, o.alpha), o.dmin, o.dmax));
  return Status::Ok();
}

Status confidence_filter(const float* fl, const float* fr, const guidance::FeatureShape& shape,
                         ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                         const guidance::ConfidenceOptions& o, cudaStream_t stream) {
  detail::ErrorStateGuard guard;
  Status s = detail::check_confidence(fl, fr, shape, hints, filtered, confidence, o);
  if (!s.ok()) return s;
  const std::uint64_t n = static_cast<std::uint64_t>(shape.batch) * shape.height * shape.width;
  if (n == 0) return Status::Ok();
  s = detail::check_grid(n, "confidence_filter");
  if (!s.ok()) return s;
  VHX_TRY(detail::launch("confidence_filter", detail::confidence_kernel,
                         dim3(detail::blocks_for(n)), dim3(detail::kThreads), 0, stream, fl, fr,
                         shape, detail::plane_of(hints), detail::plane_of(filtered),
                         detail::plane_of(confidence), o.tau));
  return Status::Ok();
}

}  // namespace cuda
}  // namespace vhx
