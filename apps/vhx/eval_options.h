// Options shared by the evaluation commands (eval, demo, hints, metrics), which
// need the evaluation layer and so OpenCV; the other commands do not include this.
#pragma once

#include "apps/vhx/commands.h"

#include <memory>
#include <vector>

#include "vhx/eval.h"

namespace vhx_cli {

// --scenes LIST | --kitti DIR | --middlebury DIR
void declare_scene_options(Args& a);
vhx::Status read_scenes(const Args& a, std::vector<vhx::eval::Scene>* scenes);
// --hints keypoints|lidar|file --count --density --noise --outliers --hints-dir
void declare_hint_options(Args& a, bool allow_file);
vhx::Status make_hint_source(const Args& a, std::unique_ptr<vhx::eval::HintSource>* source,
                             std::string* description);
// A scene name as one file name: "middlebury2003/teddy" -> "middlebury2003_teddy".
std::string flat_name(const std::string& scene);

}  // namespace vhx_cli
