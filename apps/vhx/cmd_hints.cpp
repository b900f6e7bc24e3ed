// vhx hints: simulated hints for scenes, written as files (for `vhx expand`,
// `vhx eval --hints file`, and the benchmarks on machines without OpenCV).
#include <cstdio>
#include <filesystem>

#include "apps/vhx/eval_options.h"
#include "vhx/io.h"
#include "vhx/viz.h"

namespace vhx_cli {

using vhx::Status;

int cmd_hints(int argc, char** argv) {
  Args a("hints", "(--scenes LIST | --kitti DIR | --middlebury DIR) --out DIR [options]");
  declare_scene_options(a);
  declare_hint_options(a, false);
  a.option("seed", "S", "seed of the simulation (default 1; same seed, same hints as vhx eval)");
  a.option("out", "DIR", "write <DIR>/<scene>.<format> per scene");
  a.option("format", "npy|pfm|png|csv", "hint file format (default npy)");
  a.flag("with-images",
         "also write each scene's left and right images as <DIR>/<scene>.{left,right}.ppm");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("hints", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  if (!a.has("out")) return fail("hints", "--out DIR is required", kExitUsage);
  std::vector<vhx::eval::Scene> scenes;
  s = read_scenes(a, &scenes);
  if (!s.ok())
    return fail("hints", s.message(), s.code() == vhx::Code::kInvalidArgument ? kExitUsage : 1);
  std::unique_ptr<vhx::eval::HintSource> source;
  std::string desc;
  s = make_hint_source(a, &source, &desc);
  long long seed = 1;
  if (s.ok()) s = a.get_int("seed", 1, 0, 0x7fffffffffffffffll, &seed);
  if (!s.ok()) return fail("hints", s.message(), kExitUsage);
  const std::string fmt = a.get("format", "npy");
  const vhx::HintFormat format = vhx::format_from_path("x." + fmt);
  if (format == vhx::HintFormat::kAuto) {
    return fail("hints", "--format: '" + fmt + "' is not a hint format (npy, pfm, png, csv)",
                kExitUsage);
  }
  // The same per-scene seed as vhx eval, so that both give the same hints.
  vhx::eval::EvalOptions eo;
  eo.seed = static_cast<std::uint64_t>(seed);
  eo.methods = {vhx::eval::Method::kSparse};
  const std::string dir = a.get("out");
  vhx::OutputSet out;
  std::vector<std::string> inputs;
  int failed = 0;
  for (const auto& sc : scenes) {
    inputs.insert(inputs.end(), {sc.left, sc.gt, sc.mask});
    vhx::eval::LoadedScene ls;
    vhx::eval::SceneResult r;
    s = vhx::eval::load_scene(sc, &ls);
    if (s.ok()) s = vhx::eval::evaluate_scene(ls, *source, eo, &r);
    std::string bytes;
    if (s.ok()) s = vhx::encode_hints(r.methods[0].map.view(), format, &bytes);
    if (!s.ok()) {
      std::fprintf(stderr, "vhx hints: scene %s failed: %s\n", sc.name.c_str(),
                   s.message().c_str());
      ++failed;
      continue;
    }
    const std::string path = dir + "/" + sc.name + "." + fmt;
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
    out.stage(path, std::move(bytes));
    if (a.has("with-images")) {
      const vhx::Image bgr = ls.left.channels() == 4 ? vhx::to_bgr(ls.left.view()) : ls.left;
      s = vhx::encode_image(bgr, ".ppm", &bytes);
      if (!s.ok()) return fail("hints", s);
      out.stage(dir + "/" + sc.name + ".left.ppm", std::move(bytes));
      vhx::Image right;
      s = vhx::read_image(sc.right, &right);
      if (!s.ok()) return fail("hints", s);
      s = vhx::encode_image(right.channels() == 4 ? vhx::to_bgr(right.view()) : right, ".ppm",
                            &bytes);
      if (!s.ok()) return fail("hints", s);
      out.stage(dir + "/" + sc.name + ".right.ppm", std::move(bytes));
    }
    std::printf("%-30s %8llu hints -> %s\n", sc.name.c_str(),
                static_cast<unsigned long long>(r.methods[0].metrics.pred_valid), path.c_str());
  }
  s = out.check_against(inputs);
  if (s.ok()) s = out.commit();
  if (!s.ok()) return fail("hints", s);
  std::printf("%s\n", desc.c_str());
  return failed ? 1 : 0;
}

}  // namespace vhx_cli
