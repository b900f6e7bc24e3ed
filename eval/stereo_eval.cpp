// Guided stereo matching on real scenes: unguided, sparse-, graph- and Lin-3D-
// guided vhx matching, and OpenCV's StereoSGBM as a peer on the same pair.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#if VHX_EVAL_WITH_SGBM
#include <opencv2/calib3d.hpp>
#endif

#include "eval/label.h"
#include "io/json.h"
#include "vhx/eval.h"
#include "vhx/viz.h"

namespace vhx {
namespace eval {

namespace {

double now_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool valid(float v) { return v > 0.f && std::isfinite(v); }

#if VHX_EVAL_WITH_SGBM
// StereoSGBM with OpenCV's recommended penalties for grey images, a 5 x 5
// block, left-right check 1 px, uniqueness 10, speckle filter 100 / 2.
Status run_sgbm(const Image& l, const Image& r, int D, HintMap* out) {
  try {
    const cv::Mat lm(l.rows(), l.cols(), CV_8UC1, const_cast<std::uint8_t*>(l.data()));
    const cv::Mat rm(r.rows(), r.cols(), CV_8UC1, const_cast<std::uint8_t*>(r.data()));
    const int bs = 5;
    cv::Ptr<cv::StereoSGBM> sgbm =
        cv::StereoSGBM::create(0, (D + 15) / 16 * 16, bs, 8 * bs * bs, 32 * bs * bs, 1, 0, 10, 100,
                               2, cv::StereoSGBM::MODE_SGBM);
    cv::Mat disp;
    sgbm->compute(lm, rm, disp);
    HintMap o(l.rows(), l.cols());
    for (int y = 0; y < l.rows(); ++y) {
      const short* row = disp.ptr<short>(y);
      for (int x = 0; x < l.cols(); ++x) o.at(y, x) = row[x] > 0 ? row[x] / 16.f : 0.f;
    }
    *out = std::move(o);
  } catch (const cv::Exception& e) {
    return Status(Code::kInternal, std::string("StereoSGBM: ") + e.what());
  }
  return Status::Ok();
}
#endif

}  // namespace

using detail::label;

bool sgbm_available() { return VHX_EVAL_WITH_SGBM != 0; }

const char* stereo_run_name(StereoRun run) {
  switch (run) {
    case StereoRun::kUnguided:
      return "unguided";
    case StereoRun::kSparse:
      return "sparse-guided";
    case StereoRun::kGraph:
      return "graph-guided";
    case StereoRun::kLinear:
      return "linear-guided";
    case StereoRun::kSgbm:
      return "StereoSGBM";
  }
  return "?";
}

Status stereo_metrics(ConstHintMapView pred, ConstHintMapView gt, const Image* mask,
                      StereoMetrics* out) {
  if (pred.rows != gt.rows || pred.cols != gt.cols) {
    return Status(Code::kInvalidArgument,
                  "stereo_metrics: the prediction and the ground truth differ in size");
  }
  std::uint64_t n = 0, predicted = 0, bad2 = 0, bad3 = 0;
  double abs_sum = 0;
  for (int y = 0; y < gt.rows; ++y) {
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt.row(y)[x];
      if (!valid(g)) continue;
      if (mask != nullptr && !mask->empty() && mask->px(y, x)[0] == 0) continue;
      ++n;
      const float p = pred.row(y)[x];
      if (!valid(p)) {
        ++bad2;
        ++bad3;
        continue;
      }
      ++predicted;
      const double e = std::fabs(static_cast<double>(p) - g);
      abs_sum += e;
      bad2 += e > 2.0;
      bad3 += e > 3.0;
    }
  }
  StereoMetrics m;
  if (n > 0) {
    m.bad2 = 100.0 * bad2 / n;
    m.bad3 = 100.0 * bad3 / n;
    m.density = 100.0 * predicted / n;
  }
  m.mae = predicted > 0 ? abs_sum / predicted : 0;
  *out = m;
  return Status::Ok();
}

Status evaluate_stereo_scene(const LoadedScene& scene, const HintSource& source,
                             const StereoEvalOptions& o, StereoSceneResult* out) {
  if (scene.right.empty()) {
    return Status(Code::kInvalidArgument, scene.scene.name + ": the right image was not loaded");
  }
  StereoSceneResult r;
  r.scene = scene.scene.name;
  r.rows = scene.left.rows();
  r.cols = scene.left.cols();
  Image gl, gr;
  Status s = to_grey(scene.left.view(), &gl);
  if (s.ok()) s = to_grey(scene.right.view(), &gr);
  if (!s.ok()) return s;
  StereoOptions so = o.stereo;
  if (o.auto_disparity) {
    float dmax = 0.f;
    for (float v : scene.gt.values())
      if (valid(v)) dmax = std::max(dmax, v);
    so.max_disparity = std::min(256, std::max(16, (static_cast<int>(dmax * 1.1f) + 16) / 16 * 16));
  }
  r.max_disparity = so.max_disparity;
  // The hint maps: sparse, graph and Lin 3D, as `vhx eval` makes them.
  EvalOptions eo;
  eo.methods = {Method::kSparse, Method::kGraph, Method::kLinear};
  eo.graph = o.graph;
  eo.linear = o.linear;
  eo.backend = o.backend;
  eo.seed = o.seed;
  eo.use_image = o.use_image;
  SceneResult hints;
  s = evaluate_scene(scene, source, eo, &hints);
  if (!s.ok()) return s;
  const Image* mask = scene.mask.empty() ? nullptr : &scene.mask;
  auto match = [&](StereoRun run, const HintMap* h, double extra_ms) -> Status {
    StereoRunResult rr;
    rr.run = run;
    rr.disparity = HintMap(r.rows, r.cols);
    StereoOptions opt = so;
    if (h == nullptr) opt.guidance = StereoGuidance::kNone;
    const double t0 = now_ms();
    const ConstHintMapView hv = h != nullptr ? h->view() : ConstHintMapView{};
    Status st = stereo_match(gl.view(), gr.view(), h != nullptr ? &hv : nullptr,
                             rr.disparity.view(), opt, nullptr, o.backend);
    if (!st.ok()) return st;
    rr.ms = now_ms() - t0 + extra_ms;
    st = stereo_metrics(rr.disparity.view(), scene.gt.view(), mask, &rr.metrics);
    if (!st.ok()) return st;
    r.runs.push_back(std::move(rr));
    return Status::Ok();
  };
  s = match(StereoRun::kUnguided, nullptr, 0);
  for (const MethodResult& mr : hints.methods) {
    if (!s.ok()) break;
    if (mr.method == Method::kSparse) r.hints = mr.stats.nodes;
    const StereoRun run = mr.method == Method::kSparse  ? StereoRun::kSparse
                          : mr.method == Method::kGraph ? StereoRun::kGraph
                                                        : StereoRun::kLinear;
    s = match(run, &mr.map, mr.expand_ms);
  }
  if (!s.ok()) return s;
#if VHX_EVAL_WITH_SGBM
  if (o.sgbm) {
    StereoRunResult rr;
    rr.run = StereoRun::kSgbm;
    const double t0 = now_ms();
    s = run_sgbm(gl, gr, so.max_disparity, &rr.disparity);
    if (!s.ok()) return s;
    rr.ms = now_ms() - t0;
    s = stereo_metrics(rr.disparity.view(), scene.gt.view(), mask, &rr.metrics);
    if (!s.ok()) return s;
    r.runs.push_back(std::move(rr));
  }
#endif
  r.ok = true;
  *out = std::move(r);
  return Status::Ok();
}

Image stereo_figure(const LoadedScene& scene, const StereoSceneResult& result) {
  const ColorScale scale = common_scale({scene.gt.view()});
  std::vector<Image> panels;
  Image left = to_bgr(scene.left.view());
  label(&left, "left: " + scene.scene.name);
  panels.push_back(std::move(left));
  const StereoRunResult* graph = nullptr;
  for (const StereoRunResult& rr : result.runs) {
    if (rr.run == StereoRun::kGraph) graph = &rr;
    if (rr.run != StereoRun::kUnguided && rr.run != StereoRun::kSparse &&
        rr.run != StereoRun::kGraph)
      continue;
    Image p = colorize(rr.disparity.view(), scale, ColorizeOptions{0});
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s: bad-3 %.1f%%", stereo_run_name(rr.run), rr.metrics.bad3);
    label(&p, buf);
    panels.push_back(std::move(p));
  }
  Image gt = colorize(scene.gt.view(), scale, ColorizeOptions{0});
  label(&gt, "ground truth");
  panels.push_back(std::move(gt));
  if (graph != nullptr) {
    Image err = colorize_error(graph->disparity.view(), scene.gt.view(), 5.f);
    label(&err, "|error| of graph-guided, 0-5 px");
    panels.push_back(std::move(err));
  }
  return tile_images(panels, 3, 4);
}

std::string stereo_table(const std::vector<StereoSceneResult>& results) {
  std::vector<StereoRun> runs;
  for (const auto& r : results)
    for (const auto& rr : r.runs)
      if (std::find(runs.begin(), runs.end(), rr.run) == runs.end()) runs.push_back(rr.run);
  std::string t;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-28s %-15s %7s %7s %7s %8s %9s\n", "scene", "run", "bad-2%",
                "bad-3%", "MAE", "dense%", "ms");
  t += buf;
  struct Acc {
    double b2 = 0, b3 = 0, mae = 0, dens = 0, ms = 0;
    int n = 0;
  };
  std::vector<Acc> acc(runs.size());
  for (const auto& r : results) {
    if (!r.ok) {
      std::snprintf(buf, sizeof buf, "%-28s failed: %s\n", r.scene.c_str(), r.error.c_str());
      t += buf;
      continue;
    }
    for (const auto& rr : r.runs) {
      std::snprintf(buf, sizeof buf, "%-28s %-15s %7.2f %7.2f %7.2f %8.1f %9.1f\n", r.scene.c_str(),
                    stereo_run_name(rr.run), rr.metrics.bad2, rr.metrics.bad3, rr.metrics.mae,
                    rr.metrics.density, rr.ms);
      t += buf;
      const std::size_t k =
          static_cast<std::size_t>(std::find(runs.begin(), runs.end(), rr.run) - runs.begin());
      acc[k].b2 += rr.metrics.bad2;
      acc[k].b3 += rr.metrics.bad3;
      acc[k].mae += rr.metrics.mae;
      acc[k].dens += rr.metrics.density;
      acc[k].ms += rr.ms;
      ++acc[k].n;
    }
  }
  t += "\n";
  for (std::size_t k = 0; k < runs.size(); ++k) {
    if (acc[k].n == 0) continue;
    const double n = acc[k].n;
    std::snprintf(buf, sizeof buf, "%-28s %-15s %7.2f %7.2f %7.2f %8.1f %9.1f\n", "mean",
                  stereo_run_name(runs[k]), acc[k].b2 / n, acc[k].b3 / n, acc[k].mae / n,
                  acc[k].dens / n, acc[k].ms / n);
    t += buf;
  }
  t += "(bad-N counts a pixel without a prediction as wrong; MAE over predicted pixels)\n";
  return t;
}

