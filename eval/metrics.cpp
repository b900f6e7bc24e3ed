// Disparity metrics: MAE and bad-t rates over the pixels valid in both maps.
#include <cmath>

#include "io/json.h"
#include "vhx/eval.h"

namespace vhx {
namespace eval {

namespace {
bool valid(float v) { return v > 0.f && std::isfinite(v); }
}  // namespace

Status compute_metrics(ConstHintMapView pred, ConstHintMapView gt, const Image* mask,
                       Metrics* out) {
  if (pred.rows != gt.rows || pred.cols != gt.cols) {
    return Status(Code::kInvalidArgument,
                  "the prediction is " + std::to_string(pred.cols) + "x" +
                      std::to_string(pred.rows) + " but the ground truth is " +
                      std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
  }
  if (mask != nullptr && !mask->empty() &&
      (mask->rows() != gt.rows || mask->cols() != gt.cols || mask->channels() != 1)) {
    return Status(Code::kInvalidArgument,
                  "the mask is " + std::to_string(mask->cols()) + "x" +
                      std::to_string(mask->rows()) + "x" + std::to_string(mask->channels()) +
                      " but the ground truth is " + std::to_string(gt.cols) + "x" +
                      std::to_string(gt.rows) + "x1");
  }
  const bool use_mask = mask != nullptr && !mask->empty();
  Metrics m;
  m.pixels = static_cast<std::uint64_t>(gt.rows) * gt.cols;
  double sum = 0;
  std::uint64_t bad[4] = {0, 0, 0, 0};
  for (int r = 0; r < gt.rows; ++r) {
    const float* p = pred.row(r);
    const float* g = gt.row(r);
    for (int c = 0; c < gt.cols; ++c) {
      const bool pv = valid(p[c]);
      m.pred_valid += pv;
      if (!valid(g[c])) continue;
      if (use_mask && mask->px(r, c)[0] != 255) continue;
      ++m.gt_valid;
      if (!pv) continue;
      ++m.valid;
      const double e = std::fabs(static_cast<double>(p[c]) - static_cast<double>(g[c]));
      sum += e;
      for (int t = 0; t < 4; ++t) bad[t] += e > (t + 2);
    }
  }
  const double n = static_cast<double>(m.valid);
  m.mae = m.valid ? sum / n : NAN;
  m.bad2 = m.valid ? 100.0 * bad[0] / n : NAN;
  m.bad3 = m.valid ? 100.0 * bad[1] / n : NAN;
  m.bad4 = m.valid ? 100.0 * bad[2] / n : NAN;
  m.bad5 = m.valid ? 100.0 * bad[3] / n : NAN;
  m.coverage = m.gt_valid ? 100.0 * n / static_cast<double>(m.gt_valid) : 0.0;
  m.density =
      m.pixels ? 100.0 * static_cast<double>(m.pred_valid) / static_cast<double>(m.pixels) : 0.0;
  *out = m;
  return Status::Ok();
}

std::string metrics_json(const Metrics& m) {
  return json::Object()
      .num("valid", m.valid)
      .num("mae", m.mae)
      .num("bad2", m.bad2)
      .num("bad3", m.bad3)
      .num("bad4", m.bad4)
      .num("bad5", m.bad5)
      .num("coverage", m.coverage)
      .num("density", m.density)
      .num("pred_valid", m.pred_valid)
      .num("gt_valid", m.gt_valid)
      .num("pixels", m.pixels)
      .str();
}

}  // namespace eval
}  // namespace vhx
