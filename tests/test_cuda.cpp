// The CUDA backend through its device-pointer API: exactly the CPU
// reference's output and statistics on seeded random inputs (sizes,
// densities, radii, orders, colour gate, pitches, batches), overflow without
// writing, growth, and a frame under CUDA graph capture. Skips without a GPU.
#include <cuda_runtime_api.h>
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "test_util.h"
#include "vhx/cuda.h"

using vhx::ExpandStats;
using vhx::GraphOptions;
using vhx::HintMap;
using vhx::LinearOptions;

namespace {

#define REQUIRE_GPU()                                                    \
  do {                                                                   \
    const vhx::Status s_ = vhx::cuda_status();                           \
    if (!s_.ok()) GTEST_SKIP() << "CUDA test skipped: " << s_.message(); \
  } while (0)

#define CUDA_OK(call) ASSERT_EQ((call), cudaSuccess) << #call

// A stack of maps in device memory with padded rows and gaps between frames.
struct DevMaps {
  char* base = nullptr;
  int rows = 0, cols = 0, frames = 1;
  std::size_t pitch = 0, stride = 0;
  DevMaps(int r, int c, int f, int pad_floats, int gap_rows) : rows(r), cols(c), frames(f) {
    pitch = static_cast<std::size_t>(c + pad_floats) * sizeof(float);
    stride = pitch * static_cast<std::size_t>(r + gap_rows);
    const std::size_t bytes = std::max<std::size_t>(1, stride * f);
    EXPECT_EQ(cudaMalloc(reinterpret_cast<void**>(&base), bytes), cudaSuccess);
    fill_bytes(0xA5);  // poison: padding must stay, outputs must be written
  }
  ~DevMaps() { cudaFree(base); }
  void fill_bytes(int v) {
    EXPECT_EQ(cudaMemset(base, v, std::max<std::size_t>(1, stride * frames)), cudaSuccess);
  }
  vhx::HintMapView view() const {
    return vhx::HintMapView{reinterpret_cast<float*>(base), rows, cols, pitch, frames, stride};
  }
  void upload(int f, const HintMap& m) {
    EXPECT_EQ(cudaMemcpy2D(base + stride * f, pitch, m.data(), cols * sizeof(float),
                           cols * sizeof(float), rows, cudaMemcpyHostToDevice),
              cudaSuccess);
  }
  HintMap download(int f) const {
    HintMap m(rows, cols);
    EXPECT_EQ(cudaMemcpy2D(m.data(), cols * sizeof(float), base + stride * f, pitch,
                           cols * sizeof(float), rows, cudaMemcpyDeviceToHost),
              cudaSuccess);
    return m;
  }
  std::vector<unsigned char> raw() const {
    std::vector<unsigned char> v(stride * frames);
    EXPECT_EQ(cudaMemcpy(v.data(), base, v.size(), cudaMemcpyDeviceToHost), cudaSuccess);
    return v;
  }
};

struct DevImage {
  std::uint8_t* base = nullptr;
  vhx::ImageView view;
  DevImage(const std::vector<vhx::Image>& frames, int pad) {
    const vhx::Image& a = frames[0];
    const std::size_t pitch = static_cast<std::size_t>(a.cols()) * a.channels() + pad;
    const std::size_t stride = pitch * a.rows();
    EXPECT_EQ(cudaMalloc(reinterpret_cast<void**>(&base),
                         std::max<std::size_t>(1, stride * frames.size())),
              cudaSuccess);
    for (std::size_t f = 0; f < frames.size(); ++f) {
      EXPECT_EQ(cudaMemcpy2D(base + stride * f, pitch, frames[f].data(), a.cols() * a.channels(),
                             a.cols() * a.channels(), a.rows(), cudaMemcpyHostToDevice),
                cudaSuccess);
    }
    view = vhx::ImageView{
        base, a.rows(), a.cols(), a.channels(), pitch, static_cast<int>(frames.size()), 0};
  }
  ~DevImage() { cudaFree(base); }
};

class CudaTest : public testing::Test {
 protected:
  void SetUp() override {
    REQUIRE_GPU();
    ASSERT_EQ(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking), cudaSuccess);
  }
  void TearDown() override {
    if (stream_ != nullptr) cudaStreamDestroy(stream_);
  }
  cudaStream_t stream_ = nullptr;
};

