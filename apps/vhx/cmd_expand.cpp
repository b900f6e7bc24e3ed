// vhx expand: one hint map in, one expanded map out.
#include <chrono>
#include <cstdio>

#include "apps/vhx/commands.h"
#include "io/json.h"
#include "vhx/config.h"
#include "vhx/io.h"
#include "vhx/viz.h"

namespace vhx_cli {

namespace {

// "COLSxROWS", both positive integers that fit an int.
bool parse_size(const std::string& text, long long* cols, long long* rows) {
  const std::size_t x = text.find('x');
  if (x == std::string::npos || x == 0 || x + 1 >= text.size()) return false;
  auto number = [](const std::string& t, long long* v) {
    if (t.empty() || t.size() > 10) return false;
    long long n = 0;
    for (char ch : t) {
      if (ch < '0' || ch > '9') return false;
      n = n * 10 + (ch - '0');
    }
    if (n < 1 || n > 0x7fffffff) return false;
    *v = n;
    return true;
  };
  return number(text.substr(0, x), cols) && number(text.substr(x + 1), rows);
}

}  // namespace

using vhx::Status;

void declare_expansion_options(Args& a) {
  a.option("radius", "R", "graph: radius in (row, col, disparity) pixels (default 8)");
  a.option("tau", "T", "graph: colour gate cos >= T, needs --image; <= 0 disables (default 0.9)");
  a.option("order", "3d|2d", "graph: rank edges by 3D (default) or 2D length");
  a.option("max-edges", "N",
           "graph: fail (saying how many are needed) above N edges (default 2^26)");
  a.option("tiles", "W1,W2,..", "linear: tile sizes, one pass each, in order (default 8,16)");
  a.flag("no-extrapolate", "linear: do not extend rows/columns beyond their outer hints");
  a.flag("border-tiles", "linear: also expand the partial tiles at the right and bottom");
}

Status read_expansion_options(const Args& a, vhx::GraphOptions* g, vhx::LinearOptions* l) {
  Status s = a.get_float("radius", g->radius, &g->radius);
  if (s.ok()) s = a.get_float("tau", g->tau, &g->tau);
  if (!s.ok()) return s;
  const std::string order = a.get("order", "3d");
  if (order == "3d") {
    g->order = vhx::EdgeOrder::kLength3d;
  } else if (order == "2d") {
    g->order = vhx::EdgeOrder::kLength2d;
  } else {
    return Status(vhx::Code::kInvalidArgument,
                  "--order: '" + order + "' is not an order (use 3d or 2d)");
  }
  long long me = 0;
  s = a.get_int("max-edges", static_cast<long long>(g->max_edges), 1, 0xffffffffll, &me);
  if (!s.ok()) return s;
  g->max_edges = static_cast<std::uint64_t>(me);
  s = a.get_int_list("tiles", l->tiles, &l->tiles);
  if (!s.ok()) return s;
  l->extrapolate = !a.has("no-extrapolate");
  l->border_tiles = a.has("border-tiles");
  return Status::Ok();
}

int cmd_expand(int argc, char** argv) {
  Args a("expand", "--hints IN --out OUT [options]");
  a.option("hints", "IN", "the sparse hints: .pfm, .png (KITTI 16-bit), .npy or .csv");
  a.option("out", "OUT", "the expanded map, format by extension (.pfm .png .npy .csv)");
  a.option("image", "LEFT", "the left image (PNG, PPM/PGM, JPEG) for the colour gate");
  a.option("method", "graph|linear", "which expansion (default graph)");
  declare_expansion_options(a);
  a.option("backend", "cpu|cuda", "where to run it (default cpu)");
  a.option("stats", "FILE.json", "write nodes, edges, filled, method, backend and time as JSON");
  a.option("viz", "FILE.png", "write a picture: the hints | the expanded map, one colour scale");
  a.option("size", "COLSxROWS", "the map's size, for a CSV hint list that does not state it");
  a.option("hints-dir", "IN", "a whole data set: every hint file under IN (recursively) ...");
  a.option("out-dir", "OUT",
           "... expanded into OUT, same relative paths (resumes: skips outputs "
           "that exist)");
  a.option("images-dir", "DIR", "with --hints-dir: left images DIR/<same path>.{png,jpg,ppm}");
  a.option("format", "pfm|npy|png", "with --out-dir: the outputs' format (default pfm)");
  a.option("jobs", "N", "with --hints-dir: worker threads (default: all cores)");
  a.option("batch", "B",
           "with --hints-dir: frames of one size per expansion call (default 8 on cuda; on "
           "cpu each worker expands its own files unless --batch is given); up to 4 batches "
           "of inputs are held at once, 2 of them expanding");
  a.flag("no-fsync",
         "with --hints-dir: do not flush each output to the disk before its rename (faster; "
         "after a power loss the last outputs may be empty, and a resumed run redoes those)");
  a.flag("progress", "with --hints-dir: show the progress line also when stderr is no terminal");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("expand", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  const bool dir_mode = a.has("hints-dir") || a.has("out-dir");
  if (dir_mode && (!a.has("hints-dir") || !a.has("out-dir") || a.has("hints") || a.has("out"))) {
    return fail("expand", "give --hints-dir IN --out-dir OUT together, without --hints / --out",
                kExitUsage);
  }
  if (!dir_mode && !a.has("hints"))
    return fail("expand", "--hints IN is required (see vhx expand --help)", kExitUsage);
  if (!dir_mode && !a.has("out"))
    return fail("expand", "--out OUT is required (see vhx expand --help)", kExitUsage);

  const std::string method = a.get("method", "graph");
  if (method != "graph" && method != "linear") {
    return fail("expand", "--method: '" + method + "' is not a method (use graph or linear)",
                kExitUsage);
  }
  vhx::GraphOptions gopt;
  vhx::LinearOptions lopt;
  s = read_expansion_options(a, &gopt, &lopt);
  if (!s.ok()) return fail("expand", s.message(), kExitUsage);
  vhx::Backend backend;
  s = a.get_backend(&backend);
  if (!s.ok()) return fail("expand", s.message(), kExitUsage);
  if (dir_mode) return expand_dir(a, method, gopt, lopt, backend);
  const std::string out_path = a.get("out");
  const vhx::HintFormat out_format = vhx::format_from_path(out_path);
  if (out_format == vhx::HintFormat::kAuto) {
    return fail("expand",
                "--out " + out_path + ": unknown extension (use .pfm, .png, .npy or .csv)",
                kExitUsage);
  }
  if (a.has("viz") && !vhx::io_has_opencv()) {
    return fail("expand", "--viz needs PNG output, and this build has no OpenCV", kExitUsage);
  }

  // Inputs.
  vhx::Image image;
  const std::string image_path = a.get("image");
  if (!image_path.empty()) {
    s = vhx::read_image(image_path, &image);
    if (!s.ok()) return fail("expand", s);
  }
  vhx::HintReadOptions ro;
  if (a.has("size")) {
    long long cols = 0, rows = 0;
    if (!parse_size(a.get("size"), &cols, &rows)) {
      return fail("expand", "--size: '" + a.get("size") + "' is not COLSxROWS (e.g. 1242x375)",
                  kExitUsage);
    }
    s = vhx::check_map_size("--size " + a.get("size"), rows, cols, vhx::Code::kInvalidArgument);
    if (!s.ok()) return fail("expand", s.message(), kExitUsage);
    ro.rows = static_cast<int>(rows);
    ro.cols = static_cast<int>(cols);
  } else if (!image.empty()) {
    ro.rows = image.rows();
    ro.cols = image.cols();
  }
  vhx::HintMap hints;
  s = vhx::read_hints(a.get("hints"), &hints, ro);
  if (!s.ok()) return fail("expand", s);
  if (!image.empty() && (image.rows() != hints.rows() || image.cols() != hints.cols())) {
    return fail("expand", "size mismatch: the hints " + a.get("hints") + " are " +
                              std::to_string(hints.cols()) + "x" + std::to_string(hints.rows()) +
                              " but the image " + image_path + " is " +
                              std::to_string(image.cols()) + "x" + std::to_string(image.rows()));
  }

  // The expansion.
  vhx::HintMap out(hints.rows(), hints.cols());
  vhx::ExpandStats stats;
  const vhx::ImageView iv = image.view();
  const auto t0 = std::chrono::steady_clock::now();
  if (method == "graph") {
    s = vhx::graph_expand(hints.view(), image.empty() ? nullptr : &iv, out.view(), gopt, &stats,
                          backend);
  } else {
    s = vhx::linear_expand(hints.view(), out.view(), lopt, &stats, backend);
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!s.ok()) return fail("expand", s);

  // Outputs: all or nothing, never over an input.
  vhx::OutputSet outputs;
  std::string bytes;
  s = vhx::encode_hints(out.view(), out_format, &bytes);
  if (!s.ok()) return fail("expand", out_path + ": " + s.message());
  outputs.stage(out_path, std::move(bytes));
  if (a.has("stats")) {
    vhx::json::Object o;
    o.str("method", method)
        .str("backend", vhx::backend_name(backend))
        .num("rows", hints.rows())
        .num("cols", hints.cols())
        .num("nodes", stats.nodes)
        .num("edges", stats.edges)
        .num("filled", stats.filled)
        .num("expand_ms", ms, 5);
    if (method == "graph") {
      o.num("radius", gopt.radius, 9)
          .num("tau", gopt.tau, 9)
          .str("order", gopt.order == vhx::EdgeOrder::kLength3d ? "3d" : "2d")
          .boolean("colour_gate", !image.empty() && gopt.tau > 0.f);
    } else {
      std::string tiles = "[";
      for (std::size_t k = 0; k < lopt.tiles.size(); ++k)
        tiles += (k ? ", " : "") + std::to_string(lopt.tiles[k]);
      o.raw("tiles", tiles + "]")
          .boolean("extrapolate", lopt.extrapolate)
          .boolean("border_tiles", lopt.border_tiles);
    }
    o.str("hints", a.get("hints")).str("out", out_path).str("vhx", VHX_VERSION_STRING);
    outputs.stage(a.get("stats"), o.str() + "\n");
  }
  if (a.has("viz")) {
    const vhx::ColorScale sc = vhx::common_scale({hints.view(), out.view()});
    vhx::ColorizeOptions exact;
    exact.point_radius = 0;
    const vhx::Image pic = vhx::tile_images(
        {vhx::colorize(hints.view(), sc), vhx::colorize(out.view(), sc, exact)}, 2, 4);
    s = vhx::encode_image(pic, ".png", &bytes);
    if (!s.ok()) return fail("expand", a.get("viz") + ": " + s.message());
    outputs.stage(a.get("viz"), std::move(bytes));
  }
  s = outputs.check_against({a.get("hints"), image_path});
  if (!s.ok()) return fail("expand", s.message(), kExitUsage);
  s = outputs.commit();
  if (!s.ok()) return fail("expand", s);
  std::printf("vhx expand: %s on %s: %llu hints, %llu edges, %llu pixels filled in %.3f ms -> %s\n",
              method.c_str(), vhx::backend_name(backend),
              static_cast<unsigned long long>(stats.nodes),
              static_cast<unsigned long long>(stats.edges),
              static_cast<unsigned long long>(stats.filled), ms, out_path.c_str());
  return 0;
}

int cmd_colorize(int argc, char** argv) {
  Args a("colorize", "--in MAP [--in MAP ...] --out FILE.png [options]");
  a.option("in", "MAP", "a disparity or hint map (.pfm .png .npy .csv); repeat for panels", true);
  a.option("out", "FILE.png", "the picture: the maps side by side, one colour scale");
  a.option("encoding", "E", "how the maps are stored: auto (by extension), png:S, pfm, npy");
  a.option("vmin", "D", "disparity at the blue end (default: the smallest value)");
  a.option("vmax", "D", "disparity at the red end (default: the largest value)");
  Status s = a.parse(argc, argv, 2);
  if (!s.ok()) return fail("colorize", s.message(), kExitUsage);
  if (a.help()) {
    std::printf("%s", a.usage().c_str());
    return 0;
  }
  if (!a.has("in") || !a.has("out"))
    return fail("colorize", "--in and --out are required", kExitUsage);
  vhx::DisparityEncoding enc;
  s = vhx::parse_encoding(a.get("encoding", "auto"), &enc);
  if (!s.ok()) return fail("colorize", s.message(), kExitUsage);
  std::vector<vhx::HintMap> maps;
  std::vector<vhx::ConstHintMapView> views;
  for (const std::string& p : a.all("in")) {
    vhx::HintMap m;
    s = vhx::read_disparity(p, enc, &m);
    if (!s.ok()) return fail("colorize", s);
    maps.push_back(std::move(m));
  }
  for (const auto& m : maps) views.push_back(m.view());
  vhx::ColorScale sc = vhx::common_scale(views);
  s = a.get_float("vmin", sc.vmin, &sc.vmin);
  if (s.ok()) s = a.get_float("vmax", sc.vmax, &sc.vmax);
  if (!s.ok()) return fail("colorize", s.message(), kExitUsage);
  std::vector<vhx::Image> panels;
  for (const auto& v : views) panels.push_back(vhx::colorize(v, sc));
  std::string bytes;
  s = vhx::encode_image(vhx::tile_images(panels, static_cast<int>(panels.size()), 4), ".png",
                        &bytes);
  if (!s.ok()) return fail("colorize", s);
  vhx::OutputSet out;
  out.stage(a.get("out"), std::move(bytes));
  s = out.check_against(a.all("in"));
  if (!s.ok()) return fail("colorize", s.message(), kExitUsage);
  s = out.commit();
  if (!s.ok()) return fail("colorize", s);
  std::printf("vhx colorize: %zu map(s), disparity %.3g to %.3g -> %s\n", maps.size(), sc.vmin,
              sc.vmax, a.get("out").c_str());
  return 0;
}

}  // namespace vhx_cli
