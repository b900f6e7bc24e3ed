// Property tests on seeded random inputs: the nanoflann candidate search finds
// exactly the edges of a brute-force O(N^2) search, and the expansion equals
// an independent per-pixel minimum-key oracle.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <new>
#include <random>
#include <thread>

#include "core/detail/thread_slot.h"
#include "oracle.h"
#include "test_util.h"
#include "vhx/graph.h"

using vhx::GraphOptions;
using vhx::HintMap;

namespace {

struct Case {
  int rows, cols;
  double density;
  float radius;
  bool gate;
  vhx::EdgeOrder order;
};

std::vector<Case> random_cases(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<Case> cases;
  const float radii[] = {1.f, 1.5f, 2.f, 3.f, 4.5f, 8.f, 12.5f, 20.f};
  for (int k = 0; k < n; ++k) {
    Case c;
    c.rows = 1 + static_cast<int>(rng() % 60);
    c.cols = 1 + static_cast<int>(rng() % 80);
    c.density = std::array<double, 5>{0.01, 0.05, 0.15, 0.4, 0.9}[rng() % 5];
    c.radius = radii[rng() % 8];
    c.gate = rng() % 2 == 0;
    c.order = rng() % 2 ? vhx::EdgeOrder::kLength3d : vhx::EdgeOrder::kLength2d;
    cases.push_back(c);
  }
  return cases;
}

// The k-d tree's edges and the brute-force search's on frame h (no image).
struct TreeAndBrute {
  vhx::detail::EdgeList tree, brute;
};

TreeAndBrute tree_and_brute(const HintMap& h, float radius) {
  GraphOptions o;
  o.radius = radius;
  const auto p = vhx::detail::edge_params(o, nullptr);
  const auto nodes = vhx::detail::extract_nodes(h.view(), nullptr, 0);
  TreeAndBrute e;
  vhx_test::brute_force_edges(nodes, p, &e.brute);
  vhx::detail::find_edges_kdtree(nodes, p, 0, ~0ull, &e.tree);
  return e;
}

TEST(GraphProperties, KdTreeFindsExactlyTheBruteForceEdges) {
  std::mt19937 rng(1234);
  for (const Case& c : random_cases(300, 99)) {
    HintMap h = vhx_test::random_hints(rng, c.rows, c.cols, c.density);
    vhx::Image img = vhx_test::random_image(rng, c.rows, c.cols, 3);
    GraphOptions o;
    o.radius = c.radius;
    o.order = c.order;
    vhx::ImageView iv = img.view();
    const auto p = vhx::detail::edge_params(o, c.gate ? &iv : nullptr);
    const auto nodes = vhx::detail::extract_nodes(h.view(), c.gate ? &iv : nullptr, 0);
    vhx::detail::EdgeList brute, tree;
    vhx_test::brute_force_edges(nodes, p, &brute);
    const std::uint64_t n = vhx::detail::find_edges_kdtree(nodes, p, 0, ~0ull, &tree);
    ASSERT_EQ(n, brute.key.size());
    ASSERT_EQ(tree.i, brute.i) << c.rows << "x" << c.cols << " R=" << c.radius;
    ASSERT_EQ(tree.j, brute.j);
    ASSERT_EQ(tree.key, brute.key);
  }
}

// Dense hints share searches a block of nodes at a time (find_edges_kdtree's
// groups); a band whose candidates outgrow the pool's cap, and every band
// after it, search node by node. Whatever the cap (none, mid-frame, the
// first band), the edges are the brute force's.
TEST(GraphProperties, KdTreeGroupsFallBackNodeByNodeAtThePoolCap) {
  std::mt19937 rng(2468);
  // (density, radius): blocks of 1 x 4, 3 x 12 and 6 x 24 pixels.
  const std::pair<double, float> runs[] = {{0.5, 5.f},   {0.5, 9.f},   {0.05, 9.f},
                                           {0.05, 16.f}, {0.02, 16.f}, {0.02, 20.f}};
  for (int trial = 0; trial < 6; ++trial) {
    HintMap h = vhx_test::random_hints(rng, 70, 110, runs[trial].first);
    GraphOptions o;
    o.radius = runs[trial].second;
    const auto p = vhx::detail::edge_params(o, nullptr);
    const auto nodes = vhx::detail::extract_nodes(h.view(), nullptr, 0);
    vhx::detail::EdgeList brute;
    vhx_test::brute_force_edges(nodes, p, &brute);
    std::size_t most = 0;
    for (std::size_t cap :
         {std::size_t{1} << 30, std::size_t{4000}, std::size_t{300}, std::size_t{0}}) {
      vhx::detail::CpuGraphScratch sc;
      sc.pool_cap = cap;
      vhx::detail::EdgeList tree;
      const std::uint64_t n = vhx::detail::find_edges_kdtree(nodes, p, 0, ~0ull, &tree, &sc);
      ASSERT_EQ(n, brute.key.size()) << "trial " << trial << " cap " << cap;
      ASSERT_EQ(tree.i, brute.i) << "trial " << trial << " cap " << cap;
      ASSERT_EQ(tree.j, brute.j);
      ASSERT_EQ(tree.key, brute.key);
      // The groups ran (their pool grew) unless the cap stopped them.
      if (cap == (std::size_t{1} << 30)) most = sc.pool.capacity();
      if (cap == 0) {
        EXPECT_LT(sc.pool.capacity(), most) << "trial " << trial;
      }
    }
    EXPECT_GT(most, 0u) << "no groups in trial " << trial;
  }
}

// The k-d tree works in float32: on disparities from 1e-30 to 3e38,
// clustered where their squares and differences overflow float32, it still
// finds exactly the brute-force edges.
TEST(GraphProperties, KdTreeFindsTheEdgesOfHugeDisparities) {
  std::mt19937 rng(4321);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int trial = 0; trial < 40; ++trial) {
    HintMap h(30, 50);
    const float centre = std::pow(10.f, -30.f + 68.5f * u(rng));
    for (int r = 0; r < h.rows(); ++r) {
      for (int c = 0; c < h.cols(); ++c) {
        const float p = u(rng);
        if (p < 0.25f) {
          h.at(r, c) = std::min(3e38f, centre * (1.f + (u(rng) - 0.5f) * 1e-6f));
        } else if (p < 0.35f) {
          h.at(r, c) = std::min(3e38f, centre + static_cast<float>(rng() % 9));
        } else if (p < 0.45f) {
          h.at(r, c) = std::pow(10.f, -30.f + 68.5f * u(rng));
        }
      }
    }
    const TreeAndBrute e = tree_and_brute(h, trial % 2 == 0 ? 4.f : 11.f);
    ASSERT_EQ(e.tree.key, e.brute.key) << "centre " << centre;
  }
}

