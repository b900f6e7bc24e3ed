// vhx internal: the per-edge and per-pixel arithmetic of the spec, written once
// and included by both the CPU reference (cpu/*.cpp) and the CUDA kernels
// (kernels/*.cu), so the two backends cannot drift apart.
//
// Every float operation here is rounded on its own: device code uses the _rn
// intrinsics; host code is compiled with -ffp-contract=off (see
// CMakeLists.txt), so `a + b * c` is never fused. Do not "simplify" the order.
#pragma once

#include <cfloat>
#include <cstdint>
#include <cstring>

#if defined(__CUDACC__)
#define VHX_HD __host__ __device__ __forceinline__
#else
#define VHX_HD inline
#endif

namespace vhx {
namespace detail {

// ---- separately rounded float32 / float64 operations --------------------------

VHX_HD float fadd(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fadd_rn(a, b);
#else
  return a + b;
#endif
}
VHX_HD float fsub(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fsub_rn(a, b);
#else
  return a - b;
#endif
}
VHX_HD float fmul(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fmul_rn(a, b);
#else
  return a * b;
#endif
}
VHX_HD float fdiv(float a, float b) {
#if defined(__CUDA_ARCH__)
  return __fdiv_rn(a, b);
#else
  return a / b;
#endif
}
VHX_HD double dmul(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __dmul_rn(a, b);
#else
  return a * b;
#endif
}

VHX_HD std::uint32_t float_bits(float v) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(v);
#else
  std::uint32_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
#endif
}

// ---- inputs ----------------------------------------------------------------------

// A pixel holds a hint when its value is finite and > 0 (NaN fails v > 0,
// +Inf fails v <= FLT_MAX).
VHX_HD bool is_hint(float v) { return v > 0.f && v <= FLT_MAX; }
VHX_HD float sanitize(float v) { return is_hint(v) ? v : 0.f; }

// ---- graph expansion: the edge test ------------------------------------------

// s = float(q) + (dd * dd), each operation rounded on its own.
VHX_HD float edge_s(std::uint32_t q, float dd) { return fadd(static_cast<float>(q), fmul(dd, dd)); }

// Colours are packed as 0x00CCBBAA (channel 0 in the low byte). `channels` is
// 1 or 3. tau2 = double(tau) * double(tau), computed by the caller.
VHX_HD bool colour_gate(std::uint32_t a, std::uint32_t b, int channels, double tau2) {
  std::int64_t dot = 0, na = 0, nb = 0;
  for (int k = 0; k < channels; ++k) {
    const std::int64_t x = (a >> (8 * k)) & 0xffu;
    const std::int64_t y = (b >> (8 * k)) & 0xffu;
    dot += x * y;
    na += x * x;
    nb += y * y;
  }
  if (na == 0 && nb == 0) return true;               // both black
  if (na == 0 || nb == 0 || dot == 0) return false;  // one black, or orthogonal
  const double lhs = static_cast<double>(dot * dot);
  const double rhs = dmul(dmul(tau2, static_cast<double>(na)), static_cast<double>(nb));
  return lhs >= rhs;
}

// Everything the edge test needs to know about one node.
struct NodeRef {
  int r;
  int c;
  float d;
  std::uint32_t rgb;  // packed colour (see colour_gate); ignored without a gate
};

struct EdgeParams {
  float r2;       // R * R in float32
  bool gate;      // an image is given and tau > 0
  int channels;   // 1 or 3 (the colour gate's channels)
  double tau2;    // double(tau) * double(tau)
  bool length2d;  // rank by q instead of s
};

struct EdgeTest {
  bool pass;
  std::uint32_t q;
  float s;
};

// The spec's exact test for the pair (a, b) with a before b in row-major order.
VHX_HD EdgeTest test_edge(const NodeRef& a, const NodeRef& b, const EdgeParams& p) {
  EdgeTest t;
  const std::int64_t dr = b.r - a.r;
  const std::int64_t dc = b.c - a.c;
  const std::int64_t q = dr * dr + dc * dc;
  if (q > 0xffffffffll) {  // far beyond any radius vhx accepts (R <= 65535)
    t.q = 0xffffffffu;
    t.s = FLT_MAX;
    t.pass = false;
    return t;
  }
  t.q = static_cast<std::uint32_t>(q);
  const float dd = fsub(b.d, a.d);
  t.s = edge_s(t.q, dd);
  t.pass = t.q > 2u && t.s <= p.r2 && (!p.gate || colour_gate(a.rgb, b.rgb, p.channels, p.tau2));
  return t;
}

// The rank key of an edge: (s or q) in the high 32 bits, the edge's position
// in (i, j) order in the low 32 bits. s >= 0, so its bit pattern orders like
// its value; ordering keys is ordering by the spec's total key (s, i, j).
VHX_HD std::uint64_t edge_key(const EdgeTest& t, std::uint32_t position, bool length2d) {
  const std::uint32_t high = length2d ? t.q : float_bits(t.s);
  return (static_cast<std::uint64_t>(high) << 32) | position;
}

// ---- graph expansion: the digital line ---------------------------------------

// floor(a / b) for b > 0.
VHX_HD std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// The spec's formula for step m of an edge with offset (dr, dc) and
// n = max(|dr|, |dc|) steps: offset floor((2*m*d + n) / (2*n)).
VHX_HD int line_offset(int d, int n, int m) {
  return static_cast<int>(
      floor_div(2 * static_cast<std::int64_t>(m) * d + n, 2 * static_cast<std::int64_t>(n)));
}

// line_offset in 32-bit arithmetic where it cannot overflow (n <= 32767:
// |2*m*d + n| <= 2*n*n + n < 2^31), for device code; identical results.
VHX_HD int line_offset_fast(int d, int n, int m) {
  if (n > 32767) return line_offset(d, n, m);
  const int a = 2 * m * d + n, b = 2 * n;
  const int q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// The value drawn at step m of n: d_i + (t * dd), t = float(m) / float(n).
VHX_HD float line_value(float di, float dd, int m, int n) {
  const float t = fdiv(static_cast<float>(m), static_cast<float>(n));
  return fadd(di, fmul(t, dd));
}

// Walks the minor axis of a digital line incrementally, giving exactly
// line_offset(d, n, m) for m = 1, 2, ... without a division per step.
// Invariant: 2*m*d + n = 2*n*quot + rem with 0 <= rem < 2*n.
struct MinorAxisWalker {
  int quot;
  int rem;
  int step;  // 2 * d
  int den;   // 2 * n

  VHX_HD MinorAxisWalker(int d, int n) : quot(0), rem(n), step(2 * d), den(2 * n) {}
  // Advances m by one and returns line_offset(d, n, m). |d| <= n, so rem
  // leaves [0, 2n) by at most one period a step; branch-free (on a line's
  // minor axis the carries follow no pattern a predictor learns).
  VHX_HD int next() {
    rem += step;
    const int up = rem >= den ? 1 : 0;
    const int down = rem < 0 ? 1 : 0;
    rem += (down - up) * den;
    quot += up - down;
    return quot;
  }
};

// The same offsets, line_offset(d, n, m) for m = 1, 2, ..., as one 64-bit
// add and shift a step (the walker above takes a dozen instructions): with
// M = ceil(2^40 / (2n)), y_m = (2*m*d + n + 2*n*n) * M, and the offset is
// floor(y_m / 2^40) - n. The bias 2*n*n makes the numerator x positive
// (x >= 3n for m >= 1, |d| <= n); it is below 4n^2 + 3n, so
// (M * 2n - 2^40) * x < 2n * x <= 2^40 and the scaled floor is the exact
// one (the Granlund-Montgomery bound); y stays below 2^53. For n up to
// kMaxSteps; tests/test_math.cpp checks it against the formula for every
// line up to n = 300 and every line of the largest n.
struct ScaledLineOffset {
  static constexpr int kShift = 40;
  static constexpr int kMaxSteps = 1024;
  std::uint64_t y;
  std::uint64_t step;  // 2 * d * M, modulo 2^64
  int bias;            // n

  // The M of lines of n steps (one division; both axes of a line share it).
  VHX_HD static std::uint64_t scale(int n) {
    const std::uint64_t den = 2 * static_cast<std::uint64_t>(n);
    return ((1ull << kShift) + den - 1) / den;
  }
  VHX_HD ScaledLineOffset(int d, int n, std::uint64_t m)
      : y((static_cast<std::uint64_t>(n) +
           2 * static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(n)) *
          m),
        step(static_cast<std::uint64_t>(2 * static_cast<std::int64_t>(d)) * m),
        bias(n) {}
  // Advances m by one and returns line_offset(d, n, m).
  VHX_HD int next() {
    y += step;
    return static_cast<int>(y >> kShift) - bias;
  }
  // Moves to m = n (the line's far end), from where prev() walks back:
  // line_offset(d, n, m) for m = n-1, n-2, ... (the same y, exactly).
  VHX_HD void to_end() { y += step * static_cast<std::uint64_t>(bias); }
  VHX_HD int prev() {
    y -= step;
    return static_cast<int>(y >> kShift) - bias;
  }
};

// ---- linear expansion ------------------------------------------------------------

// floor(u / s) for 0 <= u < 64 and 1 <= s <= 32 without a division, as
// (u * recip) >> 16 with recip = small_recip(s) = ceil(2^16 / s): the
// product overshoots u / s by less than u / 2^16 < 1/1024 < 1/s, which never
// carries it past the next integer (tests/test_math.cpp checks every case).
VHX_HD unsigned small_recip(int s) {
  return (65536u + static_cast<unsigned>(s) - 1u) / static_cast<unsigned>(s);
}
VHX_HD int small_quotient(int u, unsigned recip) {
  return static_cast<int>((static_cast<unsigned>(u) * recip) >> 16);
}

// Between hints (xp, fp) and (xq, fq), xp < x < xq:
// t = float(x - xp) / float(xq - xp); fp + (t * (fq - fp)).
VHX_HD float lerp_hint(float fp, float fq, int num, int den) {
  const float t = fdiv(static_cast<float>(num), static_cast<float>(den));
  return fadd(fp, fmul(t, fsub(fq, fp)));
}

// The largest integer q with float(q) <= r2, float(q) rounding to nearest:
// the largest q = dr^2 + dc^2 an edge within the radius can have, since
// s = float(q) + dd*dd >= float(q) and rounding is monotone. Exact for every
// accepted radius: above 2^24 float(q) is not q, and a window built from
// sqrt(r2) alone would miss pairs the test accepts (R = 4097, q = R^2:
// float(q) = r2).
inline std::uint64_t max_q_within(float r2) {
  if (!(r2 > 0.f)) return 0;
  std::uint64_t q = static_cast<std::uint64_t>(r2);  // floor: r2 is an integer above 2^24
  while (static_cast<float>(q + 1) <= r2) ++q;       // at most half an ulp of r2 (<= 128 steps)
  return q;
}

// floor(sqrt(v)) for v < 2^40, exactly (a float estimate, corrected in
// 64-bit integers; identical on host and device).
VHX_HD std::uint64_t isqrt_u64(std::uint64_t v) {
#if defined(__CUDA_ARCH__)
  std::uint64_t k = static_cast<std::uint64_t>(sqrtf(static_cast<float>(v)));
#else
  std::uint64_t k = static_cast<std::uint64_t>(__builtin_sqrtf(static_cast<float>(v)));
#endif
  while (k > 0 && k * k > v) --k;
  while ((k + 1) * (k + 1) <= v) ++k;
  return k;
}

// The largest row or column offset an edge within the radius can have.
inline int max_offset_within(float r2) { return static_cast<int>(isqrt_u64(max_q_within(r2))); }

}  // namespace detail
}  // namespace vhx
