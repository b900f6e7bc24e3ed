// Guidance operators at PSMNet's quarter resolution: cost volume
// C = 64, D = 48, 96 x 320; features C = 64; hints at 5% density.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "vhx/backend.h"
#include "vhx/config.h"
#include "vhx/guidance.h"
#include "vhx/views.h"
#if VHX_WITH_CUDA
#include <cuda_runtime_api.h>

#include "vhx/cuda_guidance.h"
#endif

namespace {

namespace g = vhx::guidance;

constexpr int kC = 64, kD = 48, kH = 96, kW = 320;

std::vector<float> random_values(std::size_t n, unsigned seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

std::vector<float> sparse_hints(int rows, int cols, double density, float dmax, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> v(static_cast<std::size_t>(rows) * cols, 0.f);
  for (float& x : v) {
    if (u(rng) < density) x = 1.f + (dmax - 2.f) * u(rng);
  }
  return v;
}

vhx::HintMapView view(float* p, int rows, int cols) {
  return vhx::HintMapView{p, rows, cols, static_cast<std::size_t>(cols) * 4};
}

struct Data {
  std::vector<float> volume =
      random_values(static_cast<std::size_t>(kC) * kD * kH * kW, 1, -1.f, 1.f);
  std::vector<float> fl = random_values(static_cast<std::size_t>(kC) * kH * kW, 2, -0.125f, 0.125f);
  std::vector<float> fr = random_values(static_cast<std::size_t>(kC) * kH * kW, 3, -0.125f, 0.125f);
  std::vector<float> hints_q =
      sparse_hints(kH, kW, 0.05, static_cast<float>(kD), 4);                        // quarter res
  std::vector<float> hints_full = sparse_hints(kH * 4, kW * 4, 0.05, 4.f * kD, 5);  // full res
};
const Data& data() {
  static Data d;
  return d;
}

void cpu_gsm(benchmark::State& st) {
  const Data& d = data();
  std::vector<float> out(d.volume.size());
  std::vector<float> h = d.hints_q;
  const g::VolumeShape sh{1, kC, kD, kH, kW};
  for (auto _ : st) {
    if (!g::gsm_modulate(d.volume.data(), out.data(), sh, view(h.data(), kH, kW)).ok())
      st.SkipWithError("failed");
    benchmark::DoNotOptimize(out.data());
  }
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(d.volume.size()) * 8);
}

void cpu_downsample(benchmark::State& st, g::Downsample mode) {
  const Data& d = data();
  std::vector<float> h = d.hints_full, out(static_cast<std::size_t>(kH) * kW);
  for (auto _ : st) {
    if (!g::downsample_hints(view(h.data(), kH * 4, kW * 4), view(out.data(), kH, kW), 4, mode)
             .ok())
      st.SkipWithError("failed");
    benchmark::DoNotOptimize(out.data());
  }
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(h.size() + out.size()) * 4);
}

void cpu_range(benchmark::State& st) {
  const Data& d = data();
  std::vector<float> h = d.hints_q, out(static_cast<std::size_t>(kD) * kH * kW);
  g::SearchRangeOptions o;
  o.candidates = kD;
  o.dmax = static_cast<float>(kD);
  for (auto _ : st) {
    if (!g::hint_search_range(view(h.data(), kH, kW), out.data(), o).ok())
      st.SkipWithError("failed");
    benchmark::DoNotOptimize(out.data());
  }
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(h.size() + out.size()) * 4);
}

void cpu_confidence(benchmark::State& st) {
  const Data& d = data();
  std::vector<float> h = d.hints_q, f(h.size()), c(h.size());
  const g::FeatureShape sh{1, kC, kH, kW};
  for (auto _ : st) {
    if (!g::confidence_filter(d.fl.data(), d.fr.data(), sh, view(h.data(), kH, kW),
                              view(f.data(), kH, kW), view(c.data(), kH, kW))
             .ok()) {
      st.SkipWithError("failed");
    }
    benchmark::DoNotOptimize(f.data());
  }
  st.SetBytesProcessed(st.iterations() * static_cast<std::int64_t>(d.fl.size() * 2 + h.size() * 3) *
                       4);
}

#if VHX_WITH_CUDA