TEST(GraphProperties, NearTheRadiusBoundaryTheFloatTestDecides) {
  // Pairs whose s lies within a few ulps of R*R: the candidate search must
  // hand every one of them to the exact test.
  std::mt19937 rng(77);
  for (float radius : {3.f, 8.f, 8.5f, 20.f}) {
    HintMap h(24, 40);
    const float r2 = radius * radius;
    for (int k = 0; k < 120; ++k) {
      const int r = static_cast<int>(rng() % 20), c = static_cast<int>(rng() % 30);
      const int dr = static_cast<int>(rng() % 4), dc = 3 + static_cast<int>(rng() % 7);
      const float base = 5.f + static_cast<float>(rng() % 50);
      const float q = static_cast<float>(dr * dr + dc * dc);
      if (q >= r2) continue;
      float d = base + std::sqrt(r2 - q);
      for (int u = static_cast<int>(rng() % 5) - 2; u != 0; u += (u > 0 ? -1 : 1)) {
        d = std::nextafter(d, u > 0 ? 1e9f : 0.f);
      }
      h.at(r, c) = base;
      if (r + dr < 24 && c + dc < 40) h.at(r + dr, c + dc) = d;
    }
    const TreeAndBrute e = tree_and_brute(h, radius);
    EXPECT_EQ(e.tree.key, e.brute.key) << "R=" << radius;
  }
}

