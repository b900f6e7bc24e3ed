// vhx eval: hints, density and error before and after each expansion, on a
// scene list or a KITTI / Middlebury folder (the paper's Table 1).
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "apps/vhx/eval_options.h"
#include "io/json.h"
#include "vhx/config.h"
#include "vhx/io.h"

namespace vhx_cli {

using vhx::Status;

std::string flat_name(const std::string& scene) {
  std::string f = scene;
  std::replace(f.begin(), f.end(), '/', '_');
  return f;
}

void declare_scene_options(Args& a) {
  a.option("scenes", "LIST", "a scene list (tab-separated, like ../shared/data/scenes.tsv)");
  a.option("kitti", "DIR", "a KITTI 2015 training folder (image_2/, disp_occ_0/)");
  a.option("middlebury", "DIR",
           "a Middlebury 2014 / MiddEval3 folder (<scene>/im0.png, disp0GT.pfm)");
}

Status read_scenes(const Args& a, std::vector<vhx::eval::Scene>* scenes) {
  const int given = a.has("scenes") + a.has("kitti") + a.has("middlebury");
  if (given != 1) {
    return Status(vhx::Code::kInvalidArgument,
                  "give exactly one of --scenes, --kitti and --middlebury");
  }
  if (a.has("scenes")) return vhx::eval::read_scene_list(a.get("scenes"), scenes);
  if (a.has("kitti")) return vhx::eval::find_kitti_scenes(a.get("kitti"), scenes);
  return vhx::eval::find_middlebury_scenes(a.get("middlebury"), scenes);
}

void declare_hint_options(Args& a, bool allow_file) {
  a.option("hints", allow_file ? "keypoints|lidar|file" : "keypoints|lidar",
           "where the hints come from (default keypoints)");
  a.option("count", "N", "keypoints: at most N corners (default 500)");
  a.option("density", "P", "lidar: fraction of all pixels, e.g. 0.05 or 5% (default 5%)");
  a.option("noise", "SIGMA", "Gaussian hint noise, px (default keypoints 1.4, lidar 0)");
  a.option("outliers", "F",
           "fraction of outliers with 3-20 px error (default keypoints 0.05, lidar 0)");
  if (allow_file) a.option("hints-dir", "DIR", "file: <DIR>/<scene>.{npy,pfm,png,csv}");
}

Status make_hint_source(const Args& a, std::unique_ptr<vhx::eval::HintSource>* source,
                        std::string* description) {
  const std::string kind = a.get("hints", "keypoints");
  if (a.has("density") && kind != "lidar") {
    return Status(vhx::Code::kInvalidArgument,
                  "--density is for --hints lidar (the hints are " + kind + ")");
  }
  if (a.has("count") && kind != "keypoints") {
    return Status(vhx::Code::kInvalidArgument,
                  "--count is for --hints keypoints (the hints are " + kind + ")");
  }
  if (kind == "file" && (a.has("noise") || a.has("outliers"))) {
    return Status(vhx::Code::kInvalidArgument,
                  "--noise and --outliers simulate hints; --hints file reads them");
  }
  char buf[256];
  if (kind == "keypoints") {
    vhx::eval::KeypointOptions o;
    long long count = 0;
    Status s = a.get_int("count", o.count, 1, 10000000, &count);
    if (s.ok()) s = a.get_float("noise", o.noise.sigma, &o.noise.sigma);
    if (s.ok()) s = a.get_float("outliers", o.noise.outliers, &o.noise.outliers);
    if (!s.ok()) return s;
    o.count = static_cast<int>(count);
    *source = vhx::eval::keypoint_hints(o);
    std::snprintf(buf, sizeof buf,
                  "keypoints: up to %d corners, noise sigma %.3g px, %.3g%% outliers", o.count,
                  o.noise.sigma, 100.0 * o.noise.outliers);
  } else if (kind == "lidar") {
    vhx::eval::LidarOptions o;
    Status s = a.get_fraction("density", o.density, &o.density);
    if (s.ok()) s = a.get_float("noise", o.noise.sigma, &o.noise.sigma);
    if (s.ok()) s = a.get_float("outliers", o.noise.outliers, &o.noise.outliers);
    if (!s.ok()) return s;
    if (o.density <= 0.0) return Status(vhx::Code::kInvalidArgument, "--density must be > 0");
    *source = vhx::eval::lidar_hints(o);
    std::snprintf(buf, sizeof buf,
                  "lidar: %.3g%% of the pixels, noise sigma %.3g px, %.3g%% outliers",
                  100.0 * o.density, o.noise.sigma, 100.0 * o.noise.outliers);
  } else if (kind == "file" && a.has("hints-dir")) {
    *source = vhx::eval::file_hints(a.get("hints-dir"));
    std::snprintf(buf, sizeof buf, "file: hint maps from %s", a.get("hints-dir").c_str());
  } else if (kind == "file") {
    return Status(vhx::Code::kInvalidArgument, "--hints file needs --hints-dir DIR");
  } else {
    return Status(vhx::Code::kInvalidArgument,
                  "--hints: '" + kind + "' is not a hint source (use keypoints, lidar or file)");
  }
  if (description != nullptr) *description = buf;
  return Status::Ok();
}

// Every scene in turn, with a progress line on a terminal: load it (with the
// right image when asked), `evaluate(scene, &result)`; a failure is reported
// on one line and kept as that scene's failed result; `done(scene, result)`
// runs on the ones that succeeded (figures, outputs). Returns the failures.
template <class Result, class Evaluate, class Done>
int for_each_scene(const std::vector<vhx::eval::Scene>& scenes, bool with_right,
                   std::vector<std::string>* inputs, std::vector<Result>* results,
                   Evaluate evaluate, Done done) {
  const bool tty = ::isatty(2) != 0;
  int failed = 0;
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    const vhx::eval::Scene& sc = scenes[k];
    if (tty) {
      std::fprintf(stderr, "\r\033[K[%zu/%zu] %s ...", k + 1, scenes.size(), sc.name.c_str());
      std::fflush(stderr);
    }
    inputs->insert(inputs->end(), {sc.left, sc.right, sc.gt, sc.mask});
    vhx::eval::LoadedScene ls;
    Result r;
    Status s = vhx::eval::load_scene(sc, &ls, with_right);
    if (s.ok()) s = evaluate(ls, &r);
    if (!s.ok()) {
      r = Result{};
      r.scene = sc.name;
      r.ok = false;
      r.error = s.message();
      ++failed;
      if (tty) std::fprintf(stderr, "\r\033[K");
      std::fprintf(stderr, "vhx eval: scene %s failed: %s\n", sc.name.c_str(), s.message().c_str());
    } else {
      done(ls, &r);
    }
    results->push_back(std::move(r));
  }
  if (tty) std::fprintf(stderr, "\r\033[K");
  return failed;
}

