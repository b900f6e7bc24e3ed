// vhx metrics: one disparity map against its ground truth.
#include <cstdio>

#include "apps/vhx/eval_options.h"
#include "vhx/eval.h"

namespace vhx_cli {

using vhx::Status;

int cmd_metrics(int argc, char** argv) {
  Args a("metrics", "--pred P --gt G [options]");
  a.option("pred", "P", "the predicted disparity or hint map (.pfm .png .npy .csv)");
  a.option("gt", "G", "the ground truth");
  a.option("gt-encoding", "E", "how G is stored: png:S (value / S), pfm, npy, or auto (default)");
  a.option("mask", "M", "evaluate only where this 8-bit image is 255 (channel 0)");
  a.flag("json", "print one JSON object instead of a table");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("metrics", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  if (!a.has("pred") || !a.has("gt"))
    return fail("metrics", "--pred and --gt are required", kExitUsage);
  vhx::DisparityEncoding enc;
  s = vhx::parse_encoding(a.get("gt-encoding", "auto"), &enc);
  if (!s.ok()) return fail("metrics", "--gt-encoding: " + s.message(), kExitUsage);
  vhx::HintMap gt, pred;
  s = vhx::read_disparity(a.get("gt"), enc, &gt);
  if (!s.ok()) return fail("metrics", s);
  vhx::HintReadOptions ro;
  ro.rows = gt.rows();
  ro.cols = gt.cols();
  s = vhx::read_hints(a.get("pred"), &pred, ro);
  if (!s.ok()) return fail("metrics", s);
  vhx::Image mask;
  if (a.has("mask")) {
    vhx::Image m;
    s = vhx::read_image(a.get("mask"), &m);
    if (!s.ok()) return fail("metrics", s);
    mask = vhx::Image(m.rows(), m.cols(), 1);
    for (int r = 0; r < m.rows(); ++r) {
      for (int c = 0; c < m.cols(); ++c) mask.px(r, c)[0] = m.px(r, c)[0];
    }
  }
  vhx::eval::Metrics m;
  s = vhx::eval::compute_metrics(pred.view(), gt.view(), a.has("mask") ? &mask : nullptr, &m);
  if (!s.ok()) return fail("metrics", a.get("pred") + " vs " + a.get("gt") + ": " + s.message());
  if (a.has("json")) {
    std::printf("%s\n", vhx::eval::metrics_json(m).c_str());
    return 0;
  }
  std::printf(
      "evaluated %llu of %llu valid ground-truth pixels (coverage %.2f%%), prediction density "
      "%.2f%%\n",
      static_cast<unsigned long long>(m.valid), static_cast<unsigned long long>(m.gt_valid),
      m.coverage, m.density);
  std::printf("MAE %.4f px   bad-2 %.2f%%   bad-3 %.2f%%   bad-4 %.2f%%   bad-5 %.2f%%\n", m.mae,
              m.bad2, m.bad3, m.bad4, m.bad5);
  return 0;
}

}  // namespace vhx_cli
