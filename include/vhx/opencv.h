// vhx with OpenCV matrices: views over cv::Mat (no copy; ROIs and padded
// steps work) and cv::Mat overloads of the expansions. Header-only; needs
// OpenCV's core module (link vhx::io).
#pragma once

#include <opencv2/core.hpp>

#include "vhx/graph.h"
#include "vhx/linear.h"

namespace vhx {

// A CV_32FC1 matrix as a hint map view.
inline Status as_hint_view(const cv::Mat& m, ConstHintMapView* out) {
  if (m.empty()) {
    *out = ConstHintMapView{};
    return Status::Ok();
  }
  if (m.type() != CV_32FC1 || m.dims != 2) {
    return Status(Code::kInvalidArgument, "a hint map must be a 2-D CV_32FC1 matrix (got type " +
                                              std::to_string(m.type()) + ")");
  }
  *out = ConstHintMapView{m.ptr<float>(), m.rows, m.cols, m.step[0]};
  return Status::Ok();
}

inline Status as_hint_view(cv::Mat& m, HintMapView* out) {
  ConstHintMapView v;
  Status s = as_hint_view(static_cast<const cv::Mat&>(m), &v);
  if (s.ok()) *out = HintMapView{m.empty() ? nullptr : m.ptr<float>(), v.rows, v.cols, v.pitch};
  return s;
}

// A CV_8UC1, CV_8UC3 or CV_8UC4 matrix as an image view.
inline Status as_image_view(const cv::Mat& m, ImageView* out) {
  if (m.depth() != CV_8U || m.dims != 2 ||
      (m.channels() != 1 && m.channels() != 3 && m.channels() != 4)) {
    return Status(Code::kInvalidArgument,
                  "an image must be a 2-D CV_8UC1, CV_8UC3 or CV_8UC4 matrix (got type " +
                      std::to_string(m.type()) + ")");
  }
  *out = ImageView{m.ptr<std::uint8_t>(), m.rows, m.cols, m.channels(), m.step[0]};
  return Status::Ok();
}

inline cv::Mat to_mat(const HintMap& m) {
  return cv::Mat(m.rows(), m.cols(), CV_32FC1, const_cast<float*>(m.data())).clone();
}
inline cv::Mat to_mat(const Image& m) {
  return cv::Mat(m.rows(), m.cols(), CV_MAKETYPE(CV_8U, m.channels()),
                 const_cast<std::uint8_t*>(m.data()))
      .clone();
}

// The expansions on matrices: `out` is (re)allocated as CV_32FC1 of the
// hints' size unless it already is one; it may be `hints` itself (in place).
inline Status graph_expand(const cv::Mat& hints, const cv::Mat* image, cv::Mat* out,
                           const GraphOptions& options, ExpandStats* stats = nullptr,
                           Backend backend = Backend::kCpu) {
  ConstHintMapView in;
  Status s = as_hint_view(hints, &in);
  ImageView iv;
  if (s.ok() && image != nullptr) s = as_image_view(*image, &iv);
  if (!s.ok()) return s;
  if (out->data != hints.data) out->create(hints.rows, hints.cols, CV_32FC1);
  HintMapView o;
  s = as_hint_view(*out, &o);
  if (!s.ok()) return s;
  return graph_expand(in, image != nullptr ? &iv : nullptr, o, options, stats, backend);
}

inline Status linear_expand(const cv::Mat& hints, cv::Mat* out, const LinearOptions& options,
                            ExpandStats* stats = nullptr, Backend backend = Backend::kCpu) {
  ConstHintMapView in;
  Status s = as_hint_view(hints, &in);
  if (!s.ok()) return s;
  if (out->data != hints.data) out->create(hints.rows, hints.cols, CV_32FC1);
  HintMapView o;
  s = as_hint_view(*out, &o);
  if (!s.ok()) return s;
  return linear_expand(in, o, options, stats, backend);
}

}  // namespace vhx
