// The evaluation layer: scene lists and native layouts, hint sources, metrics,
// the synthetic scene, and `vhx eval` on real data.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "oracle.h"
#include "test_util.h"
#include "vhx/eval.h"
#include "vhx/io.h"

namespace fs = std::filesystem;
namespace ev = vhx::eval;
using vhx::HintMap;

namespace {

using vhx_test::data_dir;
#define REQUIRE_DATA() VHX_REQUIRE_DATA()

class Tmp {
 public:
  Tmp() {
    p_ =
        fs::temp_directory_path() / ("vhx-eval-test-" + std::to_string(::getpid()) + "-" +
                                     testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(p_);
    fs::create_directories(p_);
  }
  ~Tmp() { fs::remove_all(p_); }
  std::string operator/(const std::string& n) const { return (p_ / n).string(); }
  std::string str() const { return p_.string(); }

 private:
  fs::path p_;
};

void write(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

ev::Scene scene_named(const std::string& name) {
  std::vector<ev::Scene> all;
  EXPECT_TRUE(ev::read_scene_list(data_dir() + "/scenes.tsv", &all).ok());
  for (const auto& s : all) {
    if (s.name == name) return s;
  }
  ADD_FAILURE() << "no scene " << name;
  return ev::Scene{};
}

// ---- scene lists and layouts ----------------------------------------------------------

TEST(Scenes, ListsResolvePathsAgainstTheirFolder) {
  Tmp t;
  write(t / "sub/list.tsv",
        "# scene\tleft\tright\tgt\tgt_encoding\tnonocc_mask\n"
        "a\tl.png\tr.png\tg.png\tpng:4\tm.png\n"
        "\n"
        "b\t/abs/l.png\tr.png\tg.pfm\tpfm\t-\n"
        "c\tl.png\tr.png\tg.npy\tnpy\n");
  std::vector<ev::Scene> s;
  ASSERT_TRUE(ev::read_scene_list(t / "sub/list.tsv", &s).ok());
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].left, t / "sub/l.png");
  EXPECT_EQ(s[0].mask, t / "sub/m.png");
  EXPECT_EQ(s[0].gt_encoding.kind, vhx::DisparityEncoding::kPngScaled);
  EXPECT_EQ(s[0].gt_encoding.scale, 4.f);
  EXPECT_EQ(s[1].left, "/abs/l.png");
  EXPECT_EQ(s[1].mask, "");
  EXPECT_EQ(s[2].gt_encoding.kind, vhx::DisparityEncoding::kNpy);

