// Hand-checked cases for every rule of the graph expansion (spec section 1),
// run on every backend of the build.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "oracle.h"
#include "test_util.h"
#include "vhx/graph.h"

using vhx::Backend;
using vhx::ExpandStats;
using vhx::GraphOptions;
using vhx::HintMap;
using vhx::Image;
using vhx_test::BackendTest;

namespace {

class GraphRules : public BackendTest {
 protected:
  // Expands `h` (with an optional image) and returns the output.
  HintMap expand(const HintMap& h, const GraphOptions& o = GraphOptions{},
                 const Image* img = nullptr, ExpandStats* st = nullptr) {
    HintMap out(h.rows(), h.cols(), -7.f);  // poison: every pixel must be written
    vhx::ImageView iv;
    if (img != nullptr) iv = img->view();
    const vhx::Status s =
        vhx::graph_expand(h.view(), img ? &iv : nullptr, out.view(), o, st, backend());
    EXPECT_TRUE(s.ok()) << s.to_string();
    return out;
  }
  // Pixels other than `except` must equal the (sanitised) input.
  static void expect_unchanged_elsewhere(const HintMap& in, const HintMap& out,
                                         const std::vector<std::pair<int, int>>& except) {
    for (int r = 0; r < in.rows(); ++r) {
      for (int c = 0; c < in.cols(); ++c) {
        bool skip = false;
        for (auto [er, ec] : except) skip |= (er == r && ec == c);
        if (skip) continue;
        const float v = in.at(r, c);
        const float want = (v > 0.f && std::isfinite(v)) ? v : 0.f;
        EXPECT_EQ(out.at(r, c), want) << "pixel (" << r << "," << c << ")";
      }
    }
  }
};

TEST_P(GraphRules, SpecWorkedExampleSameRow) {
  HintMap h(5, 12);
  h.at(2, 5) = 10.f;
  h.at(2, 9) = 14.f;
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(out.at(2, 6), 11.f);
  EXPECT_EQ(out.at(2, 7), 12.f);
  EXPECT_EQ(out.at(2, 8), 13.f);
  expect_unchanged_elsewhere(h, out, {{2, 6}, {2, 7}, {2, 8}});
  EXPECT_EQ(st.nodes, 2u);
  EXPECT_EQ(st.edges, 1u);
  EXPECT_EQ(st.filled, 3u);
}

// Radii above 4096: float(q) no longer represents every integer, so a
// search window taken from sqrt(R*R) misses pairs the float32 test accepts
// (issue 8). Every backend agrees with the brute-force oracle at every radius
// vhx accepts.
TEST_P(GraphRules, LargeRadiiOnOneRowMapsMatchTheOracle) {
  struct Case {
    int cols;
    float radius;
    int a, b;   // hint columns
    int edges;  // what the float32 test decides
  };
  for (const Case& c : {Case{4098, 4097.f, 0, 4097, 1}, Case{4098, 4096.9f, 0, 4097, 0},
                        Case{65536, 65535.f, 0, 65535, 1}, Case{65537, 65535.f, 0, 65536, 0},
                        Case{20001, 20000.f, 0, 20000, 1}}) {
    HintMap h(1, c.cols);
    h.at(0, c.a) = 3.f;
    h.at(0, c.b) = 3.f;  // dd = 0: s = float(q), the boundary case
    GraphOptions o;
    o.radius = c.radius;
    ExpandStats st, want_st;
    HintMap out = expand(h, o, nullptr, &st);
    HintMap want = vhx_test::oracle_expand(h, nullptr, o, &want_st);
    EXPECT_EQ(st.edges, static_cast<std::uint64_t>(c.edges)) << "R = " << c.radius;
    EXPECT_EQ(st, want_st) << "R = " << c.radius;
    EXPECT_TRUE(vhx_test::SameBits(out.view(), want.view())) << "R = " << c.radius;
    if (c.edges == 1) {
      EXPECT_EQ(st.filled, static_cast<std::uint64_t>(c.b - c.a - 1));
    }
  }
  // Many long edges on one and two rows, random disparities.
  std::mt19937 rng(4097);
  for (float radius : {4097.f, 9000.5f, 65535.f}) {
    for (int rows : {1, 2}) {
      HintMap h(rows, 70000);
      const int span = std::min(70000, static_cast<int>(2 * radius));
      for (int k = 0; k < 24; ++k) {
        h.at(static_cast<int>(rng() % rows), static_cast<int>(rng() % span)) =
            std::uniform_real_distribution<float>(1.f, 500.f)(rng);
      }
      GraphOptions o;
      o.radius = radius;
      o.order = rng() % 2 ? vhx::EdgeOrder::kLength2d : vhx::EdgeOrder::kLength3d;
      ExpandStats st, want_st;
      HintMap out = expand(h, o, nullptr, &st);
      HintMap want = vhx_test::oracle_expand(h, nullptr, o, &want_st);
      EXPECT_EQ(st, want_st) << "R = " << radius << ", " << rows << " row(s)";
      EXPECT_GT(st.edges, 10u);
      EXPECT_TRUE(vhx_test::SameBits(out.view(), want.view()))
          << "R = " << radius << ", " << rows << " row(s)";
    }
  }
}

TEST_P(GraphRules, SameRowIsDrawnBetweenItsHintsWhicheverSideIsHigher) {
  // The paper's listing draws same-row edges leftwards, away from the second
  // hint; vhx draws them between the two hints.
  HintMap h(1, 10);
  h.at(0, 3) = 20.f;
  h.at(0, 7) = 16.f;
  HintMap out = expand(h);
  EXPECT_EQ(out.at(0, 4), 19.f);
  EXPECT_EQ(out.at(0, 5), 18.f);
  EXPECT_EQ(out.at(0, 6), 17.f);
  expect_unchanged_elsewhere(h, out, {{0, 4}, {0, 5}, {0, 6}});
}

TEST_P(GraphRules, SameColumn) {
  HintMap h(7, 5);
  h.at(1, 3) = 10.f;
  h.at(5, 3) = 12.f;  // q = 16, dd = 2, s = 20
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(out.at(2, 3), 10.5f);
  EXPECT_EQ(out.at(3, 3), 11.f);
  EXPECT_EQ(out.at(4, 3), 11.5f);
  expect_unchanged_elsewhere(h, out, {{2, 3}, {3, 3}, {4, 3}});
  EXPECT_EQ(st.filled, 3u);
}

TEST_P(GraphRules, Diagonal45) {
  HintMap h(4, 4);
  h.at(0, 0) = 5.f;
  h.at(3, 3) = 8.f;  // q = 18, dd = 3, s = 27; t = 1/3, 2/3 in float32
  HintMap out = expand(h);
  EXPECT_EQ(out.at(1, 1), 6.f);
  EXPECT_EQ(out.at(2, 2), 7.f);
  expect_unchanged_elsewhere(h, out, {{1, 1}, {2, 2}});
}

TEST_P(GraphRules, SlantedLineRightwardsUsesFloorDivision) {
  HintMap h(3, 6);
  h.at(0, 0) = 10.f;
  h.at(2, 5) = 10.f;  // dr = 2, dc = 5, n = 5
  HintMap out = expand(h);
  // r = floor((4m + 5) / 10) = 0, 1, 1, 2;  c = m
  EXPECT_EQ(out.at(0, 1), 10.f);
  EXPECT_EQ(out.at(1, 2), 10.f);
  EXPECT_EQ(out.at(1, 3), 10.f);
  EXPECT_EQ(out.at(2, 4), 10.f);
  expect_unchanged_elsewhere(h, out, {{0, 1}, {1, 2}, {1, 3}, {2, 4}});
}

TEST_P(GraphRules, SlantedLineLeftwardsFloorsNegativeOffsets) {
  HintMap h(3, 6);
  h.at(0, 5) = 10.f;
  h.at(2, 0) = 15.f;  // node 0 = (0,5), node 1 = (2,0): dr = 2, dc = -5, dd = 5, s = 54
  HintMap out = expand(h);
  // c = 5 + floor((-10m + 5) / 10) = 4, 3, 2, 1;  r = 0, 1, 1, 2;  v = 10 + m
  EXPECT_EQ(out.at(0, 4), 11.f);
  EXPECT_EQ(out.at(1, 3), 12.f);
  EXPECT_EQ(out.at(1, 2), 13.f);
  EXPECT_EQ(out.at(2, 1), 14.f);
  expect_unchanged_elsewhere(h, out, {{0, 4}, {1, 3}, {1, 2}, {2, 1}});
}

TEST_P(GraphRules, AdjacentHintsMakeNoEdge) {
  HintMap h(4, 4);
  h.at(0, 0) = 10.f;
  h.at(0, 1) = 10.f;  // q = 1
  h.at(1, 2) = 10.f;  // q = 2 with (0,1)
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  // (0,0)-(1,2): q = 5 > 2 is an edge: n = 2, m = 1 -> (0 + floor(4/4), 0 + floor(6/4)) = (1, 1)
  EXPECT_EQ(st.edges, 1u);
  EXPECT_EQ(out.at(1, 1), 10.f);
  expect_unchanged_elsewhere(h, out, {{1, 1}});
}

TEST_P(GraphRules, RadiusBoundaryIsInclusive) {
  GraphOptions o;
  o.radius = 8.f;
  HintMap h(1, 9);
  h.at(0, 0) = 10.f;
  h.at(0, 8) = 10.f;  // s = 64 = R*R
  ExpandStats st;
  HintMap out = expand(h, o, nullptr, &st);
  EXPECT_EQ(st.edges, 1u);
  for (int c = 1; c < 8; ++c) EXPECT_EQ(out.at(0, c), 10.f) << c;

  h.at(0, 8) = 10.01f;  // s = 64 + 1e-4 > 64
  out = expand(h, o, nullptr, &st);
  EXPECT_EQ(st.edges, 0u);
  EXPECT_EQ(out.at(0, 4), 0.f);
}

TEST_P(GraphRules, RadiusTestRoundsInFloat32) {
  // dd = one ulp of 10 (9.5e-7): s = 64 + 9.1e-13 rounds to exactly 64 in
  // float32, so the edge is in. Evaluated in double it would be out.
  HintMap h(1, 9);
  h.at(0, 0) = 10.f;
  h.at(0, 8) = std::nextafter(10.f, 11.f);
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 1u);
  EXPECT_GT(out.at(0, 4), 0.f);
}

