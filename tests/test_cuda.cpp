// The CUDA backend through its device-pointer API: exactly the CPU
// reference's output and statistics on seeded random inputs (sizes,
// densities, radii, orders, colour gate, pitches, batches), overflow without
// writing, growth, and a frame under CUDA graph capture. Skips without a GPU.
#include <cuda_runtime_api.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <thread>

#include "kernels/graph_tail.h"
#include "kernels/linear_kernels.h"
#include "test_util.h"
#include "vhx/cuda.h"
#include "vhx/cuda_stereo.h"
#include "vhx/io.h"
#include "vhx/stereo.h"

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
// The helpers copy on the legacy default stream, which a non-blocking stream
// (the fixture's) does not wait for, and a pageable upload may still be in
// flight when cudaMemcpy returns: each helper therefore ends with a device
// synchronisation, so the work queued after it sees the data.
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
    EXPECT_EQ(cudaDeviceSynchronize(), cudaSuccess);
  }
  vhx::HintMapView view() const {
    return vhx::HintMapView{reinterpret_cast<float*>(base), rows, cols, pitch, frames, stride};
  }
  void upload(int f, const HintMap& m) {
    EXPECT_EQ(cudaMemcpy2D(base + stride * f, pitch, m.data(), cols * sizeof(float),
                           cols * sizeof(float), rows, cudaMemcpyHostToDevice),
              cudaSuccess);
    EXPECT_EQ(cudaDeviceSynchronize(), cudaSuccess);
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

HintMap sanitized(const HintMap& h) {
  HintMap o(h.rows(), h.cols());
  for (std::size_t k = 0; k < h.values().size(); ++k) {
    const float v = h.values()[k];
    o.values()[k] = (v > 0.f && std::isfinite(v)) ? v : 0.f;
  }
  return o;
}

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
    EXPECT_EQ(cudaDeviceSynchronize(), cudaSuccess);  // see DevMaps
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
    // A frame that did not fit comes back as its sanitised input.
    const int f0 = static_cast<int>(ws.graph_outcome().frames - ws.graph_outcome().frames_failed);
    for (int f = f0; f < c.frames; ++f) {
      ASSERT_EQ(ws.graph_outcome().frame(f).code, static_cast<int>(vhx::Code::kCapacityExceeded));
      ASSERT_TRUE(vhx_test::SameBits(d_out.download(f).view(), sanitized(in[f]).view()));
    }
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

// The staged pipeline's tail (kernels/graph_tail.h) for a scope: the edge
// tail above `pixels` (0: always; kNever: never), the default after.
constexpr std::uint64_t kNever = ~std::uint64_t{0};
struct EdgeTailAbove {
  explicit EdgeTailAbove(std::uint64_t pixels) { vhx::detail::set_edge_tail_pixels(pixels); }
  ~EdgeTailAbove() { vhx::detail::set_edge_tail_pixels(vhx::detail::kEdgeTailPixels); }
  EdgeTailAbove(const EdgeTailAbove&) = delete;
  EdgeTailAbove& operator=(const EdgeTailAbove&) = delete;
};

// Batches of at least `frames` frames run a block a frame (2: every batch
// the pipeline allows, kNever: none) for a scope, the default after.
struct FrameBlocksFrom {
  explicit FrameBlocksFrom(std::uint64_t frames) { vhx::detail::set_frame_blocks_min(frames); }
  ~FrameBlocksFrom() { vhx::detail::set_frame_blocks_min(vhx::detail::kFrameBlocksAuto); }
  FrameBlocksFrom(const FrameBlocksFrom&) = delete;
  FrameBlocksFrom& operator=(const FrameBlocksFrom&) = delete;
};

// Runs body(pipeline) for every graph pipeline, the staged one with each of
// its tails, each under a trace naming it, and stops at the first fatal
// failure. Batches take the staged pipeline, except under kFused, where
// every batch runs a block a frame.
template <class Body>
void for_each_pipeline(Body body) {
  for (int run = 0; run < 4; ++run) {
    const vhx::cuda::GraphPipeline pipe = run < 2    ? vhx::cuda::GraphPipeline::kStaged
                                          : run == 2 ? vhx::cuda::GraphPipeline::kFused
                                                     : vhx::cuda::GraphPipeline::kFusedSparse;
    SCOPED_TRACE(run == 0   ? "staged, per-pixel tail"
                 : run == 1 ? "staged, edge tail"
                 : run == 2 ? "fused, batches a block a frame"
                            : "fused, sparse; batches staged");
    EdgeTailAbove tail(run == 1 ? 0 : kNever);
    FrameBlocksFrom blocks(run == 2 ? 2 : kNever);
    body(pipe);
    if (testing::Test::HasFatalFailure()) return;
  }
}

// Runs body() with each path a batch can take under the default pipeline:
// the staged pipeline with each of its tails, and a block a frame.
template <class Body>
void for_each_tail(Body body) {
  for (int run = 0; run < 3; ++run) {
    SCOPED_TRACE(run == 0 ? "per-pixel tail" : run == 1 ? "edge tail" : "a block a frame");
    EdgeTailAbove tail(run == 1 ? 0 : kNever);
    FrameBlocksFrom blocks(run == 2 ? 2 : kNever);
    body();
    if (testing::Test::HasFatalFailure()) return;
  }
}

TEST_F(CudaTest, GraphEqualsCpuOnRandomInputs) {
  for_each_tail([&] {
    std::mt19937 rng(2024);
    vhx::cuda::Workspace ws;  // one workspace for all: it grows as frames get bigger
    for (const Case& c : random_cases(vhx_test::cases(400), 1)) {
      check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
      if (HasFatalFailure()) return;
    }
  });
}

TEST_F(CudaTest, ThrustSortedRanksGiveTheSameOutput) {
  for_each_tail([&] {
    std::mt19937 rng(99);
    vhx::cuda::Workspace ws;
    for (const Case& c : random_cases(vhx_test::cases(120), 2)) {
      check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kSort);
      if (HasFatalFailure()) return;
    }
  });
}

TEST_F(CudaTest, DenseMapsAndLargeRadii) {
  for_each_tail([&] {
    std::mt19937 rng(5);
    vhx::cuda::Workspace ws;
    for (const Case& c : {Case{64, 96, 1, 1.0, 3.f, 3, vhx::EdgeOrder::kLength3d, 0, 0},
                          Case{40, 200, 2, 0.5, 40.f, 0, vhx::EdgeOrder::kLength2d, 1, 1},
                          Case{120, 160, 1, 0.05, 60.f, 1, vhx::EdgeOrder::kLength3d, 2, 0}}) {
      check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
      if (HasFatalFailure()) return;
    }
  });
}

// Dense frames at every window height a warp can hold several of (kmax + 1
// <= 16 rows: kernels/graph_expand.cu, count_packed_rows, 16 nodes a warp
// at R = 1 down to 2 at R = 15), and the first radius past it (R = 16, a
// node a warp): node counts that leave a warp's last nodes partial, nodes
// on the bottom rows (windows cut short), and enough nodes (over 4,224)
// that the fused kernel takes its general stages C and D instead of its
// on-chip ones; a batch of two frames for the staged kernels.
TEST_F(CudaTest, DenseFramesAtEverySmallWindowHeight) {
  for_each_pipeline([&](vhx::cuda::GraphPipeline pipe) {
    std::mt19937 rng(16);
    vhx::cuda::Workspace ws;
    ws.set_graph_pipeline(pipe);
    const float radii[] = {1.f, 1.5f, 2.f,  3.f,  4.f,  5.5f,  7.f,
                           8.f, 9.f,  11.f, 13.f, 15.f, 15.9f, 16.f};
    // Under a sanitizer (VHX_TEST_QUICK), every fourth and the last two.
    const int step = vhx_test::cases(10) == 10 ? 1 : 4;
    for (int i = 0; i < 14; ++i) {
      if (i % step != 0 && i < 12) continue;
      const float radius = radii[i];
      for (const Case& c : {Case{203, 301, 1, 0.2, radius, 3, vhx::EdgeOrder::kLength3d, 0, 0},
                            Case{47, 133, 2, 0.35, radius, 0, vhx::EdgeOrder::kLength2d, 1, 1}}) {
        SCOPED_TRACE("R=" + std::to_string(radius));
        check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
        if (testing::Test::HasFatalFailure()) return;
      }
    }
  });
}

// The node numbering and the edge-offset scan each have two paths: few row
// segments of 256 pixels (the scatter kernel sums the segment counts itself)
// or many (vhx's multi-block scan), few pixels (one block scans the node edge
// counts) or many (the multi-block scan). Every combination that can occur,
// against the CPU, with rows of one, several and a partial segment.
TEST_F(CudaTest, EveryScanPathEqualsTheCpu) {
  std::mt19937 rng(77);
  vhx::cuda::Workspace ws;
  for (const Case& c : {Case{4096, 3, 1, 0.2, 3.f, 0, vhx::EdgeOrder::kLength3d, 0, 0},
                        Case{4097, 5, 1, 0.2, 3.f, 1, vhx::EdgeOrder::kLength3d, 1, 0},
                        Case{300, 700, 2, 0.05, 8.f, 3, vhx::EdgeOrder::kLength3d, 2, 1},
                        Case{2100, 90, 3, 0.02, 8.f, 3, vhx::EdgeOrder::kLength2d, 0, 1},
                        Case{2048, 2049, 1, 0.004, 8.f, 0, vhx::EdgeOrder::kLength3d, 0, 0},
                        Case{2100, 1100, 2, 0.004, 6.f, 3, vhx::EdgeOrder::kLength3d, 1, 1},
                        // many pixels, no node / nodes over many scan tiles
                        Case{2100, 1100, 2, 0.0, 8.f, 0, vhx::EdgeOrder::kLength3d, 0, 0},
                        Case{2050, 2050, 1, 0.3, 2.f, 0, vhx::EdgeOrder::kLength2d, 1, 0}}) {
    check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
    if (HasFatalFailure()) return;
  }
}

// A one-frame call runs in one cooperative launch with
// GraphPipeline::kFused (the default), in the staged kernels with
// kStaged. Both equal the
// CPU: on random single frames, on frames whose hints and edges span every
// block of the launch (dense, LiDAR-like, tall, wide), in place, and on the
// benchmark's real VIO and LiDAR frames with their colour images (a frame
// whose edges do not fit: TooFewEdgesFailsAfterTheFact..., both pipelines).
void too_few_edges(cudaStream_t stream_, vhx::cuda::GraphPipeline pipe);

