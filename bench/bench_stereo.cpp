// Guided stereo benchmarks: the CPU matcher on one thread, OpenCV's
// StereoSGBM on the same pair (where this build has calib3d), and the CUDA
// matcher device to device (CUDA events), unguided and guided (graph
// expansion + guidance + SGM in one stream). KITTI 1242x375 and Middlebury
// Motorcycle_Q (741x497; the data set holds no half-size Middlebury pair),
// D = 128, 4 and 8 paths.
#include <benchmark/benchmark.h>

#include <string>

#include "bench/inputs.h"
#include "vhx/graph.h"
#include "vhx/stereo.h"
#if VHX_BENCH_WITH_SGBM
#include <opencv2/calib3d.hpp>
#endif
#if VHX_WITH_CUDA
#include <cuda_runtime_api.h>

#include "vhx/cuda.h"
#include "vhx/cuda_stereo.h"
#endif

namespace {

struct Pair {
  vhx::Image left, right;  // grey
  vhx::HintMap hints;      // kp600 / kp560 corner hints
};

const Pair* pair(const std::string& scene, std::string* why) {
  static std::map<std::string, Pair> cache;
  auto it = cache.find(scene);
  if (it != cache.end()) return &it->second;
  const vhx_bench::Input* in = vhx_bench::input("kp600", scene, why);
  if (in == nullptr) return nullptr;
  Pair p;
  vhx::Image right;
  const vhx::Status s =
      vhx::read_image(vhx_bench::inputs_dir() + "/kp560/" + scene + ".right.ppm", &right);
  if (!s.ok()) {
    *why = s.message() + " (run scripts/prepare-bench-inputs.sh)";
    return nullptr;
  }
  if (!vhx::to_grey(in->image.view(), &p.left).ok() || !vhx::to_grey(right.view(), &p.right).ok()) {
    *why = "grey conversion failed";
    return nullptr;
  }
  p.hints = in->hints;
  return &cache.emplace(scene, std::move(p)).first->second;
}

void stereo_cpu(benchmark::State& st, std::string scene, int paths, bool guided) {
  std::string why;
  const Pair* p = pair(scene, &why);
  if (p == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  vhx::StereoOptions o;
  o.max_disparity = 128;
  o.paths = paths;
  vhx::HintMap dense(p->left.rows(), p->left.cols()), out(p->left.rows(), p->left.cols());
  if (guided) {
    o.guidance = vhx::StereoGuidance::kGsm;
    vhx::GraphOptions g;
    g.radius = 20.f;
    g.tau = 0.f;
    if (!vhx::graph_expand(p->hints.view(), nullptr, dense.view(), g, nullptr).ok()) {
      st.SkipWithError("expansion failed");
      return;
    }
  }
  const vhx::ConstHintMapView hv = dense.view();
  for (auto _ : st) {
    const vhx::Status s =
        vhx::stereo_match(p->left.view(), p->right.view(), guided ? &hv : nullptr, out.view(), o);
    if (!s.ok()) {
      st.SkipWithError(s.to_string().c_str());
      return;
    }
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(p->left.rows()) *
                       p->left.cols());
}

#if VHX_BENCH_WITH_SGBM
void sgbm_cpu(benchmark::State& st, std::string scene) {
  std::string why;
  const Pair* p = pair(scene, &why);
  if (p == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  cv::setNumThreads(1);
  const cv::Mat l(p->left.rows(), p->left.cols(), CV_8UC1,
                  const_cast<std::uint8_t*>(p->left.data()));
  const cv::Mat r(p->right.rows(), p->right.cols(), CV_8UC1,
                  const_cast<std::uint8_t*>(p->right.data()));
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(0, 128, 5, 8 * 25, 32 * 25, 1, 0, 10, 100,
                                                        2, cv::StereoSGBM::MODE_SGBM);
  cv::Mat d;
  for (auto _ : st) sgbm->compute(l, r, d);
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(p->left.rows()) *
                       p->left.cols());
}
#endif

#if VHX_WITH_CUDA
void stereo_cuda(benchmark::State& st, std::string scene, int paths, bool guided, bool fused) {
  std::string why;
  const Pair* p = pair(scene, &why);
  if (p == nullptr) {
    st.SkipWithError(why.c_str());
    return;
  }
  const int rows = p->left.rows(), cols = p->left.cols();
  const std::size_t n = static_cast<std::size_t>(rows) * cols;
  std::uint8_t *dl = nullptr, *dr = nullptr;
  float *dh = nullptr, *dd = nullptr, *dout = nullptr;
  void* scratch = nullptr;
  vhx::cuda::StereoPlan plan;
  vhx::Status s = vhx::cuda::StereoPlan::create({rows, cols, 1, 128}, &plan);
  if (!s.ok() || cudaMalloc(reinterpret_cast<void**>(&dl), n) ||
      cudaMalloc(reinterpret_cast<void**>(&dr), n) ||
      cudaMalloc(reinterpret_cast<void**>(&dh), 4 * n) ||
      cudaMalloc(reinterpret_cast<void**>(&dd), 4 * n) ||
      cudaMalloc(reinterpret_cast<void**>(&dout), 4 * n) ||
      cudaMalloc(&scratch, plan.scratch_bytes())) {
    st.SkipWithError("allocation failed");
    return;
  }
  cudaMemcpy(dl, p->left.data(), n, cudaMemcpyHostToDevice);
  cudaMemcpy(dr, p->right.data(), n, cudaMemcpyHostToDevice);
  cudaMemcpy(dh, p->hints.data(), 4 * n, cudaMemcpyHostToDevice);
  cudaDeviceSynchronize();  // the timed stream is non-blocking
  const vhx::ImageView L{dl, rows, cols, 1, static_cast<std::size_t>(cols)};
  const vhx::ImageView R{dr, rows, cols, 1, static_cast<std::size_t>(cols)};
  const vhx::ConstHintMapView H{dh, rows, cols, static_cast<std::size_t>(cols) * 4};
  const vhx::HintMapView Dn{dd, rows, cols, static_cast<std::size_t>(cols) * 4};
  const vhx::HintMapView O{dout, rows, cols, static_cast<std::size_t>(cols) * 4};
  cudaStream_t stream;
  cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking);
  vhx::cuda::Workspace ws;
  ws.set_graph_pipeline(fused ? vhx::cuda::GraphPipeline::kFused
                              : vhx::cuda::GraphPipeline::kStaged);
  s = ws.reserve(rows, cols, 1, 1 << 20);
  vhx::StereoOptions o;
  o.max_disparity = 128;
  o.paths = paths;
  if (guided) o.guidance = vhx::StereoGuidance::kGsm;
  vhx::GraphOptions g;
  g.radius = 20.f;
  g.tau = 0.f;
  const vhx::ConstHintMapView dense = Dn;
  cudaEvent_t a, b;
  cudaEventCreate(&a);
  cudaEventCreate(&b);
  for (auto _ : st) {
    cudaEventRecord(a, stream);
    if (guided && s.ok()) s = vhx::cuda::graph_expand(ws, H, nullptr, Dn, g, stream);
    if (s.ok())
      s = vhx::cuda::stereo_match(plan, {scratch, plan.scratch_bytes()}, L, R,
                                  guided ? &dense : nullptr, O, o, nullptr, stream);
    cudaEventRecord(b, stream);
    cudaEventSynchronize(b);
    float ms = 0;
    cudaEventElapsedTime(&ms, a, b);
    st.SetIterationTime(ms / 1e3);
  }
  if (!s.ok() || (guided && !ws.result().ok()))
    st.SkipWithError((s.ok() ? ws.result() : s).to_string().c_str());
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  cudaStreamDestroy(stream);
  for (void* q : {static_cast<void*>(dl), static_cast<void*>(dr), static_cast<void*>(dh),
                  static_cast<void*>(dd), static_cast<void*>(dout), scratch})
    cudaFree(q);
}
#endif

}  // namespace