TEST_P(GraphRules, DisparityCountsTowardsTheRadius) {
  HintMap h(1, 5);
  h.at(0, 0) = 10.f;
  h.at(0, 4) = 18.f;  // q = 16, dd = 8: s = 80 > 64
  ExpandStats st;
  expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 0u);
  GraphOptions o;
  o.order = vhx::EdgeOrder::kLength2d;  // the order does not change which edges exist
  expand(h, o, nullptr, &st);
  EXPECT_EQ(st.edges, 0u);
}

TEST_P(GraphRules, EqualKeysBreakTiesByNodeNumbers) {
  // Two edges of equal length cross at (2,2): B = (node 0, node 3) vertical,
  // A = (node 1, node 2) horizontal. (16, 0, 3) < (16, 1, 2): B wins.
  HintMap h(5, 5);
  h.at(0, 2) = 20.f;  // node 0
  h.at(2, 0) = 10.f;  // node 1
  h.at(2, 4) = 10.f;  // node 2
  h.at(4, 2) = 20.f;  // node 3
  for (vhx::EdgeOrder order : {vhx::EdgeOrder::kLength3d, vhx::EdgeOrder::kLength2d}) {
    GraphOptions o;
    o.order = order;
    ExpandStats st;
    HintMap out = expand(h, o, nullptr, &st);
    EXPECT_EQ(st.edges, 2u);
    EXPECT_EQ(out.at(2, 2), 20.f);
    EXPECT_EQ(out.at(2, 1), 10.f);
    EXPECT_EQ(out.at(2, 3), 10.f);
    EXPECT_EQ(out.at(1, 2), 20.f);
    EXPECT_EQ(out.at(3, 2), 20.f);
    EXPECT_EQ(st.filled, 5u);
  }
}