TEST_F(CudaTest, BothGraphPipelinesEqualTheCpuOnSingleFrames) {
  std::vector<Case> cases = random_cases(vhx_test::cases(160), 31);
  for (Case& c : cases) c.frames = 1;
  for (const Case& c : {Case{375, 1242, 1, 0.05, 20.f, 3, vhx::EdgeOrder::kLength3d, 1, 0},
                        Case{375, 1242, 1, 0.001, 20.f, 3, vhx::EdgeOrder::kLength3d, 0, 0},
                        Case{256, 300, 1, 1.0, 2.f, 0, vhx::EdgeOrder::kLength2d, 0, 0},
                        Case{4097, 5, 1, 0.2, 3.f, 1, vhx::EdgeOrder::kLength3d, 1, 0},
                        Case{3, 9000, 1, 0.3, 8.f, 3, vhx::EdgeOrder::kLength3d, 2, 0},
                        Case{2050, 2050, 1, 0.01, 8.f, 0, vhx::EdgeOrder::kLength2d, 1, 0}}) {
    cases.push_back(c);
  }
  // The fused kernel keeps stage C's rows on chip in blocks of at most a
  // node a warp (16) and takes the general path in the others; the nodes
  // are spread evenly over its blocks (two a multiprocessor where they
  // fit), so about 16.5 nodes a block gives a grid of both kinds at once.
  int sms = 0;
  CUDA_OK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, 0));
  const double mixed = 16.5 * 2 * sms / (375.0 * 1242.0);
  for (float radius : {8.f, 20.f}) {
    cases.push_back(Case{375, 1242, 1, mixed, radius, 3, vhx::EdgeOrder::kLength3d, 0, 0});
  }
  for_each_pipeline([&](vhx::cuda::GraphPipeline pipe) {
    std::mt19937 rng(4242);
    vhx::cuda::Workspace ws;
    ws.set_graph_pipeline(pipe);
    ASSERT_EQ(ws.graph_pipeline(), pipe);
    for (const Case& c : cases) {
      check_graph_case(c, rng, stream_, ws, vhx::cuda::RankMode::kKey);
      if (testing::Test::HasFatalFailure()) return;
    }
    // In place.
    HintMap h = vhx_test::random_hints(rng, 70, 90, 0.2);
    HintMap want(70, 90);
    ExpandStats st;
    ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, want.view(), GraphOptions{}, &st).ok());
    DevMaps d(70, 90, 1, 1, 0);
    d.upload(0, h);
    ASSERT_TRUE(
        vhx::cuda::graph_expand(ws, d.view(), nullptr, d.view(), GraphOptions{}, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
    EXPECT_TRUE(vhx_test::SameBits(d.download(0).view(), want.view()));
    EXPECT_EQ(ws.stats(), st);
  });
  if (HasFatalFailure()) return;
  // The benchmark's real frames (scripts/prepare-bench-inputs.sh), where present.
  const char* env = std::getenv("VHX_BENCH_INPUTS");
  const std::string dir = env != nullptr ? env : VHX_TEST_BENCH_INPUTS;
  int ran = 0;
  for (const char* set : {"kp600", "lidar5"}) {
    for (const char* scene : {"kitti2015/000046_10", "middlebury2003/teddy"}) {
      vhx::Image img;
      HintMap h;
      if (!vhx::read_image(dir + "/kp560/" + scene + ".left.ppm", &img).ok()) continue;
      vhx::HintReadOptions ro;
      ro.rows = img.rows();
      ro.cols = img.cols();
      if (!vhx::read_hints(dir + "/" + set + "/" + scene + ".csv", &h, ro).ok()) continue;
      for (float radius : {8.f, 20.f}) {
        GraphOptions o;
        o.radius = radius;
        HintMap want(h.rows(), h.cols());
        ExpandStats st;
        const vhx::ImageView iv = img.view();
        ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, want.view(), o, &st).ok());
        DevMaps d_in(h.rows(), h.cols(), 1, 0, 0), d_out(h.rows(), h.cols(), 1, 0, 0);
        d_in.upload(0, h);
        DevImage d_img({img}, 0);
        for (vhx::cuda::GraphPipeline pipe :
             {vhx::cuda::GraphPipeline::kFused, vhx::cuda::GraphPipeline::kFusedSparse,
              vhx::cuda::GraphPipeline::kStaged}) {
          vhx::cuda::Workspace ws;
          ws.set_graph_pipeline(pipe);
          // lidar5 at R = 20 has more edges than a workspace's default.
          ASSERT_TRUE(ws.reserve(h.rows(), h.cols(), 1, st.edges).ok());
          d_out.fill_bytes(0x7f);
          ASSERT_TRUE(
              vhx::cuda::graph_expand(ws, d_in.view(), &d_img.view, d_out.view(), o, stream_).ok());
          CUDA_OK(cudaStreamSynchronize(stream_));
          ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
          EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), want.view()))
              << set << " " << scene << " R=" << radius;
          EXPECT_EQ(ws.stats(), st) << set << " " << scene << " R=" << radius;
        }
        ++ran;
      }
    }
  }
  if (ran == 0)
    std::printf("[ note ] no benchmark inputs in %s: the real frames were skipped\n", dir.c_str());
}

TEST_F(CudaTest, TooFewEdgesFailsAfterTheFactAndLeavesTheSanitisedInput) {
  for_each_pipeline([&](vhx::cuda::GraphPipeline pipe) { too_few_edges(stream_, pipe); });
}

void too_few_edges(cudaStream_t stream_, vhx::cuda::GraphPipeline pipe) {
  std::mt19937 rng(17);
  HintMap h = vhx_test::random_hints(rng, 50, 60, 0.3);
  HintMap want(50, 60);
  ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, want.view(), GraphOptions{}, &st).ok());
  ASSERT_GT(st.edges, 100u);
  vhx::cuda::Workspace ws;
  ws.set_graph_pipeline(pipe);
  ASSERT_TRUE(ws.reserve(50, 60, 1, st.edges - 1).ok());
  DevMaps d_in(50, 60, 1, 0, 0), d_out(50, 60, 1, 0, 0);
  d_in.upload(0, h);
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), GraphOptions{}, stream_)
          .ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  vhx::Status r = ws.result();
  EXPECT_EQ(r.code(), vhx::Code::kCapacityExceeded);
  EXPECT_EQ(r.needed(), st.edges);
  EXPECT_NE(r.message().find("reserve()"), std::string::npos) << r.message();
  EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), sanitized(h).view()))
      << "an overflowing frame must come back as its sanitised input";
  EXPECT_EQ(ws.stats().filled, 0u);
  EXPECT_EQ(ws.stats().edges, st.edges);
  const vhx::cuda::Outcome& oc = ws.graph_outcome();
  EXPECT_EQ(oc.frames, 1u);
  EXPECT_EQ(oc.frames_failed, 1u);
  EXPECT_EQ(oc.frame(0).code, static_cast<int>(vhx::Code::kCapacityExceeded));
  EXPECT_EQ(oc.total.nodes, st.nodes);
  EXPECT_EQ(oc.edge_capacity, st.edges - 1);
  // The budget, when it is the limit, is named as such.
  GraphOptions tight;
  tight.max_edges = 10;
  ASSERT_TRUE(vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), tight, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  r = ws.result();
  EXPECT_NE(r.message().find("edge budget (max_edges) is 10"), std::string::npos) << r.message();
  EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), sanitized(h).view()));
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

