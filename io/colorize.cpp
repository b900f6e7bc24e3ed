// Colourised pictures of disparity and hint maps.
#include <algorithm>
#include <cmath>

#include "vhx/viz.h"

namespace vhx {

namespace {

bool valid(float v) { return v > 0.f && std::isfinite(v); }

// A blue-cyan-green-yellow-red scale, bright enough everywhere to stand out
// from the black of "no value". Control points in BGR.
void scale_colour(float t, std::uint8_t* bgr) {
  static const float kStops[][4] = {
      {0.00f, 140, 30, 40},  {0.15f, 230, 90, 40},  {0.32f, 230, 180, 20}, {0.50f, 120, 225, 60},
      {0.66f, 30, 235, 190}, {0.82f, 20, 150, 250}, {1.00f, 40, 30, 200},
  };
  t = std::min(1.f, std::max(0.f, t));
  int k = 0;
  while (k < 5 && t > kStops[k + 1][0]) ++k;
  const float a = (t - kStops[k][0]) / (kStops[k + 1][0] - kStops[k][0]);
  for (int ch = 0; ch < 3; ++ch) {
    const float v = kStops[k][1 + ch] + a * (kStops[k + 1][1 + ch] - kStops[k][1 + ch]);
    bgr[ch] = static_cast<std::uint8_t>(std::lround(v));
  }
}

}  // namespace

ColorScale common_scale(const std::vector<ConstHintMapView>& maps) {
  float lo = INFINITY, hi = -INFINITY;
  for (const ConstHintMapView& m : maps) {
    for (int r = 0; r < m.rows; ++r) {
      const float* row = m.row(r);
      for (int c = 0; c < m.cols; ++c) {
        if (!valid(row[c])) continue;
        lo = std::min(lo, row[c]);
        hi = std::max(hi, row[c]);
      }
    }
  }
  if (!(lo <= hi)) return ColorScale{0.f, 1.f};
  if (hi - lo < 1e-6f) hi = lo + 1.f;
  return ColorScale{lo, hi};
}

Image colorize(ConstHintMapView map, const ColorScale& scale, const ColorizeOptions& options) {
  Image img(map.rows, map.cols, 3, 0);
  std::size_t n_valid = 0;
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(r);
    for (int c = 0; c < map.cols; ++c) n_valid += valid(row[c]);
  }
  int radius = options.point_radius;
  if (radius < 0) {
    const double density = map.rows * map.cols > 0 ? static_cast<double>(n_valid) /
                                                         (static_cast<double>(map.rows) * map.cols)
                                                   : 1.0;
    radius = density >= 0.01 ? 0 : std::max(1, std::min(map.rows, map.cols) / 200);
  }
  const float span = scale.vmax - scale.vmin;
  for (int r = 0; r < map.rows; ++r) {
    const float* row = map.row(r);
    for (int c = 0; c < map.cols; ++c) {
      if (!valid(row[c])) continue;
      std::uint8_t bgr[3];
      scale_colour(span > 0.f ? (row[c] - scale.vmin) / span : 0.5f, bgr);
      for (int y = std::max(0, r - radius); y <= std::min(map.rows - 1, r + radius); ++y) {
        for (int x = std::max(0, c - radius); x <= std::min(map.cols - 1, c + radius); ++x) {
          std::copy(bgr, bgr + 3, img.px(y, x));
        }
      }
    }
  }
  return img;
}

Image colorize_error(ConstHintMapView pred, ConstHintMapView gt, float max_error) {
  Image img(gt.rows, gt.cols, 3, 0);
  for (int r = 0; r < gt.rows && r < pred.rows; ++r) {
    const float* p = pred.row(r);
    const float* g = gt.row(r);
    for (int c = 0; c < gt.cols && c < pred.cols; ++c) {
      if (!valid(p[c]) || !valid(g[c])) continue;
      const float t = std::min(1.f, std::fabs(p[c] - g[c]) / max_error);
      std::uint8_t* px = img.px(r, c);
      // dark grey (no error) -> red (half) -> yellow -> white (max_error)
      const float red = std::min(1.f, 0.25f + 1.5f * t);
      const float green = std::max(0.f, std::min(1.f, 2.f * t - 0.5f));
      const float blue = std::max(0.f, 3.f * t - 2.f);
      px[0] = static_cast<std::uint8_t>(std::lround(255.f * (t < 0.02f ? 0.25f : blue)));
      px[1] = static_cast<std::uint8_t>(std::lround(255.f * (t < 0.02f ? 0.25f : green)));
      px[2] = static_cast<std::uint8_t>(std::lround(255.f * (t < 0.02f ? 0.25f : red)));
    }
  }
  return img;
}

Image to_bgr(const ImageView& image) {
  Image out(image.rows, image.cols, 3);
  for (int r = 0; r < image.rows; ++r) {
    const std::uint8_t* row = image.row(0, r);
    for (int c = 0; c < image.cols; ++c) {
      const std::uint8_t* px = row + static_cast<std::size_t>(c) * image.channels;
      std::uint8_t* o = out.px(r, c);
      if (image.channels == 1) {
        o[0] = o[1] = o[2] = px[0];
      } else {
        o[0] = px[0];
        o[1] = px[1];
        o[2] = px[2];
      }
    }
  }
  return out;
}

Image tile_images(const std::vector<Image>& panels, int columns, int gap) {
  if (panels.empty() || columns < 1) return Image();
  int pw = 0, ph = 0;
  for (const Image& p : panels) {
    pw = std::max(pw, p.cols());
    ph = std::max(ph, p.rows());
  }
  const int n = static_cast<int>(panels.size());
  const int cols = std::min(columns, n);
  const int rows = (n + cols - 1) / cols;
  Image out(rows * ph + (rows - 1) * gap, cols * pw + (cols - 1) * gap, 3, 0);
  for (int k = 0; k < n; ++k) {
    const Image& p = panels[k];
    const int y0 = (k / cols) * (ph + gap), x0 = (k % cols) * (pw + gap);
    for (int r = 0; r < p.rows(); ++r) {
      for (int c = 0; c < p.cols(); ++c) {
        const std::uint8_t* s = p.px(r, c);
        std::uint8_t* d = out.px(y0 + r, x0 + c);
        if (p.channels() == 1) {
          d[0] = d[1] = d[2] = s[0];
        } else {
          d[0] = s[0];
          d[1] = s[1];
          d[2] = s[2];
        }
      }
    }
  }
  return out;
}

}  // namespace vhx
