// One picture per scene: left | sparse | graph | linear | ground truth |
// error map, one colour scale, each panel labelled.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/label.h"
#include "vhx/eval.h"
#include "vhx/viz.h"

namespace vhx {
namespace eval {

namespace detail {

void label(Image* img, const std::string& text) {
  cv::Mat m(img->rows(), img->cols(), CV_8UC3, img->data());
  const double scale = std::max(0.4, img->cols() / 900.0);
  const int thick = std::max(1, static_cast<int>(scale * 1.5));
  int base = 0;
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  cv::rectangle(m, cv::Point(0, 0), cv::Point(sz.width + 10, sz.height + base + 8),
                cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(m, text, cv::Point(5, sz.height + 4), cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
}

}  // namespace detail

using detail::label;

Image scene_figure(const LoadedScene& scene, const SceneResult& result) {
  std::vector<ConstHintMapView> maps{scene.gt.view()};
  const MethodResult* graph = nullptr;
  for (const MethodResult& mr : result.methods) {
    maps.push_back(mr.map.view());
    if (mr.method == Method::kGraph) graph = &mr;
  }
  const ColorScale scale = common_scale({scene.gt.view()});
  std::vector<Image> panels;
  Image left = to_bgr(scene.left.view());
  label(&left, "left: " + scene.scene.name);
  panels.push_back(std::move(left));
  for (const MethodResult& mr : result.methods) {
    ColorizeOptions o;
    if (mr.method != Method::kSparse) o.point_radius = 0;
    Image p = colorize(mr.map.view(), scale, o);
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s: %.2f%% dense, MAE %.2f", method_name(mr.method),
                  mr.metrics.density, mr.metrics.mae);
    label(&p, buf);
    panels.push_back(std::move(p));
  }
  Image gt = colorize(scene.gt.view(), scale, ColorizeOptions{0});
  label(&gt, "ground truth");
  panels.push_back(std::move(gt));
  const MethodResult* err_of =
      graph != nullptr ? graph : (result.methods.empty() ? nullptr : &result.methods[0]);
  if (err_of != nullptr) {
    Image err = colorize_error(err_of->map.view(), scene.gt.view(), 5.f);
    label(&err, std::string("|error| of ") + method_name(err_of->method) + ", 0-5 px");
    panels.push_back(std::move(err));
  }
  return tile_images(panels, 3, 4);
}

}  // namespace eval
}  // namespace vhx
