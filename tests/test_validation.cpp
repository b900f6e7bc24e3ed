// Bad arguments fail with a clear error that names the problem, and nothing
// is written.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include "detail/validate.h"
#include "test_util.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

using vhx::Code;
using vhx::GraphOptions;
using vhx::HintMap;
using vhx::LinearOptions;

namespace {

class Validation : public vhx_test::BackendTest {
 protected:
  void SetUp() override {
    BackendTest::SetUp();
    in = HintMap(6, 8);
    in.at(1, 1) = 5.f;
    in.at(1, 5) = 5.f;
    out = HintMap(6, 8, -1.f);
  }
  void expect_graph_error(vhx::ConstHintMapView i, const vhx::ImageView* img, vhx::HintMapView o,
                          const GraphOptions& opt, const std::string& needle) {
    const vhx::Status s = vhx::graph_expand(i, img, o, opt, nullptr, backend());
    EXPECT_EQ(s.code(), Code::kInvalidArgument) << s.to_string();
    EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
    for (float v : out.values()) ASSERT_EQ(v, -1.f) << "the output was written";
  }
  HintMap in, out;
};

TEST_P(Validation, Radius) {
  for (float r : {0.f, -1.f, NAN, INFINITY, 70000.f}) {
    GraphOptions o;
    o.radius = r;
    expect_graph_error(in.view(), nullptr, out.view(), o, "radius");
  }
}

TEST_P(Validation, Tau) {
  GraphOptions o;
  o.tau = 1.5f;
  expect_graph_error(in.view(), nullptr, out.view(), o, "tau must be <= 1 (got 1.5)");
  o.tau = NAN;
  expect_graph_error(in.view(), nullptr, out.view(), o, "tau");
}

TEST_P(Validation, SizesAndPitches) {
  HintMap small(5, 8);
  expect_graph_error(in.view(), nullptr, small.view(), GraphOptions{}, "out is 5x8");
  vhx::HintMapView o = out.view();
  vhx::ConstHintMapView bad = in.view();
  bad.pitch = 7 * sizeof(float);
  expect_graph_error(bad, nullptr, o, GraphOptions{}, "pitch 28 bytes is smaller than a row");
  bad = in.view();
  bad.pitch = 8 * sizeof(float) + 2;
  expect_graph_error(bad, nullptr, o, GraphOptions{}, "not a multiple of 4");
  bad = in.view();
  bad.data = nullptr;
  expect_graph_error(bad, nullptr, o, GraphOptions{}, "null pointer");
  bad = in.view();
  bad.rows = -1;
  expect_graph_error(bad, nullptr, o, GraphOptions{}, "rows and cols must be >= 0");
  bad = in.view();
  bad.frames = 0;
  expect_graph_error(bad, nullptr, o, GraphOptions{}, "frames must be >= 1");
}

TEST_P(Validation, Image) {
  vhx::Image img(6, 7, 3);
  vhx::ImageView iv = img.view();
  expect_graph_error(in.view(), &iv, out.view(), GraphOptions{}, "image is 7x6");
  vhx::Image two(6, 8, 2);
  iv = two.view();
  expect_graph_error(in.view(), &iv, out.view(), GraphOptions{}, "channels must be 1, 3 or 4");
  vhx::Image ok(6, 8, 3);
  iv = ok.view();
  iv.pitch = 20;
  expect_graph_error(in.view(), &iv, out.view(), GraphOptions{}, "image: pitch 20");
}

TEST_P(Validation, PartialOverlapIsRefusedInPlaceIsNot) {
  std::vector<float> buf(6 * 8 + 8, 0.f);
  vhx::HintMapView a{buf.data(), 6, 8, 8 * sizeof(float)};
  vhx::HintMapView b{buf.data() + 8, 6, 8, 8 * sizeof(float)};  // one row down
  const vhx::Status s = vhx::graph_expand(a, nullptr, b, GraphOptions{}, nullptr, backend());
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_NE(s.message().find("overlaps"), std::string::npos) << s.message();
  EXPECT_TRUE(vhx::graph_expand(a, nullptr, a, GraphOptions{}, nullptr, backend()).ok());
}

TEST_P(Validation, EdgeBudgetLimit) {
  GraphOptions o;
  o.max_edges = std::uint64_t{1} << 32;
  expect_graph_error(in.view(), nullptr, out.view(), o, "max_edges");
}

TEST_P(Validation, TileSizes) {
  LinearOptions o;
  o.tiles = {8, 0};
  const vhx::Status s = vhx::linear_expand(in.view(), out.view(), o, nullptr, backend());
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_NE(s.message().find("tile size 2 of 2 must be >= 1 (got 0)"), std::string::npos)
      << s.message();
  for (float v : out.values()) ASSERT_EQ(v, -1.f);
}

INSTANTIATE_TEST_SUITE_P(Backends, Validation, testing::ValuesIn(vhx_test::built_backends()),
                         vhx_test::backend_param_name);

TEST(Backends, CudaWithoutCudaSaysSo) {
  if (vhx::cuda_status().ok()) GTEST_SKIP() << "a GPU is present here";
  HintMap h(2, 2), o(2, 2);
  const vhx::Status s =
      vhx::graph_expand(h.view(), nullptr, o.view(), GraphOptions{}, nullptr, vhx::Backend::kCuda);
  EXPECT_TRUE(s.code() == Code::kNotBuilt || s.code() == Code::kNoDevice) << s.to_string();
  EXPECT_FALSE(s.message().empty());
  EXPECT_EQ(vhx::available_backends().size(), 1u);
}

// Without a GPU (or without CUDA) pinning says why, holds nothing, and the
// memory is untouched; the CPU path works on it as before.
TEST(Backends, PinningWithoutAGpuSaysSoAndHoldsNothing) {
  if (vhx::cuda_status().ok()) GTEST_SKIP() << "a GPU is present here";
  HintMap h(4, 5, 3.f);
  vhx::PinnedHostMemory pin;
  const vhx::Status s = pin.pin(h.data(), h.values().size() * sizeof(float));
  EXPECT_TRUE(s.code() == Code::kNotBuilt || s.code() == Code::kNoDevice) << s.to_string();
  EXPECT_FALSE(s.message().empty());
  EXPECT_FALSE(pin.pinned());
  EXPECT_EQ(pin.bytes(), 0u);
  for (float v : h.values()) ASSERT_EQ(v, 3.f);
  EXPECT_TRUE(pin.pin(h.data(), 0).ok());  // nothing to pin
  EXPECT_FALSE(pin.pinned());
  const vhx::Status null = pin.pin(nullptr, 16);
  EXPECT_EQ(null.code(), Code::kInvalidArgument);
  EXPECT_NE(null.message().find("null"), std::string::npos) << null.message();
}

}  // namespace