struct Case {
  int rows, cols, frames;
  double density;
  float radius;
  int channels;  // 0: no image
  vhx::EdgeOrder order;
  int pad, gap;
};

std::vector<Case> random_cases(int n, unsigned seed) {
  std::mt19937 rng(seed);
  const float radii[] = {1.f, 1.5f, 2.f, 2.9f, 4.f, 8.f, 12.5f, 20.f, 33.3f};
  const double dens[] = {0.002, 0.02, 0.08, 0.3, 0.7, 1.0};
  std::vector<Case> v;
  for (int k = 0; k < n; ++k) {
    Case c;
    c.rows = 1 + static_cast<int>(rng() % 90);
    c.cols = 1 + static_cast<int>(rng() % 130);
    c.frames = 1 + static_cast<int>(rng() % 3);
    c.density = dens[rng() % 6];
    c.radius = radii[rng() % 9];
    c.channels = std::array<int, 4>{0, 1, 3, 4}[rng() % 4];
    c.order = rng() % 2 ? vhx::EdgeOrder::kLength3d : vhx::EdgeOrder::kLength2d;
    c.pad = static_cast<int>(rng() % 4);
    c.gap = static_cast<int>(rng() % 3);
    v.push_back(c);
  }
  return v;
}

// Runs one graph case on both backends and compares every pixel and stat.
void check_graph_case(const Case& c, std::mt19937& rng, cudaStream_t stream,
                      vhx::cuda::Workspace& ws, vhx::cuda::RankMode mode) {
  GraphOptions o;
  o.radius = c.radius;
  o.order = c.order;
  o.tau = std::uniform_real_distribution<float>(0.5f, 0.99f)(rng);
  std::vector<HintMap> in;
  std::vector<vhx::Image> img;
  for (int f = 0; f < c.frames; ++f) {
    in.push_back(vhx_test::random_hints(rng, c.rows, c.cols, c.density));
    img.push_back(vhx_test::random_image(rng, c.rows, c.cols, c.channels ? c.channels : 3));
  }
  DevMaps d_in(c.rows, c.cols, c.frames, c.pad, c.gap),
      d_out(c.rows, c.cols, c.frames, c.pad + 1, c.gap);
  for (int f = 0; f < c.frames; ++f) d_in.upload(f, in[f]);
  DevImage d_img(img, c.pad * 3 + 1);
  const std::vector<unsigned char> before = d_out.raw();
  const vhx::ImageView* gimg = c.channels ? &d_img.view : nullptr;
  const vhx::Status first =
      vhx::cuda::graph_expand(ws, d_in.view(), gimg, d_out.view(), o, stream, mode);
  ASSERT_TRUE(first.ok()) << first.to_string();
  ASSERT_EQ(cudaStreamSynchronize(stream), cudaSuccess);
  if (ws.result().code() == vhx::Code::kCapacityExceeded) {  // grow, as a caller would
    ASSERT_EQ(d_out.raw(), before) << "an overflowing call wrote its output";
    ASSERT_TRUE(ws.reserve(c.rows, c.cols, c.frames, ws.result().needed()).ok());
    ASSERT_TRUE(vhx::cuda::graph_expand(ws, d_in.view(), gimg, d_out.view(), o, stream, mode).ok());
    ASSERT_EQ(cudaStreamSynchronize(stream), cudaSuccess);
  }
  ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
  ExpandStats total;
  for (int f = 0; f < c.frames; ++f) {
    HintMap want(c.rows, c.cols);
    ExpandStats st;
    const vhx::ImageView iv = img[f].view();
    ASSERT_TRUE(
        vhx::graph_expand(in[f].view(), c.channels ? &iv : nullptr, want.view(), o, &st).ok());
    const HintMap got = d_out.download(f);
    ASSERT_TRUE(vhx_test::SameBits(got.view(), want.view()))
        << c.rows << "x" << c.cols << " frame " << f << "/" << c.frames << " density " << c.density
        << " R=" << c.radius << " channels " << c.channels;
    ASSERT_EQ(ws.stats(f), st) << "frame " << f;
    total += st;
  }
  ASSERT_EQ(ws.stats(), total);
  // Row padding and frame gaps of the output are untouched.
  const std::vector<unsigned char> after = d_out.raw();
  for (int f = 0; f < c.frames; ++f) {
    for (std::size_t b = 0; b < d_out.stride; ++b) {
      const std::size_t row = b / d_out.pitch, col = b % d_out.pitch;
      if (row < static_cast<std::size_t>(c.rows) && col < c.cols * sizeof(float)) continue;
      ASSERT_EQ(after[f * d_out.stride + b], before[f * d_out.stride + b])
          << "padding byte written";
    }
  }
}

