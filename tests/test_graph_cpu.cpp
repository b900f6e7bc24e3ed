#include <gtest/gtest.h>
#include "vhx/graph.h"
TEST(Smoke, WorkedExample) {
  vhx::HintMap h(5, 12);
  h.at(2, 5) = 10.f;
  h.at(2, 9) = 14.f;
  vhx::HintMap out(5, 12);
  vhx::ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, out.view(), vhx::GraphOptions{}, &st).ok());
  EXPECT_EQ(out.at(2, 6), 11.f);
  EXPECT_EQ(out.at(2, 7), 12.f);
  EXPECT_EQ(out.at(2, 8), 13.f);
  EXPECT_EQ(st.edges, 1u);
  EXPECT_EQ(st.filled, 3u);
}
