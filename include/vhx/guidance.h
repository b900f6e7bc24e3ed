// vhx guidance operators: how (expanded) hints guide a stereo network, as in
// the paper's experiments. CPU versions on host memory here; CUDA versions on
// device memory and a stream in vhx/cuda_guidance.h.
//
// Tensors are contiguous float32, batch outermost, the layouts PyTorch uses:
//   cost volume  [N][C][D][H][W]   (C may be 1)
//   features     [N][C][H][W]
//   candidates   [N][K][H][W]
// Hint maps are HintMapViews with frames = N (pitch allowed).
//
// Exactness: downsampling and the search range are computed in the same
// float32 order on both backends and agree bit for bit. The modulation uses
// exp() and the confidence tanh(), which the CPU math library and CUDA round
// differently by a few ulps: CUDA equals the CPU within 8 ulps (relative
// 2^-20 of the larger magnitude; below 2^-100, where exp underflows into
// subnormals, within 2^-120 absolute), and the confidence, which lies in
// [0, 1], within 2^-21 absolute; tests/test_guidance.cpp checks both.
// Against the exact formula (in float64) the modulation is within
// (x + 8) * 2^-22 relative, x = (d - h)^2 / (2 c^2) the exponent (or 1e-30
// absolute, where exp underflows): float32 rounding of x moves exp(-x) by
// about x * 2^-23. python/tests/test_vhx.py checks that on a PSMNet-sized
// volume on the GPU.
#pragma once

#include <cstdint>

#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {
namespace guidance {

// ---- hint downsampling -----------------------------------------------------------

enum class Downsample {
  kNearest,    // out(i, j) = in(s*i, s*j) / s: what Guided Stereo Matching's code does
  kValidMean,  // out(i, j) = mean of the valid hints in the s x s cell / s
};

// `out` must be ceil(rows / s) x ceil(cols / s) with the same frames; cells at
// the right and bottom edges may be partial. Invalid pixels of `in` read as
// no hint; `out` holds 0 where there is none.
Status downsample_hints(ConstHintMapView in, HintMapView out, int scale, Downsample mode);

// ---- Guided Stereo Matching modulation (Poggi et al., CVPR 2019) -----------------

struct VolumeShape {
  int batch = 1, channels = 1, disparities = 0, height = 0, width = 0;
  std::uint64_t elements() const {
    return static_cast<std::uint64_t>(batch) * channels * disparities * height * width;
  }
};

struct GsmOptions {
  float k = 10.f;  // peak gain at the hinted disparity
  float c = 1.f;   // width of the Gaussian, at the volume's scale
};

// G = (1 - v + v * k * exp(-(d - h)^2 / (2 c^2))) * F per disparity plane d
// (d = 0 .. D-1), h the hint at that pixel (volume resolution), v = (h > 0).
// `out` may equal `in` (in place).
Status gsm_modulate(const float* in, float* out, const VolumeShape& shape, ConstHintMapView hints,
                    const GsmOptions& options = {});

// ---- hint-centred search range (the paper's DeepPruner variant) ------------------

struct SearchRangeOptions {
  float alpha = 0.2f;  // [h (1 - alpha), h (1 + alpha)] around a hint h
  float dmin = 0.f;    // the range where there is no hint
  float dmax = 192.f;
  int candidates = 64;  // K >= 2, spaced uniformly from lo to hi inclusive
};

// out [N][K][H][W]: candidate k = lo + (k / (K - 1)) * (hi - lo).
Status hint_search_range(ConstHintMapView hints, float* out, const SearchRangeOptions& options);

// ---- confidence filtering of hints (the paper's PSMNet variant) ------------------

struct FeatureShape {
  int batch = 1, channels = 0, height = 0, width = 0;
};

struct ConfidenceOptions {
  float tau = 0.9f;  // hints with conf <= tau are removed
};

// With per-pixel L2-normalised features fl, fr [N][C][H][W]:
// conf = 1 - tanh(||fl(x, y) - fr(x - h, y)||^2), fr linearly interpolated
// along x; conf = 0 where x - h falls outside [0, W - 1] or there is no hint.
// `filtered` receives the hints with conf > tau (others 0), `confidence` the
// confidence (either may be the same shape as `hints`; `filtered` may equal
// `hints`).
Status confidence_filter(const float* fl, const float* fr, const FeatureShape& shape,
                         ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                         const ConfidenceOptions& options = {});

}  // namespace guidance
}  // namespace vhx