std::string stereo_json(const std::vector<StereoSceneResult>& results,
                        const std::string& settings) {
  std::string scenes = "[";
  for (std::size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    std::string runs = "[";
    for (std::size_t k = 0; k < r.runs.size(); ++k) {
      const auto& rr = r.runs[k];
      runs += json::Object()
                  .str("run", stereo_run_name(rr.run))
                  .num("bad2", rr.metrics.bad2, 6)
                  .num("bad3", rr.metrics.bad3, 6)
                  .num("mae", rr.metrics.mae, 6)
                  .num("density", rr.metrics.density, 6)
                  .num("ms", rr.ms, 6)
                  .str();
      if (k + 1 < r.runs.size()) runs += ",";
    }
    runs += "]";
    scenes += json::Object()
                  .str("scene", r.scene)
                  .boolean("ok", r.ok)
                  .str("error", r.error)
                  .num("rows", static_cast<std::uint64_t>(r.rows))
                  .num("cols", static_cast<std::uint64_t>(r.cols))
                  .num("max_disparity", static_cast<std::uint64_t>(r.max_disparity))
                  .num("hints", r.hints)
                  .raw("runs", runs)
                  .str();
    if (i + 1 < results.size()) scenes += ",";
  }
  scenes += "]";
  return json::Object().raw("settings", settings).raw("scenes", scenes).str() + "\n";
}

}  // namespace eval
}  // namespace vhx