// Times `op(stream)` with CUDA events, device to device.
template <class Op>
void time_cuda(benchmark::State& st, Op op, std::int64_t bytes) {
  cudaStream_t s;
  cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking);
  cudaEvent_t a, b;
  cudaEventCreate(&a);
  cudaEventCreate(&b);
  if (!op(s).ok()) {
    st.SkipWithError("the operator failed");
    return;
  }
  for (auto _ : st) {
    cudaEventRecord(a, s);
    const vhx::Status r = op(s);
    cudaEventRecord(b, s);
    cudaEventSynchronize(b);
    float ms = 0;
    cudaEventElapsedTime(&ms, a, b);
    st.SetIterationTime(ms / 1e3);
    if (!r.ok()) st.SkipWithError(r.to_string().c_str());
  }
  st.SetBytesProcessed(st.iterations() * bytes);
  cudaEventDestroy(a);
  cudaEventDestroy(b);
  cudaStreamDestroy(s);
}

struct DevBuf {
  float* p = nullptr;
  explicit DevBuf(const std::vector<float>& v) {
    cudaMalloc(reinterpret_cast<void**>(&p), v.size() * 4);
    cudaMemcpy(p, v.data(), v.size() * 4, cudaMemcpyHostToDevice);
    cudaDeviceSynchronize();  // the timed stream is non-blocking
  }
  explicit DevBuf(std::size_t n) { cudaMalloc(reinterpret_cast<void**>(&p), n * 4); }
  ~DevBuf() { cudaFree(p); }
};

void cuda_gsm(benchmark::State& st) {
  const Data& d = data();
  DevBuf vol(d.volume), out(d.volume.size()), h(d.hints_q);
  const g::VolumeShape sh{1, kC, kD, kH, kW};
  time_cuda(
      st,
      [&](cudaStream_t s) {
        return vhx::cuda::gsm_modulate(vol.p, out.p, sh, view(h.p, kH, kW), g::GsmOptions{}, s);
      },
      static_cast<std::int64_t>(d.volume.size()) * 8);
}

void cuda_downsample(benchmark::State& st, g::Downsample mode) {
  const Data& d = data();
  DevBuf h(d.hints_full), out(static_cast<std::size_t>(kH) * kW);
  time_cuda(
      st,
      [&](cudaStream_t s) {
        return vhx::cuda::downsample_hints(view(h.p, kH * 4, kW * 4), view(out.p, kH, kW), 4, mode,
                                           s);
      },
      static_cast<std::int64_t>(d.hints_full.size() + static_cast<std::size_t>(kH) * kW) * 4);
}

void cuda_range(benchmark::State& st) {
  const Data& d = data();
  DevBuf h(d.hints_q), out(static_cast<std::size_t>(kD) * kH * kW);
  g::SearchRangeOptions o;
  o.candidates = kD;
  o.dmax = static_cast<float>(kD);
  time_cuda(
      st,
      [&](cudaStream_t s) { return vhx::cuda::hint_search_range(view(h.p, kH, kW), out.p, o, s); },
      static_cast<std::int64_t>(d.hints_q.size() * (1 + kD)) * 4);
}

void cuda_confidence(benchmark::State& st) {
  const Data& d = data();
  DevBuf fl(d.fl), fr(d.fr), h(d.hints_q), f(d.hints_q.size()), c(d.hints_q.size());
  const g::FeatureShape sh{1, kC, kH, kW};
  time_cuda(
      st,
      [&](cudaStream_t s) {
        return vhx::cuda::confidence_filter(fl.p, fr.p, sh, view(h.p, kH, kW), view(f.p, kH, kW),
                                            view(c.p, kH, kW), g::ConfidenceOptions{}, s);
      },
      static_cast<std::int64_t>(d.fl.size() * 2 + d.hints_q.size() * 3) * 4);
}

#endif

}  // namespace

void register_guidance_benchmarks() {
  benchmark::RegisterBenchmark("guidance/cpu/gsm_modulate/C64xD48x96x320", cpu_gsm)
      ->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("guidance/cpu/downsample_nearest/384x1280->96x320", cpu_downsample,
                               g::Downsample::kNearest)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cpu/downsample_valid_mean/384x1280->96x320",
                               cpu_downsample, g::Downsample::kValidMean)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cpu/search_range/K48x96x320", cpu_range)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cpu/confidence_filter/C64x96x320", cpu_confidence)
      ->Unit(benchmark::kMicrosecond);
#if VHX_WITH_CUDA
  if (!vhx::cuda_status().ok()) return;
  benchmark::RegisterBenchmark("guidance/cuda/gsm_modulate/C64xD48x96x320", cuda_gsm)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cuda/downsample_nearest/384x1280->96x320", cuda_downsample,
                               g::Downsample::kNearest)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cuda/downsample_valid_mean/384x1280->96x320",
                               cuda_downsample, g::Downsample::kValidMean)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cuda/search_range/K48x96x320", cuda_range)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("guidance/cuda/confidence_filter/C64x96x320", cuda_confidence)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
#endif
}
