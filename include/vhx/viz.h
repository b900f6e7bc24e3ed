// vhx visualisation: colourised disparity and hint maps.
#pragma once

#include <vector>

#include "vhx/views.h"

namespace vhx {

// The disparity range mapped onto the colour scale.
struct ColorScale {
  float vmin = 0.f;
  float vmax = 1.f;
};

// One scale for maps that belong together (hints, expansions, ground truth of
// one scene): the range of the valid (finite, > 0) values of all of them.
ColorScale common_scale(const std::vector<ConstHintMapView>& maps);

struct ColorizeOptions {
  // Each valid pixel is drawn as a square of side 2 * point_radius + 1, so
  // that sparse hints stay visible. -1 (auto): 0 when at least 1% of the
  // pixels are valid, otherwise about 1/200 of the image's shorter side.
  int point_radius = -1;
};

// A BGR picture of a map: valid pixels coloured from blue (vmin) to red
// (vmax), everything else black.
Image colorize(ConstHintMapView map, const ColorScale& scale, const ColorizeOptions& options = {});

// |pred - gt| from black (0) through red to white (>= max_error); black
// where either is invalid.
Image colorize_error(ConstHintMapView pred, ConstHintMapView gt, float max_error = 5.f);

// Grey, BGR or BGRA to BGR.
Image to_bgr(const ImageView& image);

// Panels side by side, `columns` to a row, `gap` black pixels apart.
Image tile_images(const std::vector<Image>& panels, int columns, int gap = 4);

}  // namespace vhx