TEST_P(GraphRules, Length3dAndLength2dRankDifferently) {
  // A: (2,0)-(2,4), q = 16, dd = 4, s = 32.  B: (0,2)-(5,2), q = 25, dd = 0,
  // s = 25. Both cover (2,2). By 3D length B is shorter; by 2D length A is.
  HintMap h(6, 5);
  h.at(0, 2) = 30.f;
  h.at(2, 0) = 10.f;
  h.at(2, 4) = 14.f;
  h.at(5, 2) = 30.f;
  GraphOptions o3;
  EXPECT_EQ(expand(h, o3).at(2, 2), 30.f);
  GraphOptions o2;
  o2.order = vhx::EdgeOrder::kLength2d;
  EXPECT_EQ(expand(h, o2).at(2, 2), 12.f);
}

TEST_P(GraphRules, ShorterEdgeWinsAPixelWhateverItsNodeNumbers) {
  // Long vertical edge (nodes 0, 3; s = 64) and short horizontal edge
  // (nodes 1, 2; s = 16) cross at (4,4). The long edge has the smaller first
  // node, but length ranks first.
  HintMap h(9, 7);
  h.at(0, 4) = 5.f;   // node 0
  h.at(4, 2) = 20.f;  // node 1
  h.at(4, 6) = 20.f;  // node 2
  h.at(8, 4) = 5.f;   // node 3
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 2u);
  EXPECT_EQ(out.at(4, 4), 20.f);
  EXPECT_EQ(out.at(3, 4), 5.f);
  EXPECT_EQ(out.at(5, 4), 5.f);
  EXPECT_EQ(out.at(4, 3), 20.f);
  EXPECT_EQ(st.filled, 9u);
}

