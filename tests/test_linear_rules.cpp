// Hand-checked cases for the tile-wise linear expansion (spec section 2), on
// every backend of the build.
#include <gtest/gtest.h>

#include "test_util.h"
#include "vhx/linear.h"

using vhx::ExpandStats;
using vhx::HintMap;
using vhx::LinearOptions;

namespace {

class LinearRules : public vhx_test::BackendTest {
 protected:
  HintMap expand(const HintMap& h, const LinearOptions& o, ExpandStats* st = nullptr) {
    HintMap out(h.rows(), h.cols(), -7.f);
    const vhx::Status s = vhx::linear_expand(h.view(), out.view(), o, st, backend());
    EXPECT_TRUE(s.ok()) << s.to_string();
    return out;
  }
  static HintMap from_rows(const std::vector<std::vector<float>>& v) {
    HintMap m(static_cast<int>(v.size()), static_cast<int>(v[0].size()));
    for (int r = 0; r < m.rows(); ++r) {
      for (int c = 0; c < m.cols(); ++c) m.at(r, c) = v[r][c];
    }
    return m;
  }
  static void expect_map(const HintMap& got, const std::vector<std::vector<float>>& want) {
    for (int r = 0; r < got.rows(); ++r) {
      for (int c = 0; c < got.cols(); ++c) {
        EXPECT_EQ(got.at(r, c), want[r][c]) << "pixel (" << r << "," << c << ")";
      }
    }
  }
};

// Hints (0,0)=1, (0,3)=4, (2,2)=6, (3,1)=8 in one 4x4 tile. First dense():
// row 0 -> 1 2 3 4; column 1 -> 2 4 6 8; column 2 -> 3 4.5 6 (6). The second
// dense() then fills rows 1-3, which now hold two hints each.
TEST_P(LinearRules, TwoDensePassesPerTileWithExtrapolation) {
  HintMap h = from_rows({{1, 0, 0, 4}, {0, 0, 0, 0}, {0, 0, 6, 0}, {0, 8, 0, 0}});
  LinearOptions o;
  o.tiles = {4};
  ExpandStats st;
  HintMap out = expand(h, o, &st);
  expect_map(out, {{1, 2, 3, 4}, {4, 4, 4.5f, 4.5f}, {6, 6, 6, 6}, {8, 8, 6, 6}});
  EXPECT_EQ(st.nodes, 4u);
  EXPECT_EQ(st.filled, 12u);
  EXPECT_EQ(st.edges, 0u);
}

TEST_P(LinearRules, WithoutExtrapolationOnlyBetweenHints) {
  HintMap h = from_rows({{1, 0, 0, 4}, {0, 0, 0, 0}, {0, 0, 6, 0}, {0, 8, 0, 0}});
  LinearOptions o;
  o.tiles = {4};
  o.extrapolate = false;
  ExpandStats st;
  HintMap out = expand(h, o, &st);
  expect_map(out, {{1, 2, 3, 4}, {0, 4, 4.5f, 0}, {0, 6, 6, 0}, {0, 8, 0, 0}});
  EXPECT_EQ(st.filled, 5u);
}

TEST_P(LinearRules, FewerThanThreeHintsLeaveATileAlone) {
  HintMap h = from_rows({{1, 0, 0, 4}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}});
  LinearOptions o;
  o.tiles = {4};
  ExpandStats st;
  HintMap out = expand(h, o, &st);
  expect_map(out, {{1, 0, 0, 4}, {0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}});
  EXPECT_EQ(st.filled, 0u);
}

TEST_P(LinearRules, RowsNeedTwoHintsOfTheirOwn) {
  // Three hints in the tile, but in three different rows and columns.
  HintMap h = from_rows({{1, 0, 0}, {0, 2, 0}, {0, 0, 3}});
  LinearOptions o;
  o.tiles = {3};
  HintMap out = expand(h, o);
  expect_map(out, {{1, 0, 0}, {0, 2, 0}, {0, 0, 3}});
}

TEST_P(LinearRules, InterpolationRoundsInFloat32) {
  // 1 + (1/3) * (2 - 1) and 1 + (2/3) * 1 in float32.
  HintMap h = from_rows({{1, 0, 0, 2}, {1, 0, 0, 0}, {0, 0, 0, 0}});
  LinearOptions o;
  o.tiles = {4};
  o.border_tiles = true;
  HintMap out = expand(h, o);
  EXPECT_EQ(out.at(0, 1), 1.f + (1.f / 3.f));
  EXPECT_EQ(out.at(0, 2), 1.f + (2.f / 3.f));
}

