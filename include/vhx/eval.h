// vhx evaluation layer: scenes with ground truth, simulated hints, metrics,
// and the evaluation that the paper's Table 1 reports. Needs OpenCV.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vhx/graph.h"
#include "vhx/io.h"
#include "vhx/linear.h"
#include "vhx/status.h"
#include "vhx/stereo.h"
#include "vhx/views.h"

namespace vhx {
namespace eval {

// ---- metrics -----------------------------------------------------------------------

// Pixels are evaluated where both the prediction and the ground truth are
// valid (finite and > 0) and, when a mask is given, the mask is 255
// (Middlebury's "non-occluded"). All rates are percentages.
struct Metrics {
  std::uint64_t pixels = 0;      // rows * cols
  std::uint64_t pred_valid = 0;  // valid prediction pixels
  std::uint64_t gt_valid = 0;    // valid ground-truth pixels (inside the mask)
  std::uint64_t valid = 0;       // evaluated pixels
  double mae = 0;                // mean |pred - gt| over the evaluated pixels (NaN if none)
  double bad2 = 0, bad3 = 0, bad4 = 0, bad5 = 0;  // % of evaluated pixels with error > t
  double coverage = 0;                            // % of valid ground truth that was evaluated
  double density = 0;                             // % of all pixels with a valid prediction
};

// `mask`: nullptr, or a 1-channel image of the same size.
Status compute_metrics(ConstHintMapView pred, ConstHintMapView gt, const Image* mask, Metrics* out);
std::string metrics_json(const Metrics& m);  // one JSON object, keys as in Metrics

// ---- scenes -------------------------------------------------------------------------

struct Scene {
  std::string name;         // "middlebury2003/teddy"
  std::string left, right;  // image paths
  std::string gt;           // ground-truth path
  DisparityEncoding gt_encoding;
  std::string mask;  // "" when there is none
};

// A scene list like ../shared/data/scenes.tsv: tab-separated
// scene, left, right, gt, gt_encoding, nonocc_mask ('-' for none), paths
// relative to the list's folder; '#' starts a comment line.
Status read_scene_list(const std::string& path, std::vector<Scene>* scenes);
// The same from the list's text: paths are relative to `base_dir`; `name`
// (the file) is used in errors.
Status parse_scene_list(const std::string& text, const std::string& base_dir,
                        const std::string& name, std::vector<Scene>* scenes);
// KITTI 2015 training layout: image_2/, image_3/, disp_occ_0/ (one scene per
// image in disp_occ_0).
Status find_kitti_scenes(const std::string& dir, std::vector<Scene>* scenes);
// Middlebury 2014 / MiddEval3 layout: <scene>/im0.png, im1.png,
// disp0GT.pfm, mask0nocc.png (optional).
Status find_middlebury_scenes(const std::string& dir, std::vector<Scene>* scenes);

struct LoadedScene {
  Scene scene;
  Image left;   // 8-bit grey, BGR or BGRA
  Image right;  // as the left image; loaded only when asked for (load_scene(..., true))
  HintMap gt;   // disparity; invalid pixels 0 or non-finite
  Image mask;   // empty, or 1 channel (channel 0 of the file)
};
Status load_scene(const Scene& scene, LoadedScene* out, bool with_right = false);

// ---- hints --------------------------------------------------------------------------

// A source of sparse hints for a scene. Deterministic for a given seed.
class HintSource {
 public:
  virtual ~HintSource() = default;
  virtual std::string name() const = 0;
  virtual Status make(const LoadedScene& scene, std::uint64_t seed, HintMap* hints) const = 0;
};

// Disparity noise of simulated hints: Gaussian with `sigma` pixels, and a
// fraction `outliers` of hints whose error is uniform in +-[3, 20] pixels.
// The defaults give hints with a mean absolute error of about 1.6 px
// (0.95 * 0.80 * 1.4 + 0.05 * 11.5), like the VIO hints of the paper (1.43 to
// 2.06 px away from KITTI); tests/test_eval.cpp checks it on the data set.
struct NoiseModel {
  float sigma = 1.4f;
  float outliers = 0.05f;
};

struct KeypointOptions {
  int count = 500;            // at most this many hints
  double quality = 0.01;      // cv::goodFeaturesToTrack quality level
  double min_distance = 3.0;  // pixels between corners (real detectors cluster on texture)
  NoiseModel noise;
};
// Shi-Tomasi corners (cv::goodFeaturesToTrack) on the left image, strongest
// first; the first `count` on valid ground truth become hints (the ground
// truth read there, plus noise).
std::unique_ptr<HintSource> keypoint_hints(const KeypointOptions& options);

struct LidarOptions {
  double density = 0.05;  // fraction of all pixels
  NoiseModel noise{0.f, 0.f};
};
// A uniform random sample of the valid ground truth, `density` of all pixels
// (or all valid pixels if there are fewer), optionally with noise.
std::unique_ptr<HintSource> lidar_hints(const LidarOptions& options);

// Hint maps read from files: <dir>/<scene>.{npy,pfm,png,csv} (the scene name's
// '/' may also be written '_').
std::unique_ptr<HintSource> file_hints(const std::string& dir);

// The file a scene's hints are written to / read from: <dir>/<scene>.npy.
std::string hint_file_for(const std::string& dir, const std::string& scene, const std::string& ext);

// ---- a synthetic scene with exact ground truth --------------------------------------

// Textured slanted planes with occluding objects, rendered into both views so
// that the ground-truth disparity is exact. Deterministic for a seed.
struct SyntheticScene {
  Image left, right;  // BGR
  HintMap gt;         // disparity of the left view, every pixel valid
};
SyntheticScene make_synthetic_scene(int rows = 375, int cols = 450, std::uint32_t seed = 1);

// ---- evaluation --------------------------------------------------------------------

enum class Method { kSparse, kGraph, kLinear };
const char* method_name(Method m);
Status parse_methods(const std::string& text, std::vector<Method>* out);  // "sparse,graph,linear"

struct EvalOptions {
  std::vector<Method> methods{Method::kSparse, Method::kGraph, Method::kLinear};
  GraphOptions graph;
  LinearOptions linear;
  Backend backend = Backend::kCpu;
  std::uint64_t seed = 1;
  bool use_image = true;  // colour gate from the left image
};

struct MethodResult {
  Method method;
  Metrics metrics;
  ExpandStats stats;
  double expand_ms = 0;  // time in the expansion call (0 for sparse)
  HintMap map;           // the hints (sparse) or the expanded map
};

struct SceneResult {
  std::string scene;
  int rows = 0, cols = 0;
  bool ok = false;
  std::string error;  // why the scene failed, when !ok
  std::vector<MethodResult> methods;
};

// Evaluates one loaded scene: hints from `source`, each method, metrics
// against the ground truth inside the scene's mask (if any).
Status evaluate_scene(const LoadedScene& scene, const HintSource& source,
                      const EvalOptions& options, SceneResult* out);

// The figure of one scene: left | sparse hints | graph | linear | ground
// truth | error map of the graph expansion, one colour scale, labelled.
Image scene_figure(const LoadedScene& scene, const SceneResult& result);

// Means over the scenes that succeeded, per method (metrics averaged per
// scene, as the paper's Table 1 averages per image).
struct MethodSummary {
  Method method;
  int scenes = 0;
  double hints = 0;  // mean valid pixels
  double density = 0, mae = 0, bad2 = 0, bad3 = 0, bad4 = 0, bad5 = 0, coverage = 0;
  double expand_ms = 0;
};
std::vector<MethodSummary> summarize(const std::vector<SceneResult>& results,
                                     const std::vector<Method>& methods);

std::string results_json(const std::vector<SceneResult>& results,
                         const std::vector<MethodSummary>& summary, const std::string& settings);
std::string results_csv(const std::vector<SceneResult>& results);
std::string results_table(const std::vector<SceneResult>& results,
                          const std::vector<MethodSummary>& summary);

// ---- guided stereo matching on the scenes ---------------------------------------------

// What drives the matcher: nothing (unguided), the sparse hints, their graph
// or Lin 3D expansion, and OpenCV's StereoSGBM on the same pair as a peer.
enum class StereoRun { kUnguided, kSparse, kGraph, kLinear, kSgbm };
const char* stereo_run_name(StereoRun run);

struct StereoEvalOptions {
  StereoEvalOptions() { stereo.guidance = StereoGuidance::kGsm; }
  // Guidance mode (default gsm) and matcher settings; max_disparity: below.
  StereoOptions stereo;
  // D = the scene's largest ground truth + 10%, rounded up to 16, at most 256.
  bool auto_disparity = true;
  GraphOptions graph;
  LinearOptions linear;
  Backend backend = Backend::kCpu;
  std::uint64_t seed = 1;
  bool use_image = true;
  bool sgbm = true;  // add the StereoSGBM row (when this build has OpenCV's calib3d)
};

// bad-N: the fraction (percent) of ground-truth pixels (inside the mask)
// whose prediction is missing or more than N px off: a pixel without a
// prediction counts as wrong. MAE over the predicted ones; density = predicted
// / ground-truth pixels (percent).
struct StereoMetrics {
  double bad2 = 0, bad3 = 0, mae = 0, density = 0;
};
Status stereo_metrics(ConstHintMapView pred, ConstHintMapView gt, const Image* mask,
                      StereoMetrics* out);

struct StereoRunResult {
  StereoRun run;
  StereoMetrics metrics;
  double ms = 0;  // matching (and, for graph / Lin 3D, expansion) time
  HintMap disparity;
};

struct StereoSceneResult {
  std::string scene;
  int rows = 0, cols = 0, max_disparity = 0;
  std::uint64_t hints = 0;
  bool ok = false;
  std::string error;
  std::vector<StereoRunResult> runs;
};

// Needs the scene's right image (load_scene(..., true)).
Status evaluate_stereo_scene(const LoadedScene& scene, const HintSource& source,
                             const StereoEvalOptions& options, StereoSceneResult* out);
// left | unguided | sparse-guided | graph-guided | ground truth | error of
// graph-guided, one colour scale, labelled.
Image stereo_figure(const LoadedScene& scene, const StereoSceneResult& result);
// Per scene and mean, bad-2 / bad-3 / MAE / density / ms for each run.
std::string stereo_table(const std::vector<StereoSceneResult>& results);
std::string stereo_json(const std::vector<StereoSceneResult>& results, const std::string& settings);
bool sgbm_available();

}  // namespace eval
}  // namespace vhx