// A VIO-like frame (a node a warp of the fused kernel at most) whose blocks
// have very different edge counts: sparse nodes over a KITTI-sized frame
// and a dense patch of them, at R = 20 (every patch node has hundreds of
// edges), 142,619 edges in all. The fused kernel takes its on-chip path in
// every block (with docs/pending/gpu-own.patch: some blocks keep their
// edges in shared memory, the others write them to the scratch's edge list
// at places they claim). Both pipelines equal the CPU, and with one edge too
// few (the capacity, then the budget) the frame fails as a whole and comes
// back as its sanitised input.
TEST_F(CudaTest, GraphBlocksWithManyEdgesEqualTheCpu) {
  std::mt19937 rng(808);
  HintMap h = vhx_test::random_hints(rng, 375, 1242, 0.001);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (int r = 100; r < 140; ++r) {
    for (int c = 600; c < 640; ++c) {
      if (u(rng) < 0.5f) h.at(r, c) = 5.f + 20.f * u(rng);
    }
  }
  GraphOptions o;
  o.radius = 20.f;
  HintMap want(h.rows(), h.cols());
  ExpandStats st;
  ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, want.view(), o, &st).ok());
  ASSERT_GT(st.edges, 50000u);
  ASSERT_LT(st.nodes, 2000u);  // well within 16 a fused block on any GPU vhx runs on
  DevMaps d_in(h.rows(), h.cols(), 1, 0, 0), d_out(h.rows(), h.cols(), 1, 0, 0);
  d_in.upload(0, h);
  for_each_pipeline([&](vhx::cuda::GraphPipeline pipe) {
    vhx::cuda::Workspace ws;
    ws.set_graph_pipeline(pipe);
    ASSERT_TRUE(ws.reserve(h.rows(), h.cols(), 1, st.edges).ok());
    d_out.fill_bytes(0x7f);
    ASSERT_TRUE(vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), o, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
    EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), want.view()));
    EXPECT_EQ(ws.stats(), st);
    // One edge too few: in the capacity, then in the budget.
    for (int budget : {0, 1}) {
      SCOPED_TRACE(budget != 0 ? "max_edges" : "capacity");
      vhx::cuda::Workspace tight;
      tight.set_graph_pipeline(pipe);
      GraphOptions to = o;
      if (budget != 0) {
        ASSERT_TRUE(tight.reserve(h.rows(), h.cols(), 1, st.edges).ok());
        to.max_edges = st.edges - 1;
      } else {
        ASSERT_TRUE(tight.reserve(h.rows(), h.cols(), 1, st.edges - 1).ok());
      }
      d_out.fill_bytes(0x7f);
      ASSERT_TRUE(
          vhx::cuda::graph_expand(tight, d_in.view(), nullptr, d_out.view(), to, stream_).ok());
      CUDA_OK(cudaStreamSynchronize(stream_));
      EXPECT_EQ(tight.result().code(), vhx::Code::kCapacityExceeded);
      EXPECT_EQ(tight.result().needed(), st.edges);
      EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), sanitized(h).view()));
      EXPECT_EQ(tight.stats().edges, st.edges);
      EXPECT_EQ(tight.stats().filled, 0u);
      // Then with enough edges the same workspace expands the frame right.
      to.max_edges = o.max_edges;
      ASSERT_TRUE(tight.reserve(h.rows(), h.cols(), 1, st.edges).ok());
      ASSERT_TRUE(
          vhx::cuda::graph_expand(tight, d_in.view(), nullptr, d_out.view(), to, stream_).ok());
      CUDA_OK(cudaStreamSynchronize(stream_));
      ASSERT_TRUE(tight.result().ok()) << tight.result().to_string();
      EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), want.view()));
    }
  });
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
  // A batch in place, padded rows and frame gaps, a colour gate: the staged
  // pipeline's edge tail writes the sanitised output where it read the input.
  for_each_tail([&] {
    const int rows = 33, cols = 70, frames = 3;
    std::vector<HintMap> in;
    std::vector<vhx::Image> img;
    for (int f = 0; f < frames; ++f) {
      in.push_back(vhx_test::random_hints(rng, rows, cols, f == 1 ? 0.4 : 0.05));
      img.push_back(vhx_test::random_image(rng, rows, cols, 3));
    }
    GraphOptions o;
    o.radius = 9.f;
    DevMaps d(rows, cols, frames, 2, 3);
    for (int f = 0; f < frames; ++f) d.upload(f, in[f]);
    DevImage d_img(img, 7);
    ASSERT_TRUE(vhx::cuda::graph_expand(ws, d.view(), &d_img.view, d.view(), o, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
    for (int f = 0; f < frames; ++f) {
      HintMap want(rows, cols);
      ExpandStats st;
      const vhx::ImageView iv = img[f].view();
      ASSERT_TRUE(vhx::graph_expand(in[f].view(), &iv, want.view(), o, &st).ok());
      EXPECT_TRUE(vhx_test::SameBits(d.download(f).view(), want.view())) << "frame " << f;
      EXPECT_EQ(ws.stats(f), st) << "frame " << f;
    }
  });
}

// Host views packed in pinned memory (vhx::PinnedHostMemory) go straight to
// and from the GPU: the workspace stages nothing for them, and every output
// equals the CPU's (pinned input and output, pageable output, in place, a
// padded view of pinned memory, which is staged, Lin 3D, the dispatcher).
TEST_F(CudaTest, PinnedHostViewsAreCopiedDirectlyAndEqualTheCpu) {
  std::mt19937 rng(77);
  const int rows = 61, cols = 97, frames = 3;
  const std::size_t plane = static_cast<std::size_t>(rows) * cols;
  HintMap in(rows * frames, cols);
  vhx::Image img(rows * frames, cols, 3);
  for (int f = 0; f < frames; ++f) {
    const HintMap h = vhx_test::random_hints(rng, rows, cols, 0.05 * (f + 1));
    const vhx::Image im = vhx_test::random_image(rng, rows, cols, 3);
    std::copy(h.values().begin(), h.values().end(), in.values().begin() + plane * f);
    std::copy(im.data(), im.data() + plane * 3, img.data() + plane * 3 * f);
  }
  const std::size_t pitch = cols * sizeof(float);
  auto stack = [&](HintMap& m) { return vhx::HintMapView{m.data(), rows, cols, pitch, frames}; };
  const vhx::ImageView iv{img.data(), rows, cols, 3, static_cast<std::size_t>(cols) * 3, frames};
  GraphOptions o;
  o.radius = 6.f;
  HintMap want(rows * frames, cols), want_lin(rows * frames, cols);
  ExpandStats want_st, want_lin_st;
  ASSERT_TRUE(vhx::graph_expand(stack(in), &iv, stack(want), o, &want_st).ok());
  ASSERT_TRUE(vhx::linear_expand(stack(in), stack(want_lin), LinearOptions{}, &want_lin_st).ok());
  ASSERT_GT(want_st.filled, 0u);

  vhx::PinnedHostMemory pin_in, pin_img, pin_out;
  HintMap got(rows * frames, cols, -1.f);
  ASSERT_TRUE(pin_in.pin(in.data(), in.values().size() * sizeof(float)).ok());
  ASSERT_TRUE(pin_img.pin(img.data(), plane * 3 * frames).ok());
  ASSERT_TRUE(pin_out.pin(got.data(), got.values().size() * sizeof(float)).ok());
  EXPECT_TRUE(pin_in.pinned());
  {
    vhx::cuda::Workspace ws;
    ExpandStats st;
    ASSERT_TRUE(vhx::cuda::graph_expand_host(ws, stack(in), &iv, stack(got), o, &st).ok());
    EXPECT_EQ(ws.host_bytes(), 0u) << "a pinned, packed call was staged";
    EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view()));
    EXPECT_EQ(st, want_st);
    // A pageable output is staged (and only it).
    HintMap page(rows * frames, cols, -1.f);
    ASSERT_TRUE(vhx::cuda::graph_expand_host(ws, stack(in), &iv, stack(page), o, &st).ok());
    EXPECT_EQ(ws.host_bytes(), page.values().size() * sizeof(float));
    EXPECT_TRUE(vhx_test::SameBits(page.view(), want.view()));
    // Lin 3D, pinned.
    std::fill(got.values().begin(), got.values().end(), -1.f);
    ASSERT_TRUE(
        vhx::cuda::linear_expand_host(ws, stack(in), stack(got), LinearOptions{}, &st).ok());
    EXPECT_TRUE(vhx_test::SameBits(got.view(), want_lin.view()));
    EXPECT_EQ(st, want_lin_st);
  }
  {
    // In place, pinned.
    HintMap same = in;
    vhx::PinnedHostMemory pin_same;
    ASSERT_TRUE(pin_same.pin(same.data(), same.values().size() * sizeof(float)).ok());
    vhx::cuda::Workspace ws;
    ASSERT_TRUE(vhx::cuda::graph_expand_host(ws, stack(same), &iv, stack(same), o, nullptr).ok());
    EXPECT_EQ(ws.host_bytes(), 0u);
    EXPECT_TRUE(vhx_test::SameBits(same.view(), want.view()));
  }
  {
    // Padded rows in pinned memory are staged; the padding stays.
    const int wide = cols + 3;
    HintMap pin_pad_in(rows * frames, wide, 7.f), pin_pad_out(rows * frames, wide, -1.f);
    for (int r = 0; r < rows * frames; ++r)
      std::copy(in.data() + static_cast<std::size_t>(r) * cols,
                in.data() + static_cast<std::size_t>(r + 1) * cols,
                pin_pad_in.data() + static_cast<std::size_t>(r) * wide);
    vhx::PinnedHostMemory p1, p2;
    ASSERT_TRUE(p1.pin(pin_pad_in.data(), pin_pad_in.values().size() * sizeof(float)).ok());
    ASSERT_TRUE(p2.pin(pin_pad_out.data(), pin_pad_out.values().size() * sizeof(float)).ok());
    const std::size_t wp = wide * sizeof(float);
    vhx::cuda::Workspace ws;
    ASSERT_TRUE(vhx::cuda::graph_expand_host(
                    ws, vhx::HintMapView{pin_pad_in.data(), rows, cols, wp, frames}, &iv,
                    vhx::HintMapView{pin_pad_out.data(), rows, cols, wp, frames}, o, nullptr)
                    .ok());
    EXPECT_GT(ws.host_bytes(), 0u);
    for (int r = 0; r < rows * frames; ++r) {
      for (int c = 0; c < wide; ++c) {
        const float v = pin_pad_out.at(r, c);
        if (c >= cols) {
          ASSERT_EQ(v, -1.f) << "padding written at row " << r;
        } else {
          ASSERT_EQ(std::memcmp(&v, &want.at(r, c), sizeof v), 0) << r << "," << c;
        }
      }
    }
  }
  // The dispatcher (the thread's workspace) takes the same path.
  std::fill(got.values().begin(), got.values().end(), -1.f);
  ASSERT_TRUE(vhx::graph_expand(stack(in), &iv, stack(got), o, nullptr, vhx::Backend::kCuda).ok());
  EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view()));

  // Pinning memory pinned already fails cleanly, with no CUDA error left.
  vhx::PinnedHostMemory twice;
  const vhx::Status s = twice.pin(in.data() + 10, 400);
  EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument) << s.to_string();
  EXPECT_NE(s.message().find("pinned already"), std::string::npos) << s.message();
  EXPECT_FALSE(twice.pinned());
  EXPECT_EQ(cudaGetLastError(), cudaSuccess);
  // Moving hands the pin over; reset unpins.
  vhx::PinnedHostMemory moved(std::move(pin_in));
  EXPECT_FALSE(pin_in.pinned());  // NOLINT(bugprone-use-after-move): documented state
  EXPECT_TRUE(moved.pinned());
  EXPECT_EQ(moved.data(), static_cast<const void*>(in.data()));
  moved.reset();
  cudaPointerAttributes a{};
  CUDA_OK(cudaPointerGetAttributes(&a, in.data()));
  EXPECT_NE(a.type, cudaMemoryTypeHost);
  EXPECT_TRUE(moved.pin(in.data(), 64).ok());  // pinnable again
}

static void empty_and_hint_free_frames(cudaStream_t stream) {
  vhx::cuda::Workspace ws;
  HintMap none(7, 9);
  DevMaps d(7, 9, 2, 1, 1), o(7, 9, 2, 0, 0);
  d.upload(0, none);
  d.upload(1, none);
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d.view(), nullptr, o.view(), GraphOptions{}, stream).ok());
  ASSERT_TRUE(vhx::cuda::linear_expand(ws, d.view(), o.view(), LinearOptions{}, stream).ok());
  CUDA_OK(cudaStreamSynchronize(stream));
  EXPECT_EQ(ws.stats(), (ExpandStats{0, 0, 0}));
  const HintMap frame1 = o.download(1);
  for (float v : frame1.values()) EXPECT_EQ(v, 0.f);
  vhx::HintMapView zero{nullptr, 0, 0, 0};
  ASSERT_TRUE(vhx::cuda::graph_expand(ws, zero, nullptr, zero, GraphOptions{}, stream).ok());
  CUDA_OK(cudaStreamSynchronize(stream));
  EXPECT_TRUE(ws.result().ok());
}

TEST_F(CudaTest, EmptyAndHintFreeFrames) {
  for_each_tail([&] { empty_and_hint_free_frames(stream_); });
}

// ---- linear expansion ------------------------------------------------------------