TEST_F(CudaTest, GraphEqualsCpuOnRandomInputs) {
  std::mt19937 rng(2024);
  vhx::cuda::Workspace ws;  // one workspace for all: it grows as frames get bigger
  for (const Case& c : random_cases(vhx_test::cases(400), 1)) {
    check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
    if (HasFatalFailure()) return;
  }
}

TEST_F(CudaTest, ThrustSortedRanksGiveTheSameOutput) {
  std::mt19937 rng(99);
  vhx::cuda::Workspace ws;
  for (const Case& c : random_cases(vhx_test::cases(120), 2)) {
    check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kSort);
    if (HasFatalFailure()) return;
  }
}

TEST_F(CudaTest, DenseMapsAndLargeRadii) {
  std::mt19937 rng(5);
  vhx::cuda::Workspace ws;
  for (const Case& c : {Case{64, 96, 1, 1.0, 3.f, 3, vhx::EdgeOrder::kLength3d, 0, 0},
                        Case{40, 200, 2, 0.5, 40.f, 0, vhx::EdgeOrder::kLength2d, 1, 1},
                        Case{120, 160, 1, 0.05, 60.f, 1, vhx::EdgeOrder::kLength3d, 2, 0}}) {
    check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
    if (HasFatalFailure()) return;
  }
}

TEST_F(CudaTest, TooFewEdgesFailsAfterTheFactAndWritesNothing) {
  std::mt19937 rng(17);
  HintMap h = vhx_test::random_hints(rng, 50, 60, 0.3);
  HintMap want(50, 60);
  ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, want.view(), GraphOptions{}, &st).ok());
  ASSERT_GT(st.edges, 100u);
  vhx::cuda::Workspace ws;
  ASSERT_TRUE(ws.reserve(50, 60, 1, st.edges - 1).ok());
  DevMaps d_in(50, 60, 1, 0, 0), d_out(50, 60, 1, 0, 0);
  d_in.upload(0, h);
  const std::vector<unsigned char> before = d_out.raw();
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), GraphOptions{}, stream_)
          .ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  vhx::Status r = ws.result();
  EXPECT_EQ(r.code(), vhx::Code::kCapacityExceeded);
  EXPECT_EQ(r.needed(), st.edges);
  EXPECT_NE(r.message().find("reserve()"), std::string::npos) << r.message();
  EXPECT_EQ(d_out.raw(), before) << "the output was written";
  // The budget, when it is the limit, is named as such.
  GraphOptions tight;
  tight.max_edges = 10;
  ASSERT_TRUE(vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), tight, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  r = ws.result();
  EXPECT_NE(r.message().find("edge budget (max_edges) is 10"), std::string::npos) << r.message();
  EXPECT_EQ(d_out.raw(), before);
  // Enough edges: the same call succeeds, and the owner map was left clean.
  ASSERT_TRUE(ws.reserve(50, 60, 1, st.edges).ok());
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), GraphOptions{}, stream_)
          .ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  ASSERT_TRUE(ws.result().ok());
  const HintMap got = d_out.download(0);
  EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view()));
  EXPECT_EQ(ws.stats(), st);
}