TEST(GraphProperties, HugeDisparities) {
  HintMap h(3, 12);
  h.at(0, 0) = 3e38f;
  h.at(0, 4) = 3e38f;   // dd = 0: an edge
  h.at(2, 0) = 1e-30f;  // tiny but a hint
  h.at(2, 5) = 2e-30f;
  h.at(1, 8) = 1e30f;
  h.at(1, 11) = 1.f;  // dd^2 overflows to inf: no edge
  vhx::ExpandStats got, want;
  HintMap oracle = vhx_test::oracle_expand(h, nullptr, GraphOptions{}, &want);
  HintMap out(3, 12);
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), GraphOptions{}, &got).ok());
  EXPECT_TRUE(vhx_test::SameBits(out.view(), oracle.view()));
  EXPECT_EQ(got, want);
  // (0,0)-(0,4) with dd = 0; (2,0)-(2,5); and (1,11)-(2,5): q = 37, dd ~ -1.
  // (1,8)-(1,11) is not one: dd^2 = 1e60 overflows float32 to inf > R*R.
  EXPECT_EQ(got.edges, 3u);
  EXPECT_EQ(out.at(0, 2), 3e38f);
  for (float v : out.values()) EXPECT_TRUE(v == 0.f || (v > 0.f && std::isfinite(v)));
}

TEST(GraphProperties, ExpansionEqualsTheMinimumKeyOracle) {
  std::mt19937 rng(4321);
  for (const Case& c : random_cases(250, 7)) {
    HintMap h = vhx_test::random_hints(rng, c.rows, c.cols, c.density);
    vhx::Image img = vhx_test::random_image(rng, c.rows, c.cols, 3);
    GraphOptions o;
    o.radius = c.radius;
    o.order = c.order;
    vhx::ExpandStats want, got;
    HintMap oracle = vhx_test::oracle_expand(h, c.gate ? &img : nullptr, o, &want);
    HintMap out(c.rows, c.cols);
    vhx::ImageView iv = img.view();
    ASSERT_TRUE(vhx::graph_expand(h.view(), c.gate ? &iv : nullptr, out.view(), o, &got).ok());
    ASSERT_TRUE(vhx_test::SameBits(out.view(), oracle.view()))
        << c.rows << "x" << c.cols << " density " << c.density << " R=" << c.radius;
    ASSERT_EQ(got, want);
    for (float v : out.values()) ASSERT_TRUE(v == 0.f || (v > 0.f && std::isfinite(v)));
  }
}

// Frames the CPU draws by the per-pixel minimum (an edge or more for every
// 16 pixels) keep a window of 4 (span + 1) rows that slides down the frame:
// tall frames with short edges slide it many times, at every span; and
// lines of over 1,024 steps take the other line walker there.
TEST(GraphProperties, DenseFramesEqualTheOracleWhereTheirWindowSlides) {
  std::mt19937 rng(99);
  for (int k = 0; k < 24; ++k) {
    const int rows = 120 + static_cast<int>(rng() % 200), cols = 5 + static_cast<int>(rng() % 40);
    HintMap h = vhx_test::random_hints(rng, rows, cols, k % 2 ? 0.3 : 0.6);
    GraphOptions o;
    o.radius = std::array<float, 6>{3.f, 4.5f, 6.f, 9.f, 12.f, 20.f}[k % 6];
    vhx::ExpandStats want, got;
    HintMap oracle = vhx_test::oracle_expand(h, nullptr, o, &want);
    HintMap out(rows, cols);
    ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), o, &got).ok());
    ASSERT_TRUE(vhx::detail::rasterises_dense(got.edges, rows, cols)) << k << " " << got.edges;
    ASSERT_TRUE(vhx_test::SameBits(out.view(), oracle.view()))
        << rows << "x" << cols << " R=" << o.radius;
    ASSERT_EQ(got, want);
  }
  // Two rows of 1,100 columns: a cluster of 24 hints at the left (enough
  // edges to draw by the minimum) and one hint at the far right, whose
  // edges of 1,077 steps and more are the only ones over the pixels between.
  HintMap h(2, 1100);
  for (int k = 0; k < 12; ++k) {
    h.at(0, 2 * k) = 10.f + 0.37f * k;
    h.at(1, 2 * k + 1) = 11.f + 0.21f * k;
  }
  h.at(1, 1099) = 30.f;
  GraphOptions o;
  o.radius = 1200.f;
  vhx::ExpandStats want, got;
  HintMap oracle = vhx_test::oracle_expand(h, nullptr, o, &want);
  HintMap out(2, 1100);
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), o, &got).ok());
  ASSERT_TRUE(vhx::detail::rasterises_dense(got.edges, 2, 1100)) << got.edges;
  ASSERT_TRUE(vhx_test::SameBits(out.view(), oracle.view()));
  ASSERT_EQ(got, want);
  ASSERT_GT(out.at(0, 300), 10.f);   // drawn by the edge (0, 22) - (1, 1099)
  ASSERT_GT(out.at(1, 1000), 11.f);  // by (1, 23) - (1, 1099)
}

