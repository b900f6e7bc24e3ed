// CPU reference of the guided semi-global matcher (include/vhx/stereo.h has
// the formulas; core/detail/stereo_math.h the arithmetic both backends share).
// Written for clarity: one frame at a time, a full cost volume, one path at a
// time.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "detail/stereo_checks.h"
#include "detail/stereo_math.h"
#include "vhx/stereo.h"

namespace vhx {
namespace detail {

namespace {

std::vector<std::uint64_t> census(const ImageView& img, int f) {
  const int rows = img.rows, cols = img.cols;
  std::vector<std::uint64_t> out(static_cast<std::size_t>(rows) * cols);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const int centre = img.row(f, y)[x];
      std::uint64_t code = 0;
      for (int v = -kCensusH / 2; v <= kCensusH / 2; ++v) {
        for (int u = -kCensusW / 2; u <= kCensusW / 2; ++u) {
          if (u == 0 && v == 0) continue;
          const int yy = y + v, xx = x + u;
          const bool inside = yy >= 0 && yy < rows && xx >= 0 && xx < cols;
          const int n = inside ? img.row(f, yy)[xx] : centre;
          code = (code << 1) | (n < centre ? 1u : 0u);
        }
      }
      out[static_cast<std::size_t>(y) * cols + x] = code;
    }
  }
  return out;
}

}  // namespace

Status cpu_stereo_costs(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, const StereoOptions& o, int f,
                        std::vector<std::uint8_t>* cost_out, std::uint64_t* guided) {
  const int rows = left.rows, cols = left.cols, D = o.max_disparity;
  const std::size_t P = static_cast<std::size_t>(rows) * cols;
  const std::vector<int> table = gsm_table(o.gsm_c);
  const std::vector<std::uint64_t> cl = census(left, f), cr = census(right, f);
  std::vector<std::uint8_t>& cost = *cost_out;
  cost.resize(P * D);
  std::uint64_t n = 0;
  for (int y = 0; y < rows; ++y) {
    const float* hrow = hints != nullptr ? hints->row(f, y) : nullptr;
    for (int x = 0; x < cols; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * cols + x;
      std::uint8_t* c = &cost[p * D];
      for (int d = 0; d < D; ++d)
        c[d] = static_cast<std::uint8_t>(x - d < 0 ? kCostMax : census_cost(cl[p], cr[p - d]));
      if (hrow == nullptr || o.guidance == StereoGuidance::kNone || !is_hint(hrow[x])) continue;
      const float h = hrow[x];
      ++n;
      if (o.guidance == StereoGuidance::kGsm) {
        const int q = quarter_pixels(h);
        for (int d = 0; d < D; ++d)
          c[d] = static_cast<std::uint8_t>(gsm_cost(c[d], table[gsm_index(d, q)], o.gsm_k));
      } else {
        const float lo = fsub(h, o.range_delta), hi = fadd(h, o.range_delta);
        for (int d = 0; d < D; ++d)
          if (outside_range(d, lo, hi)) c[d] = static_cast<std::uint8_t>(kGuidedMax);
      }
    }
  }
  if (guided != nullptr) *guided = n;
  return Status::Ok();
}