TEST_F(CudaTest, InPlaceAndGrowingFrames) {
  std::mt19937 rng(23);
  vhx::cuda::Workspace ws;
  for (int size : {10, 40, 25, 90}) {  // grows twice, shrinks once
    HintMap h = vhx_test::random_hints(rng, size, size + 7, 0.1);
    HintMap want(h.rows(), h.cols());
    ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, want.view(), GraphOptions{}, nullptr).ok());
    DevMaps d(h.rows(), h.cols(), 1, 3, 0);
    d.upload(0, h);
    ASSERT_TRUE(
        vhx::cuda::graph_expand(ws, d.view(), nullptr, d.view(), GraphOptions{}, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    ASSERT_TRUE(ws.result().ok());
    const HintMap got = d.download(0);
    EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view())) << size;
  }
}

TEST_F(CudaTest, EmptyAndHintFreeFrames) {
  vhx::cuda::Workspace ws;
  HintMap none(7, 9);
  DevMaps d(7, 9, 2, 1, 1), o(7, 9, 2, 0, 0);
  d.upload(0, none);
  d.upload(1, none);
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d.view(), nullptr, o.view(), GraphOptions{}, stream_).ok());
  ASSERT_TRUE(vhx::cuda::linear_expand(ws, d.view(), o.view(), LinearOptions{}, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  EXPECT_EQ(ws.stats(), (ExpandStats{0, 0, 0}));
  const HintMap frame1 = o.download(1);
  for (float v : frame1.values()) EXPECT_EQ(v, 0.f);
  vhx::HintMapView zero{nullptr, 0, 0, 0};
  ASSERT_TRUE(vhx::cuda::graph_expand(ws, zero, nullptr, zero, GraphOptions{}, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  EXPECT_TRUE(ws.result().ok());
}

// ---- linear expansion ------------------------------------------------------------

TEST_F(CudaTest, LinearEqualsCpuOnRandomInputs) {
  std::mt19937 rng(31);
  vhx::cuda::Workspace ws;
  const std::vector<std::vector<int>> tilings = {{8, 16}, {3}, {5, 7, 11}, {1, 2}, {64}, {}, {300}};
  for (int k = 0; k < vhx_test::cases(300); ++k) {
    const int rows = 1 + static_cast<int>(rng() % 100), cols = 1 + static_cast<int>(rng() % 140);
    const int frames = 1 + static_cast<int>(rng() % 3);
    LinearOptions o;
    o.tiles = tilings[rng() % tilings.size()];
    o.extrapolate = rng() % 2;
    o.border_tiles = rng() % 2;
    const double density = std::array<double, 4>{0.01, 0.05, 0.2, 0.6}[rng() % 4];
    std::vector<HintMap> in;
    DevMaps d_in(rows, cols, frames, static_cast<int>(rng() % 3), static_cast<int>(rng() % 2));
    DevMaps d_out(rows, cols, frames, static_cast<int>(rng() % 3), 0);
    for (int f = 0; f < frames; ++f) {
      in.push_back(vhx_test::random_hints(rng, rows, cols, density));
      d_in.upload(f, in[f]);
    }
    ASSERT_TRUE(vhx::cuda::linear_expand(ws, d_in.view(), d_out.view(), o, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    for (int f = 0; f < frames; ++f) {
      HintMap want(rows, cols);
      ExpandStats st;
      ASSERT_TRUE(vhx::linear_expand(in[f].view(), want.view(), o, &st).ok());
      const HintMap got = d_out.download(f);
      ASSERT_TRUE(vhx_test::SameBits(got.view(), want.view()))
          << rows << "x" << cols << " case " << k << " tiles " << o.tiles.size() << " extrapolate "
          << o.extrapolate << " border " << o.border_tiles;
      ASSERT_EQ(ws.stats(f), st);
    }
  }
}

TEST_F(CudaTest, LinearTilesBeyondSharedMemoryRunInGlobalMemory) {
  std::mt19937 rng(37);
  vhx::cuda::Workspace ws;
  HintMap h = vhx_test::random_hints(rng, 310, 320, 0.003);
  for (bool border : {false, true}) {
    LinearOptions o;
    o.tiles = {300};  // 300 x 301 floats: more than a block's shared memory
    o.border_tiles = border;
    HintMap want(310, 320);
    ExpandStats st;
    ASSERT_TRUE(vhx::linear_expand(h.view(), want.view(), o, &st).ok());
    DevMaps d(310, 320, 1, 0, 0);
    d.upload(0, h);
    ASSERT_TRUE(vhx::cuda::linear_expand(ws, d.view(), d.view(), o, stream_).ok());  // in place
    CUDA_OK(cudaStreamSynchronize(stream_));
    const HintMap got = d.download(0);
    EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view()));
    EXPECT_EQ(ws.stats(), st);
    EXPECT_GT(st.filled, 1000u);
  }
}

// ---- CUDA graph capture ------------------------------------------------------------

TEST_F(CudaTest, AFrameUnderCudaGraphCapture) {
  const int rows = 60, cols = 80;
  vhx::cuda::Workspace ws;
  ASSERT_TRUE(ws.reserve(rows, cols, 1, 1 << 16).ok());
  DevMaps d_in(rows, cols, 1, 2, 0), d_graph(rows, cols, 1, 0, 0), d_lin(rows, cols, 1, 0, 0);
  std::mt19937 rng(41);
  vhx::Image img = vhx_test::random_image(rng, rows, cols, 3);
  DevImage d_img({img}, 0);
  GraphOptions go;
  LinearOptions lo;

  cudaGraph_t graph;
  CUDA_OK(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
  const vhx::Status a =
      vhx::cuda::graph_expand(ws, d_in.view(), &d_img.view, d_graph.view(), go, stream_);
  const vhx::Status b = vhx::cuda::linear_expand(ws, d_graph.view(), d_lin.view(), lo, stream_);
  CUDA_OK(cudaStreamEndCapture(stream_, &graph));
  ASSERT_TRUE(a.ok()) << a.to_string();
  ASSERT_TRUE(b.ok()) << b.to_string();
  cudaGraphExec_t exec;
  CUDA_OK(cudaGraphInstantiate(&exec, graph, 0));
  // Replay on new inputs: the graph reads whatever the buffers hold.
  for (int replay = 0; replay < 3; ++replay) {
    HintMap h = vhx_test::random_hints(rng, rows, cols, 0.05 + 0.05 * replay);
    d_in.upload(0, h);
    CUDA_OK(cudaGraphLaunch(exec, stream_));
    CUDA_OK(cudaStreamSynchronize(stream_));
    HintMap g(rows, cols), l(rows, cols);
    const vhx::ImageView iv = img.view();
    ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, g.view(), go, nullptr).ok());
    ExpandStats lst;
    ASSERT_TRUE(vhx::linear_expand(g.view(), l.view(), lo, &lst).ok());
    const HintMap got_g = d_graph.download(0), got_l = d_lin.download(0);
    EXPECT_TRUE(vhx_test::SameBits(got_g.view(), g.view())) << "replay " << replay;
    EXPECT_TRUE(vhx_test::SameBits(got_l.view(), l.view())) << "replay " << replay;
    EXPECT_EQ(ws.stats(), lst);  // the statistics of the last call in the graph
  }
  cudaGraphExecDestroy(exec);
  cudaGraphDestroy(graph);
}

TEST_F(CudaTest, GrowingInsideACaptureFailsCleanly) {
  vhx::cuda::Workspace ws;
  ASSERT_TRUE(ws.reserve(10, 10, 1, 100).ok());
  DevMaps d(40, 40, 1, 0, 0);
  cudaGraph_t graph;
  CUDA_OK(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
  const vhx::Status s =
      vhx::cuda::graph_expand(ws, d.view(), nullptr, d.view(), GraphOptions{}, stream_);
  CUDA_OK(cudaStreamEndCapture(stream_, &graph));
  cudaGraphDestroy(graph);
  EXPECT_EQ(s.code(), vhx::Code::kCapacityExceeded);
  EXPECT_NE(s.message().find("reserve() before capturing"), std::string::npos) << s.message();
}

TEST_F(CudaTest, BadArgumentsAreRefusedBeforeAnyWork) {
  vhx::cuda::Workspace ws;
  DevMaps d(5, 5, 1, 0, 0);
  GraphOptions o;
  o.radius = -1.f;
  const vhx::Status s = vhx::cuda::graph_expand(ws, d.view(), nullptr, d.view(), o, stream_);
  EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument);
  EXPECT_EQ(ws.device_bytes(), 0u);
}

}  // namespace
