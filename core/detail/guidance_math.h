// vhx internal: the per-element arithmetic of the guidance operators, written
// once for the CPU (cpu/guidance.cpp) and the GPU (kernels/guidance.cu).
// Everything but expf/tanhf is rounded identically on both.
#pragma once

#include <cmath>

#include "detail/expansion_math.h"

namespace vhx {
namespace detail {

VHX_HD float exp_f(float x) {
#if defined(__CUDA_ARCH__)
  return expf(x);  // the accurate version (no --use_fast_math): <= 2 ulp
#else
  return std::exp(x);
#endif
}
VHX_HD float tanh_f(float x) {
#if defined(__CUDA_ARCH__)
  return tanhf(x);
#else
  return std::tanh(x);
#endif
}

// The modulation factor of plane d for hint h: 1 - v + v * k * exp(-(d-h)^2 / (2c^2)),
// which is 1 without a hint and k * exp(...) with one (exactly, in float32).
// two_c2 = 2 * c * c, computed once by the caller in float32.
VHX_HD float gsm_factor(float d, float h, float k, float two_c2) {
  if (!is_hint(h)) return 1.f;
  const float e = fsub(d, h);
  return fmul(k, exp_f(-fdiv(fmul(e, e), two_c2)));
}

// The linear interpolation of fr at xr = x - h (0 <= xr <= W - 1) along a
// row: (1 - a) * fr(x0) + a * fr(x0 + 1), a = xr - x0.
struct Sample {
  int x0, x1;
  float a;
};
VHX_HD bool sample_at(float x, float h, int width, Sample* s) {
  const float xr = fsub(x, h);
  if (!(xr >= 0.f) || xr > static_cast<float>(width - 1)) return false;
  s->x0 = static_cast<int>(xr);  // xr >= 0: truncation is floor
  s->a = fsub(xr, static_cast<float>(s->x0));
  s->x1 = s->x0 + 1 < width ? s->x0 + 1 : s->x0;
  return true;
}
VHX_HD float lerp2(float v0, float v1, float a) {
  return fadd(fmul(fsub(1.f, a), v0), fmul(a, v1));
}

// Candidate k of K from lo to hi: lo + (k / (K - 1)) * (hi - lo).
VHX_HD float range_candidate(float lo, float hi, int k, int count) {
  const float t = fdiv(static_cast<float>(k), static_cast<float>(count - 1));
  return fadd(lo, fmul(t, fsub(hi, lo)));
}

}  // namespace detail
}  // namespace vhx
