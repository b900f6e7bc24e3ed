// CUDA benchmarks: device-to-device time of one call, from CUDA events on the
// call's stream, with the workspace reserved and the inputs on the GPU before
// the timed loop.
#include <benchmark/benchmark.h>
#include <cuda_runtime_api.h>

#include <cstdio>
#include <string>
#include <vector>

#include "bench/inputs.h"
#include "kernels/graph_tail.h"
#include "kernels/linear_kernels.h"
#include "vhx/cuda.h"

namespace {

using vhx_bench::Input;

const char* kTeddy = "middlebury2003/teddy";
const char* kKitti = "kitti2015/000046_10";

#define BENCH_CUDA(call)                        \
  do {                                          \
    const cudaError_t e_ = (call);              \
    if (e_ != cudaSuccess) {                    \
      st.SkipWithError(cudaGetErrorString(e_)); \
      return;                                   \
    }                                           \
  } while (0)

// A frame (or `frames` copies of it) on the GPU.
struct DeviceFrames {
  float* hints = nullptr;
  float* out = nullptr;
  std::uint8_t* image = nullptr;
  vhx::ConstHintMapView in;
  vhx::HintMapView o;
  vhx::ImageView img;
  ~DeviceFrames() {
    cudaFree(hints);
    cudaFree(out);
    cudaFree(image);
  }
  cudaError_t upload(const Input& src, int frames) {
    const int rows = src.hints.rows(), cols = src.hints.cols(), ch = src.image.channels();
    const std::size_t n = static_cast<std::size_t>(rows) * cols, img_n = n * ch;
    cudaError_t e = cudaMalloc(reinterpret_cast<void**>(&hints), n * 4 * frames);
    if (e == cudaSuccess) e = cudaMalloc(reinterpret_cast<void**>(&out), n * 4 * frames);
    if (e == cudaSuccess) e = cudaMalloc(reinterpret_cast<void**>(&image), img_n * frames);
    for (int f = 0; f < frames && e == cudaSuccess; ++f) {
      e = cudaMemcpy(hints + n * f, src.hints.data(), n * 4, cudaMemcpyHostToDevice);
      if (e == cudaSuccess)
        e = cudaMemcpy(image + img_n * f, src.image.data(), img_n, cudaMemcpyHostToDevice);
    }
    if (e == cudaSuccess) e = cudaDeviceSynchronize();  // the timed streams are non-blocking
    in = vhx::ConstHintMapView{hints, rows, cols, static_cast<std::size_t>(cols) * 4, frames};
    o = vhx::HintMapView{out, rows, cols, static_cast<std::size_t>(cols) * 4, frames};
    img = vhx::ImageView{image, rows, cols, ch, static_cast<std::size_t>(cols) * ch, frames};
    return e;
  }
};

struct Timer {
  cudaEvent_t a = nullptr, b = nullptr;
  Timer() {
    cudaEventCreate(&a);
    cudaEventCreate(&b);
  }
  ~Timer() {
    cudaEventDestroy(a);
    cudaEventDestroy(b);
  }
};

void set_counters(benchmark::State& st, const Input& in, const vhx::ExpandStats& s, int frames) {
  st.counters["hints"] = static_cast<double>(s.nodes) / frames;
  st.counters["edges"] = static_cast<double>(s.edges) / frames;
  st.counters["filled"] = static_cast<double>(s.filled) / frames;
  st.counters["frames/s"] =
      benchmark::Counter(frames, benchmark::Counter::kIsIterationInvariantRate);
  st.SetItemsProcessed(st.iterations() * frames * static_cast<std::int64_t>(in.hints.rows()) *
                       in.hints.cols());
}

// The workspace's graph pipeline in a case: the library's default, or one
// named; kBlocks: the default with every batch a block a frame (fewer
// frames than the device's multiprocessors too).
enum Pipe { kDefault, kFused, kFusedSparse, kStaged, kBlocks };

// Batches from `frames` frames on run a block a frame, for a case's scope.
struct FrameBlocksFrom {
  explicit FrameBlocksFrom(std::uint64_t frames) { vhx::detail::set_frame_blocks_min(frames); }
  ~FrameBlocksFrom() { vhx::detail::set_frame_blocks_min(vhx::detail::kFrameBlocksAuto); }
  FrameBlocksFrom(const FrameBlocksFrom&) = delete;
  FrameBlocksFrom& operator=(const FrameBlocksFrom&) = delete;
};

void graph_cuda(benchmark::State& st, std::string set, std::string scene, float radius, int frames,
                vhx::cuda::RankMode mode, bool use_graph, Pipe pipe) {
  std::string why;
  const Input* in = vhx_bench::input(set, scene, &why);
  if (in == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  DeviceFrames d;
  BENCH_CUDA(d.upload(*in, frames));
  cudaStream_t stream;
  BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  vhx::GraphOptions o;
  o.radius = radius;
  FrameBlocksFrom blocks(pipe == kBlocks ? 2 : vhx::detail::kFrameBlocksAuto);
  vhx::cuda::Workspace ws;
  if (pipe == kFused) ws.set_graph_pipeline(vhx::cuda::GraphPipeline::kFused);
  if (pipe == kStaged) ws.set_graph_pipeline(vhx::cuda::GraphPipeline::kStaged);
  if (pipe == kFusedSparse) ws.set_graph_pipeline(vhx::cuda::GraphPipeline::kFusedSparse);
  // Enough edges for these inputs: measure once, then reserve that much.
  vhx::Status s = ws.reserve(in->hints.rows(), in->hints.cols(), frames, 1 << 16);
  if (s.ok()) s = vhx::cuda::graph_expand(ws, d.in, &d.img, d.o, o, stream, mode);
  if (s.ok() && cudaStreamSynchronize(stream) == cudaSuccess && !ws.result().ok()) {
    s = ws.reserve(in->hints.rows(), in->hints.cols(), frames, ws.result().needed());
    if (s.ok()) s = vhx::cuda::graph_expand(ws, d.in, &d.img, d.o, o, stream, mode);
    cudaStreamSynchronize(stream);
  }
  if (s.ok()) s = ws.result();
  if (!s.ok()) {
    st.SkipWithError(s.to_string().c_str());
    return;
  }
  cudaGraphExec_t exec = nullptr;
  if (use_graph) {
    cudaGraph_t graph;
    BENCH_CUDA(cudaStreamBeginCapture(stream, cudaStreamCaptureModeThreadLocal));
    s = vhx::cuda::graph_expand(ws, d.in, &d.img, d.o, o, stream, mode);
    BENCH_CUDA(cudaStreamEndCapture(stream, &graph));
    if (!s.ok()) {
      st.SkipWithError(s.to_string().c_str());
      return;
    }
    BENCH_CUDA(cudaGraphInstantiate(&exec, graph, 0));
    cudaGraphDestroy(graph);
  }
  Timer t;
  for (auto _ : st) {
    cudaEventRecord(t.a, stream);
    if (exec != nullptr) {
      cudaGraphLaunch(exec, stream);
    } else {
      s = vhx::cuda::graph_expand(ws, d.in, &d.img, d.o, o, stream, mode);
    }
    cudaEventRecord(t.b, stream);
    BENCH_CUDA(cudaEventSynchronize(t.b));
    float ms = 0;
    cudaEventElapsedTime(&ms, t.a, t.b);
    st.SetIterationTime(ms / 1e3);
  }
  if (!s.ok() || !ws.result().ok()) {
    st.SkipWithError((s.ok() ? ws.result() : s).to_string().c_str());
    return;
  }
  set_counters(st, *in, ws.stats(), frames);
  st.counters["device_MiB"] = static_cast<double>(ws.device_bytes()) / (1 << 20);
  if (exec != nullptr) cudaGraphExecDestroy(exec);
  cudaStreamDestroy(stream);
}

// Lin 3D; warp false: without fused_warp (kernels/linear_kernels.h), the
// kernels tilings of 8s and 16s took before it.
void linear_cuda(benchmark::State& st, std::string set, std::string scene, int frames, bool warp) {
  struct Scope {
    explicit Scope(bool on) { vhx::detail::set_linear_warp_tiles(on); }
    ~Scope() { vhx::detail::set_linear_warp_tiles(true); }
  } scope(warp);
  std::string why;
  const Input* in = vhx_bench::input(set, scene, &why);
  if (in == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  DeviceFrames d;
  BENCH_CUDA(d.upload(*in, frames));
  cudaStream_t stream;
  BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  vhx::cuda::Workspace ws;
  vhx::Status s = ws.reserve(0, 0, frames, 0);
  if (s.ok()) s = vhx::cuda::linear_expand(ws, d.in, d.o, vhx::LinearOptions{}, stream);
  if (!s.ok()) {
    st.SkipWithError(s.to_string().c_str());
    return;
  }
  Timer t;
  for (auto _ : st) {
    cudaEventRecord(t.a, stream);
    s = vhx::cuda::linear_expand(ws, d.in, d.o, vhx::LinearOptions{}, stream);
    cudaEventRecord(t.b, stream);
    BENCH_CUDA(cudaEventSynchronize(t.b));
    float ms = 0;
    cudaEventElapsedTime(&ms, t.a, t.b);
    st.SetIterationTime(ms / 1e3);
  }
  if (!s.ok()) {
    st.SkipWithError(s.to_string().c_str());
    return;
  }
  set_counters(st, *in, ws.stats(), frames);
  cudaStreamDestroy(stream);
}

std::string short_scene(const std::string& scene) {
  if (scene == kTeddy) return "teddy450x375";
  if (scene == kKitti) return "kitti1242x375";
  if (scene == "middlebury2014/Motorcycle_Q") return "motorcycle741x497";
  return "sceneflow960x540";
}

}  // namespace

void register_cuda_benchmarks() {
  const vhx::Status gpu = vhx::cuda_status();
  if (!gpu.ok()) {
    // Said on stderr, so that a run with no CUDA case says why.
    std::fprintf(stderr, "vhx_bench: no CUDA benchmarks registered: %s\n", gpu.to_string().c_str());
    return;
  }
  using vhx::cuda::RankMode;
  struct G {
    const char* set;
    const char* scene;
    float radius;
    int frames;
    RankMode mode;
    bool graph;
    Pipe pipe = kDefault;  // the workspace's graph pipeline
  };
  // The issue's inputs, VIO-like and LiDAR-like, one frame in each
  // pipeline (GraphPipeline::kFused, one cooperative launch, and kStaged);
  // then the two VIO-like ones replayed from a CUDA graph (launch gaps
  // removed), in each pipeline.
  const G one_frame[] = {{"kp560", kTeddy, 8.f, 1, RankMode::kKey, false},
                         {"kp600", kKitti, 20.f, 1, RankMode::kKey, false},
                         {"lidar5", kKitti, 8.f, 1, RankMode::kKey, false},
                         {"lidar5", kKitti, 20.f, 1, RankMode::kKey, false}};
  std::vector<G> cases;
  for (bool replay : {false, true}) {
    for (Pipe pipe : {kFused, kFusedSparse, kStaged}) {
      for (G g : one_frame) {
        if (replay && g.set != std::string("kp560") && g.set != std::string("kp600")) continue;
        g.graph = replay;
        g.pipe = pipe;
        cases.push_back(g);
      }
    }
  }
  cases.insert(cases.end(),
               {
                   // Thrust-sorted ranks instead of the key minimum
                   {"kp600", kKitti, 20.f, 1, RankMode::kSort, false},
                   {"lidar5", kKitti, 8.f, 1, RankMode::kSort, false},
                   {"lidar5", kKitti, 20.f, 1, RankMode::kSort, false},
                   // batched VIO-like frames (a block a frame from as many frames as
                   // multiprocessors on) and LiDAR-like ones, in each batch path
                   {"kp560", kTeddy, 8.f, 64, RankMode::kKey, false},
                   {"kp600", kKitti, 20.f, 16, RankMode::kKey, false},
                   {"kp600", kKitti, 20.f, 32, RankMode::kKey, false},
                   {"kp600", kKitti, 20.f, 64, RankMode::kKey, false},
                   {"kp600", kKitti, 20.f, 256, RankMode::kKey, false},
                   {"kp560", kTeddy, 8.f, 64, RankMode::kKey, false, kStaged},
                   {"kp600", kKitti, 20.f, 16, RankMode::kKey, false, kBlocks},
                   {"kp600", kKitti, 20.f, 32, RankMode::kKey, false, kStaged},
                   {"kp600", kKitti, 20.f, 64, RankMode::kKey, false, kStaged},
                   {"kp600", kKitti, 20.f, 256, RankMode::kKey, false, kStaged},
                   {"lidar5", kKitti, 8.f, 16, RankMode::kKey, false, kStaged},
                   {"lidar5", kKitti, 8.f, 16, RankMode::kKey, false, kBlocks},
                   {"lidar5", kKitti, 8.f, 64, RankMode::kKey, false, kStaged},
                   {"lidar5", kKitti, 8.f, 64, RankMode::kKey, false},
                   {"lidar1", kKitti, 8.f, 64, RankMode::kKey, false, kStaged},
                   {"lidar1", kKitti, 8.f, 64, RankMode::kKey, false},
                   // sweeps: density (R = 8), radius (5%), image size (5%, R = 8)
                   {"lidar1", kKitti, 8.f, 1, RankMode::kKey, false},
                   {"lidar2", kKitti, 8.f, 1, RankMode::kKey, false},
                   {"lidar10", kKitti, 8.f, 1, RankMode::kKey, false},
                   {"lidar5", kKitti, 4.f, 1, RankMode::kKey, false},
                   {"lidar5", kKitti, 12.f, 1, RankMode::kKey, false},
                   {"lidar5", kTeddy, 8.f, 1, RankMode::kKey, false},
                   {"lidar5", "middlebury2014/Motorcycle_Q", 8.f, 1, RankMode::kKey, false},
                   {"lidar5", "sceneflow/A-0032-0006", 8.f, 1, RankMode::kKey, false},
                   {"lidar1", kKitti, 8.f, 1, RankMode::kKey, false, kFused},
               });
  for (const G& g : cases) {
    std::string name = std::string("graph/cuda/") + short_scene(g.scene) + "/" + g.set + "/R" +
                       std::to_string(static_cast<int>(g.radius));
    if (g.frames > 1) name += "/batch" + std::to_string(g.frames);
    if (g.mode == RankMode::kSort) name += "/thrust-sort";
    if (g.graph) name += "/cuda-graph";
    if (g.pipe != kDefault) {
      name += g.pipe == kFused         ? "/fused"
              : g.pipe == kFusedSparse ? "/fused-sparse"
              : g.pipe == kBlocks      ? "/blocks"
                                       : "/staged";
    }
    benchmark::RegisterBenchmark(name.c_str(), graph_cuda, std::string(g.set), std::string(g.scene),
                                 g.radius, g.frames, g.mode, g.graph, g.pipe)
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  }
  for (const char* set : {"kp600", "lidar5"}) {
    for (int frames : {1, 64}) {
      for (bool warp : {true, false}) {
        if (frames == 1 && !warp) continue;  // one frame runs fused_small either way
        std::string name =
            std::string("linear/cuda/") + short_scene(kKitti) + "/" + set + "/tiles8,16";
        if (frames > 1) name += "/batch" + std::to_string(frames);
        if (!warp) name += "/nowarp";
        benchmark::RegisterBenchmark(name.c_str(), linear_cuda, std::string(set),
                                     std::string(kKitti), frames, warp)
            ->UseManualTime()
            ->Unit(benchmark::kMicrosecond);
      }
    }
  }
}
