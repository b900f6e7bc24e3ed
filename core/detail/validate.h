// vhx internal: argument checks shared by every backend. Each returns a Status
// that names the argument, the value and what was expected.
#pragma once

#include "vhx/graph.h"
#include "vhx/linear.h"
#include "vhx/status.h"
#include "vhx/views.h"

#include "detail/expansion_math.h"

namespace vhx {
namespace detail {

Status invalid(std::string message);

// Pointer, sizes, pitch, frames; `name` is used in messages ("hints", "out").
// `align`: the alignment pitches and strides need (4 for float maps, 1 for
// 8-bit images, whose rows may start at any byte).
Status check_plane(const char* name, const void* data, int rows, int cols, std::size_t pitch,
                   std::size_t elem_bytes, int frames, std::size_t frame_stride, std::size_t align);
Status check_hints(const char* name, ConstHintMapView v);
// frames * rows * cols without overflow; vhx takes fewer than 2^32 - 1
// pixels in one call, so that a pixel, node or edge position fits 32 bits.
Status check_pixel_count(const char* name, int rows, int cols, int frames, std::uint64_t* pixels);
// `out` must have the same rows, cols and frames as `in` and must either be
// the same buffer (same data, pitch and stride) or not overlap it at all.
Status check_output(ConstHintMapView in, HintMapView out);
Status check_image(const ImageView* image, ConstHintMapView hints);
Status check_graph_options(const GraphOptions& options);
Status check_linear_options(const LinearOptions& options);

// Every check of a graph / linear expansion call, in one order for all
// backends and entry points.
Status check_graph_call(ConstHintMapView hints, const ImageView* image, HintMapView out,
                        const GraphOptions& options);
Status check_linear_call(ConstHintMapView hints, HintMapView out, const LinearOptions& options);

// The spec's edge test parameters for these options and image.
EdgeParams edge_params(const GraphOptions& options, const ImageView* image);

// Packs the colour at (r, c) of an image frame as colour_gate expects.
inline std::uint32_t pack_colour(const ImageView& image, int frame, int r, int c) {
  const std::uint8_t* px = image.row(frame, r) + static_cast<std::size_t>(c) * image.channels;
  if (image.channels == 1) return px[0];
  return static_cast<std::uint32_t>(px[0]) | (static_cast<std::uint32_t>(px[1]) << 8) |
         (static_cast<std::uint32_t>(px[2]) << 16);
}

}  // namespace detail
}  // namespace vhx