TEST_P(GraphRules, InputHintsAreNeverOverwritten) {
  HintMap h(1, 9);
  h.at(0, 0) = 10.f;
  h.at(0, 4) = 99.f;  // too far in disparity to join either neighbour
  h.at(0, 8) = 10.f;
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 1u);  // (0,0)-(0,8) passes over the hint at (0,4)
  EXPECT_EQ(out.at(0, 4), 99.f);
  EXPECT_EQ(st.filled, 6u);
}

TEST_P(GraphRules, NonHintValuesReadAsEmptyAndCanBeFilled) {
  HintMap h(1, 8);
  h.at(0, 0) = 10.f;
  h.at(0, 1) = std::numeric_limits<float>::quiet_NaN();
  h.at(0, 2) = -3.f;
  h.at(0, 3) = std::numeric_limits<float>::infinity();
  h.at(0, 4) = 10.f;
  h.at(0, 6) = -std::numeric_limits<float>::infinity();
  h.at(0, 7) = 0.f;
  ExpandStats st;
  HintMap out = expand(h, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.nodes, 2u);
  for (int c = 0; c <= 4; ++c) EXPECT_EQ(out.at(0, c), 10.f) << c;
  EXPECT_EQ(out.at(0, 5), 0.f);
  EXPECT_EQ(out.at(0, 6), 0.f);  // -Inf becomes 0
  EXPECT_EQ(out.at(0, 7), 0.f);
}