TEST(GraphProperties, GraphEdgesAreInRankOrder) {
  std::mt19937 rng(5);
  HintMap h = vhx_test::random_hints(rng, 30, 40, 0.2);
  std::vector<vhx::GraphEdge> edges;
  ASSERT_TRUE(vhx::graph_edges(h.view(), nullptr, GraphOptions{}, &edges).ok());
  ASSERT_GT(edges.size(), 20u);
  for (std::size_t k = 1; k < edges.size(); ++k) {
    const auto& a = edges[k - 1];
    const auto& b = edges[k];
    const bool ordered = a.s < b.s || (a.s == b.s && (a.i < b.i || (a.i == b.i && a.j < b.j)));
    ASSERT_TRUE(ordered) << k;
    ASSERT_LT(b.i, b.j);
    ASSERT_LE(b.s, 64.f);
    ASSERT_GT(b.q, 2u);
  }
}

// Enough edges for the radix sort (2,048 and more), with many ties of q
// (length2d) and of s: the order is still the total key (s or q, i, j).
TEST(GraphProperties, ManyEdgesAreInRankOrderInBothOrders) {
  std::mt19937 rng(6);
  HintMap h = vhx_test::random_hints(rng, 120, 160, 0.2);
  for (vhx::EdgeOrder order : {vhx::EdgeOrder::kLength3d, vhx::EdgeOrder::kLength2d}) {
    GraphOptions o;
    o.order = order;
    std::vector<vhx::GraphEdge> edges;
    ASSERT_TRUE(vhx::graph_edges(h.view(), nullptr, o, &edges).ok());
    ASSERT_GT(edges.size(), 20000u);
    std::size_t ties = 0;
    for (std::size_t k = 1; k < edges.size(); ++k) {
      const auto& a = edges[k - 1];
      const auto& b = edges[k];
      const bool three = order == vhx::EdgeOrder::kLength3d;
      const bool tie = three ? a.s == b.s : a.q == b.q;
      const bool less = three ? a.s < b.s : a.q < b.q;
      ties += tie;
      ASSERT_TRUE(less || (tie && (a.i < b.i || (a.i == b.i && a.j < b.j)))) << k;
    }
    EXPECT_GT(ties, edges.size() / 10);  // the stable order among equal lengths is tested
  }
}

}  // namespace

namespace {

// The plain call's thread workspace: it keeps a frame's buffers (a second
// call on the frame grows nothing and gives the same bits), frees them
// when they outgrow the keep limit, starts again empty after release(), and
// each thread has its own.
TEST(GraphProperties, PlainCallsKeepAThreadWorkspaceWhileItIsSmall) {
  std::mt19937 rng(26);
  HintMap h = vhx_test::random_hints(rng, 120, 160, 0.2);
  GraphOptions o;
  o.radius = 10.f;
  vhx::ExpandStats want;
  HintMap oracle = vhx_test::oracle_expand(h, nullptr, o, &want);
  ASSERT_NE(vhx::thread_cpu_workspace(), nullptr);
  vhx::CpuWorkspace& ws = *vhx::thread_cpu_workspace();
  ws.release();
  auto expand = [&] {
    HintMap out(h.rows(), h.cols(), 3.f);
    vhx::ExpandStats got;
    EXPECT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), o, &got).ok());
    EXPECT_TRUE(vhx_test::SameBits(out.view(), oracle.view()));
    EXPECT_EQ(got, want);
  };
  expand();
  const std::size_t held = ws.bytes();
  EXPECT_GT(held, 0u);
  EXPECT_LE(held, vhx::kThreadCpuWorkspaceKeep);
  expand();
  EXPECT_EQ(ws.bytes(), held) << "the second call on one frame grew the thread's workspace";
  std::size_t other = 1;
  std::thread([&] {
    vhx::CpuWorkspace* w = vhx::thread_cpu_workspace();
    other = w != nullptr && w != &ws ? w->bytes() : 1;
  }).join();
  EXPECT_EQ(other, 0u) << "a new thread's workspace is not empty";
  // Over the keep limit: the call's buffers are freed at its end.
  vhx::detail::set_thread_cpu_workspace_keep(held - 1);
  expand();
  EXPECT_EQ(ws.bytes(), 0u);
  vhx::detail::set_thread_cpu_workspace_keep(vhx::kThreadCpuWorkspaceKeep);
  expand();
  EXPECT_EQ(ws.bytes(), held);
  ws.release();
  EXPECT_EQ(ws.bytes(), 0u);
  expand();
}

