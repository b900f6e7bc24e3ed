// vhx stereo: guided semi-global matching of a rectified pair.
#include <chrono>
#include <cstdio>

#include "apps/vhx/commands.h"
#include "io/json.h"
#include "vhx/config.h"
#include "vhx/io.h"
#include "vhx/stereo.h"
#include "vhx/viz.h"

namespace vhx_cli {

using vhx::Status;

int cmd_stereo(int argc, char** argv) {
  Args a("stereo", "--left L --right R --out D.pfm [options]");
  a.option("left", "FILE", "left image (PNG, JPEG, PPM/PGM; colour is converted to grey)");
  a.option("right", "FILE", "right image, the same size and kind as the left one");
  a.option("out", "FILE", "disparity output (.pfm, .png as KITTI x256, .npy); 0 where invalid");
  a.option("max-disparity", "D", "disparities 0 .. D-1, 1 <= D <= 256 (default 128)");
  a.option("hints", "FILE", "hint map (.pfm .png .npy .csv); none: unguided matching");
  a.option("expand", "none|graph|linear", "expand the hints first (default graph with --hints)");
  a.option("guidance", "gsm|range", "how hints steer the costs (default gsm)");
  a.option("paths", "4|8", "SGM aggregation paths (default 8)");
  a.option("p1", "P1", "penalty for a disparity change of 1 (default 10)");
  a.option("p2", "P2", "penalty for larger changes (default 120)");
  a.option("gsm-k", "K", "gsm: how far costs away from the hint rise, 0..128 (default 32)");
  a.option("gsm-c", "C", "gsm: width of the Gaussian, px (default 2)");
  a.option("delta", "PX", "range: half-width of the search range around a hint (default 3)");
  a.option("lr", "T", "left-right check tolerance, px; -1 disables (default 1)");
  a.flag("no-median", "no 3x3 median filter");
  a.flag("no-subpixel", "integer disparities");
  a.option("backend", "cpu|cuda", "where the expansion and the matching run (default cpu)");
  a.option("viz", "FILE", "a picture: left | hints | disparity");
  a.option("stats", "FILE", "statistics as JSON");
  declare_expansion_options(a);
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("stereo", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  for (const char* req : {"left", "right", "out"}) {
    if (!a.has(req)) return fail("stereo", std::string("--") + req + " is required", kExitUsage);
  }
  vhx::StereoOptions so;
  long long v = 0;
  s = a.get_int("max-disparity", 128, 1, 256, &v);
  so.max_disparity = static_cast<int>(v);
  if (s.ok()) s = a.get_int("paths", 8, 4, 8, &v);
  if (s.ok() && v != 4 && v != 8)
    s = Status(vhx::Code::kInvalidArgument, "--paths: must be 4 or 8");
  so.paths = static_cast<int>(v);
  if (s.ok()) s = a.get_int("p1", 10, 0, 1023, &v);
  so.p1 = static_cast<int>(v);
  if (s.ok()) s = a.get_int("p2", 120, 1, 1024, &v);
  so.p2 = static_cast<int>(v);
  if (s.ok()) s = a.get_int("gsm-k", 32, 0, 128, &v);
  so.gsm_k = static_cast<int>(v);
  if (s.ok()) s = a.get_float("gsm-c", 2.f, &so.gsm_c);
  if (s.ok()) s = a.get_float("delta", 3.f, &so.range_delta);
  if (s.ok()) s = a.get_int("lr", 1, -1, 256, &v);
  so.lr_tolerance = static_cast<int>(v);
  so.median = !a.has("no-median");
  so.subpixel = !a.has("no-subpixel");
  vhx::Backend backend = vhx::Backend::kCpu;
  if (s.ok()) s = a.get_backend(&backend);
  vhx::GraphOptions gopt;
  vhx::LinearOptions lopt;
  if (s.ok()) s = read_expansion_options(a, &gopt, &lopt);
  if (!s.ok()) return fail("stereo", s.message(), kExitUsage);
  const std::string guidance = a.get("guidance", "gsm");
  if (guidance != "gsm" && guidance != "range") {
    return fail("stereo", "--guidance: '" + guidance + "' is not gsm or range", kExitUsage);
  }
  const std::string expand = a.get("expand", a.has("hints") ? "graph" : "none");
  if (expand != "none" && expand != "graph" && expand != "linear") {
    return fail("stereo", "--expand: '" + expand + "' is not none, graph or linear", kExitUsage);
  }
  if (!a.has("hints") && a.has("expand") && expand != "none") {
    return fail("stereo", "--expand " + expand + " needs --hints", kExitUsage);
  }
  const std::string out_path = a.get("out");
  const vhx::HintFormat out_format = vhx::format_from_path(out_path);
  if (out_format == vhx::HintFormat::kAuto || out_format == vhx::HintFormat::kCsv) {
    return fail("stereo", "--out " + out_path + ": use .pfm, .png or .npy", kExitUsage);
  }

  // Inputs.
  vhx::Image left, right;
  s = vhx::read_image(a.get("left"), &left);
  if (s.ok()) s = vhx::read_image(a.get("right"), &right);
  if (!s.ok()) return fail("stereo", s);
  if (left.rows() != right.rows() || left.cols() != right.cols()) {
    return fail("stereo", "size mismatch: the left image " + a.get("left") + " is " +
                              std::to_string(left.cols()) + "x" + std::to_string(left.rows()) +
                              " but the right image " + a.get("right") + " is " +
                              std::to_string(right.cols()) + "x" + std::to_string(right.rows()));
  }
  if ((left.channels() == 1) != (right.channels() == 1)) {
    return fail("stereo", "the left image " + a.get("left") + " has " +
                              std::to_string(left.channels()) + " channel(s) but the right image " +
                              a.get("right") + " has " + std::to_string(right.channels()) +
                              ": give a grey pair or a colour pair");
  }
  vhx::Image gl, gr;
  s = vhx::to_grey(left.view(), &gl);
  if (s.ok()) s = vhx::to_grey(right.view(), &gr);
  if (!s.ok()) return fail("stereo", s);
  vhx::HintMap hints;
  vhx::ExpandStats est;
  if (a.has("hints")) {
    vhx::HintReadOptions ro;
    ro.rows = left.rows();
    ro.cols = left.cols();
    s = vhx::read_hints(a.get("hints"), &hints, ro);
    if (!s.ok()) return fail("stereo", s);
    if (hints.rows() != left.rows() || hints.cols() != left.cols()) {
      return fail("stereo", "size mismatch: the hints " + a.get("hints") + " are " +
                                std::to_string(hints.cols()) + "x" + std::to_string(hints.rows()) +
                                " but the images are " + std::to_string(left.cols()) + "x" +
                                std::to_string(left.rows()));
    }
    so.guidance = guidance == "gsm" ? vhx::StereoGuidance::kGsm : vhx::StereoGuidance::kRange;
    if (expand != "none") {
      vhx::HintMap ex(hints.rows(), hints.cols());
      const vhx::ImageView iv = left.view();
      s = expand == "graph" ? vhx::graph_expand(hints.view(), &iv, ex.view(), gopt, &est, backend)
                            : vhx::linear_expand(hints.view(), ex.view(), lopt, &est, backend);
      if (!s.ok()) return fail("stereo", s);
      hints = std::move(ex);
    }
  }

  const auto t0 = std::chrono::steady_clock::now();
  vhx::HintMap disp(left.rows(), left.cols());
  vhx::StereoStats st;
  const vhx::ConstHintMapView hv = hints.view();
  s = vhx::stereo_match(gl.view(), gr.view(), hints.empty() ? nullptr : &hv, disp.view(), so, &st,
                        backend);
  if (!s.ok()) return fail("stereo", s);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

  vhx::OutputSet outputs;
  std::string bytes;
  s = vhx::encode_hints(disp.view(), out_format, &bytes);
  if (!s.ok()) return fail("stereo", out_path + ": " + s.message());
  outputs.stage(out_path, std::move(bytes));
  if (a.has("stats")) {
    vhx::json::Object o;
    o.str("left", a.get("left"))
        .num("rows", left.rows())
        .num("cols", left.cols())
        .num("max_disparity", so.max_disparity)
        .num("paths", so.paths)
        .str("hints", a.get("hints"))
        .str("expand", a.has("hints") ? expand : "none")
        .str("guidance", a.has("hints") ? guidance : "none")
        .num("hint_pixels", st.guided)
        .num("expanded_nodes", est.nodes)
        .num("expanded_filled", est.filled)
        .num("valid", st.valid)
        .num("density", st.pixels ? 100.0 * st.valid / st.pixels : 0.0, 6)
        .str("backend", vhx::backend_name(backend))
        .num("match_ms", ms, 6)
        .str("vhx", VHX_VERSION_STRING);
    outputs.stage(a.get("stats"), o.str() + "\n");
  }
  if (a.has("viz")) {
    std::vector<vhx::ConstHintMapView> maps{disp.view()};
    if (!hints.empty()) maps.push_back(hints.view());
    const vhx::ColorScale sc = vhx::common_scale(maps);
    std::vector<vhx::Image> panels{vhx::to_bgr(left.view())};
    if (!hints.empty()) panels.push_back(vhx::colorize(hints.view(), sc));
    panels.push_back(vhx::colorize(disp.view(), sc, vhx::ColorizeOptions{0}));
    s = vhx::encode_image(vhx::tile_images(panels, static_cast<int>(panels.size()), 4), ".png",
                          &bytes);
    if (!s.ok()) return fail("stereo", a.get("viz") + ": " + s.message());
    outputs.stage(a.get("viz"), std::move(bytes));
  }
  s = outputs.check_against({a.get("left"), a.get("right"), a.get("hints")});
  if (s.ok()) s = outputs.commit();
  if (!s.ok()) return fail("stereo", s);
  std::printf(
      "vhx stereo: %dx%d, D = %d, %d paths, %s%s: %.1f%% of the pixels matched in %.1f ms -> %s\n",
      left.cols(), left.rows(), so.max_disparity, so.paths,
      a.has("hints") ? (expand + "-expanded hints, " + guidance).c_str() : "unguided",
      a.has("hints") ? " guidance" : "", st.pixels ? 100.0 * st.valid / st.pixels : 0.0, ms,
      out_path.c_str());
  return 0;
}

}  // namespace vhx_cli
