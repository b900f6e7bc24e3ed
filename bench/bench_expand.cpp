// Throughput of both expansions, CPU and CUDA, on hints taken from real
// scenes (see bench/README.md for the figures and how they were measured).
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bench/inputs.h"
#include "vhx/config.h"
#include "vhx/graph.h"
#include "vhx/linear.h"

namespace {

using vhx_bench::Input;

const char* kTeddy = "middlebury2003/teddy";
const char* kKitti = "kitti2015/000046_10";

void set_counters(benchmark::State& st, const Input& in, const vhx::ExpandStats& s) {
  st.counters["hints"] = static_cast<double>(s.nodes);
  st.counters["edges"] = static_cast<double>(s.edges);
  st.counters["filled"] = static_cast<double>(s.filled);
  st.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(in.hints.rows()) *
                       in.hints.cols());
}

void graph_cpu(benchmark::State& st, std::string set, std::string scene, float radius,
               bool workspace) {
  std::string why;
  const Input* in = vhx_bench::input(set, scene, &why);
  if (in == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  vhx::GraphOptions o;
  o.radius = radius;
  const vhx::ImageView iv = in->image.view();
  vhx::HintMap out(in->hints.rows(), in->hints.cols());
  vhx::ExpandStats s;
  vhx::CpuWorkspace ws;  // `workspace` rows: one kept across the calls, as a pipeline would
  auto call = [&] {
    return workspace ? vhx::graph_expand(ws, in->hints.view(), &iv, out.view(), o, &s)
                     : vhx::graph_expand(in->hints.view(), &iv, out.view(), o, &s);
  };
  // One call before the timed ones: the steady state of a loop of frames,
  // where the workspace (the row's, or the plain call's thread workspace)
  // has grown to the frame. Without it a row of a few iterations counted
  // its workspace's growth (KITTI 5% LiDAR at R = 20: 94-100 ms against
  // 76-77 ms).
  const vhx::Status first = call();
  if (!first.ok()) {
    st.SkipWithError(first.to_string().c_str());
    return;
  }
  for (auto _ : st) {
    const vhx::Status status = call();
    if (!status.ok()) {
      st.SkipWithError(status.to_string().c_str());
      return;
    }
    benchmark::DoNotOptimize(out.data());
  }
  set_counters(st, *in, s);
  // The host memory the call's workspace holds after it (the plain call's is
  // the thread's, kept while it is at most kThreadCpuWorkspaceKeep).
  st.counters["held_MiB"] = static_cast<double>(workspace ? ws.bytes()
                                                : vhx::thread_cpu_workspace() != nullptr
                                                    ? vhx::thread_cpu_workspace()->bytes()
                                                    : 0) /
                            (1024.0 * 1024.0);
}

void linear_cpu(benchmark::State& st, std::string set, std::string scene) {
  std::string why;
  const Input* in = vhx_bench::input(set, scene, &why);
  if (in == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  vhx::HintMap out(in->hints.rows(), in->hints.cols());
  vhx::ExpandStats s;
  for (auto _ : st) {
    const vhx::Status status =
        vhx::linear_expand(in->hints.view(), out.view(), vhx::LinearOptions{}, &s);
    if (!status.ok()) {
      st.SkipWithError(status.to_string().c_str());
      return;
    }
    benchmark::DoNotOptimize(out.data());
  }
  set_counters(st, *in, s);
}

// name: what/where/input/radius, e.g. "graph/cpu/kitti/lidar5/R8"
std::string short_scene(const std::string& scene) {
  if (scene == kTeddy) return "teddy450x375";
  if (scene == kKitti) return "kitti1242x375";
  if (scene == "middlebury2014/Motorcycle_Q") return "motorcycle741x497";
  return "sceneflow960x540";
}

}  // namespace

void register_cpu_benchmarks() {
  struct G {
    const char* set;
    const char* scene;
    float radius;
  };
  const std::vector<G> graph = {
      // The issue's reference frames: the paper's Python takes ~0.1 s and ~16 s on them.
      {"kp560", kTeddy, 8.f},
      {"lidar5", kKitti, 8.f},
      // VIO-like and LiDAR-like at R = 20
      {"kp600", kKitti, 20.f},
      {"lidar5", kKitti, 20.f},
      // issue 12's second CPU reference: KITTI 1% LiDAR at R = 20
      {"lidar1", kKitti, 20.f},
      // sweeps: hint density (KITTI, R = 8), radius (KITTI 5%), image size (5%, R = 8)
      {"lidar1", kKitti, 8.f},
      {"lidar2", kKitti, 8.f},
      {"lidar10", kKitti, 8.f},
      {"lidar5", kKitti, 4.f},
      {"lidar5", kKitti, 12.f},
      {"lidar5", kTeddy, 8.f},
      {"lidar5", "middlebury2014/Motorcycle_Q", 8.f},
      {"lidar5", "sceneflow/A-0032-0006", 8.f},
  };
  for (const G& g : graph) {
    const std::string name = std::string("graph/cpu/") + short_scene(g.scene) + "/" + g.set + "/R" +
                             std::to_string(static_cast<int>(g.radius));
    for (bool ws : {false, true}) {
      benchmark::RegisterBenchmark((name + (ws ? "/workspace" : "")).c_str(), graph_cpu,
                                   std::string(g.set), std::string(g.scene), g.radius, ws)
          ->Unit(benchmark::kMillisecond);
    }
  }
  for (const char* set : {"kp600", "lidar5"}) {
    const std::string name =
        std::string("linear/cpu/") + short_scene(kKitti) + "/" + set + "/tiles8,16";
    benchmark::RegisterBenchmark(name.c_str(), linear_cpu, std::string(set), std::string(kKitti))
        ->Unit(benchmark::kMillisecond);
  }
}

void register_guidance_benchmarks();
void register_stereo_benchmarks();
#if VHX_WITH_CUDA
void register_cuda_benchmarks();
#endif

int main(int argc, char** argv) {
  benchmark::AddCustomContext("vhx", VHX_VERSION_STRING);
  benchmark::AddCustomContext("inputs", vhx_bench::inputs_dir());
  benchmark::AddCustomContext("gpu", vhx::cuda_device_description());
  register_cpu_benchmarks();
  register_guidance_benchmarks();
  register_stereo_benchmarks();
#if VHX_WITH_CUDA
  register_cuda_benchmarks();
#endif
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