TEST_F(CudaTest, LinearEqualsCpuOnRandomInputs) {
  std::mt19937 rng(31);
  vhx::cuda::Workspace ws;
  // Divisible tilings run fused in one launch ({1, 64}: too many inner tiles,
  // and {5, 7, 11}: not divisible, run a launch per size).
  const std::vector<std::vector<int>> tilings = {
      {8, 16}, {3},    {5, 7, 11}, {1, 2},  {64},         {},       {300},     {4, 8, 16, 32},
      {3, 6},  {2, 2}, {8, 128},   {1, 64}, {6, 12, 300}, {16, 16}, {8, 8, 16}};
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

// A divisible tiling with an outer tile of at most 32 runs a thread per
// pixel (fused_small) when its outer tiles are few, one warp per tile
// (fused_passes) when they are many (more than 32 per SM), and {8, 16} a
// warp per tile with its pixels in registers (fused_warp): all equal the
// CPU. 6 frames of 300 x 700 have 5,016 tiles of 16 and 35,100 of 6; a
// 40 x 60 frame has 12 of 16.
TEST_F(CudaTest, LinearFusedKernelsEqualTheCpuOnFramesAndBatches) {
  std::mt19937 rng(43);
  vhx::cuda::Workspace ws;
  for (int k = 0; k < vhx_test::cases(12); ++k) {
    const bool batch = k % 2 == 0;
    const int rows = batch ? 300 : 40, cols = batch ? 700 : 60, frames = batch ? 6 : 1;
    LinearOptions o;
    o.tiles = std::vector<std::vector<int>>{{8, 16}, {3, 6}, {4, 8, 16, 32}}[(k / 2) % 3];
    o.extrapolate = (k / 6) % 2 == 0;
    o.border_tiles = k % 3 == 0;
    std::vector<HintMap> in;
    DevMaps d_in(rows, cols, frames, 0, 0), d_out(rows, cols, frames, 1, 0);
    for (int f = 0; f < frames; ++f) {
      in.push_back(vhx_test::random_hints(rng, rows, cols, f % 2 == 0 ? 0.1 : 0.3));
      d_in.upload(f, in[f]);
    }
    ASSERT_TRUE(vhx::cuda::linear_expand(ws, d_in.view(), d_out.view(), o, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    for (int f = 0; f < frames; ++f) {
      HintMap want(rows, cols);
      ExpandStats st;
      ASSERT_TRUE(vhx::linear_expand(in[f].view(), want.view(), o, &st).ok());
      ASSERT_TRUE(vhx_test::SameBits(d_out.download(f).view(), want.view()))
          << "case " << k << " frame " << f;
      ASSERT_EQ(ws.stats(f), st) << "case " << k << " frame " << f;
      EXPECT_GT(st.filled, 0u);
    }
  }
}

// fused_warp (kernels/linear_kernels.h) for one scope: on (the default) or
// off, when calls of many tiles with tilings of 8s and 16s take
// fused_passes.
struct LinearWarpTiles {
  explicit LinearWarpTiles(bool on) { vhx::detail::set_linear_warp_tiles(on); }
  ~LinearWarpTiles() { vhx::detail::set_linear_warp_tiles(true); }
};

// Calls of more than 32 outer tiles a multiprocessor with tilings of 8s and
// 16s that end in 16 run a warp per outer tile (fused_warp), and with it off
// fused_passes; calls of fewer run fused_small either way. All equal the
// CPU, bits and counts, over what the kernels tell apart: partial border
// tiles, maps of fewer than 16 rows or columns, rows aligned to 16 bytes
// (float4 loads), to 8 (float2, as tight KITTI rows) and to 4 (a float at a
// time), in place, sparse hints (passes of counts only) and dense ones
// (every step), one large frame and batches (1100 x 1000 is 4,347 tiles of
// 16, 6 frames of 400 x 640 are 6,000 and 3 KITTI frames 5,616: above the
// 4,224 of a 132-SM GPU).
TEST_F(CudaTest, LinearWarpTilesEqualTheCpu) {
  std::mt19937 rng(47);
  vhx::cuda::Workspace ws;
  const std::vector<std::vector<int>> tilings = {{8, 16}, {16, 16}, {8, 8, 16}, {8, 16, 16}};
  struct Shape {
    int rows, cols, frames, pad;  // pad: floats after each row
    bool in_place;
  };
  // 96, 640 and 1000 floats: 16-byte rows; 1242 (KITTI): 8-byte; 53 + 3 = 56:
  // 16-byte, 53 and 641: 4-byte.
  const Shape shapes[] = {
      {64, 96, 1, 0, false},     {64, 96, 3, 0, true},    {37, 53, 1, 3, false},
      {37, 53, 2, 0, false},     {9, 13, 1, 0, true},     {16, 16, 1, 2, false},
      {375, 1242, 1, 0, false},  {100, 200, 4, 1, false}, {23, 40, 2, 4, true},
      {1100, 1000, 1, 0, false}, {400, 640, 6, 1, true},  {400, 640, 6, 0, false},
      {375, 1242, 3, 0, false}};
  // And a KITTI batch sized from this GPU's multiprocessors, so that it
  // passes fused_warp's threshold (32 outer tiles a multiprocessor; a KITTI
  // frame is 1,872) on any GPU, not only on one of 132.
  int sms = 0;
  CUDA_OK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, 0));
  const int kitti_frames = 32 * sms / 1872 + 2;
  std::vector<Shape> all(std::begin(shapes), std::end(shapes));
  all.push_back(Shape{375, 1242, kitti_frames, 0, false});
  std::uint64_t want_frames = 0;
  for (const Shape& sh : all) want_frames += static_cast<std::uint64_t>(sh.frames);
  std::uint64_t filled = 0, frames_seen = 0;
  int k = 0;
  for (const Shape& sh : all) {
    for (const std::vector<int>& tiles : tilings) {
      LinearOptions o;
      o.tiles = tiles;
      o.extrapolate = k % 2 == 0;
      o.border_tiles = (k / 2) % 2 == 0;
      const double density = std::array<double, 4>{0.003, 0.02, 0.08, 0.3}[k % 4];
      ++k;
      std::vector<HintMap> in, want;
      std::vector<ExpandStats> want_st(sh.frames);
      for (int f = 0; f < sh.frames; ++f) {
        in.push_back(vhx_test::random_hints(rng, sh.rows, sh.cols, density));
        want.emplace_back(sh.rows, sh.cols);
        ASSERT_TRUE(vhx::linear_expand(in[f].view(), want[f].view(), o, &want_st[f]).ok());
        filled += want_st[f].filled;
      }
      for (int warp = 0; warp < 2; ++warp) {
        LinearWarpTiles scope(warp == 1);
        DevMaps d_in(sh.rows, sh.cols, sh.frames, sh.pad, 0),
            d_out(sh.rows, sh.cols, sh.frames, sh.pad, 1);
        for (int f = 0; f < sh.frames; ++f) d_in.upload(f, in[f]);
        const DevMaps& o_maps = sh.in_place ? d_in : d_out;
        ASSERT_TRUE(vhx::cuda::linear_expand(ws, d_in.view(), o_maps.view(), o, stream_).ok());
        CUDA_OK(cudaStreamSynchronize(stream_));
        for (int f = 0; f < sh.frames; ++f) {
          ASSERT_TRUE(vhx_test::SameBits(o_maps.download(f).view(), want[f].view()))
              << sh.rows << "x" << sh.cols << " frames " << sh.frames << " tiles " << tiles.size()
              << " warp " << warp << " frame " << f;
          ASSERT_EQ(ws.stats(f), want_st[f]) << sh.rows << "x" << sh.cols << " warp " << warp;
          ++frames_seen;
        }
      }
    }
  }
  EXPECT_EQ(frames_seen, 2u * 4u * want_frames);
  EXPECT_GT(filled, 10000u);  // the dense cases interpolate
}

TEST_F(CudaTest, LinearTilesBeyondSharedMemoryRunInGlobalMemory) {
  std::mt19937 rng(37);
  vhx::cuda::Workspace ws;
  HintMap h = vhx_test::random_hints(rng, 310, 320, 0.003);
  for (int k = 0; k < 4; ++k) {
    const bool border = k % 2 == 1;
    LinearOptions o;
    // 300 x 301 floats: more than a block's shared memory, also for {4, 300},
    // which divides but cannot be fused.
    o.tiles = k < 2 ? std::vector<int>{300} : std::vector<int>{4, 300};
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

void capture_and_replay(cudaStream_t stream_, vhx::cuda::GraphPipeline pipe);

TEST_F(CudaTest, AFrameUnderCudaGraphCapture) {
  for_each_pipeline([&](vhx::cuda::GraphPipeline pipe) { capture_and_replay(stream_, pipe); });
}

void capture_and_replay(cudaStream_t stream_, vhx::cuda::GraphPipeline pipe) {
  const int rows = 60, cols = 80;
  vhx::cuda::Workspace ws;
  ws.set_graph_pipeline(pipe);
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

// ---- plan + caller scratch, stream-ordered outcomes (issue 8) -------------------

// Pinned host memory for outcomes, mapped into the device's address space.
struct PinnedOutcome {
  vhx::cuda::Outcome* p = nullptr;
  explicit PinnedOutcome(int frames) {
    EXPECT_EQ(cudaHostAlloc(reinterpret_cast<void**>(&p), vhx::cuda::outcome_bytes(frames),
                            cudaHostAllocMapped),
              cudaSuccess);
    std::memset(static_cast<void*>(p), 0x5a, vhx::cuda::outcome_bytes(frames));
  }
  ~PinnedOutcome() { cudaFreeHost(p); }
};

// Shapes vhx cannot hold are refused by Plan::create before it touches the
// GPU (this runs, and passes, without one).
TEST(CudaPlan, ShapesBeyondTheLimitsAreRefusedWithoutAllocating) {
  vhx::cuda::Plan plan;
  vhx::cuda::PlanShape s;
  s.rows = 65536;
  s.cols = 65536;
  vhx::Status st = vhx::cuda::Plan::create(s, &plan);
  EXPECT_EQ(st.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(st.message().find("2^32 - 1"), std::string::npos) << st.message();
  s.rows = 1000;
  s.cols = 1000;
  s.frames = 5000;  // 5e9 pixels
  EXPECT_EQ(vhx::cuda::Plan::create(s, &plan).code(), vhx::Code::kInvalidArgument);
  s.frames = 1;
  s.edge_capacity = std::uint64_t{1} << 32;
  st = vhx::cuda::Plan::create(s, &plan);
  EXPECT_EQ(st.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(st.message().find("edge_capacity"), std::string::npos) << st.message();
  s.edge_capacity = 100;
  s.tiles = {8, 0};
  EXPECT_EQ(vhx::cuda::Plan::create(s, &plan).code(), vhx::Code::kInvalidArgument);
  s.tiles = {8, 16};
  EXPECT_EQ(s.graph_pipeline, vhx::cuda::GraphPipeline::kFused);  // the default
  s.graph_pipeline = static_cast<vhx::cuda::GraphPipeline>(7);
  st = vhx::cuda::Plan::create(s, &plan);
  EXPECT_EQ(st.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(st.message().find("graph_pipeline"), std::string::npos) << st.message();
  EXPECT_EQ(plan.scratch_bytes(), 0u);
  // Both pipelines plan the same scratch (the fused one's totals are part of it).
  vhx::cuda::Plan staged, fused;
  s.graph_pipeline = vhx::cuda::GraphPipeline::kStaged;
  ASSERT_TRUE(vhx::cuda::Plan::create(s, &staged).ok());
  s.graph_pipeline = vhx::cuda::GraphPipeline::kFused;
  ASSERT_TRUE(vhx::cuda::Plan::create(s, &fused).ok());
  EXPECT_EQ(staged.scratch_bytes(), fused.scratch_bytes());
  vhx::cuda::Plan sparse;
  s.graph_pipeline = vhx::cuda::GraphPipeline::kFusedSparse;
  ASSERT_TRUE(vhx::cuda::Plan::create(s, &sparse).ok());
  EXPECT_EQ(sparse.scratch_bytes(), fused.scratch_bytes());
  EXPECT_EQ(vhx::cuda::Workspace().graph_pipeline(), vhx::cuda::GraphPipeline::kFused);
}

// The CUB-style path: the caller sizes and owns the scratch (poisoned before
// every call: nothing may be kept in it), the outcome lands in device memory
// or in mapped pinned memory, and everything equals the CPU.
TEST_F(CudaTest, PlanWithCallerScratchEqualsTheCpu) {
  std::mt19937 rng(808);
  for (int k = 0; k < vhx_test::cases(60); ++k) {
    const int rows = 1 + static_cast<int>(rng() % 80), cols = 1 + static_cast<int>(rng() % 120);
    const int frames = 1 + static_cast<int>(rng() % 4);
    vhx::cuda::PlanShape shape;
    shape.rows = rows + static_cast<int>(rng() % 5);  // calls may be smaller than the plan
    shape.cols = cols;
    shape.frames = frames + static_cast<int>(rng() % 2);
    shape.edge_capacity = 1 << 18;
    shape.rank_mode = rng() % 4 == 0 ? vhx::cuda::RankMode::kSort : vhx::cuda::RankMode::kKey;
    vhx::cuda::Plan plan;
    ASSERT_TRUE(vhx::cuda::Plan::create(shape, &plan).ok());
    char* raw = nullptr;
    const std::size_t offset = rng() % 64;  // any alignment
    CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&raw), plan.scratch_bytes() + offset));
    const vhx::cuda::Scratch scratch{raw + offset, plan.scratch_bytes()};
    // Too small a scratch is refused before any work.
    EXPECT_EQ(vhx::cuda::graph_expand(plan, {scratch.data, scratch.bytes - 1}, vhx::HintMapView{},
                                      nullptr, vhx::HintMapView{}, GraphOptions{}, nullptr, stream_)
                  .code(),
              vhx::Code::kInvalidArgument);

    GraphOptions go;
    go.radius = std::array<float, 4>{2.f, 5.f, 8.f, 20.f}[rng() % 4];
    LinearOptions lo;
    std::vector<HintMap> in;
    std::vector<vhx::Image> img;
    DevMaps d_in(rows, cols, frames, static_cast<int>(rng() % 3), 1);
    DevMaps d_g(rows, cols, frames, 1, 0), d_l(rows, cols, frames, 0, 1);
    for (int f = 0; f < frames; ++f) {
      in.push_back(vhx_test::random_hints(rng, rows, cols, 0.05 + 0.1 * (rng() % 4)));
      img.push_back(vhx_test::random_image(rng, rows, cols, 3));
      d_in.upload(f, in[f]);
    }
    DevImage d_img(img, 2);
    PinnedOutcome pinned(frames);
    vhx::cuda::Outcome* dev_oc = nullptr;
    CUDA_OK(cudaMalloc(reinterpret_cast<void**>(&dev_oc), vhx::cuda::outcome_bytes(frames)));
    CUDA_OK(cudaMemset(raw, 0xA5, plan.scratch_bytes() + offset));
    CUDA_OK(cudaDeviceSynchronize());  // the memset ran on the legacy stream
    ASSERT_TRUE(vhx::cuda::graph_expand(plan, scratch, d_in.view(), &d_img.view, d_g.view(), go,
                                        pinned.p, stream_)
                    .ok());
    CUDA_OK(cudaMemsetAsync(raw, 0x5A, plan.scratch_bytes() + offset, stream_));
    ASSERT_TRUE(
        vhx::cuda::linear_expand(plan, scratch, d_g.view(), d_l.view(), lo, dev_oc, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    std::vector<unsigned char> lin_oc(vhx::cuda::outcome_bytes(frames));
    CUDA_OK(cudaMemcpy(lin_oc.data(), dev_oc, lin_oc.size(), cudaMemcpyDeviceToHost));
    const auto* loc = reinterpret_cast<const vhx::cuda::Outcome*>(lin_oc.data());
    ASSERT_TRUE(vhx::cuda::outcome_status(*pinned.p).ok());
    EXPECT_EQ(pinned.p->kind, 1u);
    EXPECT_EQ(loc->kind, 2u);
    ASSERT_EQ(pinned.p->frames, static_cast<unsigned>(frames));
    ExpandStats gsum, lsum;
    for (int f = 0; f < frames; ++f) {
      HintMap g(rows, cols), l(rows, cols);
      ExpandStats gst, lst;
      const vhx::ImageView iv = img[f].view();
      ASSERT_TRUE(vhx::graph_expand(in[f].view(), &iv, g.view(), go, &gst).ok());
      ASSERT_TRUE(vhx::linear_expand(g.view(), l.view(), lo, &lst).ok());
      ASSERT_TRUE(vhx_test::SameBits(d_g.download(f).view(), g.view())) << "case " << k;
      ASSERT_TRUE(vhx_test::SameBits(d_l.download(f).view(), l.view())) << "case " << k;
      EXPECT_EQ(pinned.p->frame(f).stats, gst);
      EXPECT_EQ(pinned.p->frame(f).code, 0);
      EXPECT_EQ(loc->frame(f).stats, lst);
      gsum += gst;
      lsum += lst;
    }
    EXPECT_EQ(pinned.p->total, gsum);
    EXPECT_EQ(loc->total, lsum);
    cudaFree(dev_oc);
    cudaFree(raw);
  }
}

// Pageable host memory cannot be written by the stream without a sync.
TEST_F(CudaTest, PageableOutcomeMemoryIsRefused) {
  vhx::cuda::PlanShape shape;
  shape.rows = 8;
  shape.cols = 8;
  vhx::cuda::Plan plan;
  ASSERT_TRUE(vhx::cuda::Plan::create(shape, &plan).ok());
  void* scratch = nullptr;
  CUDA_OK(cudaMalloc(&scratch, plan.scratch_bytes()));
  DevMaps d(8, 8, 1, 0, 0);
  std::vector<std::uint64_t> host(vhx::cuda::outcome_bytes(1) / 8);
  const vhx::Status s = vhx::cuda::graph_expand(
      plan, {scratch, plan.scratch_bytes()}, d.view(), nullptr, d.view(), GraphOptions{},
      reinterpret_cast<vhx::cuda::Outcome*>(host.data()), stream_);
  EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(s.message().find("pageable"), std::string::npos) << s.message();
  cudaFree(scratch);
}

// The README's chain, graph_expand -> linear_expand on one workspace, with a
// graph call that overflows: the overflow is still reported after the linear
// call, the graph output is the sanitised input, and Lin 3D ran on exactly
// that. Then the same chain captured in a CUDA graph and replayed with inputs
// that overflow and that fit: each replay's outcome is read from mapped
// memory after an event, with no copy and no sync of the stream.
TEST_F(CudaTest, TheChainCannotSwallowAnOverflowEvenInAReplayedGraph) {
  const int rows = 48, cols = 64, frames = 3;
  std::mt19937 rng(3003);
  std::vector<HintMap> sparse, dense;
  for (int f = 0; f < frames; ++f) {
    sparse.push_back(vhx_test::random_hints(rng, rows, cols, 0.01));
    dense.push_back(vhx_test::random_hints(rng, rows, cols, 0.5));
  }
  ExpandStats sparse_st;
  for (const HintMap& h : sparse) {
    ExpandStats st;
    HintMap o(rows, cols);
    ASSERT_TRUE(vhx::graph_expand(h.view(), nullptr, o.view(), GraphOptions{}, &st).ok());
    sparse_st += st;
  }
  vhx::cuda::Workspace ws;
  ASSERT_TRUE(ws.reserve(rows, cols, frames, sparse_st.edges + 10).ok());
  DevMaps d_in(rows, cols, frames, 0, 0), d_g(rows, cols, frames, 0, 0),
      d_l(rows, cols, frames, 0, 0);

  auto check = [&](const std::vector<HintMap>& in, bool overflow) {
    for (int f = 0; f < frames; ++f) {
      const bool fits = ws.graph_outcome().frame(f).code == 0;
      if (overflow && f == frames - 1) {
        EXPECT_FALSE(fits);
      }
      HintMap g(rows, cols), l(rows, cols);
      if (fits) {
        ASSERT_TRUE(
            vhx::graph_expand(in[f].view(), nullptr, g.view(), GraphOptions{}, nullptr).ok());
      } else {
        g = sanitized(in[f]);
      }
      ASSERT_TRUE(vhx::linear_expand(g.view(), l.view(), LinearOptions{}, nullptr).ok());
      EXPECT_TRUE(vhx_test::SameBits(d_g.download(f).view(), g.view())) << "frame " << f;
      EXPECT_TRUE(vhx_test::SameBits(d_l.download(f).view(), l.view())) << "frame " << f;
    }
    const vhx::Status r = ws.result();
    if (overflow) {
      EXPECT_EQ(r.code(), vhx::Code::kCapacityExceeded) << r.to_string();
      EXPECT_GT(r.needed(), ws.edge_capacity());
      EXPECT_GT(ws.graph_outcome().frames_failed, 0u);
    } else {
      EXPECT_TRUE(r.ok()) << r.to_string();
    }
  };

  // Eager.
  for (int f = 0; f < frames; ++f) d_in.upload(f, dense[f]);
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_g.view(), GraphOptions{}, stream_).ok());
  ASSERT_TRUE(vhx::cuda::linear_expand(ws, d_g.view(), d_l.view(), LinearOptions{}, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  check(dense, true);
  if (HasFatalFailure()) return;

  // Captured once, replayed on new inputs.
  cudaGraph_t graph;
  CUDA_OK(cudaStreamBeginCapture(stream_, cudaStreamCaptureModeThreadLocal));
  const vhx::Status a =
      vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_g.view(), GraphOptions{}, stream_);
  const vhx::Status b =
      vhx::cuda::linear_expand(ws, d_g.view(), d_l.view(), LinearOptions{}, stream_);
  CUDA_OK(cudaStreamEndCapture(stream_, &graph));
  ASSERT_TRUE(a.ok()) << a.to_string();
  ASSERT_TRUE(b.ok()) << b.to_string();
  cudaGraphExec_t exec;
  CUDA_OK(cudaGraphInstantiate(&exec, graph, 0));
  cudaEvent_t done;
  CUDA_OK(cudaEventCreateWithFlags(&done, cudaEventDisableTiming));
  for (int replay = 0; replay < 4; ++replay) {
    const bool overflow = replay % 2 == 0;
    const std::vector<HintMap>& in = overflow ? dense : sparse;
    for (int f = 0; f < frames; ++f) d_in.upload(f, in[f]);
    CUDA_OK(cudaGraphLaunch(exec, stream_));
    CUDA_OK(cudaEventRecord(done, stream_));
    CUDA_OK(cudaEventSynchronize(done));  // the plugin's own event; no stream sync
    check(in, overflow);
    if (HasFatalFailure()) break;
  }
  cudaEventDestroy(done);
  cudaGraphExecDestroy(exec);
  cudaGraphDestroy(graph);
}

// Frames that fit are expanded even when a later frame of the batch does not.
TEST_F(CudaTest, FramesBeforeTheOverflowAreExpanded) {
  for_each_tail([&] {
    const int rows = 40, cols = 50;
    std::mt19937 rng(77);
    std::vector<HintMap> in{vhx_test::random_hints(rng, rows, cols, 0.02),
                            vhx_test::random_hints(rng, rows, cols, 0.6),
                            vhx_test::random_hints(rng, rows, cols, 0.02)};
    std::vector<ExpandStats> st(3);
    std::vector<HintMap> want;
    for (int f = 0; f < 3; ++f) {
      want.emplace_back(rows, cols);
      ASSERT_TRUE(
          vhx::graph_expand(in[f].view(), nullptr, want[f].view(), GraphOptions{}, &st[f]).ok());
    }
    vhx::cuda::Workspace ws;
    ASSERT_TRUE(ws.reserve(rows, cols, 3, st[0].edges + st[1].edges / 2).ok());
    DevMaps d_in(rows, cols, 3, 0, 0), d_out(rows, cols, 3, 0, 0);
    for (int f = 0; f < 3; ++f) d_in.upload(f, in[f]);
    ASSERT_TRUE(
        vhx::cuda::graph_expand(ws, d_in.view(), nullptr, d_out.view(), GraphOptions{}, stream_)
            .ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    const vhx::cuda::Outcome& oc = ws.graph_outcome();
    EXPECT_EQ(oc.frames_failed, 2u);
    EXPECT_EQ(oc.edges_needed, st[0].edges + st[1].edges + st[2].edges);
    EXPECT_EQ(oc.frame(0).code, 0);
    EXPECT_EQ(oc.frame(1).code, static_cast<int>(vhx::Code::kCapacityExceeded));
    EXPECT_EQ(oc.frame(2).code, static_cast<int>(vhx::Code::kCapacityExceeded));
    EXPECT_EQ(oc.frame(0).stats, st[0]);
    EXPECT_EQ(oc.frame(1).stats.edges, st[1].edges);
    EXPECT_EQ(oc.frame(1).stats.filled, 0u);
    EXPECT_TRUE(vhx_test::SameBits(d_out.download(0).view(), want[0].view()));
    EXPECT_TRUE(vhx_test::SameBits(d_out.download(1).view(), sanitized(in[1]).view()));
    EXPECT_TRUE(vhx_test::SameBits(d_out.download(2).view(), sanitized(in[2]).view()));
  });
}

// A batch's frames against the CPU, with the frames' statistics.
struct BatchCase {
  std::vector<HintMap> in, want;
  std::vector<vhx::Image> img;
  std::vector<ExpandStats> st;
  GraphOptions o;
  std::uint64_t edges = 0;
  void add(HintMap h, std::mt19937& rng) {
    img.push_back(vhx_test::random_image(rng, h.rows(), h.cols(), 3));
    want.emplace_back(h.rows(), h.cols());
    st.emplace_back();
    const vhx::ImageView iv = img.back().view();
    ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, want.back().view(), o, &st.back()).ok());
    edges += st.back().edges;
    in.push_back(std::move(h));
  }
  int frames() const { return static_cast<int>(in.size()); }
};

// Expands bc in one call, out of place and then in place, and compares every
// frame and statistic with the CPU.
void check_batch(const BatchCase& bc, cudaStream_t stream) {
  const int rows = bc.in[0].rows(), cols = bc.in[0].cols(), frames = bc.frames();
  DevMaps d_in(rows, cols, frames, 1, 2), d_out(rows, cols, frames, 2, 1);
  for (int f = 0; f < frames; ++f) d_in.upload(f, bc.in[f]);
  DevImage d_img(bc.img, 5);
  vhx::cuda::Workspace ws;
  ASSERT_TRUE(ws.reserve(rows, cols, frames, bc.edges).ok());
  auto check = [&](const DevMaps& d, const char* what) {
    SCOPED_TRACE(what);
    ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
    ExpandStats total;
    for (int f = 0; f < frames; ++f) {
      ASSERT_TRUE(vhx_test::SameBits(d.download(f).view(), bc.want[f].view())) << "frame " << f;
      ASSERT_EQ(ws.stats(f), bc.st[f]) << "frame " << f;
      total += bc.st[f];
    }
    ASSERT_EQ(ws.stats(), total);
  };
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), &d_img.view, d_out.view(), bc.o, stream).ok());
  CUDA_OK(cudaStreamSynchronize(stream));
  check(d_out, "out of place");
  ASSERT_TRUE(
      vhx::cuda::graph_expand(ws, d_in.view(), &d_img.view, d_in.view(), bc.o, stream).ok());
  CUDA_OK(cudaStreamSynchronize(stream));
  check(d_in, "in place");
}

// Expands bc with edges for frames 0 .. fit - 1 only (capacity cap): those
// frames equal the CPU, the rest keep their sanitised input and fail, and
// the outcome counts every frame's nodes and edges.
void check_prefix_fits(const BatchCase& bc, int fit, std::uint64_t cap, int pad, int gap,
                       cudaStream_t stream) {
  const int rows = bc.in[0].rows(), cols = bc.in[0].cols(), frames = bc.frames();
  vhx::cuda::Workspace small;
  ASSERT_TRUE(small.reserve(rows, cols, frames, cap).ok());
  DevMaps d_in(rows, cols, frames, pad, gap), d_out(rows, cols, frames, pad + 1, 0);
  for (int f = 0; f < frames; ++f) d_in.upload(f, bc.in[f]);
  DevImage d_img(bc.img, 2 * pad);
  ASSERT_TRUE(
      vhx::cuda::graph_expand(small, d_in.view(), &d_img.view, d_out.view(), bc.o, stream).ok());
  CUDA_OK(cudaStreamSynchronize(stream));
  const vhx::cuda::Outcome& oc = small.graph_outcome();
  EXPECT_EQ(small.result().code(), vhx::Code::kCapacityExceeded);
  EXPECT_EQ(oc.frames_failed, static_cast<unsigned>(frames - fit));
  EXPECT_EQ(oc.edges_needed, bc.edges);
  std::uint64_t filled = 0, nodes = 0;
  for (int f = 0; f < frames; ++f) {
    const bool fits = f < fit;
    EXPECT_EQ(oc.frame(f).code, fits ? 0 : static_cast<int>(vhx::Code::kCapacityExceeded)) << f;
    EXPECT_EQ(oc.frame(f).stats.nodes, bc.st[f].nodes) << f;
    EXPECT_EQ(oc.frame(f).stats.edges, bc.st[f].edges) << f;
    EXPECT_EQ(oc.frame(f).stats.filled, fits ? bc.st[f].filled : 0u) << f;
    EXPECT_TRUE(vhx_test::SameBits(d_out.download(f).view(),
                                   fits ? bc.want[f].view() : sanitized(bc.in[f]).view()))
        << "frame " << f;
    if (fits) filled += bc.st[f].filled;
    nodes += bc.st[f].nodes;
  }
  EXPECT_EQ(oc.total.filled, filled);
  EXPECT_EQ(oc.total.nodes, nodes);
  EXPECT_EQ(oc.total.edges, bc.edges);
}

// A batch run a block a frame takes each of its paths in one call, against
// the CPU (kernels/graph_expand.cu: kFrameNodes = 2048, kFrameEdges = 4096,
// kFrameRows = 1024): frames whose edges stay in shared memory; frames with
// more edges, their owners along the edges or (more steps than a quarter of
// the pixels) over the frame's pixels; empty frames; frames of 1,024 rows or
// more (no row starts kept). A batch with a frame of more than 2,048 nodes
// runs the staged pipeline's kernels after the block-a-frame ones; it too is
// checked, and with too few edges, where a prefix of the frames fits and the
// rest keep their sanitised input.
TEST_F(CudaTest, ABatchABlockAFrameEqualsTheCpuOnEveryPath) {
  FrameBlocksFrom blocks(2);
  std::mt19937 rng(4242);
  {
    SCOPED_TRACE("a block a frame");
    BatchCase bc;
    bc.o.radius = 5.f;
    bc.o.tau = 0.f;  // no colour gate: the lattices' pairs all pass
    const int rows = 640, cols = 640;
    bool shared = false, along = false, by_pixels = false;
    for (int f = 0; f < 35; ++f) {
      HintMap h(rows, cols);
      switch (f % 5) {
        case 0:
          h = vhx_test::random_hints(rng, rows, cols, 0.001);
          break;
        case 1:
          break;  // empty
        case 2:   // a 45 x 45 lattice of spacing 2: about 20,000 edges
          for (int r = 0; r < 90; r += 2)
            for (int c = 0; c < 90; c += 2) h.at(100 + r, 200 + c) = 10.f + 0.01f * (r + c + f);
          break;
        case 3:
          h = vhx_test::random_hints(rng, rows, cols, 0.004);
          break;
        case 4:  // a 45 x 45 block with holes: 70,000 edges, 4 steps each
          for (int r = 0; r < 45; ++r)
            for (int c = 0; c < 45; ++c)
              if ((r * 45 + c) % 7 != 3) h.at(300 + r, 50 + c) = 20.f + 0.003f * (r * c % 11);
          break;
      }
      bc.add(std::move(h), rng);
      if (HasFatalFailure()) return;
      const ExpandStats& st = bc.st.back();
      ASSERT_LE(st.nodes, 2048u) << f;
      const std::uint64_t steps = st.edges * 4;  // kmax - 1 at R = 5
      shared = shared || (st.edges > 0 && st.edges <= 4096);
      along = along || (st.edges > 4096 && steps <= rows * cols / 4);
      by_pixels = by_pixels || (st.edges > 4096 && steps > rows * cols / 4);
    }
    ASSERT_TRUE(shared && along && by_pixels) << "the frames miss a path";
    check_batch(bc, stream_);
    if (HasFatalFailure()) return;
  }
  {
    SCOPED_TRACE("1,100 rows");
    BatchCase bc;
    bc.o.radius = 8.f;
    for (int f = 0; f < 32; ++f) {
      bc.add(vhx_test::random_hints(rng, 1100, 40, 0.01), rng);
      if (HasFatalFailure()) return;
    }
    check_batch(bc, stream_);
    if (HasFatalFailure()) return;
  }
  SCOPED_TRACE("a frame of too many nodes: the staged kernels");
  BatchCase bc;
  bc.o.radius = 10.f;
  bc.o.tau = 0.8f;
  const double dens[] = {0.002, 0.02, 0.09, 0.3, 0.0, 1.0, 0.05, 0.15};
  const int rows = 100, cols = 150, frames = 40;
  for (int f = 0; f < frames; ++f) {
    bc.add(vhx_test::random_hints(rng, rows, cols, dens[f % 8]), rng);
    if (HasFatalFailure()) return;
  }
  check_batch(bc, stream_);
  if (HasFatalFailure()) return;
  // Edges for frames 0 .. 12 and half of frame 13's.
  int fit = 13;
  while (bc.st[fit].edges < 2) ++fit;
  std::uint64_t cap = bc.st[fit].edges / 2;
  for (int f = 0; f < fit; ++f) cap += bc.st[f].edges;
  check_prefix_fits(bc, fit, cap, 0, 0, stream_);
}

// The same overflow in a batch of sparse frames, which a block a frame
// expands: the frames before it fit, the rest keep their sanitised input.
TEST_F(CudaTest, ABatchABlockAFrameExpandsTheFramesBeforeTheOverflow) {
  FrameBlocksFrom blocks(2);
  std::mt19937 rng(515);
  BatchCase bc;
  bc.o.radius = 20.f;
  const int rows = 120, cols = 300, frames = 34;
  for (int f = 0; f < frames; ++f) {
    bc.add(vhx_test::random_hints(rng, rows, cols, f % 3 == 0 ? 0.03 : 0.006), rng);
    if (HasFatalFailure()) return;
    ASSERT_LE(bc.st.back().nodes, 2048u);
  }
  const int fit = 20;
  ASSERT_GE(bc.st[fit].edges, 2u);
  std::uint64_t cap = bc.st[fit].edges - 1;
  for (int f = 0; f < fit; ++f) cap += bc.st[f].edges;
  check_prefix_fits(bc, fit, cap, 1, 1, stream_);
}

// An error the application left pending is neither cleared nor taken for
// vhx's; vhx leaves none of its own behind.
TEST_F(CudaTest, TheApplicationsPendingErrorIsLeftAlone) {
  DevMaps d(20, 30, 1, 0, 0);
  std::mt19937 rng(5);
  d.upload(0, vhx_test::random_hints(rng, 20, 30, 0.1));
  vhx::cuda::Workspace ws;
  ASSERT_EQ(cudaPeekAtLastError(), cudaSuccess);
  // Plant a (non-sticky) error, as an application's failed call would.
  ASSERT_NE(cudaFree(reinterpret_cast<void*>(0x10)), cudaSuccess);
  const cudaError_t planted = cudaPeekAtLastError();
  ASSERT_NE(planted, cudaSuccess);
  EXPECT_TRUE(
      vhx::cuda::graph_expand(ws, d.view(), nullptr, d.view(), GraphOptions{}, stream_).ok());
  EXPECT_TRUE(vhx::cuda::linear_expand(ws, d.view(), d.view(), LinearOptions{}, stream_).ok());
  EXPECT_EQ(cudaPeekAtLastError(), planted) << "vhx cleared or replaced the application's error";
  EXPECT_EQ(cudaGetLastError(), planted);
  CUDA_OK(cudaStreamSynchronize(stream_));
  // A vhx call that fails inside CUDA (here: far too much memory) reports it
  // as a Status naming the buffer and the bytes, and leaves no error behind.
  vhx::cuda::Workspace big;
  const vhx::Status s = big.reserve(46000, 46000, 2, 0xffffffffull);
  EXPECT_EQ(s.code(), vhx::Code::kOutOfMemory) << s.to_string();
  EXPECT_NE(s.message().find("scratch"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("bytes"), std::string::npos) << s.message();
  EXPECT_EQ(cudaPeekAtLastError(), cudaSuccess);
}

// Two streams with their own scratch, and several host threads with their
// own workspaces (and the per-thread, per-device one behind Backend::kCuda),
// all at once: every result equals the CPU.
TEST_F(CudaTest, StreamsAndThreadsRunConcurrently) {
  const int rows = 120, cols = 160, frames = 2;
  std::mt19937 rng(1234);
  std::vector<HintMap> in;
  std::vector<HintMap> want;
  for (int k = 0; k < 8; ++k) {
    in.push_back(vhx_test::random_hints(rng, rows, cols, 0.03 + 0.02 * k));
    want.emplace_back(rows, cols);
    ASSERT_TRUE(
        vhx::graph_expand(in[k].view(), nullptr, want[k].view(), GraphOptions{}, nullptr).ok());
  }
  // Two streams, two scratches, one plan.
  vhx::cuda::PlanShape shape;
  shape.rows = rows;
  shape.cols = cols;
  shape.frames = frames;
  vhx::cuda::Plan plan;
  ASSERT_TRUE(vhx::cuda::Plan::create(shape, &plan).ok());
  cudaStream_t s2;
  CUDA_OK(cudaStreamCreateWithFlags(&s2, cudaStreamNonBlocking));
  void *a = nullptr, *b = nullptr;
  CUDA_OK(cudaMalloc(&a, plan.scratch_bytes()));
  CUDA_OK(cudaMalloc(&b, plan.scratch_bytes()));
  DevMaps ia(rows, cols, frames, 0, 0), ib(rows, cols, frames, 0, 0);
  DevMaps oa(rows, cols, frames, 0, 0), ob(rows, cols, frames, 0, 0);
  for (int f = 0; f < frames; ++f) {
    ia.upload(f, in[f]);
    ib.upload(f, in[2 + f]);
  }
  for (int rep = 0; rep < 20; ++rep) {
    ASSERT_TRUE(vhx::cuda::graph_expand(plan, {a, plan.scratch_bytes()}, ia.view(), nullptr,
                                        oa.view(), GraphOptions{}, nullptr, stream_)
                    .ok());
    ASSERT_TRUE(vhx::cuda::graph_expand(plan, {b, plan.scratch_bytes()}, ib.view(), nullptr,
                                        ob.view(), GraphOptions{}, nullptr, s2)
                    .ok());
  }
  CUDA_OK(cudaStreamSynchronize(stream_));
  CUDA_OK(cudaStreamSynchronize(s2));
  for (int f = 0; f < frames; ++f) {
    EXPECT_TRUE(vhx_test::SameBits(oa.download(f).view(), want[f].view()));
    EXPECT_TRUE(vhx_test::SameBits(ob.download(f).view(), want[2 + f].view()));
  }
  cudaFree(a);
  cudaFree(b);
  cudaStreamDestroy(s2);
  // Host threads.
  std::vector<std::thread> threads;
  std::vector<int> ok(8, 0);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      bool good = true;
      for (int rep = 0; rep < 10 && good; ++rep) {
        HintMap out(rows, cols);
        vhx::Status s;
        if (t % 2 == 0) {
          s = vhx::graph_expand(in[t].view(), nullptr, out.view(), GraphOptions{}, nullptr,
                                vhx::Backend::kCuda);
        } else {
          thread_local vhx::cuda::Workspace own;
          s = vhx::cuda::graph_expand_host(own, in[t].view(), nullptr, out.view(), GraphOptions{},
                                           nullptr);
        }
        good = s.ok() && vhx_test::SameBits(out.view(), want[t].view());
      }
      ok[t] = good ? 1 : 0;
    });
  }
  for (std::thread& th : threads) th.join();
  for (int t = 0; t < 8; ++t) EXPECT_EQ(ok[t], 1) << "thread " << t;
}

