// CPU reference of the guided semi-global matcher (include/vhx/stereo.h has
// the formulas; core/detail/stereo_math.h the arithmetic both backends share).
// Written for clarity: one frame at a time, a full cost volume, one path at a
// time. The inner loops over the disparities are kept free of branches and
// aliasing so that the compiler vectorises them; their integer results are
// the formulas' (the tests check them against a direct evaluation).
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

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

constexpr int kBig = 1 << 20;  // "no neighbour": larger than any L + P1

// An uninitialised array of n values for the costs and the path sums (60 and
// 120 MB for KITTI at D = 128), freshly mapped by every call: on Linux it
// asks for transparent huge pages, so touching it first costs one fault per
// 2 MiB, not per 4 KiB (the faults were a third of a KITTI frame's time).
// Throws std::bad_alloc.
template <class T>
class Buffer {
 public:
  explicit Buffer(std::size_t n) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    const std::size_t bytes = (std::max<std::size_t>(n * sizeof(T), 1) + kHuge - 1) / kHuge * kHuge;
    p_ = static_cast<T*>(std::aligned_alloc(kHuge, bytes));
    if (p_ == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p_, bytes, MADV_HUGEPAGE);  // advice only: without it, 4 KiB pages
#endif
  }
  ~Buffer() { std::free(p_); }
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  T& operator[](std::size_t i) { return p_[i]; }

 private:
  T* p_ = nullptr;
};

// One pixel of a path: L(p, d) from the pixel's costs c and the previous
// pixel's L (lq, with minimum m; null on the path's first pixel), into lp;
// the path's L added to the sums s (or stored, on the first path). Returns
// the minimum of L(p, .). D >= 1.
int path_pixel(const std::uint8_t* __restrict c, const std::uint16_t* __restrict lq, int m, int p1,
               int p2, int D, bool first_path, std::uint16_t* __restrict lp,
               std::uint16_t* __restrict s) {
  int mn = kBig;
  auto put = [&](int d, int v) {
    lp[d] = static_cast<std::uint16_t>(v);
    mn = std::min(mn, v);
    s[d] = static_cast<std::uint16_t>(first_path ? v : s[d] + v);
  };
  if (lq == nullptr) {
    for (int d = 0; d < D; ++d) put(d, c[d]);
    return mn;
  }
  if (D == 1) {
    put(0, sgm_step(c[0], lq[0], kBig, kBig, m, p1, p2));
    return mn;
  }
  put(0, sgm_step(c[0], lq[0], kBig, lq[1], m, p1, p2));
  put(D - 1, sgm_step(c[D - 1], lq[D - 1], lq[D - 2], kBig, m, p1, p2));
  // The inner disparities in 16-bit lanes (8 a 128-bit vector, where SSE2
  // has a 16-bit minimum and no 32-bit one): sgm_step's arithmetic, whose
  // every value fits in 16 bits (see sgm_step).
  using I16 = std::int16_t;
  const I16 P1 = static_cast<I16>(p1), P2 = static_cast<I16>(p2), M = static_cast<I16>(m);
  I16 mn16 = static_cast<I16>(mn);
  auto inner = [&](auto add) {
    for (int d = 1; d < D - 1; ++d) {
      const I16 v = sgm_step<I16>(c[d], static_cast<I16>(lq[d]), static_cast<I16>(lq[d - 1]),
                                  static_cast<I16>(lq[d + 1]), M, P1, P2);
      lp[d] = static_cast<std::uint16_t>(v);
      mn16 = std::min(mn16, v);
      s[d] = add(s[d], v);
    }
  };
  if (first_path) {
    inner([](std::uint16_t, I16 v) { return static_cast<std::uint16_t>(v); });
  } else {
    inner([](std::uint16_t o, I16 v) { return static_cast<std::uint16_t>(o + v); });
  }
  return mn16;
}

// The winner of the sums s[0 .. D), as its key (winner_key).
int best_key(const std::uint16_t* __restrict s, int D) {
  int key = INT_MAX;
  for (int d = 0; d < D; ++d) key = std::min(key, winner_key(s[d], d));
  return key;
}

