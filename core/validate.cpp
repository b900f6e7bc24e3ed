#include "detail/validate.h"

#include <cmath>
#include <cstdint>
#include <sstream>

namespace vhx {
namespace detail {

namespace {

std::string fmt_float(float v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

// The half-open byte range [begin, end) a plane view touches.
struct ByteRange {
  std::uintptr_t begin = 0;
  std::uintptr_t end = 0;
};

ByteRange range_of(const void* data, int rows, int cols, std::size_t pitch, int frames,
                   std::size_t stride, std::size_t elem) {
  ByteRange r;
  if (data == nullptr || rows == 0 || cols == 0) return r;
  r.begin = reinterpret_cast<std::uintptr_t>(data);
  r.end = r.begin + static_cast<std::size_t>(frames - 1) * stride +
          static_cast<std::size_t>(rows - 1) * pitch + static_cast<std::size_t>(cols) * elem;
  return r;
}

}  // namespace

Status invalid(std::string message) { return Status(Code::kInvalidArgument, std::move(message)); }

Status check_plane(const char* name, const void* data, int rows, int cols, std::size_t pitch,
                   std::size_t elem_bytes, int frames, std::size_t frame_stride,
                   std::size_t align) {
  const std::string n(name);
  if (rows < 0 || cols < 0) {
    return invalid(n + ": rows and cols must be >= 0 (got " + std::to_string(rows) + "x" +
                   std::to_string(cols) + ")");
  }
  if (frames < 1) return invalid(n + ": frames must be >= 1 (got " + std::to_string(frames) + ")");
  if (rows == 0 || cols == 0) return Status::Ok();
  if (data == nullptr) {
    return invalid(n + ": null pointer for a " + std::to_string(rows) + "x" + std::to_string(cols) +
                   " map");
  }
  const std::size_t row_bytes = static_cast<std::size_t>(cols) * elem_bytes;
  if (pitch < row_bytes) {
    return invalid(n + ": pitch " + std::to_string(pitch) + " bytes is smaller than a row (" +
                   std::to_string(cols) + " x " + std::to_string(elem_bytes) + " = " +
                   std::to_string(row_bytes) + " bytes)");
  }
  if (align > 1 && pitch % align != 0) {
    return invalid(n + ": pitch " + std::to_string(pitch) + " bytes is not a multiple of " +
                   std::to_string(align));
  }
  const std::size_t stride =
      frame_stride != 0 ? frame_stride : static_cast<std::size_t>(rows) * pitch;
  if (frames > 1 && stride < static_cast<std::size_t>(rows) * pitch) {
    return invalid(n + ": frame_stride " + std::to_string(stride) +
                   " bytes is smaller than a frame (" + std::to_string(rows) + " rows x " +
                   std::to_string(pitch) + " bytes)");
  }
  if (align > 1 && stride % align != 0) {
    return invalid(n + ": frame_stride " + std::to_string(stride) + " is not a multiple of " +
                   std::to_string(align));
  }
  std::uint64_t pixels = 0;
  return check_pixel_count(name, rows, cols, frames, &pixels);
}

Status check_pixel_count(const char* name, int rows, int cols, int frames, std::uint64_t* pixels) {
  constexpr std::uint64_t kLimit = 0xffffffffull;  // 2^32 - 1
  const std::uint64_t plane = static_cast<std::uint64_t>(rows < 0 ? 0 : rows) *
                              static_cast<std::uint64_t>(cols < 0 ? 0 : cols);  // < 2^62
  const std::uint64_t f = static_cast<std::uint64_t>(frames < 1 ? 1 : frames);
  if (plane != 0 && (plane >= kLimit || f >= kLimit / plane + 1 || plane * f >= kLimit)) {
    return invalid(
        std::string(name) + ": " + std::to_string(frames) + " frame(s) of " + std::to_string(rows) +
        "x" + std::to_string(cols) +
        " pixels in one call; vhx takes fewer than 2^32 - 1 = 4294967295 pixels per call "
        "(split the batch)");
  }
  *pixels = plane * f;
  return Status::Ok();
}

Status check_hints(const char* name, ConstHintMapView v) {
  return check_plane(name, v.data, v.rows, v.cols, v.pitch, sizeof(float), v.frames, v.frame_stride,
                     alignof(float));
}

Status check_output(ConstHintMapView in, HintMapView out) {
  Status s = check_hints("out", out);
  if (!s.ok()) return s;
  if (out.rows != in.rows || out.cols != in.cols || out.frames != in.frames) {
    return invalid("out is " + std::to_string(out.rows) + "x" + std::to_string(out.cols) + "x" +
                   std::to_string(out.frames) + " (rows x cols x frames) but the hints are " +
                   std::to_string(in.rows) + "x" + std::to_string(in.cols) + "x" +
                   std::to_string(in.frames));
  }
  const ByteRange a = range_of(in.data, in.rows, in.cols, in.pitch, in.frames, in.stride(), 4);
  const ByteRange b =
      range_of(out.data, out.rows, out.cols, out.pitch, out.frames, out.stride(), 4);
  const bool same = in.data == out.data && in.pitch == out.pitch && in.stride() == out.stride();
  if (!same && a.begin < b.end && b.begin < a.end) {
    return invalid(
        "out overlaps the hints without being the same buffer (in place needs the same "
        "data pointer, pitch and frame stride)");
  }
  return Status::Ok();
}

Status check_image(const ImageView* image, ConstHintMapView hints) {
  if (image == nullptr) return Status::Ok();
  if (image->channels != 1 && image->channels != 3 && image->channels != 4) {
    return invalid("image: channels must be 1, 3 or 4 (got " + std::to_string(image->channels) +
                   ")");
  }
  Status s =
      check_plane("image", image->data, image->rows, image->cols, image->pitch,
                  static_cast<std::size_t>(image->channels), image->frames, image->frame_stride, 1);
  if (!s.ok()) return s;
  if (image->rows != hints.rows || image->cols != hints.cols || image->frames != hints.frames) {
    return invalid("image is " + std::to_string(image->cols) + "x" + std::to_string(image->rows) +
                   " (cols x rows), " + std::to_string(image->frames) +
                   " frame(s), but the hint map is " + std::to_string(hints.cols) + "x" +
                   std::to_string(hints.rows) + ", " + std::to_string(hints.frames) + " frame(s)");
  }
  return Status::Ok();
}

Status check_graph_options(const GraphOptions& o) {
  if (!std::isfinite(o.radius) || !(o.radius > 0.f)) {
    return invalid("radius must be finite and > 0 (got " + fmt_float(o.radius) + ")");
  }
  if (o.radius > 65535.f) {
    return invalid("radius must be <= 65535 (got " + fmt_float(o.radius) + ")");
  }
  if (std::isnan(o.tau)) return invalid("tau must be a number <= 1 (got nan)");
  if (o.tau > 1.f) {
    return invalid("tau must be <= 1 (got " + fmt_float(o.tau) +
                   "); tau <= 0 disables the colour gate");
  }
  if (o.order != EdgeOrder::kLength3d && o.order != EdgeOrder::kLength2d) {
    return invalid("order must be kLength3d or kLength2d");
  }
  if (o.max_edges > 0xffffffffull) {
    return invalid("max_edges must be < 2^32 (got " + std::to_string(o.max_edges) + ")");
  }
  return Status::Ok();
}

Status check_linear_options(const LinearOptions& o) {
  for (std::size_t k = 0; k < o.tiles.size(); ++k) {
    if (o.tiles[k] < 1) {
      return invalid("tile size " + std::to_string(k + 1) + " of " +
                     std::to_string(o.tiles.size()) + " must be >= 1 (got " +
                     std::to_string(o.tiles[k]) + ")");
    }
  }
  return Status::Ok();
}

Status check_graph_call(ConstHintMapView hints, const ImageView* image, HintMapView out,
                        const GraphOptions& options) {
  Status s = check_hints("hints", hints);
  if (s.ok()) s = check_output(hints, out);
  if (s.ok()) s = check_image(image, hints);
  if (s.ok()) s = check_graph_options(options);
  return s;
}

Status check_linear_call(ConstHintMapView hints, HintMapView out, const LinearOptions& options) {
  Status s = check_hints("hints", hints);
  if (s.ok()) s = check_output(hints, out);
  if (s.ok()) s = check_linear_options(options);
  return s;
}

EdgeParams edge_params(const GraphOptions& o, const ImageView* image) {
  EdgeParams p;
  p.r2 = o.radius * o.radius;
  p.gate = image != nullptr && o.tau > 0.f && image->rows > 0 && image->cols > 0;
  p.channels = (image != nullptr && image->channels == 1) ? 1 : 3;
  p.tau2 = static_cast<double>(o.tau) * static_cast<double>(o.tau);
  p.length2d = o.order == EdgeOrder::kLength2d;
  return p;
}

}  // namespace detail
}  // namespace vhx