// One batch of more than 2^31 bytes (1200 KITTI-sized frames, 2.2 GB in and
// 2.2 GB out): byte offsets past 2^31 are computed in 64 bits.
TEST_F(CudaTest, ABatchOfMoreThanTwoGigabytes) {
  const int rows = 375, cols = 1242, frames = 1200;
  const std::size_t frame_bytes = static_cast<std::size_t>(rows) * cols * 4;
  ASSERT_GT(frame_bytes * frames, std::size_t{1} << 31);
  std::mt19937 rng(2031);
  std::vector<HintMap> kinds;
  for (int k = 0; k < 3; ++k)
    kinds.push_back(vhx_test::random_hints(rng, rows, cols, 0.002 * (k + 1)));
  float *d_in = nullptr, *d_out = nullptr;
  if (cudaMalloc(reinterpret_cast<void**>(&d_in), frame_bytes * frames) != cudaSuccess ||
      cudaMalloc(reinterpret_cast<void**>(&d_out), frame_bytes * frames) != cudaSuccess) {
    cudaFree(d_in);
    (void)cudaGetLastError();
    GTEST_SKIP() << "not enough GPU memory for a 4.4 GB test";
  }
  for (int f = 0; f < frames; ++f) {
    CUDA_OK(cudaMemcpy(reinterpret_cast<char*>(d_in) + frame_bytes * f, kinds[f % 3].data(),
                       frame_bytes, cudaMemcpyHostToDevice));
  }
  CUDA_OK(cudaDeviceSynchronize());  // see DevMaps
  const vhx::ConstHintMapView in{d_in, rows, cols, static_cast<std::size_t>(cols) * 4, frames};
  const vhx::HintMapView out{d_out, rows, cols, static_cast<std::size_t>(cols) * 4, frames};
  std::vector<HintMap> g(3, HintMap(rows, cols)), l(3, HintMap(rows, cols));
  std::vector<ExpandStats> gst(3), lst(3);
  GraphOptions go;
  go.radius = 20.f;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(vhx::graph_expand(kinds[k].view(), nullptr, g[k].view(), go, &gst[k]).ok());
    ASSERT_TRUE(vhx::linear_expand(kinds[k].view(), l[k].view(), LinearOptions{}, &lst[k]).ok());
  }
  std::uint64_t edges = 0;
  for (int f = 0; f < frames; ++f) edges += gst[f % 3].edges;
  vhx::cuda::Workspace ws;
  vhx::Status s = ws.reserve(rows, cols, frames, edges);
  if (s.code() == vhx::Code::kOutOfMemory) {
    cudaFree(d_in);
    cudaFree(d_out);
    GTEST_SKIP() << s.to_string();
  }
  ASSERT_TRUE(s.ok()) << s.to_string();
  auto download = [&](int f) {
    HintMap m(rows, cols);
    EXPECT_EQ(cudaMemcpy(m.data(), reinterpret_cast<char*>(d_out) + frame_bytes * f, frame_bytes,
                         cudaMemcpyDeviceToHost),
              cudaSuccess);
    return m;
  };
  // A block a frame (the default for this many frames), then staged; the
  // output is overwritten with NaN bytes before each.
  for (const std::uint64_t from : {vhx::detail::kFrameBlocksAuto, kNever}) {
    SCOPED_TRACE(from == kNever ? "staged" : "a block a frame");
    FrameBlocksFrom blocks(from);
    CUDA_OK(cudaMemset(d_out, 0xff, frame_bytes * frames));
    ASSERT_TRUE(vhx::cuda::graph_expand(ws, in, nullptr, out, go, stream_).ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    ASSERT_TRUE(ws.result().ok()) << ws.result().to_string();
    for (int f : {0, 1, 2, 700, 1198, 1199}) {
      EXPECT_TRUE(vhx_test::SameBits(download(f).view(), g[f % 3].view())) << "frame " << f;
      EXPECT_EQ(ws.stats(f), gst[f % 3]) << "frame " << f;
    }
    EXPECT_EQ(ws.stats().filled, [&] {
      std::uint64_t t = 0;
      for (int f = 0; f < frames; ++f) t += gst[f % 3].filled;
      return t;
    }());
  }
  ASSERT_TRUE(vhx::cuda::linear_expand(ws, in, out, LinearOptions{}, stream_).ok());
  CUDA_OK(cudaStreamSynchronize(stream_));
  for (int f : {0, 1, 2, 700, 1198, 1199}) {
    EXPECT_TRUE(vhx_test::SameBits(download(f).view(), l[f % 3].view())) << "frame " << f;
    EXPECT_EQ(ws.stats(f), lst[f % 3]) << "frame " << f;
  }
  cudaFree(d_in);
  cudaFree(d_out);
}