// The per-thread slot behind the thread workspaces (detail::ThreadSlot): one
// object a thread, the same at every call on it, made only when asked for,
// destroyed when its thread exits, and nullptr (not an exception or an
// abort) when the object cannot be made, after which a later call makes it.
struct SlotProbe {
  static std::atomic<int> alive;
  static std::atomic<bool> fail;
  SlotProbe() {
    if (fail.load()) throw std::bad_alloc();
    ++alive;
  }
  ~SlotProbe() { --alive; }
  int value = 0;
};
std::atomic<int> SlotProbe::alive{0};
std::atomic<bool> SlotProbe::fail{false};

TEST(GraphProperties, ThreadSlotsGiveEachThreadItsOwnObjectAndFreeItAtExit) {
  static vhx::detail::ThreadSlot<SlotProbe> slot;
  EXPECT_EQ(slot.peek(), nullptr);
  SlotProbe::fail = true;
  EXPECT_EQ(slot.get(), nullptr) << "a constructor that throws must give nullptr";
  EXPECT_EQ(slot.peek(), nullptr);
  SlotProbe::fail = false;
  SlotProbe* mine = slot.get();
  ASSERT_NE(mine, nullptr);
  EXPECT_EQ(slot.get(), mine);
  EXPECT_EQ(slot.peek(), mine);
  mine->value = 7;
  EXPECT_EQ(SlotProbe::alive.load(), 1);
  SlotProbe* theirs[2] = {nullptr, nullptr};
  int seen_value = -1, alive_inside = 0;
  std::thread([&] {
    theirs[0] = slot.get();
    theirs[1] = slot.get();
    seen_value = theirs[0] != nullptr ? theirs[0]->value : -1;
    alive_inside = SlotProbe::alive.load();
  }).join();
  ASSERT_NE(theirs[0], nullptr);
  EXPECT_NE(theirs[0], mine);
  EXPECT_EQ(theirs[1], theirs[0]);
  EXPECT_EQ(seen_value, 0) << "a new thread saw another thread's object";
  EXPECT_EQ(alive_inside, 2);
  EXPECT_EQ(SlotProbe::alive.load(), 1) << "the thread's object outlived its thread";
  EXPECT_EQ(slot.get(), mine);
  EXPECT_EQ(mine->value, 7);
  // A thread that never asks makes nothing.
  std::thread([&] { EXPECT_EQ(slot.peek(), nullptr); }).join();
  EXPECT_EQ(SlotProbe::alive.load(), 1);
}

