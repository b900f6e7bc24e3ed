// CPU reference of the guidance operators (vhx/guidance.h).
#include <algorithm>
#include <new>
#include <vector>

#include "core/detail/oom_status.h"
#include "detail/guidance_checks.h"
#include "detail/guidance_math.h"
#include "vhx/guidance.h"

namespace vhx {
namespace guidance {

using detail::fadd;
using detail::fdiv;
using detail::fmul;
using detail::fsub;
using detail::is_hint;

Status downsample_hints(ConstHintMapView in, HintMapView out, int scale, Downsample mode) {
  Status s = detail::check_downsample(in, out, scale);
  if (!s.ok()) return s;
  const float fs = static_cast<float>(scale);
  for (int f = 0; f < in.frames; ++f) {
    for (int i = 0; i < out.rows; ++i) {
      float* o = out.row(f, i);
      for (int j = 0; j < out.cols; ++j) {
        if (mode == Downsample::kNearest) {
          const float v = in.row(f, i * scale)[j * scale];
          o[j] = is_hint(v) ? fdiv(v, fs) : 0.f;
          continue;
        }
        float sum = 0.f;
        int n = 0;
        for (int u = i * scale; u < std::min(in.rows, (i + 1) * scale); ++u) {
          const float* row = in.row(f, u);
          for (int v = j * scale; v < std::min(in.cols, (j + 1) * scale); ++v) {
            if (!is_hint(row[v])) continue;
            sum = fadd(sum, row[v]);
            ++n;
          }
        }
        o[j] = n > 0 ? fdiv(fdiv(sum, static_cast<float>(n)), fs) : 0.f;
      }
    }
  }
  return Status::Ok();
}

Status gsm_modulate(const float* in, float* out, const VolumeShape& sh, ConstHintMapView hints,
                    const GsmOptions& o) {
  Status s = detail::check_gsm(in, out, sh, hints, o);
  if (!s.ok()) return s;
  if (sh.elements() == 0) return Status::Ok();
  const float two_c2 = fmul(2.f, fmul(o.c, o.c));
  const std::size_t plane = static_cast<std::size_t>(sh.height) * sh.width;
  try {
    std::vector<float> factor(plane);
    for (int n = 0; n < sh.batch; ++n) {
      for (int d = 0; d < sh.disparities; ++d) {
        for (int y = 0; y < sh.height; ++y) {
          const float* h = hints.row(n, y);
          for (int x = 0; x < sh.width; ++x) {
            factor[static_cast<std::size_t>(y) * sh.width + x] =
                detail::gsm_factor(static_cast<float>(d), h[x], o.k, two_c2);
          }
        }
        for (int c = 0; c < sh.channels; ++c) {
          const std::size_t at =
              ((static_cast<std::size_t>(n) * sh.channels + c) * sh.disparities + d) * plane;
          for (std::size_t p = 0; p < plane; ++p) out[at + p] = fmul(factor[p], in[at + p]);
        }
      }
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "gsm_modulate: out of host memory");
    });
  }
  return Status::Ok();
}

Status hint_search_range(ConstHintMapView hints, float* out, const SearchRangeOptions& o) {
  Status s = detail::check_search_range(hints, out, o);
  if (!s.ok()) return s;
  const std::size_t plane = static_cast<std::size_t>(hints.rows) * hints.cols;
  const float below = fsub(1.f, o.alpha), above = fadd(1.f, o.alpha);
  try {
    std::vector<float> lo(plane), span(plane);
    for (int n = 0; n < hints.frames; ++n) {
      for (int y = 0; y < hints.rows; ++y) {
        const float* h = hints.row(n, y);
        for (int x = 0; x < hints.cols; ++x) {
          const bool v = is_hint(h[x]);
          const float l = v ? fmul(h[x], below) : o.dmin;
          const float hi = v ? fmul(h[x], above) : o.dmax;
          lo[static_cast<std::size_t>(y) * hints.cols + x] = l;
          span[static_cast<std::size_t>(y) * hints.cols + x] = fsub(hi, l);
        }
      }
      // Plane by plane: detail::range_candidate's arithmetic, t once a plane.
      for (int k = 0; k < o.candidates; ++k) {
        const float t = fdiv(static_cast<float>(k), static_cast<float>(o.candidates - 1));
        float* dst = out + (static_cast<std::size_t>(n) * o.candidates + k) * plane;
        for (std::size_t p = 0; p < plane; ++p) dst[p] = fadd(lo[p], fmul(t, span[p]));
      }
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "hint_search_range: out of host memory");
    });
  }
  return Status::Ok();
}

Status confidence_filter(const float* fl, const float* fr, const FeatureShape& sh,
                         ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                         const ConfidenceOptions& o) {
  Status s = detail::check_confidence(fl, fr, sh, hints, filtered, confidence, o);
  if (!s.ok()) return s;
  const std::size_t plane = static_cast<std::size_t>(sh.height) * sh.width;
  for (int n = 0; n < sh.batch; ++n) {
    for (int y = 0; y < sh.height; ++y) {
      const float* h = hints.row(n, y);
      float* fo = filtered.row(n, y);
      float* co = confidence.row(n, y);
      for (int x = 0; x < sh.width; ++x) {
        const float hv = h[x];
        detail::Sample smp;
        float conf = 0.f;
        if (is_hint(hv) && detail::sample_at(static_cast<float>(x), hv, sh.width, &smp)) {
          float sum = 0.f;
          for (int c = 0; c < sh.channels; ++c) {
            const std::size_t row =
                ((static_cast<std::size_t>(n) * sh.channels + c) * sh.height + y) * sh.width;
            const float r = detail::lerp2(fr[row + smp.x0], fr[row + smp.x1], smp.a);
            const float e = fsub(fl[row + x], r);
            sum = fadd(sum, fmul(e, e));
          }
          conf = fsub(1.f, detail::tanh_f(sum));
        }
        co[x] = conf;
        fo[x] = conf > o.tau ? hv : 0.f;
      }
    }
  }
  (void)plane;
  return Status::Ok();
}

}  // namespace guidance
}  // namespace vhx