// ---- guided stereo on the GPU (issue 10) -----------------------------------------

// The chain a pipeline runs: sparse hints -> graph expansion -> guided SGM,
// all on one stream in device memory (no host round trip), equal to the
// same chain on the CPU; and the stereo plan's scratch is caller-owned.
TEST_F(CudaTest, HintsExpandedAndMatchedOnTheDeviceEqualTheCpu) {
  const int rows = 96, cols = 160, D = 64;
  std::mt19937 rng(1010);
  vhx::Image right(rows, cols, 1), left(rows, cols, 1);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) right.px(y, x)[0] = static_cast<std::uint8_t>(rng() & 0xff);
  HintMap gt(rows, cols), sparse(rows, cols);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      const int d = 10 + x / 12 + (y > rows / 2 ? 8 : 0);
      gt.at(y, x) = static_cast<float>(d);
      left.px(y, x)[0] = right.px(y, std::max(0, x - d))[0];
      if (rng() % 200 == 0) sparse.at(y, x) = static_cast<float>(d) + 0.25f;
    }
  for (vhx::StereoGuidance g : {vhx::StereoGuidance::kGsm, vhx::StereoGuidance::kRange}) {
    vhx::StereoOptions so;
    so.max_disparity = D;
    so.guidance = g;
    // CPU chain.
    HintMap dense(rows, cols), want(rows, cols);
    const vhx::ImageView li = left.view(), ri = right.view();
    ASSERT_TRUE(vhx::graph_expand(sparse.view(), &li, dense.view(), GraphOptions{}, nullptr).ok());
    vhx::StereoStats wst;
    const vhx::ConstHintMapView dv = dense.view();
    ASSERT_TRUE(vhx::stereo_match(li, ri, &dv, want.view(), so, &wst).ok());
    // Device chain.
    DevMaps d_sparse(rows, cols, 1, 0, 0), d_dense(rows, cols, 1, 0, 0),
        d_disp(rows, cols, 1, 2, 0);
    d_sparse.upload(0, sparse);
    DevImage d_left({left}, 0), d_right({right}, 0);
    vhx::cuda::Workspace ws;
    ASSERT_TRUE(vhx::cuda::graph_expand(ws, d_sparse.view(), &d_left.view, d_dense.view(),
                                        GraphOptions{}, stream_)
                    .ok());
    vhx::cuda::StereoPlan plan;
    ASSERT_TRUE(vhx::cuda::StereoPlan::create({rows, cols, 1, D}, &plan).ok());
    void* scratch = nullptr;
    CUDA_OK(cudaMalloc(&scratch, plan.scratch_bytes()));
    CUDA_OK(cudaMemsetAsync(scratch, 0xC3, plan.scratch_bytes(), stream_));
    PinnedOutcome oc(1);
    const vhx::ConstHintMapView hdev = d_dense.view();
    ASSERT_TRUE(vhx::cuda::stereo_match(plan, {scratch, plan.scratch_bytes()}, d_left.view,
                                        d_right.view, &hdev, d_disp.view(), so, oc.p, stream_)
                    .ok());
    CUDA_OK(cudaStreamSynchronize(stream_));
    EXPECT_TRUE(vhx_test::SameBits(d_dense.download(0).view(), dense.view()));
    EXPECT_TRUE(vhx_test::SameBits(d_disp.download(0).view(), want.view()));
    EXPECT_EQ(oc.p->kind, 3u);
    EXPECT_EQ(oc.p->frame(0).stats.filled, wst.valid);
    EXPECT_EQ(oc.p->frame(0).stats.nodes, wst.guided);
    cudaFree(scratch);
  }
}