TEST_P(LinearRules, PartialBorderTilesOnlyWhenAsked) {
  // 5x6 map, tiles of 4: the tile at (0,0) is whole; the right (cols 4-5) and
  // bottom (row 4) strips are partial.
  HintMap h(5, 6);
  h.at(0, 0) = 1;
  h.at(0, 3) = 4;
  h.at(3, 0) = 4;  // whole tile
  h.at(0, 4) = 2;
  h.at(1, 5) = 3;
  h.at(2, 4) = 2;  // partial tile, cols 4-5
  h.at(4, 0) = 9;
  h.at(4, 2) = 9;
  h.at(4, 3) = 9;  // partial tile, row 4
  LinearOptions o;
  o.tiles = {4};
  HintMap off = expand(h, o);
  // The whole tile: row 0 and column 0 interpolate; no other row or column
  // ever holds two hints.
  EXPECT_EQ(off.at(0, 1), 2.f);
  EXPECT_EQ(off.at(2, 0), 3.f);
  EXPECT_EQ(off.at(1, 1), 0.f);
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 6; ++c) {
      if (r < 4 && c < 4) continue;
      EXPECT_EQ(off.at(r, c), h.at(r, c)) << "partial tile pixel (" << r << "," << c << ")";
    }
  }
  o.border_tiles = true;
  HintMap on = expand(h, o);
  EXPECT_EQ(on.at(3, 4), 2.f);  // column 4 of the 4x2 strip, extrapolated downwards
  EXPECT_EQ(on.at(0, 5), 0.f);
  EXPECT_EQ(on.at(4, 1), 9.f);  // the 1x4 strip's row interpolates between its hints
  EXPECT_EQ(on.at(4, 0), 9.f);
  EXPECT_EQ(on.at(1, 1), off.at(1, 1));
}

TEST_P(LinearRules, PassesApplyInOrderEachReadingThePreviousOutput) {
  std::mt19937 rng(21);
  HintMap h = vhx_test::random_hints(rng, 37, 45, 0.08);
  LinearOptions both;
  both.tiles = {8, 16};
  ExpandStats st_both;
  HintMap two = expand(h, both, &st_both);
  LinearOptions first, second;
  first.tiles = {8};
  second.tiles = {16};
  ExpandStats a, b;
  HintMap mid = expand(h, first, &a);
  HintMap seq = expand(mid, second, &b);
  EXPECT_TRUE(vhx_test::SameBits(two.view(), seq.view()));
  EXPECT_EQ(st_both.filled, a.filled + b.filled);
  LinearOptions reversed;
  reversed.tiles = {16, 8};
  EXPECT_FALSE(vhx_test::SameBits(expand(h, reversed).view(), two.view()));
}

TEST_P(LinearRules, NoTilesCopiesTheSanitisedInput) {
  HintMap h = from_rows({{1, -2, NAN}, {INFINITY, 0, 5}});
  LinearOptions o;
  o.tiles = {};
  HintMap out = expand(h, o);
  expect_map(out, {{1, 0, 0}, {0, 0, 5}});
}

TEST_P(LinearRules, TileOfOneAndTilesLargerThanTheMap) {
  HintMap h = from_rows({{1, 0, 3}, {0, 0, 0}, {5, 0, 0}});
  LinearOptions o;
  o.tiles = {1};
  EXPECT_TRUE(vhx_test::SameBits(expand(h, o).view(), h.view()));
  o.tiles = {64};  // one partial tile
  EXPECT_TRUE(vhx_test::SameBits(expand(h, o).view(), h.view()));
  o.border_tiles = true;
  HintMap out = expand(h, o);
  expect_map(out, {{1, 2, 3}, {3, 0, 0}, {5, 0, 0}});
}

TEST_P(LinearRules, EmptyOneByNAndPitched) {
  HintMap empty;
  HintMap e_out;
  EXPECT_TRUE(
      vhx::linear_expand(empty.view(), e_out.view(), LinearOptions{}, nullptr, backend()).ok());
  HintMap row = from_rows({{0, 3, 0, 0, 6, 0, 9, 0, 4, 0, 0, 0, 0, 0, 0, 0}});
  LinearOptions o;
  o.tiles = {8};
  o.border_tiles = true;
  HintMap out = expand(row, o);
  // the first 8-column tile has three hints (cols 1, 4, 6), the second one
  EXPECT_EQ(out.at(0, 0), 3.f);
  EXPECT_EQ(out.at(0, 2), 4.f);
  EXPECT_EQ(out.at(0, 3), 5.f);
  EXPECT_EQ(out.at(0, 5), 7.5f);
  EXPECT_EQ(out.at(0, 7), 9.f);
  EXPECT_EQ(out.at(0, 12), 0.f);

  std::mt19937 rng(4);
  HintMap h = vhx_test::random_hints(rng, 29, 35, 0.12);
  HintMap ref = expand(h, LinearOptions{});
  vhx_test::PitchedMap in(h, 7, 1e30f);
  HintMap zero(h.rows(), h.cols());
  vhx_test::PitchedMap pout(zero, 1, -9.f);
  ASSERT_TRUE(vhx::linear_expand(in.view, pout.view, LinearOptions{}, nullptr, backend()).ok());
  EXPECT_TRUE(vhx_test::SameBits(pout.packed().view(), ref.view()));
  for (int r = 0; r < h.rows(); ++r) EXPECT_EQ(pout.buf[r * (h.cols() + 1) + h.cols()], -9.f);
}

TEST_P(LinearRules, InPlace) {
  std::mt19937 rng(8);
  HintMap h = vhx_test::random_hints(rng, 33, 47, 0.1);
  HintMap ref = expand(h, LinearOptions{});
  ASSERT_TRUE(vhx::linear_expand(h.view(), h.view(), LinearOptions{}, nullptr, backend()).ok());
  EXPECT_TRUE(vhx_test::SameBits(h.view(), ref.view()));
}

INSTANTIATE_TEST_SUITE_P(Backends, LinearRules, testing::ValuesIn(vhx_test::built_backends()),
                         vhx_test::backend_param_name);

}  // namespace