// One CpuWorkspace through a run of frames that grow, shrink and come in
// stacks: every result equals the plain call's and the oracle's, bit for
// bit, with the same statistics; the workspace grows to the largest frame
// and then stays; an over-budget call fails as the plain one does and writes
// nothing; release and moves leave a workspace that still works.
TEST(GraphProperties, CpuWorkspaceCallsEqualPlainCalls) {
  std::mt19937 rng(8);
  vhx::CpuWorkspace ws;
  EXPECT_EQ(ws.bytes(), 0u);
  const int sizes[][2] = {{90, 120}, {7, 9}, {150, 200}, {1, 1}, {60, 80}, {150, 200}};
  struct Frame {
    HintMap h;
    vhx::Image img;
    GraphOptions o;
    HintMap plain;
  };
  std::vector<Frame> seen;
  for (int k = 0; k < 6; ++k) {
    const int rows = sizes[k][0], cols = sizes[k][1];
    HintMap h = vhx_test::random_hints(rng, rows, cols, k % 2 ? 0.3 : 0.08);
    vhx::Image img = vhx_test::random_image(rng, rows, cols, 3);
    vhx::ImageView iv = img.view();
    GraphOptions o;
    o.radius = k % 3 == 0 ? 12.f : 6.f;
    o.order = k % 2 ? vhx::EdgeOrder::kLength2d : vhx::EdgeOrder::kLength3d;
    vhx::ExpandStats want, plain_stats, got;
    HintMap oracle = vhx_test::oracle_expand(h, &img, o, &want);
    HintMap plain(rows, cols), out(rows, cols, 7.f);
    ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, plain.view(), o, &plain_stats).ok());
    ASSERT_TRUE(vhx::graph_expand(ws, h.view(), &iv, out.view(), o, &got).ok()) << k;
    ASSERT_TRUE(vhx_test::SameBits(out.view(), plain.view())) << k;
    ASSERT_TRUE(vhx_test::SameBits(out.view(), oracle.view())) << k;
    EXPECT_EQ(got, plain_stats);
    EXPECT_EQ(got, want);
    seen.push_back(Frame{std::move(h), std::move(img), o, std::move(plain)});
  }
  // Every frame again: the buffers have held each of them, so nothing grows.
  const std::size_t held = ws.bytes();
  EXPECT_GT(held, 0u);
  for (Frame& f : seen) {
    vhx::ImageView iv = f.img.view();
    HintMap out(f.h.rows(), f.h.cols());
    ASSERT_TRUE(vhx::graph_expand(ws, f.h.view(), &iv, out.view(), f.o).ok());
    ASSERT_TRUE(vhx_test::SameBits(out.view(), f.plain.view()));
    EXPECT_EQ(ws.bytes(), held) << "a frame seen before grew the workspace";
  }

  // A stack of three frames (the middle one empty) in one call, against the
  // plain call on the same stack.
  const int rows = 40, cols = 50;
  std::vector<float> stack(3 * rows * cols, 0.f), a(stack.size()), b(stack.size(), 3.f);
  for (int f : {0, 2}) {
    HintMap h = vhx_test::random_hints(rng, rows, cols, 0.2);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) stack[(f * rows + r) * cols + c] = h.at(r, c);
  }
  auto view = [&](std::vector<float>& v) {
    vhx::HintMapView m{v.data(), rows, cols, cols * sizeof(float)};
    m.frames = 3;
    return m;
  };
  vhx::HintMapView sv = view(stack);
  vhx::ExpandStats sa, sb;
  ASSERT_TRUE(vhx::graph_expand(sv, nullptr, view(a), GraphOptions{}, &sa).ok());
  ASSERT_TRUE(vhx::graph_expand(ws, sv, nullptr, view(b), GraphOptions{}, &sb).ok());
  EXPECT_EQ(a, b);
  EXPECT_EQ(sa, sb);
  EXPECT_GT(sa.filled, 0u);

  // Over the edge budget: the same error and `needed` as the plain call,
  // and nothing written.
  GraphOptions tight;
  tight.max_edges = sa.edges - 1;
  std::vector<float> keep(stack.size(), 5.f);
  const vhx::Status plain_s = vhx::graph_expand(sv, nullptr, view(keep), tight);
  const vhx::Status ws_s = vhx::graph_expand(ws, sv, nullptr, view(keep), tight);
  EXPECT_EQ(ws_s.code(), vhx::Code::kCapacityExceeded);
  EXPECT_EQ(ws_s.message(), plain_s.message());
  EXPECT_EQ(ws_s.needed(), sa.edges);
  for (float v : keep) ASSERT_EQ(v, 5.f);

  // A bad argument names the problem as the plain call does.
  HintMap small(3, 3);
  const vhx::Status bad = vhx::graph_expand(ws, sv, nullptr, small.view(), GraphOptions{});
  EXPECT_EQ(bad.code(), vhx::graph_expand(sv, nullptr, small.view(), GraphOptions{}).code());
  EXPECT_FALSE(bad.ok());

  // Moves and release.
  vhx::CpuWorkspace moved(std::move(ws));
  EXPECT_GT(moved.bytes(), 0u);
  EXPECT_EQ(ws.bytes(), 0u);  // NOLINT(bugprone-use-after-move): a moved-from workspace is empty
  std::fill(b.begin(), b.end(), 0.f);
  ASSERT_TRUE(vhx::graph_expand(ws, sv, nullptr, view(b), GraphOptions{}, &sb).ok());
  EXPECT_EQ(a, b);
  moved.release();
  EXPECT_EQ(moved.bytes(), 0u);
  std::fill(b.begin(), b.end(), 0.f);
  ASSERT_TRUE(vhx::graph_expand(moved, sv, nullptr, view(b), GraphOptions{}, &sb).ok());
  EXPECT_EQ(a, b);
}

}  // namespace