// vhx eval --stereo: the downstream table.
int eval_stereo(const Args& a) {
  std::vector<vhx::eval::Scene> scenes;
  Status s = read_scenes(a, &scenes);
  if (!s.ok())
    return fail("eval", s.message(), s.code() == vhx::Code::kInvalidArgument ? kExitUsage : 1);
  std::unique_ptr<vhx::eval::HintSource> source;
  std::string hint_desc;
  s = make_hint_source(a, &source, &hint_desc);
  if (!s.ok()) return fail("eval", s.message(), kExitUsage);
  vhx::eval::StereoEvalOptions so;
  s = read_expansion_options(a, &so.graph, &so.linear);
  if (s.ok()) s = a.get_backend(&so.backend);
  long long seed = 1, paths = 8, d = 0;
  if (s.ok()) s = a.get_int("seed", 1, 0, 0x7fffffffffffffffll, &seed);
  if (s.ok()) s = a.get_int("paths", 8, 4, 8, &paths);
  if (s.ok() && paths != 4 && paths != 8)
    s = Status(vhx::Code::kInvalidArgument, "--paths: must be 4 or 8");
  if (s.ok()) s = a.get_int("max-disparity", 0, 0, 256, &d);
  long long gk = so.stereo.gsm_k;
  if (s.ok()) s = a.get_int("gsm-k", so.stereo.gsm_k, 0, 128, &gk);
  so.stereo.gsm_k = static_cast<int>(gk);
  if (s.ok()) s = a.get_float("gsm-c", so.stereo.gsm_c, &so.stereo.gsm_c);
  if (s.ok()) s = a.get_float("delta", so.stereo.range_delta, &so.stereo.range_delta);
  const std::string guidance = a.get("guidance", "gsm");
  if (s.ok() && guidance != "gsm" && guidance != "range")
    s = Status(vhx::Code::kInvalidArgument, "--guidance: '" + guidance + "' is not gsm or range");
  if (!s.ok()) return fail("eval", s.message(), kExitUsage);
  so.seed = static_cast<std::uint64_t>(seed);
  so.use_image = !a.has("no-image");
  so.stereo.paths = static_cast<int>(paths);
  so.stereo.guidance = guidance == "gsm" ? vhx::StereoGuidance::kGsm : vhx::StereoGuidance::kRange;
  if (d > 0) {
    so.auto_disparity = false;
    so.stereo.max_disparity = static_cast<int>(d);
  }
  const std::string out_dir = a.get("out");
  std::vector<vhx::eval::StereoSceneResult> results;
  vhx::OutputSet outputs;
  std::vector<std::string> inputs;
  const int failed = for_each_scene(
      scenes, true, &inputs, &results,
      [&](const vhx::eval::LoadedScene& ls, vhx::eval::StereoSceneResult* r) {
        return vhx::eval::evaluate_stereo_scene(ls, *source, so, r);
      },
      [&](const vhx::eval::LoadedScene& ls, vhx::eval::StereoSceneResult* r) {
        std::string bytes;
        if (!out_dir.empty() &&
            vhx::encode_image(vhx::eval::stereo_figure(ls, *r), ".png", &bytes).ok()) {
          outputs.stage(out_dir + "/figures/stereo-" + flat_name(ls.scene.name) + ".png",
                        std::move(bytes));
        }
        for (auto& rr : r->runs) rr.disparity = vhx::HintMap();  // keep the metrics only
      });
  const std::string settings = vhx::json::Object()
                                   .str("hints", hint_desc)
                                   .num("seed", static_cast<std::uint64_t>(seed))
                                   .num("paths", static_cast<std::uint64_t>(paths))
                                   .str("guidance", guidance)
                                   .num("gsm_k", static_cast<std::uint64_t>(so.stereo.gsm_k))
                                   .num("gsm_c", so.stereo.gsm_c, 6)
                                   .num("range_delta", so.stereo.range_delta, 6)
                                   .num("radius", so.graph.radius, 9)
                                   .str("backend", vhx::backend_name(so.backend))
                                   .boolean("stereo_sgbm", vhx::eval::sgbm_available())
                                   .str("vhx", VHX_VERSION_STRING)
                                   .str();
  const std::string table = vhx::eval::stereo_table(results);
  const std::string json = vhx::eval::stereo_json(results, settings);
  if (a.has("json")) {
    std::printf("%s", json.c_str());
  } else {
    std::printf("hints: %s; guidance %s, %lld paths\n\n%s", hint_desc.c_str(), guidance.c_str(),
                paths, table.c_str());
  }
  if (!out_dir.empty()) {
    outputs.stage(out_dir + "/stereo.json", json);
    outputs.stage(out_dir + "/stereo_table.txt", "hints: " + hint_desc + "; guidance " + guidance +
                                                     ", " + std::to_string(paths) + " paths\n\n" +
                                                     table);
    std::error_code ec;
    for (const char* sub : {"", "/figures"}) std::filesystem::create_directories(out_dir + sub, ec);
    if (ec) return fail("eval", out_dir + ": cannot create the folder: " + ec.message());
    s = outputs.check_against(inputs);
    if (s.ok()) s = outputs.commit();
    if (!s.ok()) return fail("eval", s);
  }
  if (failed > 0) {
    std::fprintf(stderr, "vhx eval: %d of %zu scene(s) failed\n", failed, scenes.size());
    return 1;
  }
  return 0;
}