void register_stereo_benchmarks() {
  for (const char* scene : {"kitti2015/000046_10", "middlebury2014/Motorcycle_Q"}) {
    const std::string tag = std::string(scene).find("kitti") != std::string::npos
                                ? "kitti1242x375"
                                : "motorcycle741x497";
    for (int paths : {4, 8}) {
      for (bool guided : {false, true}) {
        const std::string name = "stereo/cpu/" + tag + "/D128/paths" + std::to_string(paths) +
                                 (guided ? "/graph-guided" : "/unguided");
        benchmark::RegisterBenchmark(name.c_str(), stereo_cpu, std::string(scene), paths, guided)
            ->Unit(benchmark::kMillisecond)
            ->Iterations(2);
#if VHX_WITH_CUDA
        if (vhx::cuda_status().ok()) {
          const std::string cname = "stereo/cuda/" + tag + "/D128/paths" + std::to_string(paths) +
                                    (guided ? "/graph-guided" : "/unguided");
          benchmark::RegisterBenchmark(cname.c_str(), stereo_cuda, std::string(scene), paths,
                                       guided, false)
              ->UseManualTime()
              ->Unit(benchmark::kMicrosecond);
          // The expansion as one cooperative launch (GraphPipeline::kFused).
          if (guided) {
            benchmark::RegisterBenchmark((cname + "-fused").c_str(), stereo_cuda,
                                         std::string(scene), paths, guided, true)
                ->UseManualTime()
                ->Unit(benchmark::kMicrosecond);
          }
        }
#endif
      }
    }
#if VHX_BENCH_WITH_SGBM
    benchmark::RegisterBenchmark(("stereo/cpu/" + tag + "/D128/opencv-StereoSGBM").c_str(),
                                 sgbm_cpu, std::string(scene))
        ->Unit(benchmark::kMillisecond)
        ->Iterations(3);
#endif
  }
}