TEST_P(GraphRules, EmptyAndHintFreeInputs) {
  HintMap empty;
  HintMap out0;
  ExpandStats st{5, 5, 5};
  EXPECT_TRUE(
      vhx::graph_expand(empty.view(), nullptr, out0.view(), GraphOptions{}, &st, backend()).ok());
  EXPECT_EQ(st, (ExpandStats{0, 0, 0}));

  // Rows of no pixels (a decoder can produce 5 x 0): nothing to write, and
  // no null row pointer reaches memset (found by fuzz_png16 under UBSan).
  HintMap no_cols(5, 0), out_nc(5, 0);
  st = ExpandStats{5, 5, 5};
  EXPECT_TRUE(
      vhx::graph_expand(no_cols.view(), nullptr, out_nc.view(), GraphOptions{}, &st, backend())
          .ok());
  EXPECT_EQ(st, (ExpandStats{0, 0, 0}));

  HintMap none(3, 4);
  none.at(1, 1) = std::nanf("");
  HintMap out = expand(none, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st, (ExpandStats{0, 0, 0}));
  for (float v : out.values()) EXPECT_EQ(v, 0.f);
}

TEST_P(GraphRules, OneRowAndOneColumnMaps) {
  HintMap row(1, 20);
  row.at(0, 2) = 3.f;
  row.at(0, 9) = 10.f;  // q = 49, dd = 7: s = 98 > 64 with R = 8
  row.at(0, 13) = 10.f;
  ExpandStats st;
  HintMap out = expand(row, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 1u);
  for (int c = 10; c < 13; ++c) EXPECT_EQ(out.at(0, c), 10.f);

  HintMap col(20, 1);
  col.at(2, 0) = 3.f;
  col.at(6, 0) = 5.f;  // q = 16, dd = 2
  out = expand(col, GraphOptions{}, nullptr, &st);
  EXPECT_EQ(st.edges, 1u);
  EXPECT_EQ(out.at(3, 0), 3.5f);
  EXPECT_EQ(out.at(4, 0), 4.f);
  EXPECT_EQ(out.at(5, 0), 4.5f);
}

TEST_P(GraphRules, PitchedRowsGiveTheSameResultAndPaddingIsUntouched) {
  std::mt19937 rng(7);
  HintMap h = vhx_test::random_hints(rng, 23, 31, 0.2);
  HintMap packed_out(h.rows(), h.cols());
  ExpandStats st_packed, st_pitched;
  ASSERT_TRUE(
      vhx::graph_expand(h.view(), nullptr, packed_out.view(), GraphOptions{}, &st_packed, backend())
          .ok());
  vhx_test::PitchedMap in(h, 5, 1e30f);  // padding holds values that would be hints
  HintMap zero(h.rows(), h.cols());
  vhx_test::PitchedMap out(zero, 3, -123.f);
  ASSERT_TRUE(
      vhx::graph_expand(in.view, nullptr, out.view, GraphOptions{}, &st_pitched, backend()).ok());
  EXPECT_TRUE(vhx_test::SameBits(out.packed().view(), packed_out.view()));
  EXPECT_EQ(st_packed, st_pitched);
  for (int r = 0; r < h.rows(); ++r) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(out.buf[r * (h.cols() + 3) + h.cols() + k], -123.f);
  }
}

TEST_P(GraphRules, InPlaceEqualsOutOfPlace) {
  std::mt19937 rng(11);
  HintMap h = vhx_test::random_hints(rng, 40, 50, 0.1);
  HintMap out(h.rows(), h.cols());
  ExpandStats a, b;
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), GraphOptions{}, &a, backend()).ok());
  HintMap inplace = h;
  ASSERT_TRUE(
      vhx::graph_expand(inplace.view(), nullptr, inplace.view(), GraphOptions{}, &b, backend())
          .ok());
  EXPECT_TRUE(vhx_test::SameBits(inplace.view(), out.view()));
  EXPECT_EQ(a, b);
}

