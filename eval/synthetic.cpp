// A synthetic stereo scene with exact ground truth: textured planar patches
// (a slanted background, a slanted board, occluding discs and a triangle),
// each with disparity d(r, c) = a + b*c + e*r in left-image coordinates.
// Both views are rendered from the same planes, so the left disparity is
// exact and the right image is consistent with it.
#include <algorithm>
#include <cmath>
#include <vector>

#include "eval/random.h"
#include "vhx/eval.h"

namespace vhx {
namespace eval {

namespace {

enum class Shape { kAll, kRect, kDisc, kTriangle };

struct Patch {
  Shape shape;
  double y0, x0, y1, x1;  // rect bounds, disc centre (y0, x0) and radius y1, triangle 3rd point
  double ty, tx;          // triangle's third vertex
  double a, b, e;         // d = a + b*c + e*r
  int cell;               // checker cell size
  std::uint8_t c0[3], c1[3];
  int pattern;  // 0 checker, 1 stripes, 2 blobs

  double disparity(double r, double c) const { return a + b * c + e * r; }

  bool contains(double r, double c) const {
    switch (shape) {
      case Shape::kAll:
        return true;
      case Shape::kRect:
        return r >= y0 && r < y1 && c >= x0 && c < x1;
      case Shape::kDisc:
        return (r - y0) * (r - y0) + (c - x0) * (c - x0) <= y1 * y1;
      case Shape::kTriangle: {
        auto side = [](double ay, double ax, double by, double bx, double py, double px) {
          return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
        };
        const double s1 = side(y0, x0, y1, x1, r, c), s2 = side(y1, x1, ty, tx, r, c),
                     s3 = side(ty, tx, y0, x0, r, c);
        return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
      }
    }
    return false;
  }
};

std::uint32_t hash3(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  std::uint32_t h =
      a * 0x9E3779B1u ^ (b + 0x7F4A7C15u) * 0x85EBCA77u ^ (c + 0x165667B1u) * 0xC2B2AE3Du;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return h;
}

// The colour of a patch at left coordinates (r, c): a texture fixed to the
// surface, with a little per-point grain.
void texture(const Patch& p, int index, double r, double c, std::uint8_t* bgr) {
  const int ir = static_cast<int>(std::floor(r / p.cell));
  const int ic = static_cast<int>(std::floor(c / p.cell));
  bool second;
  switch (p.pattern) {
    case 0:
      second = ((ir + ic) & 1) != 0;
      break;
    case 1:
      second = (static_cast<int>(std::floor((r + c) / p.cell)) & 1) != 0;
      break;
    default:
      second = (hash3(static_cast<std::uint32_t>(ir), static_cast<std::uint32_t>(ic),
                      static_cast<std::uint32_t>(index)) &
                3u) == 0;
      break;
  }
  const std::uint8_t* base = second ? p.c1 : p.c0;
  const int grain = static_cast<int>(hash3(static_cast<std::uint32_t>(std::lround(r * 4)),
                                           static_cast<std::uint32_t>(std::lround(c * 4)),
                                           static_cast<std::uint32_t>(index) + 99u) %
                                     13u) -
                    6;
  for (int ch = 0; ch < 3; ++ch)
    bgr[ch] = static_cast<std::uint8_t>(std::clamp(base[ch] + grain, 0, 255));
}

std::vector<Patch> make_patches(int rows, int cols, std::uint32_t seed) {
  Rng rng(seed);
  auto jitter = [&](double span) { return (rng.uniform() - 0.5) * span; };
  const double R = rows, C = cols;
  std::vector<Patch> p;
  // Background: a slanted plane, far away at the top and nearer at the bottom.
  p.push_back(Patch{Shape::kAll,
                    0,
                    0,
                    0,
                    0,
                    0,
                    0,
                    6.0 + jitter(1),
                    3.0 / C,
                    9.0 / R,
                    9,
                    {70, 110, 150},
                    {150, 185, 210},
                    2});
  // A slanted board.
  p.push_back(Patch{Shape::kRect,
                    R * 0.18,
                    C * 0.08,
                    R * 0.62,
                    C * 0.52,
                    0,
                    0,
                    18.0 + jitter(2),
                    0.035,
                    -0.012,
                    7,
                    {40, 40, 170},
                    {210, 210, 240},
                    0});
  // A tilted floor tile near the bottom right.
  p.push_back(Patch{Shape::kRect,
                    R * 0.66,
                    C * 0.55,
                    R * 0.95,
                    C * 0.95,
                    0,
                    0,
                    10.0 + jitter(2),
                    0.02,
                    0.03,
                    6,
                    {30, 140, 60},
                    {170, 230, 180},
                    0});
  // Occluding discs.
  p.push_back(Patch{Shape::kDisc,
                    R * 0.45,
                    C * 0.40,
                    R * 0.16,
                    0,
                    0,
                    0,
                    34.0 + jitter(2),
                    0.0,
                    0.0,
                    6,
                    {160, 40, 120},
                    {240, 200, 230},
                    1});
  p.push_back(Patch{Shape::kDisc,
                    R * 0.28,
                    C * 0.76,
                    R * 0.13,
                    0,
                    0,
                    0,
                    26.0 + jitter(2),
                    0.015,
                    0.0,
                    5,
                    {20, 150, 200},
                    {200, 240, 250},
                    0});
  // A triangle in front of the background, behind the discs.
  p.push_back(Patch{Shape::kTriangle,
                    R * 0.62,
                    C * 0.12,
                    R * 0.92,
                    C * 0.42,
                    R * 0.95,
                    C * 0.08,
                    15.0 + jitter(1),
                    0.0,
                    0.01,
                    6,
                    {120, 90, 30},
                    {220, 200, 120},
                    0});
  return p;
}

// The nearest (largest disparity) patch seen at row r of a view, where
// `left_column(p)` is the left-image column at which patch p would be seen
// (the view's own column for the left view). Returns its index and sets the
// disparity and the left column there.
template <class LeftColumn>
int nearest_patch(const std::vector<Patch>& patches, int r, LeftColumn left_column,
                  double* disparity, double* x_left) {
  int best = -1;
  double best_d = -1;
  for (std::size_t k = 0; k < patches.size(); ++k) {
    const double x = left_column(patches[k]);
    if (!patches[k].contains(r, x)) continue;
    const double d = patches[k].disparity(r, x);
    if (d > best_d) {
      best_d = d;
      best = static_cast<int>(k);
      *x_left = x;
    }
  }
  *disparity = best_d;
  return best;  // the background contains every point: never -1
}

}  // namespace

SyntheticScene make_synthetic_scene(int rows, int cols, std::uint32_t seed) {
  SyntheticScene s;
  const std::vector<Patch> patches = make_patches(rows, cols, seed);
  s.left = Image(rows, cols, 3);
  s.right = Image(rows, cols, 3);
  s.gt = HintMap(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      double d = 0, x = 0;
      // Left view: the patch at (r, c) itself.
      int k = nearest_patch(
          patches, r, [c](const Patch&) { return static_cast<double>(c); }, &d, &x);
      s.gt.at(r, c) = static_cast<float>(d);
      texture(patches[k], k, r, x, s.left.px(r, c));
      // Right view: patch p's point seen at right column c lies at left
      // column x with x - d(r, x) = c.
      k = nearest_patch(
          patches, r, [c, r](const Patch& p) { return (c + p.a + p.e * r) / (1.0 - p.b); }, &d, &x);
      texture(patches[k], k, r, x, s.right.px(r, c));
    }
  }
  return s;
}

}  // namespace eval
}  // namespace vhx