Status cpu_stereo_match(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, HintMapView disparity,
                        const StereoOptions& o, StereoStats* stats) {
  const int rows = left.rows, cols = left.cols, D = o.max_disparity;
  const std::size_t P = static_cast<std::size_t>(rows) * cols;
  StereoStats sum;
  std::vector<std::uint8_t> cost;
  std::vector<std::uint16_t> S(P * D);
  std::vector<std::uint16_t> prev(static_cast<std::size_t>(cols) * D), cur(prev.size());
  std::vector<int> prev_min(cols), cur_min(cols);
  std::vector<int> d16(P), dright(P);
  for (int f = 0; f < left.frames; ++f) {
    std::uint64_t guided = 0;
    Status s = cpu_stereo_costs(left, right, hints, o, f, &cost, &guided);
    if (!s.ok()) return s;
    sum.guided += guided;
    // Aggregation.
    std::fill(S.begin(), S.end(), std::uint16_t{0});
    const int big = 1 << 20;
    for (int k = 0; k < o.paths; ++k) {
      int dx, dy;
      path_direction(k, &dx, &dy);
      const int y0 = dy >= 0 ? 0 : rows - 1, y1 = dy >= 0 ? rows : -1, ys = dy >= 0 ? 1 : -1;
      const int x0 = dx >= 0 ? 0 : cols - 1, x1 = dx >= 0 ? cols : -1, xs = dx >= 0 ? 1 : -1;
      for (int y = y0; y != y1; y += ys) {
        for (int x = x0; x != x1; x += xs) {
          const std::size_t p = static_cast<std::size_t>(y) * cols + x;
          const int qx = x - dx, qy = y - dy;
          const bool first = qx < 0 || qx >= cols || qy < 0 || qy >= rows;
          // The previous pixel's L: in `cur` for a horizontal path (same
          // row), in `prev` (the previous row) otherwise.
          const std::uint16_t* lq = nullptr;
          int m = 0;
          if (!first) {
            lq = dy == 0 ? &cur[static_cast<std::size_t>(qx) * D]
                         : &prev[static_cast<std::size_t>(qx) * D];
            m = dy == 0 ? cur_min[qx] : prev_min[qx];
          }
          const int p2 =
              first ? o.p2
                    : path_p2(o.p1, o.p2, o.adaptive_p2, left.row(f, y)[x], left.row(f, qy)[qx]);
          std::uint16_t* lp = &cur[static_cast<std::size_t>(x) * D];
          int mn = big;
          for (int d = 0; d < D; ++d) {
            const int c = cost[p * D + d];
            int v;
            if (first) {
              v = c;
            } else {
              const int lo = d > 0 ? lq[d - 1] : big, hi = d + 1 < D ? lq[d + 1] : big;
              v = sgm_step(c, lq[d], lo, hi, m, o.p1, p2);
            }
            lp[d] = static_cast<std::uint16_t>(v);
            mn = std::min(mn, v);
            S[p * D + d] = static_cast<std::uint16_t>(S[p * D + d] + v);
          }
          cur_min[x] = mn;
        }
        if (dy != 0) {
          prev.swap(cur);
          prev_min.swap(cur_min);
        }
      }
    }
    // Winner, sub-pixel, right winner.
    for (std::size_t p = 0; p < P; ++p) {
      const std::uint16_t* s = &S[p * D];
      int best = 0;
      for (int d = 1; d < D; ++d)
        if (s[d] < s[best]) best = d;
      d16[p] = (best > 0 && best < D - 1)
                   ? subpixel16(best, s[best - 1], s[best], s[best + 1], o.subpixel)
                   : 16 * best;
      const int x = static_cast<int>(p % cols);
      int rbest = 0;
      for (int d = 1; d < D && x + d < cols; ++d)
        if (S[(p + d) * D + d] < S[(p + rbest) * D + rbest]) rbest = d;
      dright[p] = rbest;
    }
    // Median, left-right check, output.
    std::uint64_t valid = 0;
    for (int y = 0; y < rows; ++y) {
      float* out = disparity.row(f, y);
      for (int x = 0; x < cols; ++x) {
        int v[9], n = 0;
        if (o.median) {
          for (int yy = std::max(0, y - 1); yy <= std::min(rows - 1, y + 1); ++yy)
            for (int xx = std::max(0, x - 1); xx <= std::min(cols - 1, x + 1); ++xx)
              v[n++] = d16[static_cast<std::size_t>(yy) * cols + xx];
        }
        const int dv = o.median ? median_of(v, n) : d16[static_cast<std::size_t>(y) * cols + x];
        const int di = round16(dv);
        bool ok = true;
        if (o.lr_tolerance >= 0) {
          ok = x - di >= 0;
          if (ok) {
            const int dr = dright[static_cast<std::size_t>(y) * cols + (x - di)];
            ok = std::abs(di - dr) <= o.lr_tolerance;
          }
        }
        out[x] = ok ? static_cast<float>(dv) / 16.f : 0.f;
        valid += ok ? 1 : 0;
      }
    }
    sum.pixels += P;
    sum.valid += valid;
  }
  if (stats != nullptr) *stats = sum;
  return Status::Ok();
}

}  // namespace detail
}  // namespace vhx