TEST_P(GraphRules, FramesAreIndependentAndStatsAddUp) {
  std::mt19937 rng(5);
  const int rows = 17, cols = 26, frames = 3;
  std::vector<HintMap> single;
  std::vector<float> stack(static_cast<std::size_t>(rows) * cols * frames);
  ExpandStats want;
  std::vector<HintMap> outs;
  for (int f = 0; f < frames; ++f) {
    single.push_back(vhx_test::random_hints(rng, rows, cols, 0.15));
    std::copy(single[f].values().begin(), single[f].values().end(),
              stack.begin() + static_cast<std::ptrdiff_t>(f) * rows * cols);
    HintMap o(rows, cols);
    ExpandStats st;
    ASSERT_TRUE(
        vhx::graph_expand(single[f].view(), nullptr, o.view(), GraphOptions{}, &st, backend())
            .ok());
    want += st;
    outs.push_back(o);
  }
  std::vector<float> out_stack(stack.size(), -1.f);
  vhx::HintMapView in{stack.data(), rows, cols, cols * sizeof(float), frames};
  vhx::HintMapView out{out_stack.data(), rows, cols, cols * sizeof(float), frames};
  ExpandStats got;
  ASSERT_TRUE(vhx::graph_expand(in, nullptr, out, GraphOptions{}, &got, backend()).ok());
  EXPECT_EQ(got, want);
  for (int f = 0; f < frames; ++f)
    EXPECT_TRUE(vhx_test::SameBits(out.frame(f), outs[f].view())) << f;
}

TEST_P(GraphRules, EdgeBudgetFailsWithTheCountNeededAndWritesNothing) {
  std::mt19937 rng(3);
  HintMap h = vhx_test::random_hints(rng, 30, 30, 0.3);
  ExpandStats st;
  HintMap ref(h.rows(), h.cols());
  ASSERT_TRUE(
      vhx::graph_expand(h.view(), nullptr, ref.view(), GraphOptions{}, &st, backend()).ok());
  ASSERT_GT(st.edges, 10u);
  GraphOptions o;
  o.max_edges = st.edges - 1;
  HintMap out(h.rows(), h.cols(), -5.f);
  const vhx::Status s = vhx::graph_expand(h.view(), nullptr, out.view(), o, nullptr, backend());
  EXPECT_EQ(s.code(), vhx::Code::kCapacityExceeded);
  EXPECT_EQ(s.needed(), st.edges);
  EXPECT_NE(s.message().find(std::to_string(st.edges)), std::string::npos) << s.message();
  for (float v : out.values()) ASSERT_EQ(v, -5.f);
  o.max_edges = st.edges;  // exactly enough
  EXPECT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), o, nullptr, backend()).ok());
  EXPECT_TRUE(vhx_test::SameBits(out.view(), ref.view()));
}

// ---- colour gate ------------------------------------------------------------------

class ColourGate : public GraphRules {
 protected:
  // Two hints joined by an edge when the gate passes; returns the edge count.
  std::uint64_t edges_with_colours(const std::uint8_t* a, const std::uint8_t* b, int channels,
                                   float tau) {
    HintMap h(1, 5);
    h.at(0, 0) = 10.f;
    h.at(0, 4) = 10.f;
    Image img(1, 5, channels, 77);
    for (int ch = 0; ch < channels; ++ch) {
      img.px(0, 0)[ch] = a[ch];
      img.px(0, 4)[ch] = b[ch];
    }
    GraphOptions o;
    o.tau = tau;
    ExpandStats st;
    HintMap out = expand(h, o, &img, &st);
    EXPECT_EQ(out.at(0, 2), st.edges ? 10.f : 0.f);
    return st.edges;
  }
};

TEST_P(ColourGate, SimilarColoursPassAndDifferentOnesFail) {
  const std::uint8_t grey[] = {100, 100, 100}, warm[] = {90, 100, 110};  // cos = 0.9967
  EXPECT_EQ(edges_with_colours(grey, warm, 3, 0.9f), 1u);
  EXPECT_EQ(edges_with_colours(grey, warm, 3, 0.999f), 0u);
  const std::uint8_t red[] = {0, 0, 200}, green[] = {0, 200, 0};  // orthogonal: dot == 0
  EXPECT_EQ(edges_with_colours(red, green, 3, 0.1f), 0u);
}