int cmd_eval(int argc, char** argv) {
  Args a("eval", "(--scenes LIST | --kitti DIR | --middlebury DIR) [options]");
  declare_scene_options(a);
  declare_hint_options(a, true);
  a.option("seed", "S", "seed of the hint simulation (default 1)");
  a.option("methods", "M1,M2,..", "of sparse, graph, linear (default all three)");
  declare_expansion_options(a);
  a.flag("no-image", "graph: no colour gate (by default the left image gates edges)");
  a.option("backend", "cpu|cuda", "where the expansions run (default cpu)");
  a.option("out", "DIR", "write results.json, results.csv, table.txt, figures/ and hints/ here");
  a.flag("json", "print the results as JSON instead of a table");
  a.flag("stereo",
         "guided stereo matching instead: unguided, sparse-, graph- and Lin-3D-guided "
         "vhx SGM and OpenCV's StereoSGBM on each pair");
  a.option("guidance", "gsm|range", "stereo: how hints steer the costs (default gsm)");
  a.option("paths", "4|8", "stereo: SGM paths (default 8)");
  a.option("max-disparity", "D", "stereo: D (default: from each scene's ground truth)");
  a.option("gsm-k", "K", "stereo, gsm: how far costs away from a hint rise, 0..128");
  a.option("gsm-c", "C", "stereo, gsm: width of the Gaussian, px");
  a.option("delta", "PX", "stereo, range: half-width of the range around a hint, px");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("eval", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  if (a.has("stereo")) return eval_stereo(a);
  std::vector<vhx::eval::Scene> scenes;
  s = read_scenes(a, &scenes);
  if (!s.ok())
    return fail("eval", s.message(), s.code() == vhx::Code::kInvalidArgument ? kExitUsage : 1);
  std::unique_ptr<vhx::eval::HintSource> source;
  std::string hint_desc;
  s = make_hint_source(a, &source, &hint_desc);
  if (!s.ok()) return fail("eval", s.message(), kExitUsage);
  vhx::eval::EvalOptions eo;
  s = vhx::eval::parse_methods(a.get("methods", "sparse,graph,linear"), &eo.methods);
  if (s.ok()) s = read_expansion_options(a, &eo.graph, &eo.linear);
  if (s.ok()) s = a.get_backend(&eo.backend);
  long long seed = 1;
  if (s.ok()) s = a.get_int("seed", 1, 0, 0x7fffffffffffffffll, &seed);
  if (!s.ok()) return fail("eval", s.message(), kExitUsage);
  eo.seed = static_cast<std::uint64_t>(seed);
  eo.use_image = !a.has("no-image");
  const std::string out_dir = a.get("out");

  std::vector<vhx::eval::SceneResult> results;
  vhx::OutputSet outputs;
  std::vector<std::string> inputs;
  const int failed = for_each_scene(
      scenes, false, &inputs, &results,
      [&](const vhx::eval::LoadedScene& ls, vhx::eval::SceneResult* r) {
        return vhx::eval::evaluate_scene(ls, *source, eo, r);
      },
      [&](const vhx::eval::LoadedScene& ls, vhx::eval::SceneResult* r) {
        if (!out_dir.empty()) {
          std::string bytes;
          if (vhx::encode_image(vhx::eval::scene_figure(ls, *r), ".png", &bytes).ok())
            outputs.stage(out_dir + "/figures/" + flat_name(ls.scene.name) + ".png",
                          std::move(bytes));
          for (const auto& mr : r->methods) {
            if (mr.method != vhx::eval::Method::kSparse) continue;
            if (vhx::encode_hints(mr.map.view(), vhx::HintFormat::kNpy, &bytes).ok())
              outputs.stage(out_dir + "/hints/" + flat_name(ls.scene.name) + ".npy",
                            std::move(bytes));
          }
        }
        // The maps are not needed any more; keep the metrics only.
        for (auto& mr : r->methods) mr.map = vhx::HintMap();
      });
  const auto summary = vhx::eval::summarize(results, eo.methods);
  const std::string settings =
      vhx::json::Object()
          .str("hints", hint_desc)
          .num("seed", static_cast<std::uint64_t>(seed))
          .num("radius", eo.graph.radius, 9)
          .num("tau", eo.graph.tau, 9)
          .boolean("colour_gate", eo.use_image && eo.graph.tau > 0.f)
          .str("order", eo.graph.order == vhx::EdgeOrder::kLength3d ? "3d" : "2d")
          .str("tiles", a.get("tiles", "8,16"))
          .boolean("extrapolate", eo.linear.extrapolate)
          .boolean("border_tiles", eo.linear.border_tiles)
          .str("backend", vhx::backend_name(eo.backend))
          .str("vhx", VHX_VERSION_STRING)
          .str();
  const std::string json = vhx::eval::results_json(results, summary, settings);
  const std::string table = vhx::eval::results_table(results, summary);
  if (a.has("json")) {
    std::printf("%s", json.c_str());
  } else {
    std::printf("hints: %s\n\n%s", hint_desc.c_str(), table.c_str());
  }
  if (!out_dir.empty()) {
    outputs.stage(out_dir + "/results.json", json);
    outputs.stage(out_dir + "/results.csv", vhx::eval::results_csv(results));
    outputs.stage(out_dir + "/table.txt", "hints: " + hint_desc + "\n\n" + table);
    std::error_code ec;
    for (const char* sub : {"", "/figures", "/hints"})
      std::filesystem::create_directories(out_dir + sub, ec);
    if (ec) return fail("eval", out_dir + ": cannot create the folder: " + ec.message());
    s = outputs.check_against(inputs);
    if (s.ok()) s = outputs.commit();
    if (!s.ok()) return fail("eval", s);
    if (!a.has("json"))
      std::printf("\nwritten: %s/{results.json,results.csv,table.txt,figures/,hints/}\n",
                  out_dir.c_str());
  }
  if (failed > 0) {
    std::fprintf(stderr, "vhx eval: %d of %zu scene(s) failed\n", failed, scenes.size());
    return 1;
  }
  return 0;
}

}  // namespace vhx_cli