// Real pairs (the benchmark inputs of scripts/prepare-bench-inputs.sh: KITTI
// 000046_10, 1242x375, and Middlebury Motorcycle at quarter size) at D = 128:
// the CUDA matcher equals the CPU reference bit for bit, unguided and guided
// (sparse corner hints and their graph expansion; GSM and range; 4 and 8
// paths). Skips, saying why, without the inputs.
TEST_F(CudaTest, StereoOnRealPairsEqualsTheCpu) {
  const char* env = std::getenv("VHX_BENCH_INPUTS");
  const std::string dir = env != nullptr ? env : VHX_TEST_BENCH_INPUTS;
  const bool quick = std::getenv("VHX_TEST_QUICK") != nullptr;
  int ran = 0;
  std::string missing;
  for (const char* scene : {"kitti2015/000046_10", "middlebury2014/Motorcycle_Q"}) {
    vhx::Image lc, rc, left, right;
    if (!vhx::read_image(dir + "/kp560/" + scene + ".left.ppm", &lc).ok() ||
        !vhx::read_image(dir + "/kp560/" + scene + ".right.ppm", &rc).ok()) {
      missing += std::string(missing.empty() ? "" : ", ") + scene;
      continue;
    }
    ASSERT_TRUE(vhx::to_grey(lc.view(), &left).ok());
    ASSERT_TRUE(vhx::to_grey(rc.view(), &right).ok());
    HintMap sparse, dense(left.rows(), left.cols());
    vhx::HintReadOptions ro;
    ro.rows = left.rows();
    ro.cols = left.cols();
    ASSERT_TRUE(vhx::read_hints(dir + "/kp600/" + scene + ".csv", &sparse, ro).ok()) << scene;
    const vhx::ImageView lcv = lc.view();
    ASSERT_TRUE(vhx::graph_expand(sparse.view(), &lcv, dense.view(), GraphOptions{}).ok());
    struct Run {
      int paths;
      vhx::StereoGuidance guidance;
      const HintMap* hints;
    };
    std::vector<Run> runs = {{4, vhx::StereoGuidance::kNone, nullptr},
                             {8, vhx::StereoGuidance::kGsm, &dense},
                             {4, vhx::StereoGuidance::kRange, &sparse},
                             {8, vhx::StereoGuidance::kNone, nullptr}};
    if (quick) runs.resize(2);
    for (const Run& r : runs) {
      vhx::StereoOptions o;
      o.max_disparity = 128;
      o.paths = r.paths;
      o.guidance = r.guidance;
      vhx::ConstHintMapView hv;
      if (r.hints != nullptr) hv = r.hints->view();
      const vhx::ConstHintMapView* hp = r.hints != nullptr ? &hv : nullptr;
      HintMap want(left.rows(), left.cols()), got(left.rows(), left.cols(), -7.f);
      vhx::StereoStats ws, gs;
      ASSERT_TRUE(vhx::stereo_match(left.view(), right.view(), hp, want.view(), o, &ws).ok());
      const vhx::Status s =
          vhx::stereo_match(left.view(), right.view(), hp, got.view(), o, &gs, vhx::Backend::kCuda);
      ASSERT_TRUE(s.ok()) << s.to_string();
      EXPECT_TRUE(vhx_test::SameBits(got.view(), want.view()))
          << scene << ", " << r.paths << " paths, guidance " << static_cast<int>(r.guidance);
      EXPECT_EQ(gs.valid, ws.valid) << scene;
      EXPECT_EQ(gs.guided, ws.guided) << scene;
      EXPECT_GT(ws.valid, want.rows() * want.cols() / 4) << scene << ": a real match";
      ++ran;
    }
  }
  if (ran == 0)
    GTEST_SKIP() << "no stereo pairs under " << dir
                 << " (run scripts/prepare-bench-inputs.sh, or set VHX_BENCH_INPUTS)";
  // Some pairs but not all: a partial set of inputs would hide a scene.
  EXPECT_TRUE(missing.empty()) << "stereo pairs missing under " << dir << ": " << missing;
}

}  // namespace
