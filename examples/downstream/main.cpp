// Links against an installed vhx and expands the spec's worked example on
// every backend this machine can run; with a CUDA build, also through the
// integrator's API: a plan, scratch the caller allocates, and an outcome the
// stream writes into pinned host memory.
#include <cstdio>

#include <vhx/vhx.h>

#if DOWNSTREAM_WITH_CUDA
#include <cuda_runtime_api.h>
#include <vhx/cuda.h>

// The spec's example on the GPU with caller-owned memory; returns 0 on
// success, 1 on a wrong result, and skips (0) without a GPU.
static int plan_api_example(const vhx::HintMap& hints) {
  if (!vhx::cuda_status().ok()) {
    std::printf("plan API: skipped (%s)\n", vhx::cuda_status().message().c_str());
    return 0;
  }
  vhx::cuda::PlanShape shape;
  shape.rows = hints.rows();
  shape.cols = hints.cols();
  shape.edge_capacity = 1024;
  vhx::cuda::Plan plan;
  vhx::Status s = vhx::cuda::Plan::create(shape, &plan);
  if (!s.ok()) return std::fprintf(stderr, "%s\n", s.to_string().c_str()), 1;
  const std::size_t bytes = hints.values().size() * sizeof(float);
  void *scratch = nullptr, *d_in = nullptr, *d_out = nullptr;
  vhx::cuda::Outcome* outcome = nullptr;  // pinned: the stream writes it, no copy
  cudaStream_t stream = nullptr;
  if (cudaMalloc(&scratch, plan.scratch_bytes()) != cudaSuccess || cudaMalloc(&d_in, bytes) ||
      cudaMalloc(&d_out, bytes) ||
      cudaHostAlloc(reinterpret_cast<void**>(&outcome), vhx::cuda::outcome_bytes(1),
                    cudaHostAllocMapped) ||
      cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking)) {
    return std::fprintf(stderr, "CUDA allocation failed\n"), 1;
  }
  // On the stream that expands: a plain cudaMemcpy runs on the legacy default
  // stream, which a non-blocking stream does not wait for.
  cudaMemcpyAsync(d_in, hints.data(), bytes, cudaMemcpyHostToDevice, stream);
  const std::size_t pitch = static_cast<std::size_t>(hints.cols()) * sizeof(float);
  s = vhx::cuda::graph_expand(
      plan, {scratch, plan.scratch_bytes()},
      vhx::ConstHintMapView{static_cast<float*>(d_in), hints.rows(), hints.cols(), pitch}, nullptr,
      vhx::HintMapView{static_cast<float*>(d_out), hints.rows(), hints.cols(), pitch},
      vhx::GraphOptions{}, outcome, stream);
  cudaEvent_t done;
  cudaEventCreateWithFlags(&done, cudaEventDisableTiming);
  cudaEventRecord(done, stream);
  cudaEventSynchronize(done);  // an event of our own: the outcome is then in host memory
  vhx::HintMap out(hints.rows(), hints.cols());
  cudaMemcpy(out.data(), d_out, bytes, cudaMemcpyDeviceToHost);
  const vhx::Status r = vhx::cuda::outcome_status(*outcome);
  std::printf("plan API: %zu scratch bytes, %s, row 2 = %g %g %g, %llu edge(s)\n",
              plan.scratch_bytes(), r.to_string().c_str(), out.at(2, 6), out.at(2, 7), out.at(2, 8),
              static_cast<unsigned long long>(outcome->total.edges));
  const bool good = s.ok() && r.ok() && out.at(2, 7) == 12.f && outcome->total.filled == 3;
  cudaEventDestroy(done);
  cudaStreamDestroy(stream);
  cudaFreeHost(outcome);
  cudaFree(scratch);
  cudaFree(d_in);
  cudaFree(d_out);
  return good ? 0 : 1;
}
#endif

int main() {
  vhx::HintMap hints(5, 12);
  hints.at(2, 5) = 10.f;
  hints.at(2, 9) = 14.f;
  for (vhx::Backend b : vhx::available_backends()) {
    vhx::HintMap out(5, 12);
    vhx::ExpandStats stats;
    const vhx::Status s =
        vhx::graph_expand(hints.view(), nullptr, out.view(), vhx::GraphOptions{}, &stats, b);
    if (!s.ok()) {
      std::fprintf(stderr, "vhx_downstream: %s\n", s.to_string().c_str());
      return 1;
    }
    std::printf("vhx %s on %s: row 2 = %g %g %g %g %g (%llu edge, %llu filled)\n",
                VHX_VERSION_STRING, vhx::backend_name(b), out.at(2, 5), out.at(2, 6), out.at(2, 7),
                out.at(2, 8), out.at(2, 9), static_cast<unsigned long long>(stats.edges),
                static_cast<unsigned long long>(stats.filled));
    if (out.at(2, 7) != 12.f) return 1;
  }
  std::printf("CUDA backend: %s\n",
              vhx::cuda_built() ? vhx::cuda_device_description().c_str() : "not built");
#if DOWNSTREAM_WITH_CUDA
  return plan_api_example(hints);
#else
  return 0;
#endif
}
