// vhx guided stereo matching: a semi-global matcher in the libSGM family
// (census transform, Hamming costs, SGM aggregation, winner-take-all,
// sub-pixel refinement, left-right check, median filter), steered by a hint
// map on the cost volume before aggregation. CPU reference here; the CUDA
// version (vhx/cuda_stereo.h) equals it bit for bit: every step is integer
// arithmetic, and the output is a multiple of 1/16.
//
// The exact formulas (both backends):
//   census   9 x 7 window (9 wide, 7 tall) on the grey left and right images;
//            bit k of the 62 neighbours (row-major, centre skipped) is 1 when
//            the neighbour is darker than the centre; a neighbour outside the
//            image is taken equal to the centre (bit 0).
//   cost     C(x, y, d) = popcount(census_L(x, y) ^ census_R(x - d, y)),
//            0..62; x - d < 0: C = 62. d = 0 .. D-1.
//   guidance at a pixel with a hint h (finite, > 0), before aggregation:
//     gsm    G(d) = table[min(|4d - round(4h)|, 1023)], table[i] =
//            llround(64 exp(-(i/4)^2 / (2 c^2))) computed once in double on
//            the host (so both backends use the same integers);
//            C'(d) = C(d) + ((K (64 - G(d))) >> 6) - ((C(d) G(d)) >> 7):
//            halved at the hint, raised by up to K far from it.
//     range  C'(d) = 255 where d < h - delta or d > h + delta.
//   SGM      L_r(p, d) = C'(p, d) + min(L_r(q, d), L_r(q, d +- 1) + P1,
//            m + P2(p)) - m, q = p - r, m = min_k L_r(q, k); L_r = C' at the
//            first pixel of each path. P2(p) = P2 (constant), or with
//            adaptive_p2 max(P1 + 1, P2 * 16 / (16 + |I(p) - I(q)|)).
//            S = sum over the 4 (left, right, up, down) or 8 (and the
//            diagonals) paths.
//   WTA      d* = the smallest d with the smallest S(p, d).
//   subpixel for 0 < d* < D-1: a = S(d*-1), b = S(d*), c = S(d*+1),
//            den = a + c - 2b; d16 = 16 d* + floor((16 (a - c) + den) / (2 den))
//            when den > 0, else 16 d*; at the ends d16 = 16 d*.
//   median   3 x 3 median of d16 (the window clipped at the borders, the
//            lower median of an even count).
//   LR check the right image's winner d_R(x') = argmin_d S(x' + d, d) over
//            x' + d < W; a pixel is invalid (0) when x - round(d16/16) < 0
//            or |round(d16/16) - d_R(x - round(d16/16))| > lr_tolerance.
//   output   d16 / 16 (float), 0 where invalid.
#pragma once

#include <cstdint>

#include "vhx/backend.h"
#include "vhx/status.h"
#include "vhx/views.h"

namespace vhx {

enum class StereoGuidance {
  kNone,   // hints are ignored
  kGsm,    // Gaussian modulation around each hint (k, c)
  kRange,  // costs outside [h - delta, h + delta] set to the maximum
};

struct StereoOptions {
  int max_disparity = 128;  // D: disparities 0 .. D-1, 1 <= D <= 256
  int paths = 8;            // 4 or 8
  int p1 = 10;              // penalty for a disparity change of 1
  int p2 = 120;             // penalty for larger changes, P1 < P2 <= 1024
  bool adaptive_p2 = true;  // P2 falls with the image gradient along the path
  bool subpixel = true;
  int lr_tolerance = 1;  // < 0: no left-right check
  bool median = true;    // 3 x 3 median
  StereoGuidance guidance = StereoGuidance::kNone;
  int gsm_k = 32;           // K: how far costs away from the hint rise (0 .. 128)
  float gsm_c = 2.f;        // c: the Gaussian's width in pixels (> 0)
  float range_delta = 3.f;  // delta in pixels (>= 0)
};

struct StereoStats {
  std::uint64_t pixels = 0;  // pixels matched
  std::uint64_t valid = 0;   // pixels with a disparity (after the LR check)
  std::uint64_t guided = 0;  // pixels whose costs a hint changed
};

// Matches every frame of `left` against `right` (8-bit grey, same shape; a
// colour image is refused: convert it first, e.g. with vhx::to_grey) into
// `disparity` (float, same rows, cols and frames). `hints`: nullptr, or a
// hint map of the same shape (sparse, or expanded by graph_expand /
// linear_expand), used as options.guidance says.
Status stereo_match(const ImageView& left, const ImageView& right, const ConstHintMapView* hints,
                    HintMapView disparity, const StereoOptions& options,
                    StereoStats* stats = nullptr, Backend backend = Backend::kCpu);

// A grey copy of an 8-bit image: channels 1 (copied), 3 or 4 (BGR(A):
// (29 B + 150 G + 77 R + 128) >> 8).
Status to_grey(const ImageView& image, Image* grey);

}  // namespace vhx