// Frame f's guided costs into cost[0 .. rows * cols * D); returns the number
// of hinted pixels.
std::uint64_t costs_into(const ImageView& left, const ImageView& right,
                         const ConstHintMapView* hints, const StereoOptions& o, int f,
                         std::uint8_t* cost) {
  const int rows = left.rows, cols = left.cols, D = o.max_disparity;
  const std::vector<int> table = gsm_table(o.gsm_c);
  const std::vector<std::uint64_t> cl = census(left, f), cr = census(right, f);
  std::uint64_t n = 0;
  for (int y = 0; y < rows; ++y) {
    const float* hrow = hints != nullptr ? hints->row(f, y) : nullptr;
    for (int x = 0; x < cols; ++x) {
      const std::size_t p = static_cast<std::size_t>(y) * cols + x;
      std::uint8_t* c = &cost[p * D];
      // d <= x: the right pixel x - d exists; beyond, the maximum cost.
      const std::uint64_t code = cl[p];
      const std::uint64_t* rp = &cr[p];
      const int inside = std::min(D, x + 1);
      for (int d = 0; d < inside; ++d)
        c[d] = static_cast<std::uint8_t>(census_cost(code, rp[-static_cast<std::ptrdiff_t>(d)]));
      for (int d = inside; d < D; ++d) c[d] = static_cast<std::uint8_t>(kCostMax);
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
  return n;
}

}  // namespace

Status cpu_stereo_costs(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, const StereoOptions& o, int f,
                        std::vector<std::uint8_t>* cost, std::uint64_t* guided) {
  cost->resize(static_cast<std::size_t>(left.rows) * left.cols * o.max_disparity);
  const std::uint64_t n = costs_into(left, right, hints, o, f, cost->data());
  if (guided != nullptr) *guided = n;
  return Status::Ok();
}

Status cpu_stereo_match(const ImageView& left, const ImageView& right,
                        const ConstHintMapView* hints, HintMapView disparity,
                        const StereoOptions& o, StereoStats* stats) {
  const int rows = left.rows, cols = left.cols, D = o.max_disparity;
  const std::size_t P = static_cast<std::size_t>(rows) * cols;
  StereoStats sum;
  Buffer<std::uint8_t> cost(P * D);
  // Not zero-filled: the first path stores its L, the others add theirs.
  Buffer<std::uint16_t> S(P * D);
  std::vector<std::uint16_t> prev(static_cast<std::size_t>(cols) * D), cur(prev.size());
  std::vector<int> prev_min(cols), cur_min(cols);
  std::vector<int> d16(P), dright(P);
  for (int f = 0; f < left.frames; ++f) {
    sum.guided += costs_into(left, right, hints, o, f, &cost[0]);
    // Aggregation.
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
          cur_min[x] = path_pixel(&cost[p * D], lq, m, o.p1, p2, D, k == 0,
                                  &cur[static_cast<std::size_t>(x) * D], &S[p * D]);
        }
        if (dy != 0) {
          prev.swap(cur);
          prev_min.swap(cur_min);
        }
      }
    }
    // Winner and sub-pixel: the smallest d of the minimum sum.
    for (std::size_t p = 0; p < P; ++p) {
      const std::uint16_t* s = &S[p * D];
      const int best = key_disparity(best_key(s, D));
      d16[p] = winner16(s, best, D, o.subpixel);
    }
    // The right image's winner at x: the smallest d of the minimum of
    // S(x + d, d) over x + d < cols. Visiting the pixels q = x + d of a row
    // in order reads S one pixel at a time (not one pixel per disparity) and
    // offers each x its d in increasing order.
    std::vector<int> rkey(cols);
    for (int y = 0; y < rows; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * cols;
      std::fill(rkey.begin(), rkey.end(), INT_MAX);
      for (int q = 0; q < cols; ++q) {
        const std::uint16_t* s = &S[(row + q) * D];
        int* key = &rkey[q];  // key[-d]: the pixel x = q - d
        const int dn = std::min(D, q + 1);
        for (int d = 0; d < dn; ++d) {
          key[-d] = std::min(key[-d], winner_key(s[d], d));
        }
      }
      for (int x = 0; x < cols; ++x) dright[row + x] = key_disparity(rkey[x]);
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
