// stereo_match: validate once, then hand over to a backend; to_grey.
#include <cmath>
#include <new>
#include <string>

#include "core/detail/oom_status.h"
#include "detail/stereo_checks.h"
#include "detail/stereo_math.h"
#include "detail/validate.h"
#include "vhx/config.h"
#include "vhx/stereo.h"

namespace vhx {
namespace detail {

std::vector<int> gsm_table(float c) {
  std::vector<int> t(kGsmTable);
  const double c2 = static_cast<double>(c) * static_cast<double>(c);
  for (int i = 0; i < kGsmTable; ++i) {
    const double x = i / 4.0;
    t[i] = static_cast<int>(std::llround(64.0 * std::exp(-(x * x) / (2.0 * c2))));
  }
  return t;
}

Status check_stereo_call(const ImageView& left, const ImageView& right,
                         const ConstHintMapView* hints, HintMapView disparity,
                         const StereoOptions& o) {
  for (const auto& [name, img] : {std::pair<const char*, const ImageView*>{"left", &left},
                                  std::pair<const char*, const ImageView*>{"right", &right}}) {
    Status s = check_plane(name, img->data, img->rows, img->cols, img->pitch,
                           static_cast<std::size_t>(img->channels < 1 ? 1 : img->channels),
                           img->frames, img->frame_stride, 1);
    if (!s.ok()) return s;
    if (img->channels != 1) {
      return invalid(std::string(name) + " image: " + std::to_string(img->channels) +
                     " channels; the matcher takes grey images (convert with vhx::to_grey)");
    }
  }
  if (left.rows != right.rows || left.cols != right.cols || left.frames != right.frames) {
    return invalid("the left image is " + std::to_string(left.cols) + "x" +
                   std::to_string(left.rows) + " but the right image is " +
                   std::to_string(right.cols) + "x" + std::to_string(right.rows) +
                   (left.frames != right.frames ? " (frames differ)" : ""));
  }
  Status s = check_hints("disparity", disparity);
  if (!s.ok()) return s;
  if (disparity.rows != left.rows || disparity.cols != left.cols ||
      disparity.frames != left.frames) {
    return invalid("the disparity output is " + std::to_string(disparity.cols) + "x" +
                   std::to_string(disparity.rows) + " but the images are " +
                   std::to_string(left.cols) + "x" + std::to_string(left.rows));
  }
  if (hints != nullptr) {
    s = check_hints("hints", *hints);
    if (!s.ok()) return s;
    if (hints->rows != left.rows || hints->cols != left.cols || hints->frames != left.frames) {
      return invalid("the hints are " + std::to_string(hints->cols) + "x" +
                     std::to_string(hints->rows) + " but the images are " +
                     std::to_string(left.cols) + "x" + std::to_string(left.rows));
    }
  }
  if (o.max_disparity < 1 || o.max_disparity > 256) {
    return invalid("max_disparity must be 1 .. 256 (got " + std::to_string(o.max_disparity) + ")");
  }
  if (o.paths != 4 && o.paths != 8) {
    return invalid("paths must be 4 or 8 (got " + std::to_string(o.paths) + ")");
  }
  if (o.p1 < 0 || o.p2 <= o.p1 || o.p2 > 1024) {
    return invalid("penalties must satisfy 0 <= P1 < P2 <= 1024 (got P1 = " + std::to_string(o.p1) +
                   ", P2 = " + std::to_string(o.p2) + ")");
  }
  if (o.guidance != StereoGuidance::kNone && o.guidance != StereoGuidance::kGsm &&
      o.guidance != StereoGuidance::kRange) {
    return invalid("unknown stereo guidance");
  }
  if (o.gsm_k < 0 || o.gsm_k > 128) {
    return invalid("gsm_k must be 0 .. 128 (got " + std::to_string(o.gsm_k) + ")");
  }
  if (!(o.gsm_c > 0.f) || !std::isfinite(o.gsm_c)) {
    return invalid("gsm_c must be finite and > 0");
  }
  if (!(o.range_delta >= 0.f) || !std::isfinite(o.range_delta)) {
    return invalid("range_delta must be finite and >= 0");
  }
  const std::uint64_t cells = static_cast<std::uint64_t>(left.rows) * left.cols *
                              static_cast<std::uint64_t>(o.max_disparity);
  if (cells > (std::uint64_t{1} << 34)) {
    return invalid("a " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                   " frame with " + std::to_string(o.max_disparity) +
                   " disparities is a cost volume of more than 2^34 cells");
  }
  return Status::Ok();
}

}  // namespace detail

Status stereo_match(const ImageView& left, const ImageView& right, const ConstHintMapView* hints,
                    HintMapView disparity, const StereoOptions& options, StereoStats* stats,
                    Backend backend) {
  Status s = detail::check_stereo_call(left, right, hints, disparity, options);
  if (!s.ok()) return s;
  if (left.rows == 0 || left.cols == 0) {
    if (stats != nullptr) *stats = StereoStats{};
    return Status::Ok();
  }
  try {
    switch (backend) {
      case Backend::kCpu:
        return detail::cpu_stereo_match(left, right, hints, disparity, options, stats);
      case Backend::kCuda:
#if VHX_WITH_CUDA
        return detail::cuda_stereo_match_host(left, right, hints, disparity, options, stats);
#else
        return Status(Code::kNotBuilt, "the CUDA backend is not in this build of vhx");
#endif
    }
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory,
                    "stereo_match: out of host memory (a " + std::to_string(left.cols) + "x" +
                        std::to_string(left.rows) + "x" + std::to_string(options.max_disparity) +
                        " cost volume)");
    });
  }
  return detail::invalid("unknown backend");
}

Status to_grey(const ImageView& image, Image* grey) {
  if (grey == nullptr) return detail::invalid("to_grey: null output");
  if (image.channels != 1 && image.channels != 3 && image.channels != 4) {
    return detail::invalid("to_grey: channels must be 1, 3 or 4 (got " +
                           std::to_string(image.channels) + ")");
  }
  Status s = detail::check_plane("image", image.data, image.rows, image.cols, image.pitch,
                                 static_cast<std::size_t>(image.channels), 1, 0, 1);
  if (!s.ok()) return s;
  try {
    Image g(image.rows, image.cols, 1);
    for (int r = 0; r < image.rows; ++r) {
      const std::uint8_t* src = image.row(0, r);
      for (int c = 0; c < image.cols; ++c) {
        const std::uint8_t* px = src + static_cast<std::size_t>(c) * image.channels;
        g.px(r, c)[0] =
            image.channels == 1
                ? px[0]
                : static_cast<std::uint8_t>((29 * px[0] + 150 * px[1] + 77 * px[2] + 128) >> 8);
      }
    }
    *grey = std::move(g);
  } catch (const std::bad_alloc&) {
    return detail::status_without_memory(Code::kOutOfMemory, [&] {
      return Status(Code::kOutOfMemory, "to_grey: out of host memory");
    });
  }
  return Status::Ok();
}

}  // namespace vhx
