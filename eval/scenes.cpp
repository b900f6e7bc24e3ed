// Scenes with ground truth: scene lists (scenes.tsv), KITTI 2015 and
// Middlebury 2014 / MiddEval3 folders.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "vhx/eval.h"

namespace fs = std::filesystem;

namespace vhx {
namespace eval {

namespace {

std::string join(const std::string& dir, const std::string& rel) {
  if (rel.empty() || rel[0] == '/') return rel;
  return dir.empty() ? rel : dir + "/" + rel;
}

}  // namespace

Status read_scene_list(const std::string& path, std::vector<Scene>* scenes) {
  std::string bytes;
  Status s = read_file(path, &bytes);
  if (!s.ok()) return s;
  return parse_scene_list(bytes, fs::path(path).parent_path().string(), path, scenes);
}

Status parse_scene_list(const std::string& bytes, const std::string& dir, const std::string& path,
                        std::vector<Scene>* scenes) {
  Status s;
  std::istringstream in(bytes);
  std::string line;
  int line_no = 0;
  std::vector<Scene> out;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string item;
    while (std::getline(ss, item, '\t')) f.push_back(item);
    if (f.size() < 5 || f.size() > 6) {
      return Status(Code::kFormatError,
                    path + " line " + std::to_string(line_no) +
                        ": expected 5 or 6 tab-separated "
                        "fields (scene, left, right, gt, gt_encoding[, nonocc_mask]), got " +
                        std::to_string(f.size()));
    }
    Scene sc;
    sc.name = f[0];
    sc.left = join(dir, f[1]);
    sc.right = join(dir, f[2]);
    sc.gt = join(dir, f[3]);
    s = parse_encoding(f[4], &sc.gt_encoding);
    if (!s.ok())
      return Status(Code::kFormatError,
                    path + " line " + std::to_string(line_no) + ": " + s.message());
    if (f.size() == 6 && f[5] != "-" && !f[5].empty()) sc.mask = join(dir, f[5]);
    out.push_back(sc);
  }
  if (out.empty()) return Status(Code::kFormatError, path + ": no scenes listed");
  *scenes = std::move(out);
  return Status::Ok();
}

Status find_kitti_scenes(const std::string& dir, std::vector<Scene>* scenes) {
  const fs::path gt_dir = fs::path(dir) / "disp_occ_0";
  std::error_code ec;
  if (!fs::is_directory(gt_dir, ec)) {
    return Status(Code::kIoError, dir + ": not a KITTI 2015 folder (no disp_occ_0/)");
  }
  std::vector<Scene> out;
  for (const auto& e : fs::directory_iterator(gt_dir, ec)) {
    if (e.path().extension() != ".png") continue;
    const std::string file = e.path().filename().string();
    Scene sc;
    sc.name = "kitti/" + e.path().stem().string();
    sc.left = (fs::path(dir) / "image_2" / file).string();
    sc.right = (fs::path(dir) / "image_3" / file).string();
    sc.gt = e.path().string();
    sc.gt_encoding.kind = DisparityEncoding::kPngScaled;
    sc.gt_encoding.scale = 256.f;
    out.push_back(sc);
  }
  std::sort(out.begin(), out.end(), [](const Scene& a, const Scene& b) { return a.name < b.name; });
  if (out.empty()) return Status(Code::kIoError, gt_dir.string() + ": no ground-truth PNGs");
  *scenes = std::move(out);
  return Status::Ok();
}

Status find_middlebury_scenes(const std::string& dir, std::vector<Scene>* scenes) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status(Code::kIoError, dir + ": not a folder");
  std::vector<Scene> out;
  auto add = [&](const fs::path& d) {
    if (!fs::exists(d / "im0.png", ec) || !fs::exists(d / "disp0GT.pfm", ec)) return;
    Scene sc;
    sc.name = "middlebury/" + d.filename().string();
    sc.left = (d / "im0.png").string();
    sc.right = (d / "im1.png").string();
    sc.gt = (d / "disp0GT.pfm").string();
    sc.gt_encoding.kind = DisparityEncoding::kPfm;
    if (fs::exists(d / "mask0nocc.png", ec)) sc.mask = (d / "mask0nocc.png").string();
    out.push_back(sc);
  };
  add(fs::path(dir));  // the folder of one scene
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory()) add(e.path());
  }
  std::sort(out.begin(), out.end(), [](const Scene& a, const Scene& b) { return a.name < b.name; });
  if (out.empty()) {
    return Status(Code::kIoError, dir + ": no Middlebury scenes (<scene>/im0.png + disp0GT.pfm)");
  }
  *scenes = std::move(out);
  return Status::Ok();
}

Status load_scene(const Scene& scene, LoadedScene* out, bool with_right) {
  LoadedScene ls;
  ls.scene = scene;
  Status s = read_image(scene.left, &ls.left);
  if (!s.ok()) return s;
  if (with_right) {
    s = read_image(scene.right, &ls.right);
    if (!s.ok()) return s;
    if (ls.right.rows() != ls.left.rows() || ls.right.cols() != ls.left.cols()) {
      return Status(Code::kFormatError, scene.right + " is " + std::to_string(ls.right.cols()) +
                                            "x" + std::to_string(ls.right.rows()) +
                                            " but the left image " + scene.left + " is " +
                                            std::to_string(ls.left.cols()) + "x" +
                                            std::to_string(ls.left.rows()));
    }
  }
  s = read_disparity(scene.gt, scene.gt_encoding, &ls.gt);
  if (!s.ok()) return s;
  if (ls.gt.rows() != ls.left.rows() || ls.gt.cols() != ls.left.cols()) {
    return Status(Code::kFormatError, scene.gt + " is " + std::to_string(ls.gt.cols()) + "x" +
                                          std::to_string(ls.gt.rows()) + " but the left image " +
                                          scene.left + " is " + std::to_string(ls.left.cols()) +
                                          "x" + std::to_string(ls.left.rows()));
  }
  if (!scene.mask.empty()) {
    Image m;
    s = read_image(scene.mask, &m);
    if (!s.ok()) return s;
    if (m.rows() != ls.gt.rows() || m.cols() != ls.gt.cols()) {
      return Status(Code::kFormatError, scene.mask + " is " + std::to_string(m.cols()) + "x" +
                                            std::to_string(m.rows()) + " but the scene is " +
                                            std::to_string(ls.gt.cols()) + "x" +
                                            std::to_string(ls.gt.rows()));
    }
    ls.mask = Image(m.rows(), m.cols(), 1);
    for (int r = 0; r < m.rows(); ++r) {
      for (int c = 0; c < m.cols(); ++c) ls.mask.px(r, c)[0] = m.px(r, c)[0];  // channel 0
    }
  }
  *out = std::move(ls);
  return Status::Ok();
}

}  // namespace eval
}  // namespace vhx
