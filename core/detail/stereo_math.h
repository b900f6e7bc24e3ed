// vhx internal: the per-pixel and per-disparity integer arithmetic of the
// semi-global matcher (include/vhx/stereo.h gives the formulas), written once
// for the CPU reference (cpu/stereo.cpp) and the CUDA kernels
// (kernels/stereo.cu). Everything is integer arithmetic, so the two agree
// bit for bit.
#pragma once

#include <cstdint>

#include "detail/expansion_math.h"  // VHX_HD, is_hint

namespace vhx {
namespace detail {

constexpr int kCensusW = 9, kCensusH = 7;             // window: 9 wide, 7 tall
constexpr int kCensusBits = kCensusW * kCensusH - 1;  // 62
constexpr int kCostMax = kCensusBits;                 // x - d < 0
constexpr int kGuidedMax = 255;                       // "range": outside the range
constexpr int kGsmTable = 1024;                       // entries of the GSM table

VHX_HD int popcount64(std::uint64_t v) {
#if defined(__CUDA_ARCH__)
  return __popcll(v);
#elif defined(__POPCNT__) || defined(__aarch64__)
  return __builtin_popcountll(v);
#else
  // Without a popcount instruction (x86-64 baseline) GCC calls libgcc for
  // the builtin; this inline form is the same count and lets the cost loop
  // vectorise (no 64-bit multiply, which SSE2 lacks).
  v = v - ((v >> 1) & 0x5555555555555555ull);
  v = (v & 0x3333333333333333ull) + ((v >> 2) & 0x3333333333333333ull);
  v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0full;
  v += v >> 8;
  v += v >> 16;
  v += v >> 32;
  return static_cast<int>(v & 0x7f);
#endif
}

// The Hamming cost of two census codes.
VHX_HD int census_cost(std::uint64_t a, std::uint64_t b) { return popcount64(a ^ b); }

// Round(4 h) for a hint, the index base of the GSM table (h < 2^20).
VHX_HD int quarter_pixels(float h) {
  if (!(h < 65536.f)) return 262144;  // far beyond any disparity: saturates the table
  return static_cast<int>(fadd(fmul(h, 4.f), 0.5f));
}

// GSM modulation of one cost with table value g (0..64) and strength k.
VHX_HD int gsm_cost(int c, int g, int k) { return c + ((k * (64 - g)) >> 6) - ((c * g) >> 7); }

// The table index of disparity d for a hint of q quarter pixels.
VHX_HD int gsm_index(int d, int q) {
  const int i = 4 * d - q;
  const int a = i < 0 ? -i : i;
  return a < kGsmTable - 1 ? a : kGsmTable - 1;
}

// Range guidance: is d outside [h - delta, h + delta]? (float compares of
// exactly representable integers and the float bounds.)
VHX_HD bool outside_range(int d, float lo, float hi) {
  const float fd = static_cast<float>(d);
  return fd < lo || fd > hi;
}

// P2 along a path from q to p: constant, or falling with the grey-level step.
VHX_HD int path_p2(int p1, int p2, bool adaptive, int ip, int iq) {
  if (!adaptive) return p2;
  const int g = ip > iq ? ip - iq : iq - ip;
  const int v = p2 * 16 / (16 + g);
  return v > p1 + 1 ? v : p1 + 1;
}

// One SGM step at one disparity: c the (guided) cost, prev the previous
// pixel's L at d, prev_lo / prev_hi at d - 1 / d + 1 (a large value where
// they do not exist), m the previous pixel's minimum over d.
// T: int, or a 16-bit type where every value fits (the CPU's vector lanes:
// L <= 255 + P2 <= 1279, so prev + p1 <= 2302, m + p2 <= 2303 and
// c + best <= 2558).
template <class T>
VHX_HD T sgm_step(T c, T prev, T prev_lo, T prev_hi, T m, T p1, T p2) {
  T best = prev;
  const T a = static_cast<T>(prev_lo + p1), b = static_cast<T>(prev_hi + p1),
          e = static_cast<T>(m + p2);
  if (a < best) best = a;
  if (b < best) best = b;
  if (e < best) best = e;
  return static_cast<T>(c + best - m);
}
VHX_HD int sgm_step(int c, int prev, int prev_lo, int prev_hi, int m, int p1, int p2) {
  return sgm_step<int>(c, prev, prev_lo, prev_hi, m, p1, p2);
}

// The winner's order, on both images: the smallest sum, then the smallest
// disparity among equal sums. As one integer to minimise (sums < 2^16,
// D <= 256): the key s * 256 + d, whose disparity is key_disparity(key).
VHX_HD int winner_key(int s, int d) { return s * 256 + d; }
VHX_HD int key_disparity(int key) { return key & 255; }

// floor(a / b) for b > 0.
VHX_HD int floor_div_int(int a, int b) {
  const int q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// The winner in 1/16 pixel: d* refined by the parabola through its
// neighbours' sums (a = S(d*-1), b = S(d*), c = S(d*+1)).
VHX_HD int subpixel16(int d, int a, int b, int c, bool subpixel) {
  if (!subpixel) return 16 * d;
  const int den = a + c - 2 * b;
  if (den <= 0) return 16 * d;
  return 16 * d + floor_div_int(16 * (a - c) + den, 2 * den);
}

// A pixel's winner d* in 1/16 pixel from its D sums s: refined where both
// neighbours exist (0 < d* < D - 1), else 16 d*. Both backends' winners.
template <class T>
VHX_HD int winner16(const T* s, int best, int D, bool subpixel) {
  return (best > 0 && best < D - 1) ? subpixel16(best, s[best - 1], s[best], s[best + 1], subpixel)
                                    : 16 * best;
}

// round(d16 / 16) for d16 >= 0.
VHX_HD int round16(int d16) { return (d16 + 8) >> 4; }

// The lower median of n <= 9 values (sorted in place; n small, insertion sort).
VHX_HD int median_of(int* v, int n) {
  for (int i = 1; i < n; ++i) {
    const int x = v[i];
    int j = i - 1;
    while (j >= 0 && v[j] > x) {
      v[j + 1] = v[j];
      --j;
    }
    v[j + 1] = x;
  }
  return v[(n - 1) / 2];
}

// The path directions: the first 4 are left->right, right->left, top->bottom,
// bottom->top; then the four diagonals.
VHX_HD void path_direction(int k, int* dx, int* dy) {
  const int x[8] = {1, -1, 0, 0, 1, -1, 1, -1};
  const int y[8] = {0, 0, 1, -1, 1, 1, -1, -1};
  *dx = x[k];
  *dy = y[k];
}

}  // namespace detail
}  // namespace vhx