// Shapes whose pixel count does not fit vhx's 32-bit pixel, node and edge
// positions are refused by validation, before anything is read or allocated
// (the pointers here are never dereferenced). A naive 64-bit product of
// (2^31 - 1)^3 wraps to a small number; the check must not.
TEST(Limits, PixelCountsBeyondTheLimitAreRefusedBeforeAnyWork) {
  auto* fake = reinterpret_cast<float*>(std::uintptr_t{1} << 20);
  struct Shape {
    int rows, cols, frames;
    bool ok;
  };
  const int big = std::numeric_limits<int>::max();
  for (const Shape& s :
       {Shape{big, big, big, false}, Shape{65536, 65536, 1, false}, Shape{65535, 65537, 1, false},
        Shape{46341, 46341, 2, false}, Shape{1, big, 3, false}, Shape{65535, 65535, 1, true}}) {
    vhx::HintMapView v{fake, s.rows, s.cols, static_cast<std::size_t>(s.cols) * 4, s.frames};
    std::uint64_t pixels = 0;
    const vhx::Status c =
        vhx::detail::check_pixel_count("hints", s.rows, s.cols, s.frames, &pixels);
    EXPECT_EQ(c.ok(), s.ok) << s.rows << "x" << s.cols << "x" << s.frames;
    if (s.ok) {
      EXPECT_EQ(pixels, static_cast<std::uint64_t>(s.rows) * s.cols * s.frames);
      continue;
    }
    EXPECT_NE(c.message().find("fewer than 2^32 - 1"), std::string::npos) << c.message();
    for (vhx::Backend b : vhx_test::built_backends()) {
      const vhx::Status g = vhx::graph_expand(v, nullptr, v, GraphOptions{}, nullptr, b);
      EXPECT_EQ(g.code(), vhx::Code::kInvalidArgument) << g.to_string();
      const vhx::Status l = vhx::linear_expand(v, v, vhx::LinearOptions{}, nullptr, b);
      EXPECT_EQ(l.code(), vhx::Code::kInvalidArgument) << l.to_string();
    }
  }
}
