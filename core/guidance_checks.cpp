#include <cmath>
#include <cstdint>

#include "detail/guidance_checks.h"
#include "detail/validate.h"

namespace vhx {
namespace detail {

namespace {

std::string dims(int r, int c, int f) {
  return std::to_string(r) + "x" + std::to_string(c) + "x" + std::to_string(f);
}

bool overlap(const void* a, std::size_t na, const void* b, std::size_t nb) {
  const auto pa = reinterpret_cast<std::uintptr_t>(a), pb = reinterpret_cast<std::uintptr_t>(b);
  return na > 0 && nb > 0 && pa < pb + nb && pb < pa + na;
}

std::size_t extent(ConstHintMapView v) {
  if (v.rows == 0 || v.cols == 0) return 0;
  return static_cast<std::size_t>(v.frames - 1) * v.stride() +
         static_cast<std::size_t>(v.rows - 1) * v.pitch +
         static_cast<std::size_t>(v.cols) * sizeof(float);
}

}  // namespace

Status check_downsample(ConstHintMapView in, HintMapView out, int scale) {
  if (scale < 1) return invalid("scale must be >= 1 (got " + std::to_string(scale) + ")");
  Status s = check_hints("hints", in);
  if (s.ok()) s = check_hints("out", out);
  if (!s.ok()) return s;
  const int rows = (in.rows + scale - 1) / scale, cols = (in.cols + scale - 1) / scale;
  if (out.rows != rows || out.cols != cols || out.frames != in.frames) {
    return invalid("out is " + dims(out.rows, out.cols, out.frames) +
                   " (rows x cols x frames) but a " + dims(in.rows, in.cols, in.frames) +
                   " map downsampled by " + std::to_string(scale) + " is " +
                   dims(rows, cols, in.frames));
  }
  if (overlap(in.data, extent(in), out.data, extent(out))) return invalid("out overlaps the hints");
  return Status::Ok();
}

Status check_gsm(const float* in, const float* out, const guidance::VolumeShape& sh,
                 ConstHintMapView hints, const guidance::GsmOptions& o) {
  if (sh.batch < 0 || sh.channels < 0 || sh.disparities < 0 || sh.height < 0 || sh.width < 0) {
    return invalid("volume shape must not be negative");
  }
  const std::uint64_t n = sh.elements();
  if (n > 0 && (in == nullptr || out == nullptr)) return invalid("null volume pointer");
  if (!std::isfinite(o.k)) return invalid("k must be finite");
  if (!std::isfinite(o.c) || !(o.c > 0.f)) return invalid("c must be finite and > 0");
  if (n == 0) return Status::Ok();
  Status s = check_hints("hints", hints);
  if (!s.ok()) return s;
  if (hints.rows != sh.height || hints.cols != sh.width || hints.frames != sh.batch) {
    return invalid("hints are " + dims(hints.rows, hints.cols, hints.frames) +
                   " (rows x cols x frames) but the volume's H x W x N is " +
                   dims(sh.height, sh.width, sh.batch));
  }
  if (in != out && overlap(in, n * 4, out, n * 4)) {
    return invalid("out overlaps the volume without being the same buffer");
  }
  if (overlap(hints.data, extent(hints), out, n * 4)) return invalid("out overlaps the hints");
  return Status::Ok();
}

Status check_search_range(ConstHintMapView hints, const float* out,
                          const guidance::SearchRangeOptions& o) {
  if (o.candidates < 2)
    return invalid("candidates must be >= 2 (got " + std::to_string(o.candidates) + ")");
  if (!std::isfinite(o.alpha) || o.alpha < 0.f) return invalid("alpha must be finite and >= 0");
  if (!std::isfinite(o.dmin) || !std::isfinite(o.dmax) || o.dmin > o.dmax) {
    return invalid("dmin and dmax must be finite with dmin <= dmax");
  }
  Status s = check_hints("hints", hints);
  if (!s.ok()) return s;
  const std::size_t n =
      static_cast<std::size_t>(hints.frames) * o.candidates * hints.rows * hints.cols;
  if (n > 0 && out == nullptr) return invalid("null output pointer");
  if (overlap(hints.data, extent(hints), out, n * 4)) return invalid("out overlaps the hints");
  return Status::Ok();
}

Status check_confidence(const float* fl, const float* fr, const guidance::FeatureShape& sh,
                        ConstHintMapView hints, HintMapView filtered, HintMapView confidence,
                        const guidance::ConfidenceOptions& o) {
  if (sh.batch < 0 || sh.channels < 0 || sh.height < 0 || sh.width < 0)
    return invalid("negative feature shape");
  if (!std::isfinite(o.tau)) return invalid("tau must be finite");
  Status s = check_hints("hints", hints);
  if (s.ok()) s = check_hints("filtered", filtered);
  if (s.ok()) s = check_hints("confidence", confidence);
  if (!s.ok()) return s;
  for (auto [name, v] : {std::pair<const char*, ConstHintMapView>{"hints", hints},
                         {"filtered", filtered},
                         {"confidence", confidence}}) {
    if (v.rows != sh.height || v.cols != sh.width || v.frames != sh.batch) {
      return invalid(std::string(name) + " are " + dims(v.rows, v.cols, v.frames) +
                     " (rows x cols x frames) but the features' H x W x N is " +
                     dims(sh.height, sh.width, sh.batch));
    }
  }
  const std::uint64_t n = static_cast<std::uint64_t>(sh.batch) * sh.channels * sh.height * sh.width;
  if (n > 0 && (fl == nullptr || fr == nullptr)) return invalid("null feature pointer");
  if (sh.channels < 1 && sh.batch * sh.height * sh.width > 0)
    return invalid("features need >= 1 channel");
  const bool same = filtered.data == hints.data && filtered.pitch == hints.pitch &&
                    filtered.stride() == hints.stride();
  if (!same && overlap(hints.data, extent(hints), filtered.data, extent(filtered))) {
    return invalid("filtered overlaps the hints without being the same buffer");
  }
  if (overlap(confidence.data, extent(confidence), hints.data, extent(hints)) ||
      overlap(confidence.data, extent(confidence), filtered.data, extent(filtered))) {
    return invalid("confidence overlaps the hints or the filtered hints");
  }
  return Status::Ok();
}

}  // namespace detail
}  // namespace vhx
