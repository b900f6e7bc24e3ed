// vhx demo: a synthetic stereo scene with exact ground truth, hints at its
// corners as a VIO front end would take them, both expansions, guided stereo
// matching, tables and pictures. Needs no file.
#include <cstdio>
#include <filesystem>

#include "apps/vhx/eval_options.h"
#include "vhx/eval.h"
#include "vhx/io.h"
#include "vhx/viz.h"

namespace vhx_cli {

using vhx::Status;

int cmd_demo(int argc, char** argv) {
  Args a("demo", "[--out DIR] [options]");
  a.option("out", "DIR", "where the pictures and maps go (default vhx-demo)");
  a.option("backend", "cpu|cuda", "where the expansions run (default cpu)");
  a.option("count", "N", "corners to take as hints (default 600)");
  a.option("noise", "SIGMA", "Gaussian hint noise in pixels (default 1.4)");
  a.option("outliers", "F", "fraction of outlier hints, error 3-20 px (default 0.05)");
  a.option("seed", "S", "the scene's and the noise's seed (default 1)");
  a.option("radius", "R", "graph expansion radius (default 8)");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("demo", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  vhx::eval::EvalOptions eo;
  s = a.get_backend(&eo.backend);
  long long count = 0, seed = 0;
  if (s.ok()) s = a.get_int("count", 600, 1, 1000000, &count);
  if (s.ok()) s = a.get_int("seed", 1, 0, 0xffffffffll, &seed);
  vhx::eval::KeypointOptions ko;
  ko.count = static_cast<int>(count);
  if (s.ok()) s = a.get_float("noise", ko.noise.sigma, &ko.noise.sigma);
  if (s.ok()) s = a.get_float("outliers", ko.noise.outliers, &ko.noise.outliers);
  if (s.ok()) s = a.get_float("radius", eo.graph.radius, &eo.graph.radius);
  if (!s.ok()) return fail("demo", s.message(), kExitUsage);
  eo.seed = static_cast<std::uint64_t>(seed);
  const std::string dir = a.get("out", "vhx-demo");

  const int rows = 375, cols = 450;
  vhx::eval::SyntheticScene scene =
      vhx::eval::make_synthetic_scene(rows, cols, static_cast<std::uint32_t>(seed));
  vhx::eval::LoadedScene ls;
  ls.scene.name = "synthetic";
  ls.left = scene.left;
  ls.gt = scene.gt;
  vhx::eval::SceneResult res;
  s = vhx::eval::evaluate_scene(ls, *vhx::eval::keypoint_hints(ko), eo, &res);
  if (!s.ok()) return fail("demo", s);

  std::printf(
      "vhx demo: a synthetic %dx%d stereo scene (slanted planes, occluders; exact ground truth)\n",
      cols, rows);
  std::printf(
      "hints: up to %d Shi-Tomasi corners of the left image, noise sigma %.2g px + %.0f%% "
      "outliers\n\n",
      ko.count, ko.noise.sigma, 100.0 * ko.noise.outliers);
  std::printf("%-8s %8s %9s %9s %8s %10s\n", "method", "hints", "density", "MAE (px)", "bad-3",
              "time");
  for (const auto& mr : res.methods) {
    char t[32] = "";
    if (mr.method != vhx::eval::Method::kSparse)
      std::snprintf(t, sizeof t, "%.2f ms", mr.expand_ms);
    std::printf("%-8s %8llu %8.2f%% %9.3f %7.1f%% %10s\n", vhx::eval::method_name(mr.method),
                static_cast<unsigned long long>(mr.metrics.pred_valid), mr.metrics.density,
                mr.metrics.mae, mr.metrics.bad3, t);
  }

  // Guided stereo on the same pair: unguided, and steered by the sparse,
  // graph- and Lin-3D-expanded hints.
  ls.right = scene.right;
  vhx::eval::StereoEvalOptions so;
  so.graph = eo.graph;
  so.backend = eo.backend;
  so.seed = eo.seed;
  vhx::eval::StereoSceneResult sr;
  s = vhx::eval::evaluate_stereo_scene(ls, *vhx::eval::keypoint_hints(ko), so, &sr);
  if (!s.ok()) return fail("demo", s);
  std::printf("\nguided stereo matching (vhx SGM, D = %d, 8 paths, GSM guidance):\n",
              sr.max_disparity);
  std::printf("%-14s %8s %8s %9s %9s\n", "run", "bad-2", "bad-3", "MAE (px)", "matched");
  for (const auto& rr : sr.runs) {
    std::printf("%-14s %7.1f%% %7.1f%% %9.3f %8.1f%%\n", vhx::eval::stereo_run_name(rr.run),
                rr.metrics.bad2, rr.metrics.bad3, rr.metrics.mae, rr.metrics.density);
  }

  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return fail("demo", dir + ": cannot create the folder: " + ec.message());
  vhx::OutputSet out;
  std::string bytes;
  auto stage_image = [&](const std::string& name, const vhx::Image& img) {
    Status st = vhx::encode_image(img, ".png", &bytes);
    if (st.ok()) out.stage(dir + "/" + name, bytes);
    return st;
  };
  auto stage_map = [&](const std::string& name, const vhx::HintMap& m) {
    Status st = vhx::encode_hints(m.view(), vhx::HintFormat::kPfm, &bytes);
    if (st.ok()) out.stage(dir + "/" + name, bytes);
    return st;
  };
  const vhx::ColorScale sc = vhx::common_scale({ls.gt.view()});
  s = stage_image("demo.png", vhx::eval::scene_figure(ls, res));
  if (s.ok()) s = stage_image("stereo.png", vhx::eval::stereo_figure(ls, sr));
  for (const auto& rr : sr.runs) {
    if (s.ok() && rr.run != vhx::eval::StereoRun::kSgbm)
      s = stage_map(std::string("disparity-") + vhx::eval::stereo_run_name(rr.run) + ".pfm",
                    rr.disparity);
  }
  if (s.ok()) s = stage_image("left.png", scene.left);
  if (s.ok()) s = stage_image("right.png", scene.right);
  if (s.ok()) s = stage_image("gt.png", vhx::colorize(ls.gt.view(), sc));
  if (s.ok()) s = stage_map("gt.pfm", ls.gt);
  for (const auto& mr : res.methods) {
    const std::string n = vhx::eval::method_name(mr.method);
    vhx::ColorizeOptions co;
    if (mr.method != vhx::eval::Method::kSparse) co.point_radius = 0;
    if (s.ok()) s = stage_image(n + ".png", vhx::colorize(mr.map.view(), sc, co));
    if (s.ok())
      s = stage_map((mr.method == vhx::eval::Method::kSparse ? "hints" : n) + ".pfm", mr.map);
  }
  if (!s.ok()) return fail("demo", s);
  s = out.commit();
  if (!s.ok()) return fail("demo", s);
  std::printf("\npictures: %s/demo.png (left | hints | graph | linear | ground truth | error)\n",
              dir.c_str());
  std::printf(
      "          %s/stereo.png (left | unguided | sparse- | graph-guided | ground truth | "
      "error)\n",
      dir.c_str());
  std::printf(
      "maps:     %s/{hints,graph,linear,gt}.pfm; try: vhx expand --hints %s/hints.pfm --image "
      "%s/left.png --out x.pfm\n",
      dir.c_str(), dir.c_str(), dir.c_str());
  return 0;
}

}  // namespace vhx_cli