  write(t / "bad.tsv", "a\tl.png\tr.png\n");
  vhx::Status st = ev::read_scene_list(t / "bad.tsv", &s);
  EXPECT_EQ(st.code(), vhx::Code::kFormatError);
  EXPECT_NE(st.message().find("bad.tsv line 1: expected 5 or 6"), std::string::npos)
      << st.message();
  write(t / "enc.tsv", "a\tl\tr\tg\tjpeg\n");
  st = ev::read_scene_list(t / "enc.tsv", &s);
  EXPECT_NE(st.message().find("line 1: unknown encoding 'jpeg'"), std::string::npos)
      << st.message();
}

TEST(Scenes, TheDataSetListLoadsEveryScene) {
  REQUIRE_DATA();
  std::vector<ev::Scene> all;
  ASSERT_TRUE(ev::read_scene_list(data_dir() + "/scenes.tsv", &all).ok());
  ASSERT_EQ(all.size(), 12u);
  for (const auto& s : all) {
    ev::LoadedScene ls;
    const vhx::Status st = ev::load_scene(s, &ls);
    ASSERT_TRUE(st.ok()) << st.to_string();
    EXPECT_EQ(ls.left.rows(), ls.gt.rows());
    if (!s.mask.empty()) {
      EXPECT_EQ(ls.mask.channels(), 1);
      std::size_t in_mask = 0;
      for (int r = 0; r < ls.mask.rows(); ++r) {
        for (int c = 0; c < ls.mask.cols(); ++c) in_mask += ls.mask.px(r, c)[0] == 255;
      }
      EXPECT_GT(in_mask, ls.gt.values().size() / 2) << s.name;  // masks read as 255 = evaluate
    }
  }
}

TEST(Scenes, NativeKittiAndMiddleburyLayouts) {
  REQUIRE_DATA();
  Tmp t;
  const std::string k = data_dir() + "/kitti2015/000046_10";
  for (const char* sub : {"image_2", "image_3", "disp_occ_0"}) {
    fs::create_directories(t / (std::string("kitti/") + sub));
    fs::create_symlink(k + "/" + sub + "/000046_10.png",
                       t / (std::string("kitti/") + sub + "/000046_10.png"));
  }
  std::vector<ev::Scene> s;
  ASSERT_TRUE(ev::find_kitti_scenes(t / "kitti", &s).ok());
  ASSERT_EQ(s.size(), 1u);
  EXPECT_EQ(s[0].name, "kitti/000046_10");
  ev::LoadedScene ls;
  ASSERT_TRUE(ev::load_scene(s[0], &ls).ok());
  EXPECT_EQ(ls.gt.cols(), 1242);

  const std::string m = data_dir() + "/middlebury_eval3/Motorcycle_Q";
  fs::create_directories(t / "mb/Motorcycle_Q");
  for (const char* f : {"im0.png", "im1.png", "disp0GT.pfm", "mask0nocc.png"}) {
    fs::create_symlink(m + "/" + f, t / (std::string("mb/Motorcycle_Q/") + f));
  }
  ASSERT_TRUE(ev::find_middlebury_scenes(t / "mb", &s).ok());
  ASSERT_EQ(s.size(), 1u);
  EXPECT_FALSE(s[0].mask.empty());
  ASSERT_TRUE(ev::load_scene(s[0], &ls).ok());
  EXPECT_EQ(ls.gt.cols(), 741);

  EXPECT_EQ(ev::find_kitti_scenes(t / "mb", &s).code(), vhx::Code::kIoError);
  EXPECT_EQ(ev::find_middlebury_scenes(t / "kitti", &s).code(), vhx::Code::kIoError);
}

// ---- hints ------------------------------------------------------------------------------

TEST(Hints, KeypointsAreDeterministicAndReadTheGroundTruth) {
  REQUIRE_DATA();
  ev::LoadedScene ls;
  ASSERT_TRUE(ev::load_scene(scene_named("middlebury2003/teddy"), &ls).ok());
  ev::KeypointOptions exact;
  exact.count = 300;
  exact.noise = ev::NoiseModel{0.f, 0.f};
  HintMap a, b, c;
  ASSERT_TRUE(ev::keypoint_hints(exact)->make(ls, 7, &a).ok());
  std::size_t n = 0;
  for (int r = 0; r < a.rows(); ++r) {
    for (int x = 0; x < a.cols(); ++x) {
      if (a.at(r, x) > 0.f) {
        ++n;
        ASSERT_EQ(a.at(r, x), ls.gt.at(r, x));  // noise-free: the ground truth itself
      }
    }
  }
  EXPECT_EQ(n, 300u);
  ev::KeypointOptions noisy;
  noisy.count = 300;
  ASSERT_TRUE(ev::keypoint_hints(noisy)->make(ls, 7, &b).ok());
  ASSERT_TRUE(ev::keypoint_hints(noisy)->make(ls, 7, &c).ok());
  EXPECT_EQ(b.values(), c.values());  // same seed, same hints
  ASSERT_TRUE(ev::keypoint_hints(noisy)->make(ls, 8, &c).ok());
  EXPECT_NE(b.values(), c.values());
  for (std::size_t k = 0; k < a.values().size(); ++k) {
    EXPECT_EQ(a.values()[k] > 0.f, b.values()[k] > 0.f);  // the noise moves values, not positions
  }
}

TEST(Hints, DefaultNoiseIsLikeThePapersVioHints) {
  REQUIRE_DATA();
  std::vector<ev::Scene> all;
  ASSERT_TRUE(ev::read_scene_list(data_dir() + "/scenes.tsv", &all).ok());
  // Seeded per scene as vhx eval seeds them: 12 x 500 independent errors, so
  // the mean's standard error is about 0.035 px around the model's 1.64.
  ev::EvalOptions o;
  o.methods = {ev::Method::kSparse};
  double sum = 0;
  for (const auto& s : all) {
    ev::LoadedScene ls;
    ASSERT_TRUE(ev::load_scene(s, &ls).ok());
    ev::SceneResult r;
    ASSERT_TRUE(ev::evaluate_scene(ls, *ev::keypoint_hints(ev::KeypointOptions{}), o, &r).ok());
    sum += r.methods[0].metrics.mae;
  }
  const double mean = sum / static_cast<double>(all.size());
  EXPECT_GE(mean, 1.5);
  EXPECT_LE(mean, 2.0);
}

TEST(Hints, LidarSamplesTheValidGroundTruthAtTheDensity) {
  REQUIRE_DATA();
  ev::LoadedScene ls;
  ASSERT_TRUE(ev::load_scene(scene_named("kitti2015/000046_10"), &ls).ok());
  ev::LidarOptions o;
  o.density = 0.05;
  HintMap h, h2;
  ASSERT_TRUE(ev::lidar_hints(o)->make(ls, 3, &h).ok());
  std::size_t n = 0;
  for (std::size_t k = 0; k < h.values().size(); ++k) {
    if (h.values()[k] > 0.f) {
      ++n;
      ASSERT_EQ(h.values()[k], ls.gt.values()[k]);
    }
  }
  EXPECT_EQ(n, static_cast<std::size_t>(std::llround(0.05 * 1242 * 375)));
  ASSERT_TRUE(ev::lidar_hints(o)->make(ls, 3, &h2).ok());
  EXPECT_EQ(h.values(), h2.values());
  o.density = 0.5;  // more than KITTI's 12% of valid ground truth: all of it
  ASSERT_TRUE(ev::lidar_hints(o)->make(ls, 3, &h2).ok());
  std::size_t valid = 0, got = 0;
  for (std::size_t k = 0; k < h2.values().size(); ++k) {
    valid += ls.gt.values()[k] > 0.f;
    got += h2.values()[k] > 0.f;
  }
  EXPECT_EQ(got, valid);
  o.density = 0.0;
  EXPECT_EQ(ev::lidar_hints(o)->make(ls, 3, &h2).code(), vhx::Code::kInvalidArgument);
}

// Loads the named scene into *ls and samples LiDAR-like hints of it at
// `density` with `seed` into *h.
::testing::AssertionResult lidar_hints_of(const char* scene, double density, std::uint64_t seed,
                                          ev::LoadedScene* ls, HintMap* h) {
  const vhx::Status loaded = ev::load_scene(scene_named(scene), ls);
  if (!loaded.ok()) return ::testing::AssertionFailure() << scene << ": " << loaded.message();
  ev::LidarOptions lo;
  lo.density = density;
  const vhx::Status made = ev::lidar_hints(lo)->make(*ls, seed, h);
  if (!made.ok()) return ::testing::AssertionFailure() << scene << ": " << made.message();
  return ::testing::AssertionSuccess();
}

// The k-d tree search shares one query among the nodes of a small block
// where LiDAR-like hints are dense enough (find_edges_kdtree's groups): on
// real KITTI and Middlebury ground truth at several densities and radii,
// colour gate on and off, in both orders, it finds exactly the edges of the
// brute-force search, numbered alike.
TEST(Hints, KdTreeEdgesEqualTheBruteForceOnRealLidarHints) {
  REQUIRE_DATA();
  struct Run {
    const char* scene;
    double density;
    float radius;
  };
  const Run runs[] = {{"kitti2015/000046_10", 0.01, 20.f},
                      {"kitti2015/000046_10", 0.01, 8.f},
                      {"kitti2015/000046_10", 0.03, 8.f},
                      {"kitti2015/000046_10", 0.03, 4.5f},
                      {"middlebury2014/Motorcycle_Q", 0.02, 12.f}};
  for (const Run& run : runs) {
    ev::LoadedScene ls;
    HintMap h;
    ASSERT_TRUE(lidar_hints_of(run.scene, run.density, 5, &ls, &h));
    const vhx::ImageView iv = ls.left.view();
    for (int variant = 0; variant < 3; ++variant) {
      vhx::GraphOptions o;
      o.radius = run.radius;
      o.order = variant == 2 ? vhx::EdgeOrder::kLength2d : vhx::EdgeOrder::kLength3d;
      const vhx::ImageView* image = variant == 1 ? &iv : nullptr;
      const auto p = vhx::detail::edge_params(o, image);
      const auto nodes = vhx::detail::extract_nodes(h.view(), p.gate ? image : nullptr, 0);
      vhx::detail::EdgeList tree, brute;
      vhx_test::brute_force_edges(nodes, p, &brute);
      const std::uint64_t n = vhx::detail::find_edges_kdtree(nodes, p, 0, ~0ull, &tree);
      ASSERT_GT(brute.key.size(), nodes.size()) << run.scene;  // a dense graph
      EXPECT_EQ(n, brute.key.size()) << run.scene << " R=" << run.radius << " variant " << variant;
      EXPECT_TRUE(tree.i == brute.i && tree.j == brute.j && tree.key == brute.key)
          << run.scene << " R=" << run.radius << " variant " << variant;
    }
  }
}

// Dense real hints (at least one edge for every 16 pixels) are drawn by the
// CPU rasteriser in (i, j) order, each pixel keeping its least key, over a
// ring of rows that wraps (KITTI at R = 20: 21 rows of 375; Motorcycle ends
// in a partial ring). The expansion still equals the spec's per-pixel
// minimum-key oracle, over the whole frame, bit for bit.
TEST(Hints, GraphExpansionEqualsTheOracleOnRealLidarHints) {
  REQUIRE_DATA();
  struct Run {
    const char* scene;
    double density;
    float radius;
    bool gate;
  };
  const Run runs[] = {{"kitti2015/000046_10", 0.01, 20.f, false},
                      {"kitti2015/000046_10", 0.02, 8.f, true},
                      {"middlebury2014/Motorcycle_Q", 0.02, 12.f, true}};
  for (const Run& run : runs) {
    ev::LoadedScene ls;
    HintMap h;
    ASSERT_TRUE(lidar_hints_of(run.scene, run.density, 7, &ls, &h));
    vhx::GraphOptions o;
    o.radius = run.radius;
    vhx::ExpandStats want, got;
    const HintMap oracle = vhx_test::oracle_expand(h, run.gate ? &ls.left : nullptr, o, &want);
    HintMap out(h.rows(), h.cols());
    const vhx::ImageView iv = ls.left.view();
    ASSERT_TRUE(vhx::graph_expand(h.view(), run.gate ? &iv : nullptr, out.view(), o, &got).ok());
    ASSERT_TRUE(vhx::detail::rasterises_dense(got.edges, h.rows(), h.cols())) << run.scene;
    EXPECT_EQ(got, want) << run.scene << " R=" << run.radius;
    EXPECT_TRUE(vhx_test::SameBits(out.view(), oracle.view())) << run.scene << " R=" << run.radius;
  }
}

TEST(Hints, FilesByScene) {
  Tmp t;
  ev::LoadedScene ls;
  ls.scene.name = "set/scene1";
  ls.gt = HintMap(4, 5, 3.f);
  HintMap h(4, 5);
  h.at(1, 2) = 9.f;
  fs::create_directories(t / "set");
  ASSERT_TRUE(vhx::write_hints(t / "set/scene1.npy", h.view()).ok());
  HintMap got;
  ASSERT_TRUE(ev::file_hints(t.str())->make(ls, 0, &got).ok());
  EXPECT_EQ(got.values(), h.values());
  ls.scene.name = "set/scene2";
  ASSERT_TRUE(vhx::write_hints(t / "set_scene2.csv", h.view()).ok());  // the flat name works too
  ASSERT_TRUE(ev::file_hints(t.str())->make(ls, 0, &got).ok());
  EXPECT_EQ(got.values(), h.values());
  ls.scene.name = "set/none";
  const vhx::Status s = ev::file_hints(t.str())->make(ls, 0, &got);
  EXPECT_EQ(s.code(), vhx::Code::kIoError);
  EXPECT_NE(s.message().find("no hint file for scene set/none"), std::string::npos) << s.message();
}

// ---- metrics ---------------------------------------------------------------------------

TEST(Metrics, ValidInBothAndInsideTheMask) {
  HintMap gt(2, 3), pred(2, 3);
  gt.at(0, 0) = 10;
  pred.at(0, 0) = 11;  // error 1
  gt.at(0, 1) = 10;
  pred.at(0, 1) = 14.5f;  // error 4.5
  gt.at(0, 2) = INFINITY;
  pred.at(0, 2) = 5;  // invalid ground truth (MiddEval3's +inf)
  gt.at(1, 0) = 10;
  pred.at(1, 0) = NAN;  // no prediction
  gt.at(1, 1) = 10;
  pred.at(1, 1) = 40;  // masked out below
  ev::Metrics m;
  ASSERT_TRUE(ev::compute_metrics(pred.view(), gt.view(), nullptr, &m).ok());
  EXPECT_EQ(m.valid, 3u);
  EXPECT_DOUBLE_EQ(m.mae, (1.0 + 4.5 + 30.0) / 3.0);
  EXPECT_DOUBLE_EQ(m.bad4, 200.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.bad5, 100.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.coverage, 75.0);  // 3 of 4 valid ground-truth pixels
  EXPECT_DOUBLE_EQ(m.density, 400.0 / 6.0);
  vhx::Image mask(2, 3, 1, 255);
  mask.px(1, 1)[0] = 128;  // MiddEval3's "occluded": not evaluated
  ASSERT_TRUE(ev::compute_metrics(pred.view(), gt.view(), &mask, &m).ok());
  EXPECT_EQ(m.valid, 2u);
  EXPECT_DOUBLE_EQ(m.mae, 2.75);
  EXPECT_DOUBLE_EQ(m.coverage, 200.0 / 3.0);
  HintMap none(2, 3);
  ASSERT_TRUE(ev::compute_metrics(none.view(), gt.view(), nullptr, &m).ok());
  EXPECT_TRUE(std::isnan(m.mae));
  EXPECT_NE(ev::metrics_json(m).find("\"mae\": null"), std::string::npos);
  HintMap small(1, 3);
  EXPECT_EQ(ev::compute_metrics(small.view(), gt.view(), nullptr, &m).code(),
            vhx::Code::kInvalidArgument);
}

// ---- the synthetic scene ---------------------------------------------------------------

TEST(Synthetic, ViewsAgreeWithTheGroundTruth) {
  const ev::SyntheticScene s = ev::make_synthetic_scene(200, 260, 3);
  int checked = 0, matching = 0;
  for (int r = 0; r < 200; r += 7) {
    for (int c = 0; c < 260; c += 5) {
      const float d = s.gt.at(r, c);
      ASSERT_GT(d, 0.f);
      const int cr = static_cast<int>(std::lround(c - d));
      if (cr < 0) continue;
      ++checked;
      bool same = true;
      for (int ch = 0; ch < 3; ++ch)
        same &= std::abs(s.left.px(r, c)[ch] - s.right.px(r, cr)[ch]) < 25;
      matching += same;
    }
  }
  // Most left pixels reappear at x - d in the right view (occlusions and
  // sub-pixel texture edges excepted).
  EXPECT_GT(matching, checked * 8 / 10) << matching << " of " << checked;
  const ev::SyntheticScene again = ev::make_synthetic_scene(200, 260, 3);
  EXPECT_EQ(again.gt.values(), s.gt.values());
}

// Guided stereo on the demo's synthetic scene (exact ground truth): the
// unguided matcher is within a stated error, and hints expanded by the graph
// make it better where they land; StereoSGBM runs on the same pair.
TEST(Stereo, TheSyntheticSceneWithinAStatedError) {
  const ev::SyntheticScene s = ev::make_synthetic_scene(200, 260, 5);
  ev::LoadedScene ls;
  ls.scene.name = "synthetic";
  ls.left = s.left;
  ls.right = s.right;
  ls.gt = s.gt;
  ev::LidarOptions lo;
  lo.density = 0.01;
  ev::StereoSceneResult r;
  ev::StereoEvalOptions so;
  so.stereo.gsm_k = 96;
  ASSERT_TRUE(ev::evaluate_stereo_scene(ls, *ev::lidar_hints(lo), so, &r).ok());
  ASSERT_GE(r.runs.size(), 4u);
  for (const auto& rr : r.runs)
    std::printf("  %-14s bad-2 %6.2f%% bad-3 %6.2f%% MAE %.2f density %.1f%%\n",
                ev::stereo_run_name(rr.run), rr.metrics.bad2, rr.metrics.bad3, rr.metrics.mae,
                rr.metrics.density);
  const auto& unguided = r.runs[0].metrics;
  const auto& sparse = r.runs[1].metrics;
  const auto& graph = r.runs[2].metrics;
  EXPECT_EQ(r.runs[0].run, ev::StereoRun::kUnguided);
  EXPECT_EQ(r.runs[2].run, ev::StereoRun::kGraph);
  // The stated error of the unguided matcher on this scene (measured: bad-3
  // 34.3%, MAE 1.44 px, 71.7% matched; the scene's occluders and flat
  // patches are hard for any local census): bad-3 below 40% (missing pixels
  // count as wrong), MAE of the matched pixels below 1.6 px.
  EXPECT_LT(unguided.bad3, 40.0);
  EXPECT_LT(unguided.mae, 1.6);
  EXPECT_GT(unguided.density, 65.0);
  // Exact hints on 1% of the pixels help, and more once expanded (measured:
  // 30.9% sparse-guided, 27.7% graph-guided).
  EXPECT_LT(sparse.bad3, unguided.bad3 - 1.0);
  EXPECT_LT(graph.bad3, sparse.bad3 - 1.0);
  if (ev::sgbm_available()) {
    ASSERT_EQ(r.runs.back().run, ev::StereoRun::kSgbm);
    EXPECT_GT(r.runs.back().metrics.density, 30.0);
  }
  const vhx::Image fig = ev::stereo_figure(ls, r);
  EXPECT_GT(fig.cols(), 3 * 260);
}

TEST(Evaluate, TheThreeMethodsOnTheSyntheticScene) {
  const ev::SyntheticScene s = ev::make_synthetic_scene();
  ev::LoadedScene ls;
  ls.scene.name = "synthetic";
  ls.left = s.left;
  ls.gt = s.gt;
  ev::SceneResult r;
  ASSERT_TRUE(
      ev::evaluate_scene(ls, *ev::keypoint_hints(ev::KeypointOptions{}), ev::EvalOptions{}, &r)
          .ok());
  ASSERT_EQ(r.methods.size(), 3u);
  const auto& sparse = r.methods[0].metrics;
  const auto& graph = r.methods[1];
  const auto& linear = r.methods[2];
  EXPECT_EQ(sparse.pred_valid, 500u);
  EXPECT_EQ(graph.metrics.pred_valid, sparse.pred_valid + graph.stats.filled);
  EXPECT_EQ(linear.metrics.pred_valid, sparse.pred_valid + linear.stats.filled);
  EXPECT_GT(graph.stats.edges, 0u);
  EXPECT_GT(graph.metrics.density, sparse.density);
  EXPECT_GT(linear.metrics.density, sparse.density);
  const auto summary = ev::summarize({r}, ev::EvalOptions{}.methods);
  EXPECT_DOUBLE_EQ(summary[1].mae, graph.metrics.mae);
}

// ---- vhx eval ---------------------------------------------------------------------------

struct CliResult {
  int code;
  std::string out, err;
};

CliResult vhx_run(const std::string& args, const Tmp& t) {
  const std::string cmd =
      "'" VHX_CLI_PATH "' " + args + " >'" + (t / "o.txt") + "' 2>'" + (t / "e.txt") + "'";
  const int status = std::system(cmd.c_str());
  return CliResult{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(t / "o.txt"),
                   slurp(t / "e.txt")};
}

TEST(EvalCli, ABrokenSceneIsReportedAndTheOthersGoOn) {
  REQUIRE_DATA();
  Tmp t;
  std::string list;
  {
    std::ifstream in(data_dir() + "/scenes.tsv");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("middlebury2003/", 0) == 0) list += line + "\n";
    }
  }
  list += "broken/scene\tmissing/left.png\tmissing/right.png\tmissing/gt.png\tpng:4\t-\n";
  // Paths in a list are relative to its folder: point them at the data set.
  std::string abs;
  std::istringstream ls(list);
  std::string line;
  while (std::getline(ls, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) f.push_back(x);
    for (int k : {1, 2, 3}) f[k] = data_dir() + "/" + f[k];
    if (f[5] != "-") f[5] = data_dir() + "/" + f[5];
    abs += f[0] + "\t" + f[1] + "\t" + f[2] + "\t" + f[3] + "\t" + f[4] + "\t" + f[5] + "\n";
  }
  write(t / "list.tsv", abs);
  CliResult r = vhx_run("eval --scenes '" + (t / "list.tsv") + "' --out '" + (t / "out") + "'", t);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("scene broken/scene failed:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 of 3 scene(s) failed"), std::string::npos) << r.err;
  for (const char* s :
       {"middlebury2003/teddy", "middlebury2003/cones", "mean (2 scenes)", "broken/scene"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  }
  const std::string json = slurp(t / "out/results.json");
  EXPECT_NE(json.find("\"scene\": \"broken/scene\", \"ok\": false"), std::string::npos);
  EXPECT_NE(json.find("\"mean\": {\"sparse\": {\"scenes\": 2"), std::string::npos)
      << json.substr(0, 300);
  EXPECT_TRUE(fs::exists(t / "out/figures/middlebury2003_teddy.png"));
  EXPECT_TRUE(fs::exists(t / "out/hints/middlebury2003_cones.npy"));
  EXPECT_FALSE(fs::exists(t / "out/figures/broken_scene.png"));
  const std::string csv = slurp(t / "out/results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 2 * 3 + 1);

  // The saved hints, read back as a file source, give the same sparse rows.
  fs::create_directories(t / "again");
  CliResult again = vhx_run("eval --scenes '" + (t / "list.tsv") + "' --hints file --hints-dir '" +
                                (t / "out/hints") + "' --methods sparse --json",
                            t);
  EXPECT_EQ(again.code, 1);  // the broken scene still fails
  const std::size_t a = json.find("\"middlebury2003/teddy\""),
                    b = again.out.find("\"middlebury2003/teddy\"");
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  const auto mae_after = [](const std::string& s, std::size_t from) {
    const std::size_t k = s.find("\"mae\": ", from);
    return s.substr(k, s.find(',', k) - k);
  };
  EXPECT_EQ(mae_after(json, a), mae_after(again.out, b));
}

TEST(EvalCli, LidarOnAKittiFolderAndUsageErrors) {
  REQUIRE_DATA();
  Tmp t;
  const std::string k = data_dir() + "/kitti2015/000046_10";
  for (const char* sub : {"image_2", "image_3", "disp_occ_0"}) {
    fs::create_directories(t / (std::string("kitti/") + sub));
    fs::create_symlink(k + "/" + sub + "/000046_10.png",
                       t / (std::string("kitti/") + sub + "/000046_10.png"));
  }
  CliResult r =
      vhx_run("eval --kitti '" + (t / "kitti") + "' --hints lidar --density 5% --radius 20", t);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("kitti/000046_10"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("23288"), std::string::npos) << r.out;  // 5% of 1242 x 375
  r = vhx_run("eval --kitti x --middlebury y", t);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("exactly one of --scenes, --kitti and --middlebury"), std::string::npos)
      << r.err;
  r = vhx_run("eval --kitti '" + (t / "kitti") + "' --hints radar", t);
  EXPECT_NE(r.err.find("--hints: 'radar'"), std::string::npos) << r.err;
  r = vhx_run("eval --kitti '" + (t / "kitti") + "' --hints lidar --density 140%", t);
  EXPECT_NE(r.err.find("--density: 140% is not between 0 and 1"), std::string::npos) << r.err;
  r = vhx_run("eval --kitti '" + (t / "kitti") + "' --density 5%", t);  // keypoints by default
  EXPECT_NE(r.err.find("--density is for --hints lidar"), std::string::npos) << r.err;
  r = vhx_run("eval --kitti '" + (t / "kitti") + "' --hints lidar --count 9", t);
  EXPECT_NE(r.err.find("--count is for --hints keypoints"), std::string::npos) << r.err;
  r = vhx_run("eval --kitti '" + (t / "kitti") + "' --methods sparse,cubic", t);
  EXPECT_NE(r.err.find("unknown method 'cubic'"), std::string::npos) << r.err;
}

}  // namespace