TEST_P(ColourGate, BlackPixels) {
  const std::uint8_t black[] = {0, 0, 0}, grey[] = {50, 50, 50};
  EXPECT_EQ(edges_with_colours(black, black, 3, 0.9f), 1u);  // both black: passes
  EXPECT_EQ(edges_with_colours(black, grey, 3, 0.9f), 0u);   // one black: fails
  EXPECT_EQ(edges_with_colours(grey, black, 3, 0.9f), 0u);
}

TEST_P(ColourGate, ThresholdIsDecidedExactlyInDouble) {
  // a = (1,0,0), b = (1,1,0): cos^2 = 1/2. float(sqrt(0.5)) = 0.70710677
  // squares to just under 0.5 (passes); the next float up squares to just
  // over (fails).
  const std::uint8_t a[] = {1, 0, 0}, b[] = {1, 1, 0};
  const float t = 0.70710677f;
  ASSERT_LT(static_cast<double>(t) * t, 0.5);
  const float t_up = std::nextafter(t, 1.f);
  ASSERT_GT(static_cast<double>(t_up) * t_up, 0.5);
  EXPECT_EQ(edges_with_colours(a, b, 3, t), 1u);
  EXPECT_EQ(edges_with_colours(a, b, 3, t_up), 0u);
}

TEST_P(ColourGate, TauAtMostZeroDisablesTheGate) {
  const std::uint8_t red[] = {0, 0, 200}, green[] = {0, 200, 0};
  EXPECT_EQ(edges_with_colours(red, green, 3, 0.f), 1u);
  EXPECT_EQ(edges_with_colours(red, green, 3, -1.f), 1u);
  const std::uint8_t grey[] = {40, 40, 40};
  EXPECT_EQ(edges_with_colours(grey, grey, 3, 1.f), 1u);  // tau = 1: identical colours pass
}

TEST_P(ColourGate, GreyImages) {
  const std::uint8_t dark[] = {3}, light[] = {250}, black[] = {0};
  EXPECT_EQ(edges_with_colours(dark, light, 1, 0.99f), 1u);  // scalars: cos = 1
  EXPECT_EQ(edges_with_colours(black, light, 1, 0.5f), 0u);
  EXPECT_EQ(edges_with_colours(black, black, 1, 0.5f), 1u);
}

TEST_P(ColourGate, ImageRowsMayStartAtAnyByte) {
  // A BGR image with a 3 * 5 + 1 = 16-byte pitch: rows need no alignment.
  std::vector<std::uint8_t> buf(16 * 1 + 1, 0);
  for (int c = 0; c < 5; ++c) buf[3 * c] = buf[3 * c + 1] = buf[3 * c + 2] = 100;
  vhx::ImageView iv{buf.data(), 1, 5, 3, 16};
  HintMap h(1, 5), out(1, 5);
  h.at(0, 0) = 10.f;
  h.at(0, 4) = 10.f;
  ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, out.view(), GraphOptions{}, &st, backend()).ok());
  EXPECT_EQ(st.edges, 1u);
}

TEST_P(ColourGate, AlphaChannelIsIgnored) {
  const std::uint8_t a[] = {100, 100, 100, 0}, b[] = {90, 100, 110, 255};
  EXPECT_EQ(edges_with_colours(a, b, 4, 0.9f), 1u);
  const std::uint8_t c[] = {0, 0, 200, 255}, d[] = {0, 200, 0, 255};
  EXPECT_EQ(edges_with_colours(c, d, 4, 0.1f), 0u);  // alpha would make them parallel
}

INSTANTIATE_TEST_SUITE_P(Backends, GraphRules, testing::ValuesIn(vhx_test::built_backends()),
                         vhx_test::backend_param_name);
INSTANTIATE_TEST_SUITE_P(Backends, ColourGate, testing::ValuesIn(vhx_test::built_backends()),
                         vhx_test::backend_param_name);

}  // namespace
