// CPU reference of the tile-wise linear expansion (spec section 2), written as
// the spec states it: each tile P becomes dense(dense(P)), with P and Q kept
// apart, so it can check the in-place CUDA kernel.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "detail/expansion_math.h"
#include "detail/validate.h"
#include "vhx/linear.h"

namespace vhx {
namespace detail {

namespace {

// interp() of the spec over `n` values read with stride `in_step` from `in`,
// written with stride `out_step` into `out`. Needs >= 2 hints in `in`.
void interp_line(const float* in, std::size_t in_step, float* out, std::size_t out_step, int n,
                 bool extrapolate) {
  int first = -1, prev = -1;
  for (int x = 0; x < n; ++x) {
    const float fx = in[static_cast<std::size_t>(x) * in_step];
    if (!(fx > 0.f)) continue;
    if (first < 0) {
      first = x;
    } else {
      const float fp = in[static_cast<std::size_t>(prev) * in_step];
      for (int y = prev + 1; y < x; ++y)
        out[static_cast<std::size_t>(y) * out_step] = lerp_hint(fp, fx, y - prev, x - prev);
    }
    out[static_cast<std::size_t>(x) * out_step] = fx;
    prev = x;
  }
  if (extrapolate) {
    for (int y = 0; y < first; ++y)
      out[static_cast<std::size_t>(y) * out_step] = in[static_cast<std::size_t>(first) * in_step];
    for (int y = prev + 1; y < n; ++y)
      out[static_cast<std::size_t>(y) * out_step] = in[static_cast<std::size_t>(prev) * in_step];
  }
}

// Tiles may hold more than 2^31 pixels (a 50000 x 50000 map with one tile):
// counts and indices are 64-bit.
std::int64_t count_hints(const float* v, std::size_t step, std::int64_t n) {
  std::int64_t k = 0;
  for (std::int64_t x = 0; x < n; ++x) k += v[static_cast<std::size_t>(x) * step] > 0.f;
  return k;
}

// dense(P) on an h x w tile stored row-major in `p`; `q` is scratch of the
// same size. The result is left in `p`.
void dense(std::vector<float>& p, std::vector<float>& q, int h, int w, bool extrapolate) {
  if (count_hints(p.data(), 1, static_cast<std::int64_t>(h) * w) < 3) return;
  q = p;
  for (int u = 0; u < h; ++u) {
    const float* row = p.data() + static_cast<std::size_t>(u) * w;
    if (count_hints(row, 1, w) >= 2) {
      interp_line(row, 1, q.data() + static_cast<std::size_t>(u) * w, 1, w, extrapolate);
    }
  }
  // Columns read Q as the row step left it.
  p = q;
  for (int v = 0; v < w; ++v) {
    if (count_hints(q.data() + v, static_cast<std::size_t>(w), h) >= 2) {
      interp_line(q.data() + v, w, p.data() + v, w, h, extrapolate);
    }
  }
}

}  // namespace

Status cpu_linear_expand(ConstHintMapView hints, HintMapView out, const LinearOptions& options,
                         ExpandStats* stats) {
  ExpandStats sum;
  std::vector<float> p, q;
  for (int f = 0; f < hints.frames; ++f) {
    ConstHintMapView in = hints.frame(f);
    HintMapView o = out.frame(f);
    std::uint64_t before = 0;
    for (int r = 0; r < hints.rows; ++r) {
      const float* src = in.row(r);
      float* dst = o.row(r);
      for (int c = 0; c < hints.cols; ++c) {
        dst[c] = sanitize(src[c]);
        before += dst[c] > 0.f;
      }
    }
    for (int w_tile : options.tiles) {
      for (int y0 = 0; y0 < hints.rows; y0 += w_tile) {
        for (int x0 = 0; x0 < hints.cols; x0 += w_tile) {
          const int h = std::min(w_tile, hints.rows - y0);
          const int w = std::min(w_tile, hints.cols - x0);
          if ((h < w_tile || w < w_tile) && !options.border_tiles) continue;
          p.resize(static_cast<std::size_t>(h) * w);
          for (int u = 0; u < h; ++u) {
            std::copy(o.row(y0 + u) + x0, o.row(y0 + u) + x0 + w,
                      p.begin() + static_cast<std::ptrdiff_t>(u) * w);
          }
          dense(p, q, h, w, options.extrapolate);
          dense(p, q, h, w, options.extrapolate);
          for (int u = 0; u < h; ++u) {
            std::copy(p.begin() + static_cast<std::ptrdiff_t>(u) * w,
                      p.begin() + static_cast<std::ptrdiff_t>(u + 1) * w, o.row(y0 + u) + x0);
          }
        }
      }
    }
    std::uint64_t after = 0;
    for (int r = 0; r < hints.rows; ++r) {
      const float* row = o.row(r);
      for (int c = 0; c < hints.cols; ++c) after += row[c] > 0.f;
    }
    sum.nodes += before;
    sum.filled += after - before;  // a hint, once there, is never removed
  }
  if (stats != nullptr) *stats = sum;
  return Status::Ok();
}

}  // namespace detail
}  // namespace vhx
